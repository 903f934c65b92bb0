"""The Segmenter interface: a frame in, instance masks with categories out.

`GroundTruthSegmenter` reads the simulator's segmentation (easy mode only); the learned one,
`pcrgn.perception.learned.runtime.LearnedSegmenter`, sits behind the same interface. Both are
registered by name in `pcrgn.perception.registry`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from pcrgn.geometry.frame import Frame


@dataclass(frozen=True)
class Detection:
    """One instance in an image."""

    category: str
    mask: np.ndarray
    """(H, W) bool."""
    score: float = 1.0
    instance_id: int | None = None
    """The simulator's instance id where known (ground truth), else None."""


class Segmenter(ABC):
    """Instance segmentation of one RGB-D frame."""

    name: str = "segmenter"
    """The name it is registered under (recorded in results)."""
    needs_ground_truth: bool = False
    """True when the segmenter reads the frame's ground-truth segmentation."""

    @abstractmethod
    def detect(self, frame: Frame) -> list[Detection]:
        """The instances seen in `frame`."""

    def candidates(self, frame: Frame, min_score: float) -> list[Detection]:
        """The instances seen in `frame` down to `min_score`, for checks that weigh weak evidence
        (a segmenter without scores gives `detect`'s)."""
        return self.detect(frame)


class GroundTruthSegmenter(Segmenter):
    """The simulator's instance segmentation, as MRGNC's easy mode gives it."""

    name = "ground-truth"
    needs_ground_truth = True

    def __init__(self, min_pixels: int = 20):
        self.min_pixels = min_pixels

    def detect(self, frame: Frame) -> list[Detection]:
        if frame.segmentation is None or frame.instances is None:
            raise ValueError(
                "this frame carries no ground-truth segmentation: request it with segmentation=True (easy mode)"
            )
        detections = []
        for instance, (category, _) in sorted(frame.instances.items()):
            mask = frame.segmentation == instance
            if mask.sum() >= self.min_pixels:
                detections.append(Detection(category, mask, 1.0, instance))
        return detections
