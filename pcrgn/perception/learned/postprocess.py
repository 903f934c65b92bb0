"""From the network's raw outputs to scored instance masks (YOLACT, Section 3.4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from pcrgn.perception.learned.boxes import decode, fast_nms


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


def assemble_masks(prototypes: torch.Tensor, coefficients: torch.Tensor, boxes: torch.Tensor, size) -> torch.Tensor:
    """(N, H, W) mask probabilities: sigmoid(prototypes . coefficients), upsampled to `size`
    (H, W) and cropped to each box (normalised corners); zero outside the box.

    `prototypes` (k, h, w), `coefficients` (N, k)."""
    logits = torch.einsum("khw,nk->nhw", prototypes, coefficients)
    logits = F.interpolate(logits[None], size=tuple(size), mode="bilinear", align_corners=False)[0]
    return torch.sigmoid(logits) * box_crop(boxes, size)


def box_crop(boxes: torch.Tensor, size) -> torch.Tensor:
    """(N, H, W) 1 inside each normalised corner box (pixel centres tested), 0 outside."""
    h, w = size
    xs = (torch.arange(w, dtype=boxes.dtype) + 0.5) / w
    ys = (torch.arange(h, dtype=boxes.dtype) + 0.5) / h
    inside_x = (xs[None, :] >= boxes[:, 0:1]) & (xs[None, :] <= boxes[:, 2:3])
    inside_y = (ys[None, :] >= boxes[:, 1:2]) & (ys[None, :] <= boxes[:, 3:4])
    return (inside_y[:, :, None] & inside_x[:, None, :]).to(boxes.dtype)


def detect(
    outputs: dict[str, torch.Tensor], anchors: torch.Tensor, size, config: PostprocessConfig = PostprocessConfig()
) -> list[Instances]:
    """Per image of the batch: class scores, Fast NMS, masks assembled at `size` (H, W)."""
    results = []
    h, w = size
    scale = torch.tensor([w, h, w, h], dtype=torch.float32)
    for b in range(outputs["classes"].shape[0]):
        scores = torch.softmax(outputs["classes"][b], dim=-1)[:, 1:]  # (A, C)
        candidates = (scores.max(dim=1).values >= config.score_threshold).nonzero().flatten()
        if len(candidates) == 0:
            results.append(_empty(size))
            continue
        boxes = decode(outputs["boxes"][b, candidates], anchors[candidates]).clamp(0.0, 1.0)
        index, classes, kept = fast_nms(boxes, scores[candidates].T, config.nms_iou, config.top_k)
        good = kept >= config.score_threshold
        index, classes, kept = (x[good][: config.max_detections] for x in (index, classes, kept))
        masks = assemble_masks(
            outputs["prototypes"][b], outputs["coefficients"][b, candidates[index]], boxes[index], size
        )
        results.append(
            Instances(
                boxes=(boxes[index] * scale).numpy(),
                classes=classes.numpy(),
                scores=kept.numpy(),
                masks=(masks > 0.5).numpy(),
            )
        )
    return results


def _empty(size) -> Instances:
    return Instances(np.zeros((0, 4)), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, *size), dtype=bool))
