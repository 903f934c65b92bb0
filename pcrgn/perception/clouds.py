"""Point clouds of masked image regions, in the world frame."""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.camera import backproject
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.transforms import transform_points


def masked_cloud(frame: Frame, mask: np.ndarray, max_depth: float = 6.0) -> np.ndarray:
    """(N, 3) world points of the pixels in `mask` with valid depth up to `max_depth`."""
    valid = mask & np.isfinite(frame.depth) & (frame.depth < max_depth)
    return transform_points(frame.pose, backproject(frame.depth, frame.intrinsics, valid))
