"""Tests for pcrgn.perception.clustering: the object's cluster kept, the edge bleed dropped."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.perception.clustering import cluster_labels, dominant_cluster


def sphere(n: int, radius: float = 0.05, centre=(0.0, 0.0, 0.0), seed: int = 0) -> np.ndarray:
    """`n` points on a sphere's surface: a dense object."""
    directions = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(centre) + radius * directions / np.linalg.norm(directions, axis=1, keepdims=True)


def sheet(spacing: float, size: float = 0.4, z: float = 0.3) -> np.ndarray:
    """A square grid of points in the plane at height z: a background wall."""
    axis = np.arange(-size / 2, size / 2 + 1e-9, spacing)
    xs, ys = np.meshgrid(axis, axis)
    return np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, z)], axis=1)


def test_blob_kept_sparse_background_sheet_dropped() -> None:
    blob, background = sphere(3000), sheet(0.03)
    points = np.concatenate([blob, background])
    before = points.copy()
    keep = dominant_cluster(points)
    assert keep[: len(blob)].all() and not keep[len(blob) :].any()
    np.testing.assert_array_equal(points, before)


def test_largest_cluster_wins_over_a_dense_sheet_bridged_by_a_sparse_chain() -> None:
    blob, background = sphere(3000), sheet(0.01, size=0.2)  # 441 dense points 0.3 m behind
    chain = np.stack([np.zeros(24), np.zeros(24), np.linspace(0.06, 0.29, 24)], axis=1)  # flying pixels
    points = np.concatenate([blob, background, chain])
    labels = cluster_labels(points)
    assert len(np.unique(labels[labels >= 0])) == 2  # the 1 cm chain is too sparse to be core
    keep = dominant_cluster(points)
    assert keep[: len(blob)].all() and not keep[len(blob) : len(blob) + len(background)].any()


def test_single_cluster_kept_whole() -> None:
    assert dominant_cluster(sphere(2000)).all()


def test_spacing_widens_eps() -> None:
    points = np.concatenate([sphere(2000), sphere(1000, centre=(0.13, 0.0, 0.0), seed=1)])  # 3 cm gap
    assert dominant_cluster(points).sum() == 2000
    assert dominant_cluster(points, spacing=0.012).all()  # 3 footprints of 12 mm: 36 mm


@pytest.mark.parametrize("n", [0, 1, 4])
def test_empty_and_tiny_inputs_are_kept_whole(n: int) -> None:
    keep = dominant_cluster(sphere(n) if n else np.zeros((0, 3)))
    assert keep.shape == (n,) and keep.dtype == bool and keep.all()


@pytest.mark.parametrize("bad", [np.zeros((4, 2)), np.full((4, 3), np.nan)])
def test_bad_points_are_refused(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        dominant_cluster(bad)


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="eps"):
        cluster_labels(sphere(10), eps=0.0)
    with pytest.raises(ValueError, match="min_points"):
        cluster_labels(sphere(10), min_points=0)
