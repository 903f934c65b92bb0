"""The segmenter's pieces, worked by hand: boxes, matching, Fast NMS, mask assembly, the mirror
image's merge, the network's shapes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pcrgn.perception.learned.boxes import anchors_for, box_iou, decode, encode, fast_nms, match
from pcrgn.perception.learned.categories import SEG_CATEGORIES, category_id
from pcrgn.perception.learned.data import make_target, reduce_to_input
from pcrgn.perception.learned.image import downsample_labels, downsample_rgb
from pcrgn.perception.learned.model import Yolact, YolactConfig
from pcrgn.perception.learned.postprocess import (
    Instances,
    PostprocessConfig,
    binary_masks,
    box_crop,
    class_candidates,
    detect,
    merge_mirrored,
    merge_scales,
    mirrored,
)

SMALL = YolactConfig(width=8, fpn_channels=16, num_prototypes=4)


def test_iou_of_boxes_worked_by_hand() -> None:
    a = torch.tensor([[0.0, 0.0, 0.2, 0.2]])
    b = torch.tensor([[0.1, 0.1, 0.3, 0.3], [0.0, 0.0, 0.2, 0.2], [0.5, 0.5, 0.6, 0.6], [0.0, 0.0, 0.1, 0.2]])
    # overlap 0.1 x 0.1 = 0.01 of union 0.04 + 0.04 - 0.01 = 0.07; identical; disjoint; half contained
    expected = torch.tensor([[0.01 / 0.07, 1.0, 0.0, 0.02 / 0.04]])
    assert torch.allclose(box_iou(a, b), expected, atol=1e-6)


def test_encode_then_decode_returns_the_box() -> None:
    anchors = torch.tensor([[0.5, 0.5, 0.2, 0.1], [0.2, 0.7, 0.05, 0.3]])
    boxes = torch.tensor([[0.35, 0.4, 0.7, 0.62], [0.1, 0.5, 0.3, 0.95]])
    assert torch.allclose(decode(encode(boxes, anchors), anchors), boxes, atol=1e-6)
    # a box equal to its anchor encodes to zero offsets
    same = torch.tensor([[0.4, 0.45, 0.6, 0.55]])
    assert torch.allclose(encode(same, anchors[:1]), torch.zeros(1, 4), atol=1e-5)


def test_anchors_tile_each_level_with_every_shape() -> None:
    anchors = anchors_for([(2, 4)], [(10.0,)], (1.0, 4.0), (20, 40))
    assert anchors.shape == (2 * 4 * 2, 4)
    # first cell's centre is (0.5/4, 0.5/2); aspect 1 -> 10x10 px; aspect 4 -> 20x5 px
    assert torch.allclose(anchors[0], torch.tensor([0.125, 0.25, 10 / 40, 10 / 20]))
    assert torch.allclose(anchors[1], torch.tensor([0.125, 0.25, 20 / 40, 5 / 20]))


def test_match_labels_positive_negative_neutral_and_gives_every_box_an_anchor() -> None:
    anchors = torch.tensor(
        [[0.2, 0.2, 0.2, 0.2], [0.25, 0.2, 0.2, 0.2], [0.32, 0.2, 0.2, 0.2], [0.8, 0.8, 0.2, 0.2], [0.5, 0.5, 0.5, 0.5]]
    )
    truth = torch.tensor([[0.1, 0.1, 0.3, 0.3], [0.85, 0.85, 0.87, 0.87]])
    index, label = match(truth, anchors)
    # anchor 0 is the box itself (IoU 1); anchor 1 is shifted 0.05: IoU 0.15*0.2 / (0.08 - 0.03) = 0.6
    # anchor 2 shifted 0.12: IoU 0.08*0.2 / (0.08 - 0.016) = 0.25 -> negative; anchor 4 holds box 0
    # (0.04 of 0.25) -> IoU 0.16 -> negative; the tiny box 1 overlaps nothing well but claims anchor 3.
    assert label.tolist() == [1, 1, 0, 1, 0]
    assert index[[0, 1, 3]].tolist() == [0, 0, 1]
    anchors_mid = torch.tensor([[0.235, 0.2, 0.2, 0.2], [0.2, 0.2, 0.2, 0.2]])
    _, label = match(truth[:1], anchors_mid)
    # shift 0.035: IoU 0.165*0.2 / (0.08 - 0.033) = 0.702 -> positive; try a shift giving 0.45 instead
    assert label.tolist() == [1, 1]
    shift = 0.2 * (1 - 2 * 0.45 / 1.45)  # IoU(s) = (0.2 - s) / (0.2 + s) = 0.45
    _, label = match(truth[:1], torch.tensor([[0.2 + shift, 0.2, 0.2, 0.2], [0.2, 0.2, 0.2, 0.2]]))
    assert label.tolist() == [-1, 1]


def test_a_thin_box_claims_its_next_best_anchors_down_to_the_floor_but_not_another_box_s() -> None:
    truth = torch.tensor([[0.1, 0.45, 0.5, 0.55]])  # 0.4 x 0.1: no anchor below overlaps it by 0.4
    anchors = torch.tensor([[0.3, 0.5, 0.2, 0.2], [0.3, 0.5, 0.24, 0.24], [0.3, 0.5, 0.1, 0.3], [0.8, 0.8, 0.2, 0.2]])
    # IoUs: a0 0.02 / (0.04 + 0.04 - 0.02) = 1/3; a1 0.024 / (0.04 + 0.0576 - 0.024) = 0.326;
    # a2 0.01 / (0.04 + 0.03 - 0.01) = 0.167 (under the 0.3 floor); a3 0.
    _, label = match(truth, anchors)
    assert label.tolist() == [1, 0, 0, 0]  # only its best anchor
    _, label = match(truth, anchors, claimed=3)
    assert label.tolist() == [1, 1, 0, 0]
    # A second box on a1's corners overlaps a1 by 1 (and a0 by 0.04 / 0.0576 = 0.69): a1 stays its.
    # The thin box keeps a0, its best anchor, which every box claims. The second box also claims a2:
    # 0.024 / (0.03 + 0.0576 - 0.024) = 0.377, a negative for it without the claim.
    both = torch.cat([truth, torch.tensor([[0.18, 0.38, 0.42, 0.62]])])
    index, label = match(both, anchors, claimed=3)
    assert label.tolist() == [1, 1, 1, 0] and index[:3].tolist() == [0, 1, 1]
    _, label = match(both, anchors)
    assert label.tolist() == [1, 1, 0, 0]
    with pytest.raises(ValueError, match="at least its best anchor"):
        match(truth, anchors, claimed=0)


def test_fast_nms_suppresses_overlaps_within_a_class_only() -> None:
    boxes = torch.tensor([[0.0, 0.0, 0.2, 0.2], [0.01, 0.0, 0.21, 0.2], [0.5, 0.5, 0.7, 0.7], [0.0, 0.0, 0.2, 0.2]])
    # class 0 scores: box 0 0.9, box 1 0.8 (IoU with box 0 = 0.19*0.2/(0.08-0.038) = 0.905), box 2 0.7
    # class 1 scores: box 3 0.6 (same place as box 0, other class: kept)
    scores = torch.tensor([[0.9, 0.8, 0.7, 0.0], [0.0, 0.0, 0.0, 0.6]])
    index, classes, kept = fast_nms(boxes, scores, iou_threshold=0.5, top_k=4)
    found = {(int(i), int(c)) for i, c, s in zip(index, classes, kept) if s > 0}
    assert found == {(0, 0), (2, 0), (3, 1)}
    assert kept.tolist() == sorted(kept.tolist(), reverse=True)


def test_fast_nms_suppresses_by_a_box_that_is_itself_suppressed() -> None:
    """The relaxation Fast NMS makes: A > B > C in score, A overlaps B, B overlaps C, A does not
    overlap C; exact NMS would keep C, Fast NMS drops it."""
    boxes = torch.tensor([[0.0, 0.0, 0.2, 0.2], [0.05, 0.0, 0.25, 0.2], [0.1, 0.0, 0.3, 0.2]])
    # IoU(A, B) = 0.15/0.25 = 0.6; IoU(B, C) = 0.6; IoU(A, C) = 0.1/0.3 = 0.33
    index, _, _ = fast_nms(boxes, torch.tensor([[0.9, 0.8, 0.7]]), iou_threshold=0.5)
    assert index.tolist() == [0]


def dense_masks(prototypes, coefficients, boxes, size) -> torch.Tensor:
    """YOLACT's mask assembly written out whole: sigmoid of the combination, upsampled, cropped."""
    logits = torch.einsum("khw,nk->nhw", prototypes, coefficients)
    logits = torch.nn.functional.interpolate(logits[None], size=tuple(size), mode="bilinear", align_corners=False)[0]
    return torch.sigmoid(logits) * box_crop(boxes, size)


def test_class_candidates_are_the_anchors_a_softmax_over_all_of_them_passes() -> None:
    # worked by hand: logits (bg, a, b) = (0, ln 3, 0) give softmax (0.2, 0.6, 0.2); (ln 4, 0, 0): (2/3, 1/6, 1/6)
    logits = torch.tensor([[0.0, np.log(3.0), 0.0], [np.log(4.0), 0.0, 0.0]], dtype=torch.float32)
    index, scores = class_candidates(logits, 0.5)
    assert index.tolist() == [0] and torch.allclose(scores, torch.tensor([[0.6, 0.2]]))
    assert class_candidates(logits, 0.0)[0].tolist() == [0, 1]
    generator = torch.Generator().manual_seed(0)
    logits = 3 * torch.randn(5000, 31, generator=generator)
    for threshold in (0.05, 0.3, 0.6):
        expected = (torch.softmax(logits, dim=-1)[:, 1:].max(dim=1).values >= threshold).nonzero().flatten()
        index, scores = class_candidates(logits, threshold)
        assert torch.equal(index, expected) and 0 < len(index) < len(logits), threshold
        assert torch.allclose(scores, torch.softmax(logits[expected], dim=-1)[:, 1:])


def test_masks_are_the_sigmoid_of_the_prototype_combination_cropped_to_the_box() -> None:
    prototypes = torch.zeros(2, 4, 4)
    prototypes[0, :, :2] = 1.0  # left half
    prototypes[1, :2, :] = 1.0  # top half
    coefficients = torch.tensor([[10.0, -1.0], [5.0, 5.0]])
    boxes = torch.tensor([[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.5, 1.0]])
    masks = binary_masks(prototypes, coefficients, boxes, (4, 4))
    # instance 0: logit 9 on the top left, 10 bottom left, -1 top right, 0 bottom right (not above 0.5)
    assert masks[0].tolist() == [[True, True, False, False]] * 2 + [[True, True, False, False]] * 2
    # instance 1: the left half (logits 10 and 5), the right half cropped away
    assert masks[1].tolist() == [[True, True, False, False]] * 4


def test_windowed_masks_equal_the_whole_frame_assembly() -> None:
    """On random prototypes, boxes at the borders and inside, and an empty box, upsampled 8x to a
    non-square frame: the same pixels as the dense reference above 0.5."""
    generator = torch.Generator().manual_seed(0)
    prototypes = torch.randn(16, 30, 40, generator=generator)
    coefficients = torch.randn(5, 16, generator=generator)
    boxes = torch.tensor(
        [
            [0.0, 0.0, 1.0, 1.0],
            [0.1, 0.2, 0.35, 0.9],
            [0.6, 0.0, 1.0, 0.31],
            [0.5, 0.5, 0.5004, 0.5004],
            [0.2, 0.7, 0.9, 1.0],
        ]
    )
    fast = binary_masks(prototypes, coefficients, boxes, (240, 320))
    reference = (dense_masks(prototypes, coefficients, boxes, (240, 320)) > 0.5).numpy()
    assert fast.shape == reference.shape and fast[0].any() and not fast[3].any()
    assert np.mean(fast != reference) < 1e-5  # at most float rounding right at the threshold


def _instances(*detections: tuple[int, float, tuple[int, int, int, int]], size=(6, 10)) -> Instances:
    """Instances from (class, score, (x0, y0, x1, y1) pixel rectangle) with rectangular masks."""
    masks = np.zeros((len(detections), *size), dtype=bool)
    for n, (_, _, (x0, y0, x1, y1)) in enumerate(detections):
        masks[n, y0:y1, x0:x1] = True
    boxes = np.array([r for _, _, r in detections], dtype=float).reshape(-1, 4)
    classes = np.array([c for c, _, _ in detections], dtype=np.int64)
    return Instances(boxes, classes, np.array([s for _, s, _ in detections], dtype=float), masks)


def test_mirrored_detections_land_back_on_the_image() -> None:
    back = mirrored(_instances((2, 0.7, (1, 0, 3, 2))))
    assert np.array_equal(back.boxes, [[7.0, 0.0, 9.0, 2.0]])
    assert np.array_equal(np.argwhere(back.masks[0])[:, 1], [7, 8, 7, 8])  # columns 1-2 -> 7-8
    assert back.classes.tolist() == [2] and back.scores.tolist() == [0.7]


def test_merged_views_average_a_pair_and_halve_a_single_sighting() -> None:
    config = PostprocessConfig(score_threshold=0.3, nms_iou=0.5)
    direct = _instances((0, 0.8, (0, 0, 4, 4)), (1, 0.5, (6, 0, 9, 3)), (0, 0.4, (6, 3, 9, 6)))
    mirror = _instances((0, 0.6, (0, 0, 4, 3)), (0, 0.9, (6, 3, 9, 6)))
    merged = merge_mirrored(direct, mirror, config)
    # (0, 0.9) and (0, 0.4) overlap fully: 0.65, the mirror's mask. (0, 0.8) and (0, 0.6): IoU 12/16,
    # 0.7, the direct mask. The class-1 box is seen once: 0.25, under the threshold.
    assert merged.scores.tolist() == pytest.approx([0.7, 0.65])
    assert merged.classes.tolist() == [0, 0]
    assert np.array_equal(merged.masks[0], direct.masks[0]) and np.array_equal(merged.masks[1], mirror.masks[1])
    assert np.array_equal(merged.boxes, [[0, 0, 4, 4], [6, 3, 9, 6]])
    lenient = merge_mirrored(direct, mirror, PostprocessConfig(score_threshold=0.05))
    assert lenient.scores.tolist() == pytest.approx([0.7, 0.65, 0.25])
    # A same-view duplicate is dropped, not averaged: its partner must come from the other view.
    twice = merge_mirrored(_instances((0, 0.8, (0, 0, 4, 4)), (0, 0.6, (0, 0, 4, 4))), _instances(), config)
    assert twice.scores.tolist() == pytest.approx([0.4])
    assert len(merge_mirrored(_instances(), _instances(), config)) == 0


def test_two_scales_give_small_objects_from_the_fine_pass_and_the_rest_from_the_coarse_one() -> None:
    table = category_id("table") - 1

    def found(boxes, classes, scores) -> Instances:
        masks = np.zeros((len(boxes), 480, 640), dtype=bool)
        for k, (x1, y1, x2, y2) in enumerate(boxes):
            masks[k, y1:y2, x1:x2] = True
        return Instances(np.array(boxes, float).reshape(-1, 4), np.array(classes), np.array(scores), masks)

    # fine: a small apple (kept), a 200 px wide apple (dropped: large), a table (dropped: furniture)
    fine = found([(10, 10, 40, 40), (0, 0, 200, 100), (300, 200, 500, 400)], [0, 0, table], [0.6, 0.9, 0.8])
    # coarse: a small apple (dropped: the fine pass has small objects), a large apple and a table (kept)
    coarse = found([(12, 12, 38, 38), (0, 0, 210, 100), (290, 190, 510, 410)], [0, 0, table], [0.7, 0.5, 0.95])
    merged = merge_scales(fine, coarse, PostprocessConfig())
    assert merged.scores.tolist() == [0.95, 0.6, 0.5]  # best first
    assert merged.classes.tolist() == [table, 0, 0]
    assert merged.boxes[1].tolist() == [10, 10, 40, 40] and merged.boxes[2].tolist() == [0, 0, 210, 100]
    assert np.array_equal(merged.masks[0], coarse.masks[2])
    # a box of 127 px is small at 640 px (128 is LARGE's 0.2), one of 128 is not
    edge = found([(0, 0, 127, 10), (0, 0, 128, 10)], [0, 0], [0.5, 0.4])
    assert merge_scales(edge, found([], [], []), PostprocessConfig()).scores.tolist() == [0.5]
    assert len(merge_scales(fine, coarse, PostprocessConfig(max_detections=2))) == 2


def test_box_crop_tests_pixel_centres() -> None:
    crop = box_crop(torch.tensor([[0.25, 0.0, 0.5, 0.5]]), (2, 4))
    # pixel centres at x = 0.125, 0.375, 0.625, 0.875 and y = 0.25, 0.75
    assert crop[0].tolist() == [[0, 1, 0, 0], [0, 0, 0, 0]]


def test_targets_take_boxes_from_masks_and_mark_small_instances_crowd() -> None:
    masks = torch.zeros(3, 10, 20)
    masks[0, 2:5, 4:10] = 1  # 18 px
    masks[1, 0:2, 0:2] = 1  # 4 px: below MIN_AREA
    target = make_target(masks, torch.tensor([3, 5, 7]))  # instance 2 is empty: dropped
    assert torch.allclose(target.boxes[0], torch.tensor([4 / 20, 2 / 10, 10 / 20, 5 / 10]))
    assert target.crowd.tolist() == [False, True]
    assert target.classes.tolist() == [3, 5]


def test_resampling_between_frame_and_network() -> None:
    rgb = np.zeros((4, 4, 3), dtype=np.uint8)
    rgb[:2, :2] = [10, 20, 30]
    rgb[0, 0] = [50, 60, 70]
    small = downsample_rgb(rgb, 2)
    assert small[0, 0].tolist() == [20, 30, 40]  # (50 + 3 * 10) / 4, ...
    ties = np.array([[[1], [1]], [[2], [2]]], dtype=np.uint8)  # 6 / 4 = 1.5 and 10 / 4 = 2.5: to even
    assert downsample_rgb(ties, 2).item() == 2 and downsample_rgb(ties + 1, 2).item() == 2
    frame = np.random.default_rng(0).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    as_floats = np.rint(frame.reshape(24, 2, 32, 2, 3).astype(np.float32).mean(axis=(1, 3)))
    assert np.array_equal(downsample_rgb(frame, 2), as_floats.astype(np.uint8))  # the integer path
    labels = np.arange(16).reshape(4, 4)
    assert downsample_labels(labels, 2).tolist() == [[5, 7], [13, 15]]
    stack = np.stack([labels, labels + 100])  # instance masks: each reduced as a label image
    assert downsample_labels(stack, 2).tolist() == [[[5, 7], [13, 15]], [[105, 107], [113, 115]]]
    with pytest.raises(ValueError, match="divide"):
        downsample_rgb(np.zeros((5, 4, 3), dtype=np.uint8), 2)


def test_category_table() -> None:
    assert category_id(SEG_CATEGORIES[0]) == 1 and category_id("table") == SEG_CATEGORIES.index("table") + 1
    with pytest.raises(ValueError, match="known:"):
        category_id("unicorn")


def test_network_shapes_and_detection_output() -> None:
    torch.manual_seed(0)
    model = Yolact(SMALL).eval()
    images = torch.rand(2, 3, SMALL.input_height, SMALL.input_width)
    with torch.no_grad():
        outputs = model(images)
    anchors = len(model.anchors)
    # P3..P6 of a 240x320 input: 30x40, 15x20, 8x10, 4x5 cells, 6 anchors each
    assert anchors == (30 * 40 + 15 * 20 + 8 * 10 + 4 * 5) * 6
    assert outputs["classes"].shape == (2, anchors, len(SEG_CATEGORIES) + 1)
    assert outputs["coefficients"].shape == (2, anchors, 4)
    assert outputs["prototypes"].shape == (2, 4, 60, 80)
    assert "semantic" not in outputs
    found = detect(outputs, model.anchors, (480, 640), PostprocessConfig(score_threshold=0.0, max_detections=5))
    assert len(found) == 2 and found[0].masks.shape == (5, 480, 640)
    assert np.all(np.isfinite(found[0].boxes)) and np.all(found[0].boxes <= 640)


def test_detections_selected_before_their_masks_are_those_selected_after() -> None:
    torch.manual_seed(1)
    model = Yolact(SMALL).eval()
    with torch.no_grad():
        outputs = model(torch.rand(1, 3, SMALL.input_height, SMALL.input_width))
    config = PostprocessConfig(score_threshold=0.0, max_detections=30)  # an untrained network scores low
    everything = detect(outputs, model.anchors, (240, 320), config)[0]

    def left_half(boxes: np.ndarray, classes: np.ndarray) -> np.ndarray:
        return boxes[:, 0] + boxes[:, 2] < 320.0

    chosen = detect(outputs, model.anchors, (240, 320), config, keep=left_half)[0]
    expected = left_half(everything.boxes, everything.classes)
    assert 0 < expected.sum() < len(everything)  # the selection leaves some out
    assert np.array_equal(chosen.boxes, everything.boxes[expected])
    assert np.array_equal(chosen.classes, everything.classes[expected])
    assert np.array_equal(chosen.scores, everything.scores[expected])
    assert np.array_equal(chosen.masks, everything.masks[expected])


def test_a_network_trained_at_one_input_runs_at_another_with_the_same_anchors_in_pixels() -> None:
    trained, shipped = Yolact(SMALL), Yolact(SMALL.at_input(480, 640))
    assert shipped.config.input_height == 480 and shipped.config.anchor_scales[0] == (6.0, 10.0)
    assert torch.equal(shipped.anchors, trained.anchors_at(480, 640))
    # the first P3 anchor: 12 px square at 320x240 and at 640x480 (0.5 scale, 1:1 aspect is the 2nd shape)
    for model, (h, w) in ((trained, (240, 320)), (shipped, (480, 640))):
        assert torch.allclose(model.anchors[1, 2:] * torch.tensor([w, h]), torch.tensor([12.0, 12.0]))
    assert len(shipped.anchors) == (60 * 80 + 30 * 40 + 15 * 20 + 8 * 10) * 6


def test_a_larger_frame_becomes_the_input_whole_or_as_a_window_at_full_resolution() -> None:
    rgb = np.random.default_rng(0).integers(0, 256, (8, 12, 3), dtype=np.uint8)
    masks = np.zeros((2, 8, 12), dtype=np.uint8)
    masks[0, 6:8, 10:12] = 1  # an object in the bottom-right corner
    masks[1, 0:2, 0:4] = 1  # furniture
    anns = [
        {"category_id": 1, "iscrowd": 0, "bbox": [10, 6, 2, 2]},
        {"category_id": category_id("table"), "iscrowd": 0, "bbox": [0, 0, 4, 2]},
    ]
    kinds = set()
    for seed in range(40):
        image, reduced = reduce_to_input(rgb, masks, anns, (4, 6), np.random.default_rng(seed))
        assert image.shape == (4, 6, 3) and reduced.shape == (2, 4, 6)
        if np.array_equal(image, downsample_rgb(rgb, 2)):
            kinds.add("whole")
            assert np.array_equal(reduced, masks[:, 1::2, 1::2])
        else:
            kinds.add("window")
            offsets = [(y, x) for y in range(5) for x in range(7) if np.array_equal(image, rgb[y : y + 4, x : x + 6])]
            assert len(offsets) == 1
            ((y, x),) = offsets
            assert np.array_equal(reduced, masks[:, y : y + 4, x : x + 6])
            assert y + 4 > 7 - 1 and x + 6 > 11 - 1 and reduced[0].sum() > 0  # it holds the object's centre
    assert kinds == {"whole", "window"}
    with pytest.raises(ValueError, match="whole multiple"):
        reduce_to_input(rgb, masks, anns, (5, 6), np.random.default_rng(0))


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="width"):
        YolactConfig(width=0)
    with pytest.raises(ValueError, match="divide by 16"):
        YolactConfig(input_height=250)
    with pytest.raises(ValueError, match="score_threshold"):
        PostprocessConfig(score_threshold=1.5)
