"""`Frame`: one RGB-D capture with its intrinsics and pose, as the simulator sends it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcrgn.geometry.camera import Intrinsics


@dataclass(frozen=True)
class Frame:
    """One capture from one camera."""

    camera: str
    rgb: np.ndarray
    """(H, W, 3) uint8."""
    depth: np.ndarray
    """(H, W) float32 metres, inf where invalid."""
    intrinsics: Intrinsics
    pose: np.ndarray
    """(4, 4) camera-to-world, OpenCV convention."""
    time: float
    """Simulated time of the capture (s)."""
    segmentation: np.ndarray | None = None
    """(H, W) int32 instance ids, or None when not requested."""
    instances: dict[int, tuple[str, str]] | None = None
    """Instance id -> (category, name) for the ids present, with the segmentation."""
