"""The shipped segmenter: its files check out, it finds the objects of fixed val frames (golden
test), and PCRGN runs the normal track (no ground-truth masks) on it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.frame import Frame
from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES
from pcrgn.perception.learned.coco import decode_mask
from pcrgn.perception.learned.collect import iter_scene_views
from pcrgn.perception.learned.postprocess import mirrored
from pcrgn.perception.learned.quantize import int8_path
from pcrgn.perception.learned.runtime import BACKENDS, LearnedSegmenter
from pcrgn.perception.learned.segmenter_weights import SHIPPED, check_manifest, manifest_path
from pcrgn.perception.learned.verifier import SHIPPED_VERIFIER, load_verifier
from pcrgn.perception.registry import shared_segmenter
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.world import World

GOLDEN_SCENE, GOLDEN_VIEWS = 64, tuple(range(0, 50, 5))
"""Ten views of the first val scene at 640x480, as the benchmark renders them (no randomisation)."""
MEAN_IOU_BAR = 0.80
"""Mean, over the object instances of those views, of the best same-category mask IoU (a missed
instance counts 0). Measured for the shipped weights (fine-tuned on 640x480 frames whose objects'
colours were randomised the "mild" way, each thin box claiming up to 4 anchors, head frames in two
passes, hand frames at 320x240, at their runtime bar 0.4) over 24 instances: 0.886 on the 8-bit
graph (23 found, at IoU 0.78-0.98), 0.885 with the mirror image too (`flip`); 0.889 on the float
graph, 0.889 with `flip`; the same four figures with the shipped verifier (`verifier.py`) and
its bar 0.3 on the fused scores, and without it. With the head frames' fine pass on the window
around what their coarse pass sees (`window.py`, the default since): 0.894, 0.883, 0.898 and
0.898 (23 found in each); the same four with the verifier trained with all eight symmetries of
its crops (shipped since). The mild schedule's weights (shipped before) measured 0.882 (0.883 on
the machine they were shipped from), the fifth schedule's 0.885, the fourth's 0.845, the third's
(320x240) 0.73, the second's 0.58, the first's 0.50."""


def test_the_shipped_files_match_their_manifests() -> None:
    manifest = json.loads(manifest_path(SHIPPED).read_text())
    assert manifest["backend"] in BACKENDS[1:] and "pcrgn seg export" in manifest["command"]
    eight_bit = ("int8" in manifest) == int8_path(SHIPPED).is_file()  # exported with --int8, or not at all
    assert eight_bit and (manifest["backend"] != "onnxruntime-int8" or manifest["int8"]["agree"])
    for path in (SHIPPED, SHIPPED.with_suffix(".onnx"), int8_path(SHIPPED)):
        if path.exists() or path != int8_path(SHIPPED):
            assert manifest_path(path).is_file(), path
            assert check_manifest(path)["bytes"] == path.stat().st_size
            assert path.stat().st_size < 20_000_000  # the repository's limit per weights file


def test_the_shipped_verifier_matches_its_manifest_and_carries_its_fusion() -> None:
    manifest = json.loads(manifest_path(SHIPPED_VERIFIER).read_text())
    assert check_manifest(SHIPPED_VERIFIER)["bytes"] == SHIPPED_VERIFIER.stat().st_size < 20_000_000
    _, info = load_verifier(SHIPPED_VERIFIER)
    assert info["fusion"] == manifest["fusion"] and "pcrgn seg ship-verifier" in manifest["command"]
    assert LearnedSegmenter().verifier is not None  # the shipped segmenter runs it


@pytest.fixture(scope="module")
def full_world() -> World:
    """A world with the agents' 640x480 cameras (the shared test world renders at 320x240)."""
    return World()


@pytest.fixture(scope="module")
def golden_views(full_world):
    return list(iter_scene_views(GOLDEN_SCENE, 50, randomize=False, world=full_world, indices=GOLDEN_VIEWS, scale=1))


@pytest.mark.golden
@pytest.mark.parametrize("backend", ["onnxruntime-int8", "onnxruntime"])
@pytest.mark.parametrize("flip", [False, True])
def test_golden_frames_are_segmented_as_measured(golden_views, backend: str, flip: bool) -> None:
    segmenter = LearnedSegmenter(backend=backend, flip=flip)
    ious = []
    for view in golden_views:
        found = segmenter.instances(view.image, view.entry["camera"])
        for a in view.annotations:
            if a["category_id"] not in OBJECT_IDS or a["iscrowd"]:
                continue
            truth = decode_mask(a["segmentation"])
            same = [m for c, m in zip(found.classes, found.masks) if c == a["category_id"] - 1]
            ious.append(
                max((np.logical_and(m, truth).sum() / np.logical_or(m, truth).sum() for m in same), default=0.0)
            )
    assert len(ious) >= 10
    assert np.mean(ious) >= MEAN_IOU_BAR, (np.mean(ious), len(ious))


@pytest.mark.golden
def test_detections_at_the_agents_resolution(golden_views) -> None:
    segmenter = shared_segmenter("learned")
    rgb = golden_views[0].image
    frame = Frame("head", rgb, np.ones(rgb.shape[:2], np.float32), Intrinsics.default(640, 480), np.eye(4), 0.0)
    detections = segmenter.detect(frame)
    assert detections and all(d.mask.shape == (480, 640) and d.category in SEG_CATEGORIES for d in detections)
    assert all(0.0 < d.score <= 1.0 and d.instance_id is None for d in detections)
    weak = segmenter.candidates(frame, 0.05)  # what a close look weighs: the whole frame's detections and weaker ones
    whole = shared_segmenter("learned-whole-frame").detect(frame)
    assert len(weak) >= len(whole) and all(d.score >= 0.05 for d in weak)
    assert {(d.category, round(d.score, 6)) for d in whole} <= {(d.category, round(d.score, 6)) for d in weak}


@pytest.mark.parametrize("flip", [False, True])
def test_one_frame_runs_the_network_once(golden_views, monkeypatch, flip: bool) -> None:
    """`detect` then `candidates` on one frame reuse the network's outputs (one run a pass and a
    view: the head camera's two passes, twice with `flip`); a new frame runs it again. (Here the
    fine pass is on the whole frame; on a window, `candidates` runs it once more:
    `test_segmenter_window.py`.)"""
    segmenter = LearnedSegmenter(flip=flip, fine_window=None)
    views = len(segmenter.inputs_for("head")) * (2 if flip else 1)
    calls = []
    network = segmenter._run
    monkeypatch.setattr(segmenter, "_run", lambda images: calls.append(1) or network(images))
    frames = [
        Frame(
            "head",
            v.image,
            np.ones((480, 640), np.float32),
            Intrinsics.default(640, 480),
            np.eye(4),
            0.0,
        )
        for v in golden_views[:2]
    ]
    strong = segmenter.detect(frames[0])
    weak = segmenter.candidates(frames[0], 0.05)
    assert len(calls) == views and len(weak) >= len(strong)
    segmenter.detect(frames[1])
    assert len(calls) == 2 * views


def test_flip_treats_a_frame_and_its_mirror_image_alike(golden_views) -> None:
    """The merge is symmetric: the mirror image's merged detections, mirrored back, are the frame's.
    Without the verifier, which reads a mirrored crop a little differently (it learned with flips,
    but is not built to be mirror-invariant)."""
    segmenter = LearnedSegmenter(flip=True, verifier=False)
    for view in golden_views[:3]:
        camera = view.entry["camera"]
        found = segmenter.instances(view.image, camera)
        from_mirror = mirrored(segmenter.instances(np.ascontiguousarray(view.image[:, ::-1]), camera))
        assert len(found) > 0
        pairs = sorted(zip(found.classes.tolist(), np.round(found.scores, 5).tolist()))
        assert pairs == sorted(zip(from_mirror.classes.tolist(), np.round(from_mirror.scores, 5).tolist()))


SEARCH_SCENE = 65
"""A val scene whose target (a mug) the shipped weights find on the normal track, and the close
look confirms (the val split's normal track with them, three episodes a house: 45 of 48
finished)."""


@pytest.mark.slow
def test_pcrgn_finds_the_target_on_the_normal_track_without_ground_truth(full_world) -> None:
    result = run_episode(EvalConfig("pcrgn", "normal", clock="sim", robot="free-hand"), SEARCH_SCENE, 0, full_world)
    assert result["segmenter"] == "learned"
    assert result["error"] is None
    assert result["search"] > 0, result["failure"]
