"""The physical gripper's outline: corner points of its fingers, base plate and wrist.

Used to keep grasps clear of what the grasp metric does not see (the support surface, the
rest of the scene). Frame: the grasp's (x approach, y closing, z height), origin at t.
"""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.grasps import GraspSet

FINGER_LENGTH, FINGER_WIDTH, BASE_DEPTH, WRIST_LENGTH, WRIST_RADIUS = 0.06, 0.01, 0.02, 0.09, 0.04


def box_corners(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> np.ndarray:
    """(8, 3) corners of an axis-aligned box: corner 4i + 2j + k takes the i-th x, j-th y and k-th z bound."""
    return np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])


def gripper_points(grasps: GraspSet) -> np.ndarray:
    """(N, K, 3) world corner points of each grasp's fingers, base plate and wrist."""
    points = []
    for width, height, depth in zip(grasps.widths, grasps.heights, grasps.depths):
        half, h = width / 2, height / 2
        tip, back = depth, depth - FINGER_LENGTH
        outline = [
            box_corners(back, tip, half, half + FINGER_WIDTH, -h, h),
            box_corners(back, tip, -half - FINGER_WIDTH, -half, -h, h),
            box_corners(back - BASE_DEPTH, back, -half - FINGER_WIDTH, half + FINGER_WIDTH, -h, h),
            box_corners(
                back - BASE_DEPTH - WRIST_LENGTH,
                back - BASE_DEPTH,
                -WRIST_RADIUS,
                WRIST_RADIUS,
                -WRIST_RADIUS,
                WRIST_RADIUS,
            ),
        ]
        points.append(np.concatenate(outline))
    local = np.array(points)
    return np.einsum("nij,nkj->nki", grasps.rotations, local) + grasps.translations[:, None, :]


def clear_of_plane(grasps: GraspSet, height: float, margin: float = 0.005) -> np.ndarray:
    """(N,) bool: the gripper stays above the horizontal plane z = height by `margin`."""
    if len(grasps) == 0:
        return np.zeros(0, dtype=bool)
    return gripper_points(grasps)[:, :, 2].min(axis=1) > height + margin
