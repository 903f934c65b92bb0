"""The second look at each detection: crop geometry and labels worked by hand, the fusion worked by
hand, the verifier's weights checked on load, its training (the loss falls, a resume is exact),
the harvest, and the segmenter that runs it."""

from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from pcrgn.cli import app
from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES
from pcrgn.perception.learned.coco import decode_mask, encode_mask
from pcrgn.perception.learned.crops import (
    CROP_SIZE,
    LABELS,
    NOT_OBJECT,
    crop,
    detection_label,
    harvest,
    mask_extent,
    window,
)
from pcrgn.perception.learned.data import collected_views
from pcrgn.perception.learned.model import Yolact, YolactConfig
from pcrgn.perception.learned.postprocess import Instances, PostprocessConfig
from pcrgn.perception.learned.quantize import int8_path
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.segmenter_weights import SHIPPED, WeightsError, manifest_path, save_weights
from pcrgn.perception.learned.verifier import (
    Fusion,
    Verifier,
    VerifierConfig,
    VerifierTrainConfig,
    augment,
    fuse,
    load_crops,
    load_verifier,
    reread,
    save_verifier,
    train_verifier,
)

SCISSORS, SCREWDRIVER = SEG_CATEGORIES.index("scissors"), SEG_CATEGORIES.index("screwdriver")
TABLE = SEG_CATEGORIES.index("table")


def square(size, x0, y0, side) -> np.ndarray:
    mask = np.zeros(size, dtype=bool)
    mask[y0 : y0 + side, x0 : x0 + side] = True
    return mask


def test_a_masks_extent_and_its_window() -> None:
    mask = np.zeros((8, 10), dtype=bool)
    mask[2:5, 3:8] = True
    assert mask_extent(mask) == (3.0, 2.0, 8.0, 5.0)
    assert mask_extent(np.zeros((4, 4), dtype=bool)) is None
    # Longer side 40 -> 1.3 x 40 = 52 px, centred on (120, 60).
    assert window((100.0, 50.0, 140.0, 70.0)) == (94, 34, 52)
    # A small mask still gets 24 px; a shift moves the centre by sides, a scale grows the side.
    assert window((10.0, 10.0, 14.0, 14.0)) == (0, 0, 24)
    assert window((100.0, 50.0, 140.0, 70.0), shift=(0.5, 0.0), scale=2.0) == (120, 8, 104)


def test_a_crop_is_padded_where_its_window_leaves_the_frame() -> None:
    rgb = np.arange(10 * 10 * 3, dtype=np.uint8).reshape(10, 10, 3)
    mask = square((10, 10), 4, 4, 3)
    out = crop(rgb, mask, (-2, -3, CROP_SIZE))  # no resize at the crop's own size
    assert out.shape == (4, CROP_SIZE, CROP_SIZE) and out.dtype == np.uint8
    assert np.array_equal(out[:3, 3:13, 2:12].transpose(1, 2, 0), rgb)
    assert out[:3, :3].sum() == 0 and out[:3, 13:].sum() == 0 and out[:3, :, :2].sum() == 0
    assert np.array_equal(out[3] == 255, np.pad(mask, ((3, 35), (2, 36)))) and set(np.unique(out[3])) == {0, 255}
    resized = crop(rgb, mask, (0, 0, 96))  # twice the crop size: each output pixel averages 2x2
    assert resized.shape == (4, CROP_SIZE, CROP_SIZE) and resized[3, 2:3, 2:3].item() > 0


def test_a_detection_is_labelled_by_the_instance_it_overlaps() -> None:
    size = (40, 40)
    truth = [{"category_id": SCISSORS + 1, "segmentation": encode_mask(square(size, 0, 0, 10)), "iscrowd": 0}]
    assert detection_label(encode_mask(square(size, 0, 0, 10)), truth) == SCISSORS
    assert detection_label(encode_mask(square(size, 20, 20, 10)), truth) == NOT_OBJECT
    # 10x10 against a 10x5 half: IoU 0.5 is the instance; a 10x3 part (IoU 0.3) is neither.
    half = np.zeros(size, dtype=bool)
    half[0:10, 0:5] = True
    assert detection_label(encode_mask(half), truth) == SCISSORS
    part = np.zeros(size, dtype=bool)
    part[0:10, 0:3] = True
    assert detection_label(encode_mask(part), truth) is None
    assert detection_label(encode_mask(part), []) == NOT_OBJECT


def three_detections() -> Instances:
    """A screwdriver and scissors on one box, a can far from them, a table."""
    size = (40, 40)
    masks = np.stack(
        [square(size, 0, 0, 10), square(size, 0, 0, 10), square(size, 25, 25, 10), square(size, 0, 20, 20)]
    )
    boxes = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [25, 25, 35, 35], [0, 20, 20, 40]], dtype=np.float32)
    return Instances(
        boxes, np.array([SCREWDRIVER, SCISSORS, 2, TABLE]), np.array([0.6, 0.5, 0.8, 0.9], np.float32), masks
    )


def probabilities_for(first: dict[int, float], second: dict[int, float], third: dict[int, float]) -> np.ndarray:
    probs = np.zeros((3, len(LABELS)))
    for row, values in enumerate((first, second, third)):
        for label, p in values.items():
            probs[row, label] = p
    return probs


def test_the_fusion_worked_by_hand() -> None:
    found = three_detections()
    probs = probabilities_for({SCISSORS: 0.8, SCREWDRIVER: 0.1}, {SCISSORS: 0.9}, {NOT_OBJECT: 0.96, 2: 0.04})
    index = np.array([0, 1, 2])  # the table is no object: not read again
    fused = fuse(found, index, probs, Fusion(alpha=0.5))
    # The screwdriver becomes scissors at sqrt(0.6 x 0.8) = 0.693 and beats the scissors' own
    # sqrt(0.5 x 0.9) = 0.671 on the same box; the can falls to sqrt(0.8 x 0.04) = 0.179.
    assert fused.classes.tolist() == [TABLE, SCISSORS, 2]
    assert np.allclose(fused.scores, [0.9, np.sqrt(0.48), np.sqrt(0.032)], atol=1e-6)
    assert np.array_equal(fused.masks[1], found.masks[0])
    kept = fuse(found, index, probs, Fusion(alpha=0.5, relabel=False))
    # Without relabelling both tools stay, the screwdriver at sqrt(0.6 x 0.1) = 0.245.
    assert kept.classes.tolist() == [TABLE, SCISSORS, SCREWDRIVER, 2]
    assert np.allclose(kept.scores, [0.9, np.sqrt(0.45), np.sqrt(0.06), np.sqrt(0.032)], atol=1e-6)
    alone = fuse(found, index, probs, Fusion(alpha=0.0, relabel=False))  # alpha 0: the segmenter's scores
    assert np.allclose(alone.scores, [0.9, 0.8, 0.6, 0.5])


@pytest.mark.parametrize(
    "bad", [{"alpha": 1.5}, {"alpha": -0.1}, {"nms_iou": 0.0}, {"prefilter": 0.0}, {"score_threshold": 1.0}]
)
def test_a_fusion_out_of_range_is_refused(bad: dict) -> None:
    with pytest.raises(ValueError):
        Fusion(**bad)


def test_reread_drops_what_falls_under_the_bar() -> None:
    torch.manual_seed(0)
    model = Verifier(VerifierConfig(width=4)).eval()
    found = three_detections()
    rgb = np.zeros((40, 40, 3), np.uint8)
    kept = Fusion(relabel=False)  # four classes: no duplicates to suppress
    everything = reread(model, rgb, found, kept, bar=0.0)
    assert len(everything) == 4 and TABLE in everything.classes  # nothing dropped at bar 0
    assert np.isclose(everything.scores[everything.classes == TABLE], 0.9).all()  # furniture passes unchanged
    bar = float(np.sort(everything.scores)[1])
    assert len(reread(model, rgb, found, kept, bar=bar)) == 3


def test_verifier_weights_load_and_damaged_ones_give_one_clear_error(tmp_path) -> None:
    torch.manual_seed(0)
    model = Verifier(VerifierConfig(width=4)).eval()
    path = tmp_path / "verifier.pt"
    save_verifier(path, model, {"fusion": {"alpha": 0.3}})
    loaded, info = load_verifier(path)
    crops = torch.randint(0, 255, (2, 4, CROP_SIZE, CROP_SIZE), dtype=torch.uint8)
    with torch.no_grad():
        assert torch.equal(loaded(crops), model(crops))
    assert info["fusion"] == {"alpha": 0.3}
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(WeightsError, match=r"verifier weights .*verifier\.pt cannot be read"):
        load_verifier(path)
    with pytest.raises(WeightsError, match="not found"):
        load_verifier(tmp_path / "missing.pt")


def coloured_crops(count: int, seed: int) -> dict[str, np.ndarray]:
    """Crops whose label is their colour: red scissors, blue no-objects."""
    rng = np.random.default_rng(seed)
    labels = np.where(rng.random(count) < 0.5, SCISSORS, NOT_OBJECT)
    crops = rng.integers(0, 60, (count, 4, CROP_SIZE, CROP_SIZE)).astype(np.uint8)
    crops[labels == SCISSORS, 0] += 150
    crops[labels == NOT_OBJECT, 2] += 150
    crops[:, 3] = 255
    return {"crops": crops, "labels": labels, "sources": np.ones(count, np.int64), "scores": np.ones(count, np.float32)}


@pytest.fixture(scope="module")
def crop_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("crops")
    for name, seed in (("train", 0), ("val", 1)):
        np.savez_compressed(folder / f"{name}.npz", **coloured_crops(64, seed))
    return folder / "train.npz", folder / "val.npz"


def tiny(steps: int) -> VerifierTrainConfig:
    return VerifierTrainConfig(
        steps=steps, batch_size=16, warmup=2, checkpoint_every=2, eval_every=4, log_every=2, threads=1,
        model=VerifierConfig(width=4),
    )  # fmt: skip


def test_training_lowers_the_loss_and_learns_the_colours(crop_files, tmp_path) -> None:
    summary = train_verifier(*crop_files, tmp_path / "run", tiny(24))
    history = json.loads((tmp_path / "run" / "history.json").read_text())
    assert history["loss"][-1]["loss"] < 0.8 * history["loss"][0]["loss"], history["loss"]  # measured 2.92 -> 2.05
    assert summary["best_val_detection_accuracy"] >= 0.9  # two colours apart by 150 of 255
    assert (tmp_path / "run" / "best.pt").exists() and (tmp_path / "run" / "curves.png").exists()


def test_a_resumed_verifier_run_ends_in_the_same_state(
    crop_files, tmp_path, monkeypatch, interrupt_after_checkpoint
) -> None:
    train_verifier(*crop_files, tmp_path / "straight", tiny(4))
    interrupt_after_checkpoint(2)
    with pytest.raises(KeyboardInterrupt):
        train_verifier(*crop_files, tmp_path / "resumed", tiny(4))
    monkeypatch.undo()
    train_verifier(*crop_files, tmp_path / "resumed", tiny(4))
    straight = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=False)["model"]
    resumed = torch.load(tmp_path / "resumed" / "checkpoint.pt", weights_only=False)["model"]
    assert all(torch.equal(straight[k], resumed[k]) for k in straight)


@pytest.mark.parametrize("all_symmetries", [False, True])
def test_augmentation_turns_image_and_mask_alike(all_symmetries: bool) -> None:
    """A crop whose colour channels and mask are one pattern comes out as one of the square's
    symmetries of it, the same for all four channels: horizontal flips alone by default, all eight
    with `all_symmetries`."""
    pattern = torch.arange(16, dtype=torch.uint8).reshape(4, 4) * 10
    crops = pattern.expand(400, 4, 4, 4).clone()
    out = augment(crops, np.random.default_rng(3), all_symmetries)
    colours, mask = out[:, :3], out[:, 3:]
    ratio = (colours / mask.clamp(min=1))[mask.expand_as(colours) > 0]
    assert 0.9 - 1e-4 <= ratio.min() and ratio.max() <= 1.1 + 1e-4  # the colours turned as the mask, times a gain
    mask = mask[:, 0]
    turns = [pattern, pattern.flip(-1), pattern.flip(-2), pattern.flip(-1).flip(-2)]
    turns += [t.T for t in turns]
    seen = {next(k for k, t in enumerate(turns) if torch.equal(m.to(torch.uint8), t)) for m in mask}
    assert seen == ({0, 1} if not all_symmetries else set(range(8)))


def test_a_missing_crop_file_names_the_fix(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="harvest crops first"):
        load_crops(tmp_path / "none.npz")


class TruthAndAFalseOne:
    """A stand-in segmenter: every object instance of the view found right, plus one false detection
    (a 20x20 square in the top-left corner) called a can. It raises KeyboardInterrupt (a Ctrl-C)
    on call number `die_at`, if given."""

    def __init__(self, folder, die_at: int | None = None):
        images, entries, annotations = collected_views(folder)
        self.truth = {}
        for image, entry in zip(images, entries):
            self.truth[image.tobytes()] = [a for a in annotations if a["image_id"] == entry["id"]]
        self.calls, self.die_at = 0, die_at

    def instances(self, image, camera):
        self.calls += 1
        if self.calls == self.die_at:
            raise KeyboardInterrupt
        objects = [a for a in self.truth[image.tobytes()] if a["category_id"] in OBJECT_IDS and not a["iscrowd"]]
        masks = [decode_mask(a["segmentation"]).astype(bool) for a in objects] + [square(image.shape[:2], 0, 0, 20)]
        classes = [a["category_id"] - 1 for a in objects] + [2]
        boxes = np.zeros((len(masks), 4), np.float32)
        return Instances(boxes, np.array(classes), np.full(len(masks), 0.7, np.float32), np.stack(masks))


def test_the_harvest_labels_true_and_false_detections(two_views, tmp_path) -> None:
    _, _, annotations = collected_views(two_views)
    objects = [a for a in annotations if a["category_id"] in OBJECT_IDS and not a["iscrowd"]]
    counts = harvest(two_views, tmp_path / "crops.npz", TruthAndAFalseOne(two_views), progress=False)
    data = load_crops(tmp_path / "crops.npz")
    truth, found = data["sources"] == 0, data["sources"] == 1
    assert counts == {"views": 2, "crops": len(data["labels"]), "from_detections": int(found.sum())}
    assert truth.sum() == len(objects) and found.sum() >= len(objects)  # each instance twice, plus false ones
    assert sorted(data["labels"][truth]) == sorted(a["category_id"] - 1 for a in objects)
    assert np.all(data["scores"][truth] == 1.0) and np.allclose(data["scores"][found], 0.7)
    assert (data["labels"][found] == NOT_OBJECT).sum() >= 1  # the corner square lies on no object
    assert data["crops"].shape[1:] == (4, CROP_SIZE, CROP_SIZE)
    assert not (tmp_path / "crops.parts").exists()  # the parts go once the whole is written


def test_an_interrupted_harvest_resumes_to_what_an_uninterrupted_one_writes(two_views, tmp_path) -> None:
    harvest(two_views, tmp_path / "whole.npz", TruthAndAFalseOne(two_views), progress=False, part_views=1)
    with pytest.raises(KeyboardInterrupt):  # after the first view's part
        harvest(two_views, tmp_path / "cut.npz", TruthAndAFalseOne(two_views, die_at=2), progress=False, part_views=1)
    assert [p.name for p in (tmp_path / "cut.parts").iterdir()] == ["000000.npz"]
    again = TruthAndAFalseOne(two_views)
    harvest(two_views, tmp_path / "cut.npz", again, progress=False, part_views=1)
    assert again.calls == 1  # the saved part was not harvested again
    whole, cut = load_crops(tmp_path / "whole.npz"), load_crops(tmp_path / "cut.npz")
    assert all(np.array_equal(whole[k], cut[k]) for k in whole)  # the ground-truth jitter included


@pytest.fixture(scope="module")
def shipped_copy(tmp_path_factory):
    """The shipped segmenter's files copied, and a small untrained verifier beside them."""
    folder = tmp_path_factory.mktemp("with_verifier")
    for path in (SHIPPED, SHIPPED.with_suffix(".onnx"), int8_path(SHIPPED)):
        for source in (path, manifest_path(path)):
            if source.exists():
                shutil.copy(source, folder / source.name)
    torch.manual_seed(0)
    fusion = {"alpha": 0.1, "prefilter": 0.5, "score_threshold": 0.35}
    save_verifier(folder / "verifier.pt", Verifier(VerifierConfig(width=4)), {"fusion": fusion})
    return folder


def test_the_segmenter_reads_its_detections_again_with_the_verifier_beside_it(shipped_copy) -> None:
    from pcrgn.perception.learned.collect import iter_scene_views

    view = next(iter(iter_scene_views(64, 50, randomize=False, indices=(0,), scale=1)))
    weights = shipped_copy / SHIPPED.name
    second = LearnedSegmenter(weights)
    assert second.verifier is not None and second.fusion == Fusion(alpha=0.1, prefilter=0.5, score_threshold=0.35)
    alone = LearnedSegmenter(weights, verifier=False)
    assert alone.verifier is None and alone.postprocess.score_threshold == 0.4  # the segmenter's own bar
    bar = second.postprocess.score_threshold
    assert bar == 0.35  # the fusion's bar, for the fused scores
    plain = LearnedSegmenter(weights, verifier=False, postprocess=PostprocessConfig(score_threshold=bar * 0.5))
    expected = reread(second.verifier, view.image, plain.instances(view.image, "head"), second.fusion, bar)
    found = second.instances(view.image, "head")
    assert len(found) and found.classes.tolist() == expected.classes.tolist()
    assert np.allclose(found.scores, expected.scores) and found.scores.min() >= bar


def test_ship_verifier_writes_the_fusion_and_a_manifest(shipped_copy, tmp_path) -> None:
    torch.manual_seed(1)
    save_verifier(tmp_path / "best.pt", Verifier(VerifierConfig(width=4)), {"step": 3})
    runner = CliRunner()
    args = ["seg", "ship-verifier", "--weights", str(tmp_path / "best.pt"), "--out", str(tmp_path / "ship")]
    result = runner.invoke(app, [*args, "--alpha", "0.4", "--no-relabel"])
    assert result.exit_code == 0, result.output
    _, info = load_verifier(tmp_path / "ship" / "verifier.pt")
    fusion = {"alpha": 0.4, "relabel": False, "nms_iou": 0.5, "prefilter": 1.0, "score_threshold": None}
    assert info["step"] == 3 and info["fusion"] == fusion
    manifest = json.loads(manifest_path(tmp_path / "ship" / "verifier.pt").read_text())
    assert "pcrgn seg ship-verifier" in manifest["command"] and manifest["fusion"]["alpha"] == 0.4
    refused = runner.invoke(app, [*args, "--alpha", "2"])
    assert refused.exit_code != 0 and "alpha" in refused.output


def test_a_verifier_shipped_for_other_segmenter_weights_is_refused(tmp_path) -> None:
    folder = tmp_path / "ship"
    folder.mkdir()
    for source in (SHIPPED, manifest_path(SHIPPED)):
        shutil.copy(source, folder / source.name)
    save_verifier(tmp_path / "best.pt", Verifier(VerifierConfig(width=4)), {"step": 1})
    args = ["seg", "ship-verifier", "--weights", str(tmp_path / "best.pt"), "--out", str(folder)]
    assert CliRunner().invoke(app, args).exit_code == 0
    weights = folder / SHIPPED.name
    served = json.loads(manifest_path(folder / "verifier.pt").read_text())["segmenter_sha256"]
    assert served == hashlib.sha256(weights.read_bytes()).hexdigest()
    assert LearnedSegmenter(weights, backend="torch").verifier is not None  # the weights it was shipped for
    manifest_path(weights).unlink()  # new weights exported over the old ones, the verifier left beside them
    save_weights(weights, Yolact(YolactConfig(width=4, fpn_channels=8, num_prototypes=2)))
    with pytest.raises(WeightsError, match="shipped for other segmenter weights"):
        LearnedSegmenter(weights, backend="torch")
    assert LearnedSegmenter(weights, backend="torch", verifier=False).verifier is None
