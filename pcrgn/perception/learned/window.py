"""Where a two-pass camera's fine pass needs to look: a window around what its coarse pass sees.

The fine (full-resolution) pass is for small objects, and it costs four times the coarse pass's
pixels. The coarse pass runs first and, at a low score, already places nearly every small object:
on the 641 val head views, the union of the boxes of its anchors whose best object class scores
0.02 or more, widened by 32 px, holds 99.7% of the small objects whole, in 30% of the frame on
average (at 0.05: 99.3% in 23%, but val AP50 fell by 0.0065). The fine pass then runs on that
window only, and its detections are placed back on the frame. Boxes of a fifth of the frame's
width or more are taken from the coarse pass (`postprocess.merge_scales`), so anchors whose box
is much larger do not widen the window. The network is fully convolutional, so a window snapped
to its stride has the frame's anchors there. Its features are not the frame's, though: the
deepest ones see beyond a 32 px margin, so a detection can score differently inside the window
(on test, one close look lost a mustard bottle the whole frame found at 0.91; BENCHMARKS.md).
So a close look, which decides, runs the fine pass on the whole frame (`LearnedSegmenter.candidates`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from pcrgn.perception.learned.boxes import decode
from pcrgn.perception.learned.categories import OBJECT_IDS
from pcrgn.perception.learned.postprocess import Instances

Window = tuple[int, int, int, int]
"""Pixel rows y0:y1 and columns x0:x1 of a frame."""


@dataclass(frozen=True)
class WindowConfig:
    """How the fine pass's window is drawn from the coarse pass's outputs."""

    bar: float = 0.02
    """The coarse pass's anchors whose best object class scores this or more mark the window."""
    largest: float = 0.3
    """Anchors whose box's longer side spans this fraction of the input's width or more are left out
    (the fine pass's objects are under `postprocess.LARGE`, 0.2; the margin is for the coarse boxes)."""
    margin: int = 32
    """Pixels (at the fine pass's input) the union of their boxes is widened by on every side."""
    step: int = 32
    """The window's corners are snapped out to multiples of this (the network's stride at C5)."""

    def __post_init__(self):
        if not 0.0 < self.bar < 1.0:
            raise ValueError(f"WindowConfig.bar must be in (0, 1), got {self.bar}")
        if not 0.0 < self.largest <= 1.0:
            raise ValueError(f"WindowConfig.largest must be in (0, 1], got {self.largest}")
        if self.margin < 0 or self.step < 1:
            raise ValueError(f"WindowConfig needs margin >= 0 and step >= 1, got {self.margin} and {self.step}")


def object_window(
    outputs: dict[str, torch.Tensor], anchors: torch.Tensor, size: tuple[int, int], config: WindowConfig
) -> Window | None:
    """The window, in pixels of an input of `size` (h, w), around the object boxes of the first
    image's raw `outputs` (any input size: boxes are normalised) at `config.bar`, those under
    `config.largest`; None where no anchor passes."""
    logits = outputs["classes"][0]
    # An object's softmax score is at most the sigmoid of its logit less the background's: only
    # the anchors that pass that bound need the softmax (as `postprocess.class_candidates`).
    bound = logits[:, 1 : 1 + len(OBJECT_IDS)].amax(dim=1) - logits[:, 0]
    near = (bound >= math.log(config.bar / (1.0 - config.bar)) - 1e-4).nonzero().flatten()
    objects = torch.softmax(logits[near], dim=-1)[:, 1 : 1 + len(OBJECT_IDS)].amax(dim=1)
    near = near[objects >= config.bar]
    boxes = decode(outputs["boxes"][0, near], anchors[near]).clamp(0.0, 1.0)
    h, w = size
    sides = torch.maximum((boxes[:, 2] - boxes[:, 0]) * w, (boxes[:, 3] - boxes[:, 1]) * h)
    boxes = boxes[sides < config.largest * w]
    if len(boxes) == 0:
        return None
    low, high = boxes[:, :2].amin(dim=0), boxes[:, 2:].amax(dim=0)
    x0, y0 = (float(v) for v in low * torch.tensor([w, h]))
    x1, y1 = (float(v) for v in high * torch.tensor([w, h]))
    step, margin = config.step, config.margin

    def snapped(low: float, high: float, side: int) -> tuple[int, int]:
        start = max(0, math.floor((low - margin) / step) * step)
        return start, min(side, max(start + step, math.ceil((high + margin) / step) * step))

    (y0, y1), (x0, x1) = snapped(y0, y1, h), snapped(x0, x1, w)
    return y0, y1, x0, x1


def mirrored_window(window: Window | None, width: int) -> Window | None:
    """A window of an image `width` wide, on its left-right mirror image."""
    if window is None:
        return None
    y0, y1, x0, x1 = window
    return y0, y1, width - x1, width - x0


def enclosing(windows: list[Window | None]) -> Window | None:
    """The smallest window holding every one of `windows` (None: no window)."""
    present = [w for w in windows if w is not None]
    if not present:
        return None
    y0, y1, x0, x1 = zip(*present)
    return min(y0), max(y1), min(x0), max(x1)


def placed(found: Instances, window: Window, size: tuple[int, int]) -> Instances:
    """Detections made in `window` of a frame of `size` (h, w), placed on the frame."""
    y0, y1, x0, x1 = window
    masks = np.zeros((len(found), *size), dtype=bool)
    masks[:, y0:y1, x0:x1] = found.masks
    boxes = found.boxes.reshape(-1, 4) + np.array([x0, y0, x0, y0], dtype=float)
    return Instances(boxes, found.classes, found.scores, masks)
