"""Point clouds of masked pixels, and which world points a frame sees, worked by hand."""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.camera import Intrinsics, backproject
from pcrgn.geometry.frame import Frame
from pcrgn.perception.clouds import masked_cloud, visible_points

INTRINSICS = Intrinsics(64, 48, 50.0, 50.0, 32.0, 24.0)


def half_wall() -> Frame:
    """Camera at the origin looking down +z: a wall at 1 m on the image's left half, one at 2 m on
    its right half, the bottom row without depth."""
    depth = np.full((48, 64), 2.0, np.float32)
    depth[:, :32] = 1.0
    depth[47] = np.inf
    return Frame("head", np.zeros((48, 64, 3), np.uint8), depth, INTRINSICS, np.eye(4), 0.0)


def test_a_masked_cloud_holds_the_masks_pixels_with_depth() -> None:
    mask = np.zeros((48, 64), dtype=bool)
    mask[10:12, 30:34] = True  # 8 pixels, 4 on each wall
    mask[47, 0] = True  # no depth there
    cloud = masked_cloud(half_wall(), mask)
    assert cloud.shape == (8, 3) and sorted(np.round(cloud[:, 2], 6)) == [1.0] * 4 + [2.0] * 4


def test_points_behind_a_nearer_surface_are_not_seen() -> None:
    frame = half_wall()
    points = backproject(np.full((48, 64), 1.5, np.float32), INTRINSICS)  # one point a pixel, at 1.5 m
    # All 3072 fall in the frame; the right half's 47 rows with depth (47 x 32 = 1504) are in front
    # of the 2 m wall, the left half lies behind the 1 m one, the bottom row has no depth.
    assert visible_points(frame, points) == (3072, 1504)
    # On the left half (u = 50 x -0.2 / z + 31.5, about 22) the wall is at 1 m: a point 2 cm
    # behind its surface counts as seen (the 3 cm tolerance), one 5 cm behind does not; behind
    # the camera or outside the image a point is not in the frame.
    near, far = np.array([[-0.204, 0.0, 1.02]]), np.array([[-0.21, 0.0, 1.05]])
    assert visible_points(frame, near) == (1, 1) and visible_points(frame, far) == (1, 0)
    assert visible_points(frame, np.array([[0.0, 0.0, -1.0], [10.0, 0.0, 1.0]])) == (0, 0)
