"""From the network's raw outputs to scored instance masks (YOLACT, Section 3.4)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from pcrgn.perception.learned.boxes import decode, fast_nms
from pcrgn.perception.learned.categories import OBJECT_IDS

LARGE = 0.2
"""A detection whose box's longer side spans this fraction of the frame's width or more (128 px of
640) is taken from a two-pass camera's coarse pass (`merge_scales`)."""


@dataclass(frozen=True)
class PostprocessConfig:
    """Thresholds of the detections an image yields."""

    score_threshold: float = 0.3
    """Drop detections whose class score is below this."""
    nms_iou: float = 0.5
    """Fast NMS: a box overlapping a higher-scoring box of its class by more than this is dropped."""
    top_k: int = 200
    """Candidates per class that enter NMS."""
    max_detections: int = 100
    """Detections kept per image, best first."""

    def __post_init__(self):
        if not 0.0 <= self.score_threshold < 1.0:
            raise ValueError(f"score_threshold must be in [0, 1), got {self.score_threshold}")
        if not 0.0 < self.nms_iou <= 1.0:
            raise ValueError(f"nms_iou must be in (0, 1], got {self.nms_iou}")
        if self.top_k < 1 or self.max_detections < 1:
            raise ValueError("top_k and max_detections must be at least 1")


Selection = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""Which of some detections to keep (a boolean mask), given their (N, 4) pixel boxes and (N,) classes."""

AP_POSTPROCESS = PostprocessConfig(score_threshold=0.05)
"""For COCO AP: keep low-scoring detections too, as COCO evaluation expects (the agent uses 0.3)."""


@dataclass(frozen=True)
class Instances:
    """One image's detections; boxes in pixels of the mask size."""

    boxes: np.ndarray
    """(N, 4) float x1, y1, x2, y2."""
    classes: np.ndarray
    """(N,) int, 0-based index into SEG_CATEGORIES."""
    scores: np.ndarray
    """(N,) float."""
    masks: np.ndarray
    """(N, H, W) bool."""

    def __len__(self) -> int:
        return len(self.scores)


def interpolation_matrix(size_out: int, size_in: int) -> torch.Tensor:
    """(size_out, size_in) weights of 1-D linear resizing as torch's bilinear interpolate does it
    (align_corners=False, edges clamped): bilinear resizing is this along rows, then along columns."""
    source = ((torch.arange(size_out, dtype=torch.float64) + 0.5) * (size_in / size_out) - 0.5).clamp(min=0.0)
    low = source.floor().long().clamp(max=size_in - 1)
    high = (low + 1).clamp(max=size_in - 1)
    weight = (source - low).to(torch.float32)
    matrix = torch.zeros(size_out, size_in)
    rows = torch.arange(size_out)
    matrix.index_put_((rows, low), 1.0 - weight, accumulate=True)
    matrix.index_put_((rows, high), weight, accumulate=True)
    return matrix


def box_window(box: torch.Tensor, size) -> tuple[int, int, int, int]:
    """Pixel rows y0:y1 and columns x0:x1 whose centres lie in a normalised corner box (as `box_crop`)."""
    h, w = size
    x0, y0 = math.ceil(float(box[0]) * w - 0.5), math.ceil(float(box[1]) * h - 0.5)
    x1, y1 = math.floor(float(box[2]) * w - 0.5) + 1, math.floor(float(box[3]) * h - 0.5) + 1
    return max(y0, 0), min(y1, h), max(x0, 0), min(x1, w)


def binary_masks(prototypes: torch.Tensor, coefficients: torch.Tensor, boxes: torch.Tensor, size) -> np.ndarray:
    """(N, H, W) bool instance masks: sigmoid(prototypes . coefficients), bilinearly upsampled to
    `size` (H, W), above 0.5 inside each box (normalised corners, pixel centres tested) and False
    outside it. Only each box's window is upsampled (the logit above 0, with the separable
    interpolation matrices), so the cost follows the boxes' area rather than N frames.

    `prototypes` (k, h, w), `coefficients` (N, k)."""
    h, w = size
    logits = torch.einsum("khw,nk->nhw", prototypes, coefficients)
    rows, columns = interpolation_matrix(h, prototypes.shape[1]), interpolation_matrix(w, prototypes.shape[2])
    masks = np.zeros((len(coefficients), h, w), dtype=bool)
    for n, box in enumerate(boxes):
        y0, y1, x0, x1 = box_window(box, size)
        if y1 > y0 and x1 > x0:
            masks[n, y0:y1, x0:x1] = (rows[y0:y1] @ logits[n] @ columns[x0:x1].T > 0).numpy()
    return masks


def box_crop(boxes: torch.Tensor, size) -> torch.Tensor:
    """(N, H, W) 1 inside each normalised corner box (pixel centres tested), 0 outside."""
    h, w = size
    xs = (torch.arange(w, dtype=boxes.dtype) + 0.5) / w
    ys = (torch.arange(h, dtype=boxes.dtype) + 0.5) / h
    inside_x = (xs[None, :] >= boxes[:, 0:1]) & (xs[None, :] <= boxes[:, 2:3])
    inside_y = (ys[None, :] >= boxes[:, 1:2]) & (ys[None, :] <= boxes[:, 3:4])
    return (inside_y[:, :, None] & inside_x[:, None, :]).to(boxes.dtype)


def class_candidates(logits: torch.Tensor, threshold: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The anchors whose best object or furniture class scores `threshold` or more under the softmax
    of their (A, 1 + C) `logits` (background first), and their (n, C) class scores.

    A class's softmax score is at most the sigmoid of its logit less the background's, so only the
    anchors that pass that bound (a max and a subtraction over all anchors) need the softmax:
    the same anchors as a softmax over all of them, at a fraction of the time."""
    near = torch.arange(len(logits))
    if threshold > 0.0:
        bound = logits[:, 1:].amax(dim=1) - logits[:, 0]
        near = (bound >= math.log(threshold / (1.0 - threshold)) - 1e-4).nonzero().flatten()  # rounding margin
    scores = torch.softmax(logits[near], dim=-1)[:, 1:]
    passed = scores.max(dim=1).values >= threshold
    return near[passed], scores[passed]


def detect(
    outputs: dict[str, torch.Tensor],
    anchors: torch.Tensor,
    size,
    config: PostprocessConfig = PostprocessConfig(),
    keep: Selection | None = None,
) -> list[Instances]:
    """Per image of the batch: class scores, Fast NMS, masks assembled at `size` (H, W). `keep`,
    given the detections' pixel boxes and classes, selects those whose masks are wanted (after
    `config.max_detections`: the same detections as selecting afterwards, fewer masks made)."""
    results = []
    h, w = size
    scale = torch.tensor([w, h, w, h], dtype=torch.float32)
    for b in range(outputs["classes"].shape[0]):
        candidates, scores = class_candidates(outputs["classes"][b], config.score_threshold)
        if len(candidates) == 0:
            results.append(empty_instances(size))
            continue
        boxes = decode(outputs["boxes"][b, candidates], anchors[candidates]).clamp(0.0, 1.0)
        # Only classes some candidate scores the bar in can keep a detection: NMS runs on those.
        present = (scores >= config.score_threshold).any(dim=0).nonzero().flatten()
        index, classes, kept = fast_nms(boxes, scores[:, present].T, config.nms_iou, config.top_k)
        good = kept >= config.score_threshold
        index, classes, kept = (x[good][: config.max_detections] for x in (index, present[classes], kept))
        pixel_boxes, classes = (boxes[index] * scale).numpy(), classes.numpy()
        wanted = np.ones(len(index), dtype=bool) if keep is None else keep(pixel_boxes, classes)
        index = index[torch.from_numpy(wanted)]
        masks = binary_masks(
            outputs["prototypes"][b], outputs["coefficients"][b, candidates[index]], boxes[index], size
        )
        results.append(Instances(pixel_boxes[wanted], classes[wanted], kept.numpy()[wanted], masks))
    return results


def mirrored(instances: Instances) -> Instances:
    """Detections made on a left-right mirrored image, mirrored back onto the image."""
    width = instances.masks.shape[2]
    boxes = instances.boxes.copy()
    boxes[:, [0, 2]] = width - instances.boxes[:, [2, 0]]
    masks = np.ascontiguousarray(instances.masks[:, :, ::-1])
    return Instances(boxes, instances.classes.copy(), instances.scores.copy(), masks)


def _mask_iou(masks: np.ndarray, boxes: np.ndarray, i: int, j: int) -> float:
    """IoU of masks i and j, counted inside the window their two boxes span (nothing lies outside)."""
    x0, y0 = np.floor(np.minimum(boxes[i, :2], boxes[j, :2])).astype(int).clip(min=0)
    x1, y1 = np.ceil(np.maximum(boxes[i, 2:], boxes[j, 2:])).astype(int) + 1
    a, b = masks[i, y0:y1, x0:x1], masks[j, y0:y1, x0:x1]
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 0.0


def merge_mirrored(direct: Instances, mirror: Instances, config: PostprocessConfig) -> Instances:
    """One image's detections from the image itself and from its mirror image (`mirrored` back).

    Best score first, each detection is kept with its mask and box, and the same-class
    detections whose masks overlap it by more than `config.nms_iou` are dropped. Its score
    becomes the mean of its own and that of the best of them from the other view, 0 where the
    other view has none: a detection both views make keeps its score, one seen once is halved.
    Then `config.score_threshold` and `config.max_detections` apply to the merged scores."""
    both = _concatenate(direct, mirror)
    boxes, classes, scores, masks = both.boxes, both.classes, both.scores, both.masks
    view = np.repeat([0, 1], [len(direct), len(mirror)])
    order = np.argsort(-scores, kind="stable")
    taken = np.zeros(len(scores), dtype=bool)
    kept, merged = [], []
    for i in order:
        if taken[i]:
            continue
        taken[i] = True
        same = [j for j in order if not taken[j] and classes[j] == classes[i]]
        overlapping = [j for j in same if _mask_iou(masks, boxes, i, j) > config.nms_iou]
        partner = next((j for j in overlapping if view[j] != view[i]), None)
        taken[overlapping] = True
        kept.append(i)
        merged.append((scores[i] + (scores[partner] if partner is not None else 0.0)) / 2)
    kept, merged = np.array(kept, dtype=int), np.array(merged, dtype=float)
    best = np.argsort(-merged, kind="stable")
    best = best[merged[best] >= config.score_threshold][: config.max_detections]
    index = kept[best]
    return Instances(boxes[index].reshape(-1, 4), classes[index], merged[best], masks[index])


def merge_scales(fine: Instances, coarse: Instances, config: PostprocessConfig) -> Instances:
    """One frame's detections from a full-resolution pass (`fine`) and a half-resolution one
    (`coarse`), masks at the frame's size. Small objects are taken from the fine pass, where they
    cover four times the pixels; furniture and objects whose box's longer side is `LARGE` of the
    frame's width or more from the coarse pass, whose input shows them at the sizes the network
    learnt them whole. Best score first, at most `config.max_detections`."""
    width = fine.masks.shape[2]
    found = _concatenate(
        subset(fine, small_objects(fine.boxes, fine.classes, width)),
        subset(coarse, ~small_objects(coarse.boxes, coarse.classes, width)),
    )
    return subset(found, np.argsort(-found.scores, kind="stable")[: config.max_detections])


def small_objects(boxes: np.ndarray, classes: np.ndarray, width: int) -> np.ndarray:
    """Which detections (pixel boxes, classes) `merge_scales` takes from the fine pass of a frame
    `width` wide: objects whose box's longer side is under `LARGE` of it."""
    side = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    return (classes < len(OBJECT_IDS)) & (side < LARGE * width)


def subset(found: Instances, index: np.ndarray) -> Instances:
    """The detections `index` (a boolean mask or positions) selects, in its order."""
    return Instances(found.boxes[index].reshape(-1, 4), found.classes[index], found.scores[index], found.masks[index])


def _concatenate(first: Instances, second: Instances) -> Instances:
    """One image's detections from two sources, `first`'s then `second`'s."""
    return Instances(
        np.concatenate([first.boxes, second.boxes]).reshape(-1, 4),
        np.concatenate([first.classes, second.classes]),
        np.concatenate([first.scores, second.scores]),
        np.concatenate([first.masks, second.masks]),
    )


def empty_instances(size) -> Instances:
    return Instances(np.zeros((0, 4)), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, *size), dtype=bool))
