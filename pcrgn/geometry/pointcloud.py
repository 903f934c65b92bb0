"""Point-cloud operations on plain (N, 3) arrays; inputs are never mutated."""

from __future__ import annotations

import numpy as np


def voxel_downsample(
    points: np.ndarray, voxel_size: float, normals: np.ndarray | None = None
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """One point per occupied voxel: the mean of its points (Open3D's `voxel_down_sample`).

    The grid is Open3D's: voxel index = floor((p - (min(points) - voxel_size / 2)) / voxel_size),
    so downsampling here matches graspnetAPI's collision detector. Output is sorted by voxel index
    (x, then y, then z), hence deterministic. With `normals`, also returns each voxel's mean
    normal renormalised to unit length (left as the zero vector where the normals cancel).
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got shape {points.shape}")
    if not np.isfinite(voxel_size) or voxel_size <= 0:
        raise ValueError(f"voxel_size must be positive, got {voxel_size}")
    if not np.all(np.isfinite(points)):
        raise ValueError("points have non-finite entries")
    if normals is not None:
        normals = np.asarray(normals, dtype=float)
        if normals.shape != points.shape:
            raise ValueError(f"normals shape {normals.shape} does not match points {points.shape}")
    if len(points) == 0:
        return (points.copy(), normals.copy()) if normals is not None else points.copy()

    keys = np.floor((points - (points.min(axis=0) - 0.5 * voxel_size)) / voxel_size).astype(np.int64)
    # One integer per voxel, x most significant: a 1-D unique is far faster than unique rows,
    # and sorts the voxels in the same (x, y, z) order.
    dims = keys.max(axis=0) + 1
    linear = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, inverse, counts = np.unique(linear, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()

    def voxel_mean(values: np.ndarray) -> np.ndarray:
        sums = np.stack([np.bincount(inverse, weights=values[:, k], minlength=len(counts)) for k in range(3)], axis=1)
        return sums / counts[:, None]

    means = voxel_mean(points)
    if normals is None:
        return means
    mean_normals = voxel_mean(normals)
    norms = np.linalg.norm(mean_normals, axis=1, keepdims=True)
    return means, np.divide(mean_normals, norms, out=np.zeros_like(mean_normals), where=norms > 1e-12)
