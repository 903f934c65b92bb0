"""Checks of the numbers a request brings, shared by the World's requests: finite arrays and rigid
poses, refused with a ValueError naming the input before anything changes."""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.transforms import is_rotation


def finite_array(what: str, values) -> np.ndarray:
    """`values` as a float array; ValueError naming `what` when any entry is NaN or infinite."""
    array = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be finite, got {array.tolist()}")
    return array


def rigid_pose(what: str, pose) -> np.ndarray:
    """`pose` as a finite 4x4 matrix whose rotation part is a rotation; ValueError naming `what`."""
    pose = finite_array(what, pose)
    if pose.shape != (4, 4):
        raise ValueError(f"{what} must be a 4x4 matrix, got shape {pose.shape}")
    if not is_rotation(pose[:3, :3], atol=1e-4):
        raise ValueError(f"{what} has a rotation part that is not a rotation matrix")
    return pose
