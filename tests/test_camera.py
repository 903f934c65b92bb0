"""Pinhole camera model: conventions, round trips and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcrgn.geometry.camera import (
    Intrinsics,
    backproject,
    cv_pose_from_mujoco,
    pixel_grid_points,
    project,
)
from pcrgn.geometry.transforms import transform_points


@pytest.mark.parametrize("width,height", [(640, 480), (320, 240), (64, 48)])
def test_backproject_project_round_trip(width: int, height: int) -> None:
    intr = Intrinsics.default(width, height)
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.3, 5.0, size=(height, width)).astype(np.float32)
    points = backproject(depth, intr)
    assert points.shape == (width * height, 3)
    uv = project(points, intr)
    vv, uu = np.mgrid[0:height, 0:width]
    np.testing.assert_allclose(uv, np.stack([uu.ravel(), vv.ravel()], axis=1), atol=1e-6)
    np.testing.assert_allclose(points[:, 2], depth.ravel(), rtol=1e-6)


def test_flat_wall_gives_constant_z() -> None:
    intr = Intrinsics.default(160, 120)
    points = backproject(np.full((120, 160), 2.0, dtype=np.float32), intr)
    np.testing.assert_allclose(points[:, 2], 2.0)
    # The wall's extent follows the field of view: half height = z * tan(fovy / 2) minus half a pixel.
    half_h = 2.0 * math.tan(math.radians(intr.fovy_deg) / 2.0)
    assert points[:, 1].max() == pytest.approx(half_h * (1 - 1 / 120))


@pytest.mark.parametrize("width,height", [(640, 480), (320, 240)])
def test_centre_pixel_pair_is_symmetric(width: int, height: int) -> None:
    intr = Intrinsics.default(width, height)
    grid = pixel_grid_points(np.ones((height, width), dtype=np.float32), intr)
    left, right = grid[0, width // 2 - 1], grid[0, width // 2]
    top, bottom = grid[height // 2 - 1, 0], grid[height // 2, 0]
    assert left[0] == pytest.approx(-right[0]) and right[0] > 0
    assert top[1] == pytest.approx(-bottom[1]) and bottom[1] > 0
    assert right[0] == pytest.approx(0.5 / intr.fx)


def test_default_intrinsics_and_fovy() -> None:
    intr = Intrinsics.default()
    assert (intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy) == (640, 480, 585.0, 585.0, 320.0, 240.0)
    assert intr.fovy_deg == pytest.approx(math.degrees(2 * math.atan(240 / 585)))
    small = Intrinsics.default(320, 240)
    assert small.fx == pytest.approx(292.5)
    assert small.fovy_deg == pytest.approx(intr.fovy_deg)
    np.testing.assert_allclose(intr.matrix(), [[585, 0, 320], [0, 585, 240], [0, 0, 1]])


def test_invalid_depth_and_mask_are_dropped() -> None:
    intr = Intrinsics.default(4, 3)
    depth = np.ones((3, 4), dtype=np.float32)
    depth[0, 0], depth[0, 1], depth[0, 2] = np.nan, 0.0, np.inf
    depth[1, 0] = -1.0
    assert backproject(depth, intr).shape == (8, 3)
    grid = pixel_grid_points(depth, intr)
    assert np.isnan(grid[0, :3]).all() and np.isnan(grid[1, 0]).all()
    mask = np.zeros((3, 4), dtype=bool)
    mask[2, 3] = mask[0, 0] = True
    masked = backproject(depth, intr, mask)
    np.testing.assert_allclose(project(masked, intr), [[3.0, 2.0]])


def test_project_behind_camera_is_nan() -> None:
    uv = project(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.1, 0.1, 0.0]]), Intrinsics.default())
    np.testing.assert_allclose(uv[0], [319.5, 239.5])
    assert np.isnan(uv[1:]).all()


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"width": 0, "height": 480, "fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0}, "width"),
        ({"width": 640, "height": -1, "fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0}, "height"),
        ({"width": 640.5, "height": 480, "fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0}, "width"),
        ({"width": 640, "height": 480, "fx": 0.0, "fy": 500.0, "cx": 320.0, "cy": 240.0}, "fx"),
        ({"width": 640, "height": 480, "fx": 500.0, "fy": float("inf"), "cx": 320.0, "cy": 240.0}, "fy"),
        ({"width": 640, "height": 480, "fx": 500.0, "fy": 500.0, "cx": float("nan"), "cy": 240.0}, "cx"),
    ],
)
def test_intrinsics_validation(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Intrinsics(**kwargs)


def test_argument_validation() -> None:
    intr = Intrinsics.default(4, 3)
    with pytest.raises(ValueError, match="focal"):
        Intrinsics.default(focal=-1.0)
    with pytest.raises(ValueError, match="shape"):
        backproject(np.ones((4, 3), dtype=np.float32), intr)
    with pytest.raises(ValueError, match="float"):
        backproject(np.ones((3, 4), dtype=np.uint16), intr)
    with pytest.raises(ValueError, match="mask"):
        backproject(np.ones((3, 4), dtype=np.float32), intr, np.ones((3, 4)))
    with pytest.raises(ValueError, match="N, 3"):
        project(np.ones((5, 2)), intr)
    with pytest.raises(ValueError, match="rotation"):
        cv_pose_from_mujoco(np.zeros(3), 2 * np.eye(3))
    with pytest.raises(ValueError, match="cam_xpos"):
        cv_pose_from_mujoco(np.array([0.0, np.nan, 0.0]), np.eye(3))


def test_cv_pose_of_mujoco_camera_looking_along_world_x() -> None:
    # MuJoCo camera axes in world: x = -y_world, y (up) = +z_world, z (backwards) = -x_world.
    r_mj = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    position = np.array([1.0, 2.0, 1.5])
    pose = cv_pose_from_mujoco(position, r_mj.ravel())
    np.testing.assert_allclose(pose[:3, 2], [1, 0, 0])  # optical axis looks along world +x
    np.testing.assert_allclose(pose[:3, 1], [0, 0, -1])  # image down is world down
    np.testing.assert_allclose(pose[:3, 0], [0, -1, 0])  # image right is world -y
    np.testing.assert_allclose(pose[:3, 3], position)
    # A point 3 m ahead of the camera at the image centre lands 3 m along world +x.
    np.testing.assert_allclose(transform_points(pose, np.array([[0.0, 0.0, 3.0]])), [[4.0, 2.0, 1.5]])
