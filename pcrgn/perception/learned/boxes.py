"""Anchor boxes, their encoding, matching and Fast NMS (YOLACT, Sections 3.3 and 3.4), in torch.

Boxes are (x1, y1, x2, y2) in coordinates normalised to the image (0..1 on both axes);
anchors are (cx, cy, w, h) in the same units.
"""

from __future__ import annotations

import torch

VARIANCES = (0.1, 0.2)
"""SSD's box-encoding variances (centre, size), as YOLACT uses them."""


def anchors_for(feature_sizes: list[tuple[int, int]], scales: list[tuple[float, ...]], aspect_ratios, image_hw):
    """(A, 4) anchors (cx, cy, w, h): for each level (h, w) and each cell, each scale (px) x
    aspect ratio (w/h); sizes normalised by the image's width and height."""
    image_h, image_w = image_hw
    out = []
    for (fh, fw), level_scales in zip(feature_sizes, scales):
        ys, xs = torch.meshgrid(torch.arange(fh), torch.arange(fw), indexing="ij")
        cx, cy = (xs.flatten() + 0.5) / fw, (ys.flatten() + 0.5) / fh
        shapes = [(s * ar**0.5 / image_w, s / ar**0.5 / image_h) for s in level_scales for ar in aspect_ratios]
        per_cell = [torch.stack([cx, cy, torch.full_like(cx, w), torch.full_like(cx, h)], dim=1) for w, h in shapes]
        out.append(torch.stack(per_cell, dim=1).reshape(-1, 4))
    return torch.cat(out).float()


def centre_to_corners(boxes: torch.Tensor) -> torch.Tensor:
    """(cx, cy, w, h) -> (x1, y1, x2, y2)."""
    return torch.cat([boxes[..., :2] - boxes[..., 2:] / 2, boxes[..., :2] + boxes[..., 2:] / 2], dim=-1)


def box_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., N, M) IoU of corner boxes a (..., N, 4) and b (..., M, 4)."""
    lo = torch.maximum(a[..., :, None, :2], b[..., None, :, :2])
    hi = torch.minimum(a[..., :, None, 2:], b[..., None, :, 2:])
    inter = (hi - lo).clamp(min=0).prod(dim=-1)
    area_a = (a[..., 2:] - a[..., :2]).clamp(min=0).prod(dim=-1)
    area_b = (b[..., 2:] - b[..., :2]).clamp(min=0).prod(dim=-1)
    return inter / (area_a[..., :, None] + area_b[..., None, :] - inter).clamp(min=1e-12)


def encode(matched: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    """(A, 4) regression targets of corner boxes against (cx, cy, w, h) anchors (SSD encoding)."""
    centre = (matched[:, :2] + matched[:, 2:]) / 2
    size = (matched[:, 2:] - matched[:, :2]).clamp(min=1e-6)
    return torch.cat(
        [(centre - anchors[:, :2]) / (VARIANCES[0] * anchors[:, 2:]), torch.log(size / anchors[:, 2:]) / VARIANCES[1]],
        dim=1,
    )


def decode(deltas: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    """Corner boxes from regression outputs (..., A, 4); the inverse of `encode`."""
    centre = anchors[:, :2] + deltas[..., :2] * VARIANCES[0] * anchors[:, 2:]
    size = anchors[:, 2:] * torch.exp(deltas[..., 2:].clamp(max=20.0) * VARIANCES[1])
    return torch.cat([centre - size / 2, centre + size / 2], dim=-1)


def match(
    truth: torch.Tensor,
    anchors: torch.Tensor,
    positive: float = 0.5,
    negative: float = 0.4,
    claimed: int = 1,
    claim_floor: float = 0.3,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Assign each anchor a ground-truth box: (A,) index into `truth` and (A,) label, 1 positive,
    0 negative, -1 neutral (IoU between the thresholds). Each box also claims its best anchor,
    so no box goes unmatched however small, and its next `claimed - 1` best anchors whose IoU
    with it is `claim_floor` or more and that overlap no other box more: a long thin box (a
    screwdriver) overlaps few of the anchors' aspect ratios by `positive`, and would otherwise
    train its class on one or two anchors."""
    if claimed < 1:
        raise ValueError(f"a box claims at least its best anchor, got claimed={claimed}")
    count = len(anchors)
    if len(truth) == 0:
        return torch.zeros(count, dtype=torch.long), torch.zeros(count, dtype=torch.long)
    iou = box_iou(truth, centre_to_corners(anchors))  # (G, A)
    best_iou, best_truth = iou.max(dim=0)
    label = torch.full((count,), -1, dtype=torch.long)
    label[best_iou < negative] = 0
    label[best_iou >= positive] = 1
    if claimed > 1:  # an anchor another box overlaps more stays that box's
        top_iou, top_anchor = iou.topk(min(claimed, count), dim=1)
        own = best_truth[top_anchor] == torch.arange(len(truth))[:, None]
        label[top_anchor[(top_iou >= claim_floor) & own]] = 1
    best_anchor = iou.argmax(dim=1)
    best_truth[best_anchor] = torch.arange(len(truth))
    label[best_anchor] = 1
    return best_truth, label


def fast_nms(
    boxes: torch.Tensor, scores: torch.Tensor, iou_threshold: float = 0.5, top_k: int = 200
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """YOLACT's Fast NMS over classes at once.

    `boxes` (A, 4) corner boxes, `scores` (C, A) per-class scores. For each class the top_k
    boxes by score are kept, then a box is suppressed if any higher-scoring box of its class
    overlaps it by more than `iou_threshold`, even one that is itself suppressed (the relaxation
    that makes it a matrix operation). Returns (kept anchor indices, their classes, scores),
    sorted by score, descending.
    """
    top_k = min(top_k, scores.shape[1])
    score, index = scores.topk(top_k, dim=1)  # (C, K), sorted descending
    iou = box_iou(boxes[index], boxes[index]).triu(diagonal=1)  # (C, K, K): higher vs lower
    keep = iou.max(dim=1).values <= iou_threshold
    classes = torch.arange(scores.shape[0])[:, None].expand_as(index)
    kept_index, kept_class, kept_score = index[keep], classes[keep], score[keep]
    order = kept_score.argsort(descending=True)
    return kept_index[order], kept_class[order], kept_score[order]
