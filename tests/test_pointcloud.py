"""Tests for pcrgn.geometry.pointcloud."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.geometry.pointcloud import voxel_downsample


def test_known_voxels_means_and_order():
    # voxel 0.01, grid anchored at min - 0.005 (Open3D): x in [-0.005, 0.005) -> 0, [0.005, 0.015) -> 1
    points = np.array([[0.006, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.02, 0.0], [0.002, 0.0, 0.0], [0.012, 0.0, 0.0]])
    normals = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0], [0, 0, 1.0]])
    before = points.copy(), normals.copy()
    down, down_normals = voxel_downsample(points, 0.01, normals)
    # keys: (1,0,0) (0,0,0) (0,2,0) (0,0,0) (1,0,0) -> sorted (0,0,0), (0,2,0), (1,0,0)
    np.testing.assert_allclose(down, [[0.001, 0, 0], [0, 0.02, 0], [0.009, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(down_normals, [[np.sqrt(0.5), np.sqrt(0.5), 0], [0, 0, -1], [0, 0, 1]])
    np.testing.assert_array_equal(points, before[0])
    np.testing.assert_array_equal(normals, before[1])


def test_regular_grid_at_voxel_spacing_is_kept():
    axis = np.arange(5) * 0.01
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    shuffled = grid[np.random.default_rng(0).permutation(len(grid))]
    down = voxel_downsample(shuffled, 0.01)
    np.testing.assert_allclose(down, grid, atol=1e-15)  # back in sorted (x, y, z) order


def test_dense_grid_count_and_deterministic():
    axis = np.arange(20) * 0.0012  # anchor -0.005: offsets < 0.005 (i <= 4), < 0.015 (i <= 12), rest
    grid = np.stack(np.meshgrid(axis, axis, [0.0], indexing="ij"), -1).reshape(-1, 3)
    down = voxel_downsample(grid, 0.01)
    assert len(down) == 9
    np.testing.assert_allclose(np.unique(down[:, 0].round(9)), [2 * 0.0012, 8.5 * 0.0012, 16 * 0.0012], atol=1e-12)
    np.testing.assert_array_equal(down, voxel_downsample(grid, 0.01))
    np.testing.assert_allclose(down, voxel_downsample(grid[::-1], 0.01), atol=1e-15)  # order-free


def test_cancelling_normals_give_zero():
    _, normals = voxel_downsample(np.zeros((2, 3)), 0.01, np.array([[0, 0, 1.0], [0, 0, -1.0]]))
    np.testing.assert_array_equal(normals, [[0, 0, 0]])


def test_empty_and_invalid():
    assert voxel_downsample(np.zeros((0, 3)), 0.01).shape == (0, 3)
    with pytest.raises(ValueError):
        voxel_downsample(np.zeros((4, 2)), 0.01)
    with pytest.raises(ValueError):
        voxel_downsample(np.zeros((4, 3)), 0.0)
    with pytest.raises(ValueError):
        voxel_downsample(np.full((4, 3), np.nan), 0.01)
    with pytest.raises(ValueError):
        voxel_downsample(np.zeros((4, 3)), 0.01, np.zeros((3, 3)))
