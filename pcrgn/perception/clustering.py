"""Euclidean (DBSCAN-style) clustering of an object's point cloud, to drop mask edge bleed.

A segmentation mask that bleeds a few pixels past the object's silhouette picks up the table or
wall behind it; those pixels back-project far behind (or beside) the object and drag its
centroid away (paper, Section 4.1). The object's own surface is one dense, connected cluster;
the bleed lies across a depth gap, so radius-graph clustering separates them.

Implemented with scipy only (no scikit-learn): points are binned into cells of eps / 4, each
cell stands for its points by their mean, and DBSCAN runs on the cells with the cells' point
counts as weights (core: at least `min_points` points within eps; borders join a neighbouring
core's cluster). The binning moves each point by at most 0.22 eps, so the linking radius is
eps to within about +-0.45 eps: fine for gaps of several centimetres, and it keeps the cost
bounded however dense the cloud (10k points in a few ms).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

CELLS_PER_EPS = 4
"""Cells per eps along each axis: the binning's resolution (see the module doc)."""
SPACING_FACTOR = 3.0
"""With a pixel footprint `spacing`, eps grows to at least this many footprints: surfaces seen
at a slant are sampled several footprints apart, and must stay connected."""


def cluster_labels(points: np.ndarray, eps: float = 0.015, min_points: int = 5) -> np.ndarray:
    """(N,) int cluster label of each point, -1 for noise (DBSCAN semantics, binned; module doc).

    Labels are 0..K-1, numbered by each cluster's lowest cell; deterministic.
    """
    points = _check(points)
    if not np.isfinite(eps) or eps <= 0:
        raise ValueError(f"eps must be positive, got {eps}")
    if min_points < 1:
        raise ValueError(f"min_points must be at least 1, got {min_points}")
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor((points - points.min(axis=0)) * (CELLS_PER_EPS / eps)).astype(np.int64)
    size = keys.max(axis=0) + 1
    flat = (keys[:, 0] * size[1] + keys[:, 1]) * size[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    cells = len(counts)
    centres = np.stack([np.bincount(inverse, weights=points[:, k], minlength=cells) for k in range(3)], axis=1)
    centres /= counts[:, None]

    pairs = cKDTree(centres).query_pairs(eps, output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]
    density = (
        counts + np.bincount(a, weights=counts[b], minlength=cells) + np.bincount(b, weights=counts[a], minlength=cells)
    )
    core = density >= min_points
    linked = core[a] & core[b]
    graph = coo_matrix((np.ones(int(linked.sum()), dtype=np.int8), (a[linked], b[linked])), shape=(cells, cells))
    _, component = connected_components(graph, directed=False)
    label = np.where(core, component, -1)
    for src, dst in ((a, b), (b, a)):  # a border cell joins (one of) its core neighbours' clusters
        border = core[src] & ~core[dst]
        label[dst[border]] = component[src[border]]
    kept = label >= 0
    _, label[kept] = np.unique(label[kept], return_inverse=True)
    return label[inverse]


def dominant_cluster(
    points: np.ndarray,
    eps: float = 0.015,
    min_points: int = 5,
    spacing: float | None = None,
    spacing_factor: float = SPACING_FACTOR,
) -> np.ndarray:
    """(N,) bool mask of the object's dominant cluster: the one with the most points.

    "Largest" is the rule because the bleed is a thin strip along the silhouette, split across
    the background surfaces it falls on, while the object is the mask's bulk. It can lose when
    the mask is tiny and its bleed lands on a single surface (see `studies/edge_study/`). `spacing` is
    the pixel footprint at the object's range (median depth / fx, m): eps is raised to
    `spacing_factor` footprints so far, sparse objects stay whole. Clouds with no dense region
    (fewer than `min_points` points, say) are returned whole: too few points to judge.
    """
    points = _check(points)
    if spacing is not None:
        if not np.isfinite(spacing) or spacing < 0:
            raise ValueError(f"spacing must be non-negative, got {spacing}")
        eps = max(eps, spacing_factor * spacing)
    labels = cluster_labels(points, eps, min_points)
    clustered = labels >= 0
    if not clustered.any():
        return np.ones(len(points), dtype=bool)
    return labels == int(np.argmax(np.bincount(labels[clustered])))


def _check(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("points have non-finite entries")
    return points
