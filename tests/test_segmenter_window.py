"""The fine pass's window (`window.py`), worked by hand, and the segmenter running its fine pass on it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.frame import Frame
from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES, category_id
from pcrgn.perception.learned.collect import iter_scene_views
from pcrgn.perception.learned.model import Yolact, YolactConfig, level_shapes
from pcrgn.perception.learned.postprocess import Instances
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.window import WindowConfig, enclosing, mirrored_window, object_window, placed
from pcrgn.perception.registry import SEGMENTERS
from pcrgn.sim.world import World


def test_level_shapes_are_the_networks_own() -> None:
    model = Yolact(YolactConfig(width=4, fpn_channels=8, num_prototypes=2)).eval()
    for height, width in ((240, 320), (96, 160), (112, 144), (64, 96), (480, 640)):
        with torch.no_grad():
            levels = model.fpn(model.backbone(torch.zeros(1, 3, height, width)))
        assert level_shapes(height, width) == [tuple(p.shape[-2:]) for p in levels]


def raw_outputs(anchors: list[tuple[float, float, float, float]], scores: list[tuple[int, float]]) -> dict:
    """Outputs whose box deltas are zero (each box is its anchor) and whose anchor i has the class
    logit scores[i] = (class index, logit) against a background logit 0 (the others at -20)."""
    logits = torch.full((1, len(anchors), len(SEG_CATEGORIES) + 1), -20.0)
    logits[0, :, 0] = 0.0
    for i, (label, logit) in enumerate(scores):
        logits[0, i, 1 + label] = logit
    return {"classes": logits, "boxes": torch.zeros(1, len(anchors), 4)}, torch.tensor(anchors)


def test_the_window_holds_the_object_boxes_widened_and_snapped_to_the_stride() -> None:
    table = category_id("table") - 1
    outputs, anchors = raw_outputs(
        [
            (0.5, 0.5, 0.1, 0.1),  # an object: x 288-352, y 216-264 of a 640x480 input
            (0.1, 0.1, 0.1, 0.1),  # furniture, however sure: not the fine pass's business
            (0.9, 0.9, 0.1, 0.1),  # an object, but scored about 0.007
            (0.5, 0.3, 0.5, 0.1),  # an object 320 px wide: the coarse pass's
        ],
        [(0, 10.0), (table, 10.0), (3, -5.0), (5, 10.0)],
    )
    config = WindowConfig()
    # widened by 32: x 256-384, y 184-296; snapped out to multiples of 32: y 160-320
    assert object_window(outputs, anchors, (480, 640), config) == (160, 320, 256, 384)
    assert object_window(outputs, anchors, (480, 640), WindowConfig(margin=0, step=1)) == (216, 264, 288, 352)
    # the large object counts once the bar on size allows it: x 160-480 widened to 128-512, and
    # y 120-168 widened to 88-200, snapped out to 64
    assert object_window(outputs, anchors, (480, 640), WindowConfig(largest=0.6)) == (64, 320, 128, 512)
    # the weak object counts from a bar below its score: its box ends at the frame's corner
    assert object_window(outputs, anchors, (480, 640), WindowConfig(bar=0.005)) == (160, 480, 256, 640)
    nothing, anchors = raw_outputs([(0.1, 0.1, 0.1, 0.1)], [(table, 10.0)])
    assert object_window(nothing, anchors, (480, 640), config) is None


def test_windows_mirror_enclose_and_place_detections_on_the_frame() -> None:
    assert mirrored_window((0, 32, 64, 160), 640) == (0, 32, 480, 576)
    assert mirrored_window(None, 640) is None
    assert enclosing([(0, 32, 64, 160), None, (16, 96, 0, 96)]) == (0, 96, 0, 160)
    assert enclosing([None, None]) is None
    masks = np.zeros((1, 2, 3), dtype=bool)
    masks[0, 1, 2] = True
    found = Instances(np.array([[2.0, 1.0, 3.0, 2.0]]), np.array([4]), np.array([0.9]), masks)
    on_frame = placed(found, (1, 3, 2, 5), (4, 6))
    assert on_frame.masks.shape == (1, 4, 6) and np.argwhere(on_frame.masks[0]).tolist() == [[2, 4]]
    assert on_frame.boxes.tolist() == [[4.0, 2.0, 5.0, 3.0]] and on_frame.classes.tolist() == [4]


def test_window_config_rejects_bad_values() -> None:
    for bad in ({"bar": 0.0}, {"bar": 1.0}, {"largest": 0.0}, {"margin": -1}, {"step": 0}):
        with pytest.raises(ValueError, match="WindowConfig"):
            WindowConfig(**bad)


@pytest.fixture(scope="module")
def head_views():
    views = iter_scene_views(64, 50, randomize=False, world=World(), indices=(0, 10, 20), scale=1)
    return [v for v in views if v.entry["camera"] == "head"]


def test_the_fine_pass_sees_the_frame_s_window_only(head_views, monkeypatch) -> None:
    segmenter = LearnedSegmenter()
    seen = []
    network = segmenter._run
    monkeypatch.setattr(segmenter, "_run", lambda images: seen.append(images) or network(images))
    image = head_views[0].image
    segmenter.instances(image, "head")
    coarse, fine = seen  # the coarse pass first, to draw the window
    y0, y1, x0, x1 = segmenter.last_fine_window
    assert coarse.shape == (1, 3, 240, 320) and 0 < (y1 - y0) * (x1 - x0) < 480 * 640
    expected = image[y0:y1, x0:x1].transpose(2, 0, 1)[None].astype(np.float32) / 255.0
    assert np.array_equal(fine, expected)
    seen.clear()
    grey = np.full_like(image, 128)  # nothing there: no window, and no fine pass
    assert len(segmenter.instances(grey, "head")) == 0 and len(seen) == 1
    assert segmenter.last_fine_window == (0, 0, 0, 0)


def test_the_window_finds_what_the_whole_frame_finds(head_views) -> None:
    """Every object detection the whole-frame fine pass makes at the runtime bar is made in the
    window too, of the same category, with nearly the same mask."""
    windowed, whole = LearnedSegmenter(), LearnedSegmenter(fine_window=None)
    count = 0
    for view in head_views:
        found, reference = windowed.instances(view.image, "head"), whole.instances(view.image, "head")
        for c, m in zip(reference.classes, reference.masks):
            if c + 1 not in OBJECT_IDS:
                continue
            same = [w for k, w in zip(found.classes, found.masks) if k == c]
            best = max((np.logical_and(m, w).sum() / np.logical_or(m, w).sum() for w in same), default=0.0)
            assert best >= 0.8, (SEG_CATEGORIES[c], best)
            count += 1
    assert count >= 5


def test_a_close_look_s_candidates_see_the_whole_frame(head_views, monkeypatch) -> None:
    """`candidates` after `detect` on one frame runs the fine pass once more, on the whole frame,
    and gives what the whole-frame segmenter gives; `detect` keeps the window's detections. On a
    frame not segmented before, `candidates` draws no window."""
    windowed, whole = LearnedSegmenter(), LearnedSegmenter(fine_window=None)
    seen = []
    network = windowed._run
    monkeypatch.setattr(windowed, "_run", lambda images: seen.append(images.shape) or network(images))
    for view in head_views:
        frame = Frame("head", view.image, np.ones((480, 640), np.float32), Intrinsics.default(640, 480), np.eye(4), 0.0)
        seen.clear()
        windowed.detect(frame)
        window = windowed.last_fine_window
        weak = windowed.candidates(frame, 0.2)
        assert seen[0] == (1, 3, 240, 320) and seen[-1] == (1, 3, 480, 640)
        assert len(seen) == (2 if window == (0, 0, 0, 0) else 3) and windowed.last_fine_window is None
        expected = whole.candidates(frame, 0.2)
        assert weak and [(d.category, d.score) for d in weak] == [(d.category, d.score) for d in expected]
        assert all(np.array_equal(a.mask, b.mask) for a, b in zip(weak, expected))
        windowed.candidates(frame, 0.3)
        assert len(seen) == (2 if window == (0, 0, 0, 0) else 3)  # the whole frame's pass is kept
    fresh = Frame(
        "head",
        head_views[0].image.copy(),
        np.ones((480, 640), np.float32),
        Intrinsics.default(640, 480),
        np.eye(4),
        0.0,
    )
    seen.clear()
    weak = windowed.candidates(fresh, 0.2)  # no `detect` before: no window drawn, two passes only
    assert sorted(seen) == [(1, 3, 240, 320), (1, 3, 480, 640)]
    assert [(d.category, d.score) for d in weak] == [(d.category, d.score) for d in whole.candidates(fresh, 0.2)]


def test_each_learned_segmenter_records_the_name_it_is_registered_by() -> None:
    learned = [name for name in SEGMENTERS if name.startswith("learned")]
    assert "learned-whole-frame" in learned
    for name in learned:
        assert SEGMENTERS[name]().name == name
