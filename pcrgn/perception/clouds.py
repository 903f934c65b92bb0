"""Point clouds of masked image regions, in the world frame."""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.camera import backproject, project
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.transforms import transform_points


def masked_cloud(frame: Frame, mask: np.ndarray, max_depth: float = 6.0) -> np.ndarray:
    """(N, 3) world points of the pixels in `mask` with valid depth up to `max_depth`."""
    valid = mask & np.isfinite(frame.depth) & (frame.depth < max_depth)
    return transform_points(frame.pose, backproject(frame.depth, frame.intrinsics, valid))


def visible_points(frame: Frame, points: np.ndarray, tolerance: float = 0.03) -> tuple[int, int]:
    """Of world `points`, how many fall inside the frame and how many of those the frame sees: its
    depth there reaches their own depth, less `tolerance` (m). A point behind something nearer,
    or in a pixel of no depth, is not seen."""
    camera = transform_points(np.linalg.inv(frame.pose), np.asarray(points, dtype=np.float64))
    uv = project(camera, frame.intrinsics)
    height, width = frame.depth.shape
    inside = np.isfinite(uv).all(axis=1)
    u, v = np.round(uv[inside]).astype(int).T
    in_frame = (u >= 0) & (u < width) & (v >= 0) & (v < height)
    depth = frame.depth[v[in_frame], u[in_frame]]
    seen = np.isfinite(depth) & (depth >= camera[inside][in_frame, 2] - tolerance)
    return int(in_frame.sum()), int(seen.sum())
