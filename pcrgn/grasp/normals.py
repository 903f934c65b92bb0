"""Surface normals of an observed point cloud, by local PCA, oriented outwards."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def estimate_normals(points: np.ndarray, k: int = 16, viewpoint: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) unit normals: the smallest principal axis of each point's k nearest neighbours.

    Oriented towards `viewpoint`, the camera that saw a single-view cloud (a visible surface
    faces its camera, concave insides such as a bowl's included); without one, away from the
    cloud's centroid (right for convex objects only).
    """
    points = np.asarray(points, dtype=float)
    if len(points) < 3:
        return np.tile([0.0, 0.0, 1.0], (len(points), 1))
    k = min(k, len(points))
    _, neighbours = cKDTree(points).query(points, k=k)
    local = points[neighbours] - points[neighbours].mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", local, local)
    _, vectors = np.linalg.eigh(covariance)
    normals = vectors[:, :, 0]
    reference = points - points.mean(axis=0) if viewpoint is None else np.asarray(viewpoint) - points
    flip = np.einsum("ni,ni->n", normals, reference) < 0
    normals[flip] *= -1
    return normals
