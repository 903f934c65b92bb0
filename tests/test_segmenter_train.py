"""Training the segmenter on a tiny collected set: the loss falls, a resumed run is exact, the
weights load (and a damaged file gives one clear error), ONNX Runtime agrees with torch."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from pcrgn.cli import app
from pcrgn.perception.learned.collect import CollectConfig, collect, scene_views
from pcrgn.perception.learned.data import collected_views
from pcrgn.perception.learned.loss import LossConfig
from pcrgn.perception.learned.model import YolactConfig
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS, PostprocessConfig, merge_scales
from pcrgn.perception.learned.quantize import AP_TOLERANCE, int8_path
from pcrgn.perception.learned.runtime import LearnedSegmenter, export_onnx
from pcrgn.perception.learned.segmenter_eval import export
from pcrgn.perception.learned.segmenter_weights import (
    WeightsError,
    load_weights,
    manifest_path,
    save_weights,
    write_manifest,
)
from pcrgn.perception.learned.train import TrainConfig, train

SMALL = YolactConfig(width=8, fpn_channels=16, num_prototypes=4)


def tiny(steps: int, **overrides) -> TrainConfig:
    values = {"steps": steps, "batch_size": 2, "warmup": 2, "checkpoint_every": 2, "eval_every": 1000, "val_limit": 2}
    return TrainConfig(**{**values, "log_every": 2, "threads": 1, "model": SMALL, **overrides})


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("seg_tiny")
    collect([0], out, CollectConfig(views=6))
    return out


@pytest.mark.slow
def test_training_lowers_the_loss(dataset, tmp_path) -> None:
    train(dataset, dataset, tmp_path / "run", tiny(24, batch_size=4, lr=3e-3, log_every=4))
    history = json.loads((tmp_path / "run" / "history.json").read_text())
    first, last = history["loss"][0]["total"], history["loss"][-1]["total"]
    assert last < 0.85 * first, (first, last)  # measured: 17.7 -> 13.7 (0.77)
    assert (tmp_path / "run" / "best.pt").exists() and (tmp_path / "run" / "curves.png").exists()
    assert "step 24/24" in (tmp_path / "run" / "log.txt").read_text()


def test_a_resumed_run_ends_in_the_same_state_as_an_uninterrupted_one(
    dataset, tmp_path, monkeypatch, interrupt_after_checkpoint
) -> None:
    train(dataset, dataset, tmp_path / "straight", tiny(4))
    interrupt_after_checkpoint(2)
    with pytest.raises(KeyboardInterrupt):
        train(dataset, dataset, tmp_path / "resumed", tiny(4))
    monkeypatch.undo()
    train(dataset, dataset, tmp_path / "resumed", tiny(4))
    straight = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=False)
    resumed = torch.load(tmp_path / "resumed" / "checkpoint.pt", weights_only=False)
    assert resumed["state"]["step"] == 4
    for name, value in straight["model"].items():
        assert torch.equal(value, resumed["model"][name]), name
    assert "resumed at step 2" in (tmp_path / "resumed" / "log.txt").read_text()


def test_a_run_folder_refuses_another_config(dataset, tmp_path) -> None:
    train(dataset, dataset, tmp_path / "run", tiny(2))
    with pytest.raises(ValueError, match="another config"):
        train(dataset, dataset, tmp_path / "run", tiny(2, lr=1e-2))


def test_a_run_records_how_many_anchors_each_box_claims(dataset, tmp_path) -> None:
    train(dataset, dataset, tmp_path / "run", tiny(2, loss=LossConfig(claimed_anchors=4)))
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["loss"]["claimed_anchors"] == 4 and config["loss"]["claim_floor"] == 0.3
    with pytest.raises(ValueError, match="another config"):
        train(dataset, dataset, tmp_path / "run", tiny(2))
    with pytest.raises(ValueError, match="claimed_anchors"):
        LossConfig(claimed_anchors=0)
    with pytest.raises(ValueError, match="claim_floor"):
        LossConfig(claim_floor=0.6)


@pytest.fixture(scope="module")
def trained_weights(dataset, tmp_path_factory):
    run = tmp_path_factory.mktemp("seg_run")
    train(dataset, dataset, run, tiny(6))
    return run / "best.pt"


def test_onnx_runtime_agrees_with_torch(trained_weights, dataset) -> None:
    model, _ = load_weights(trained_weights)
    export_onnx(model, trained_weights.with_suffix(".onnx"))
    rgb = np.asarray(
        __import__("PIL.Image", fromlist=["Image"]).open(next((dataset / "images").iterdir())).convert("RGB")
    )
    frame_rgb = np.repeat(np.repeat(rgb, 2, axis=0), 2, axis=1)  # a 640x480 frame as the agent gets it
    torch_seg = LearnedSegmenter(trained_weights, backend="torch")
    onnx_seg = LearnedSegmenter(trained_weights, backend="onnxruntime")
    a, b = torch_seg.outputs(rgb), onnx_seg.outputs(rgb)
    for name in a:
        assert torch.allclose(a[name], b[name], atol=1e-4), name
    found_torch, found_onnx = torch_seg.instances(frame_rgb), onnx_seg.instances(frame_rgb)
    assert found_torch.masks.shape[1:] == (480, 640)
    assert np.array_equal(found_torch.classes, found_onnx.classes)
    assert np.allclose(found_torch.scores, found_onnx.scores, atol=1e-4)


def test_export_replaces_a_shipped_model_with_its_manifests(trained_weights, dataset, tmp_path) -> None:
    images = [view.image for view in scene_views(0, views=2)]
    export(trained_weights, tmp_path, images, "first")
    other = tmp_path / "other.pt"
    model, info = load_weights(trained_weights)
    torch.nn.init.normal_(next(model.parameters()))  # other weights of the same size
    save_weights(other, model, info)
    export(other, tmp_path, images, "second")  # over the first export and its manifests
    manifest = json.loads((tmp_path / "segmenter.pt.json").read_text())
    assert manifest["command"] == "second"
    assert LearnedSegmenter(tmp_path / "segmenter.pt").outputs(images[0])


def test_weights_carry_their_runtime_bar_and_a_segmenter_runs_at_it(trained_weights, tmp_path) -> None:
    images = [view.image for view in scene_views(0, views=1)]
    export(trained_weights, tmp_path, images, "default bar")
    assert LearnedSegmenter(tmp_path / "segmenter.pt").postprocess == PostprocessConfig()
    export(trained_weights, tmp_path, images, "own bar", score_threshold=0.4)
    shipped = tmp_path / "segmenter.pt"
    assert load_weights(shipped)[1]["score_threshold"] == 0.4
    assert LearnedSegmenter(shipped).postprocess.score_threshold == 0.4
    assert LearnedSegmenter(shipped, postprocess=AP_POSTPROCESS).postprocess == AP_POSTPROCESS  # asked for
    export(trained_weights, tmp_path, images, "default again")  # a bar is not left from an export before
    assert "score_threshold" not in load_weights(shipped)[1]
    with pytest.raises(ValueError, match="score_threshold"):
        export(trained_weights, tmp_path, images, "no bar", score_threshold=1.5)


def test_an_8_bit_graph_is_calibrated_scored_and_never_left_beside_other_weights(
    trained_weights, dataset, tmp_path, monkeypatch
) -> None:
    views = collected_views(dataset)
    images = views[0][:2]
    result = export(trained_weights, tmp_path, images, "with int8", int8_views=views)
    shipped = tmp_path / "segmenter.pt"
    manifest = json.loads(manifest_path(shipped).read_text())
    assert manifest["int8"] == result["int8"] and manifest["int8"]["calibration_views"] == len(views[0])
    assert manifest["latency"]["onnxruntime-int8_ms"] > 0
    assert manifest["int8"]["agree"] == (manifest["int8"]["float_ap"] - manifest["int8"]["int8_ap"] <= AP_TOLERANCE)
    float_graph = LearnedSegmenter(shipped, backend="onnxruntime")
    eight_bit = LearnedSegmenter(shipped, backend="onnxruntime-int8")
    a, b = float_graph.outputs(images[0]), eight_bit.outputs(images[0])
    for name in a:  # 8-bit steps of each tensor's range: close to the float outputs, not equal to them
        spread = float(a[name].max() - a[name].min())
        error = (a[name] - b[name]).abs()
        # measured on this tiny network: mean 0.2-0.9% of the range, the largest 2.5-11%
        assert a[name].shape == b[name].shape and 0 < float(error.mean()) < 0.02 * spread, name
        assert float(error.max()) < 0.25 * spread, name

    graph = int8_path(shipped)
    graph.write_bytes(graph.read_bytes()[:-10])
    with pytest.raises(WeightsError, match="truncated or replaced"):
        LearnedSegmenter(shipped, backend="onnxruntime-int8")

    monkeypatch.setattr("pcrgn.perception.learned.segmenter_eval.AP_TOLERANCE", -1.0)  # no 8-bit graph agrees
    refused = export(trained_weights, tmp_path, images, "refused", int8_views=views)
    assert not refused["int8"]["agree"] and refused["backend"] in ("torch", "onnxruntime")
    export(trained_weights, tmp_path, images, "float only")
    assert not graph.exists() and not manifest_path(graph).exists()
    with pytest.raises(WeightsError, match="--int8"):
        LearnedSegmenter(shipped, backend="onnxruntime-int8")


def test_damaged_or_foreign_weights_give_one_clear_error(trained_weights, tmp_path) -> None:
    with pytest.raises(WeightsError, match="not found"):
        load_weights(tmp_path / "missing.pt")
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(trained_weights.read_bytes()[:1000])
    with pytest.raises(WeightsError, match="cannot be read"):
        load_weights(truncated)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(WeightsError, match="not a PCRGN segmenter"):
        load_weights(foreign)
    # a manifest catches a file replaced after it was written
    shipped = tmp_path / "segmenter.pt"
    shipped.write_bytes(trained_weights.read_bytes())
    write_manifest(shipped)
    load_weights(shipped)
    shipped.write_bytes(trained_weights.read_bytes()[:-10])
    with pytest.raises(WeightsError, match="truncated or replaced") as error:
        load_weights(shipped)
    assert str(shipped) in str(error.value) and "BENCHMARKS.md" in str(error.value)


def test_weights_of_another_shape_are_refused(trained_weights, tmp_path) -> None:
    model, _ = load_weights(trained_weights)
    path = tmp_path / "other.pt"
    save_weights(path, model)
    payload = torch.load(path, weights_only=True)
    payload["config"]["width"] = 12
    torch.save(payload, path)
    with pytest.raises(WeightsError, match="do not fit"):
        load_weights(path)


def test_a_new_run_can_start_from_trained_weights(trained_weights, dataset, tmp_path) -> None:
    train(dataset, dataset, tmp_path / "more", tiny(2), init=trained_weights)
    assert f"initialised from {trained_weights}" in (tmp_path / "more" / "log.txt").read_text()
    with pytest.raises(ValueError, match="another shape"):
        train(dataset, dataset, tmp_path / "other", tiny(2, model=YolactConfig(width=12)), init=trained_weights)


def test_a_network_trained_on_windows_of_full_frames_ships_at_full_resolution(
    trained_weights, dataset, tmp_path
) -> None:
    full = tmp_path / "full"
    collect([0], full, CollectConfig(views=3, scale=1))
    train(full, full, tmp_path / "run", tiny(2), init=trained_weights)  # 320x240 windows, val on 640x480 frames
    assert "val step 2" in (tmp_path / "run" / "log.txt").read_text()
    frames = [view.image for view in scene_views(0, views=2, scale=1)]
    export(tmp_path / "run" / "best.pt", tmp_path / "shipped", frames, "full", (480, 640), {"hand": [(240, 320)]})
    shipped = LearnedSegmenter(tmp_path / "shipped" / "segmenter.pt", backend="torch")
    assert shipped.input_size == (480, 640) and shipped.info["trained_input"] == [240, 320]
    assert shipped.inputs == {"hand": ((240, 320),)} and shipped.inputs_for("head") == ((480, 640),)
    trained, _ = load_weights(tmp_path / "run" / "best.pt")
    assert torch.equal(shipped.model.anchors, trained.anchors_at(480, 640))
    with torch.no_grad():  # the same network: the frame's outputs as the trained weights give them
        expected = trained(torch.from_numpy(frames[0]).permute(2, 0, 1)[None].float() / 255.0)
    for name, value in shipped.outputs(frames[0]).items():
        assert torch.allclose(value, expected[name], atol=1e-5), name
    # a hand frame runs at 320x240: what the trained weights make of the frame at their own input
    at_trained = LearnedSegmenter(tmp_path / "run" / "best.pt", backend="torch").instances(frames[0])
    as_hand = shipped.instances(frames[0], "hand")
    assert np.array_equal(as_hand.classes, at_trained.classes) and np.allclose(as_hand.scores, at_trained.scores)
    onnx = LearnedSegmenter(tmp_path / "shipped" / "segmenter.pt", backend="onnxruntime")
    for camera in ("head", "hand"):  # one ONNX graph, free image size
        found, expected_found = onnx.instances(frames[0], camera), shipped.instances(frames[0], camera)
        assert np.array_equal(found.classes, expected_found.classes)
        assert np.allclose(found.scores, expected_found.scores, atol=1e-4)
    # two passes for head frames: small objects from the 640x480 one, the rest from the 320x240 one
    two = LearnedSegmenter(
        tmp_path / "shipped" / "segmenter.pt", backend="torch", inputs={"head": [(480, 640), (240, 320)]}
    )
    expected_merge = merge_scales(shipped.instances(frames[0]), as_hand, two.postprocess)
    merged = two.instances(frames[0], "head")
    assert np.array_equal(merged.classes, expected_merge.classes) and np.array_equal(merged.masks, expected_merge.masks)
    fixed = tmp_path / "fixed"  # a graph traced at one size cannot serve the hand camera's
    fixed.mkdir()
    (fixed / "segmenter.pt").write_bytes((tmp_path / "shipped" / "segmenter.pt").read_bytes())
    torch.onnx.export(shipped.model, (torch.zeros(1, 3, 480, 640),), str(fixed / "segmenter.onnx"), dynamo=False)
    with pytest.raises(WeightsError, match="takes 640x480 images only"):
        LearnedSegmenter(fixed / "segmenter.pt", backend="onnxruntime")
    weights = ["--weights", str(tmp_path / "shipped" / "segmenter.pt")]
    result = CliRunner().invoke(app, ["seg", "eval", "--data", str(full), *weights, "--out", str(tmp_path / "r.json")])
    assert result.exit_code == 0, result.output
    scored = json.loads((tmp_path / "r.json").read_text())
    assert 0 <= scored["ap"] <= 1 and scored["images"] == 3 and scored["latency"]["frame"] == "640x480"
    result = CliRunner().invoke(
        app, ["seg", "eval", "--data", str(dataset), *weights, "--out", str(tmp_path / "s.json")]
    )
    assert result.exit_code == 2 and "not a whole multiple of the segmenter's input 640x480" in result.output
