"""The robot: a differential-drive base, a pan-tilt head RGB-D camera, and an arm whose
parallel-jaw gripper carries the hand RGB-D camera, as plain data: its geometry and limits
(`RobotConfig`), the gripper's dimensions, the cameras, and the reach checks of arm and head.

No MuJoCo here: agents and the socket client read the same description that the simulator
builds the robot's bodies from (`robot_model.py`).

Frames. Base: x forward, y left, z up, origin on the floor at the base centre. Hand (gripper):
GraspNet's grasp frame, x the approach, y the closing axis, z the height axis, origin at the
fingertips' centre; a grasp with point t and depth d puts the hand origin at t + d * approach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcrgn.geometry.transforms import (
    invert_pose,
    make_pose,
    rotation_z,
    transform_points,
)

GRIPPER_MAX_WIDTH = 0.10
FINGER_LENGTH = 0.06
FINGER_WIDTH = 0.01
FINGER_HEIGHT = 0.02
BASE_DEPTH = 0.02
"""Gripper dimensions of the rules (docs/rules.md, m); the collision model of the grasp metric uses the same."""
CAMERAS = ("head", "hand")
"""The robot's RGB-D cameras: the pan-tilt head's and the one on the gripper."""


DEFAULT_ROBOT = "moma"
"""The benchmark's robot unless told otherwise (`pcrgn eval`, `demo`, `serve`, `scene show`,
`pcrgn.evaluate`): MOMA's. A bare `WorldConfig` still builds the free hand, the simulator's
lighter default for unit work."""


@dataclass(frozen=True)
class RobotConfig:
    """Geometry and limits of the robot."""

    base_radius: float = 0.3
    """Base radius (m): the cost map is inflated by it."""
    head_height: float = 1.3
    """Height of the head camera above the floor (m)."""
    pan_limit: float = 2.8
    """Head pan range +- (rad)."""
    tilt_range: tuple[float, float] = (-0.6, 1.3)
    """Head tilt range (rad), positive looks down."""
    shoulder: tuple[float, float, float] = (0.15, 0.0, 0.95)
    """The arm's shoulder in the base frame (m)."""
    reach: tuple[float, float] = (0.2, 0.95)
    """Allowed distance from the shoulder to the hand origin (m)."""
    hand_height: tuple[float, float] = (0.05, 1.8)
    """Allowed height of the hand origin above the floor (m)."""
    max_bearing: float = np.deg2rad(110.0)
    """The hand must lie within this angle of the base's forward direction (rad)."""
    stow: tuple[float, float, float] = (0.3, 0.0, 0.75)
    """Stowed hand origin in the base frame (m); the stowed hand looks forward and down."""

    def __post_init__(self) -> None:
        if not 0.1 <= self.base_radius <= 0.6:
            raise ValueError(f"base_radius must be in [0.1, 0.6] m, got {self.base_radius}")
        if not self.reach[0] < self.reach[1]:
            raise ValueError(f"reach must be (min, max) with min < max, got {self.reach}")


def check_camera(camera: str) -> None:
    """Raise ValueError unless `camera` names one of the robot's cameras."""
    if camera not in CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; known: {', '.join(CAMERAS)}")


class ReachError(ValueError):
    """A hand or grasp pose the arm cannot take; the message says why."""


def base_pose(x: float, y: float, yaw: float) -> np.ndarray:
    """The base's 4x4 pose in the world."""
    return make_pose(rotation_z(yaw), np.array([x, y, 0.0]))


def head_pose(base: np.ndarray, pan: float, tilt: float, config: RobotConfig) -> np.ndarray:
    """The head's 4x4 pose: above the base, panned about z, then tilted about its y axis."""
    c, s = np.cos(tilt), np.sin(tilt)
    tilt_rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    local = make_pose(rotation_z(pan) @ tilt_rotation, np.array([0.0, 0.0, config.head_height]))
    return base @ local


def aim_head(base: tuple[float, float, float], point: np.ndarray, config: RobotConfig) -> tuple[float, float]:
    """(pan, tilt) that centres `point` in the head camera from the base pose (x, y, yaw), clipped
    to the head's range (positive tilt looks down)."""
    x, y, yaw = base
    dx, dy = point[0] - x, point[1] - y
    pan = float((np.arctan2(dy, dx) - yaw + np.pi) % (2 * np.pi) - np.pi)
    tilt = float(np.arctan2(config.head_height - point[2], np.hypot(dx, dy)))
    limit = config.pan_limit - 1e-6
    return float(np.clip(pan, -limit, limit)), float(np.clip(tilt, *config.tilt_range))


def stowed_hand_pose(base: np.ndarray, config: RobotConfig) -> np.ndarray:
    """The hand's rest pose: in front of the base, approach axis 45 degrees down."""
    c = np.sqrt(0.5)
    rotation = np.array([[c, 0.0, c], [0.0, 1.0, 0.0], [-c, 0.0, c]])
    return base @ make_pose(rotation, np.array(config.stow))


def check_reach(base: np.ndarray, hand: np.ndarray, config: RobotConfig) -> None:
    """Raise ReachError when the arm cannot put the hand at `hand` from the base `base`."""
    if not np.all(np.isfinite(hand)):
        raise ReachError("hand pose has non-finite entries")
    point = hand[:3, 3]
    local = transform_points(invert_pose(base), point[None])[0]
    distance = float(np.linalg.norm(local - np.array(config.shoulder)))
    lo, hi = config.reach
    if not lo <= distance <= hi:
        raise ReachError(f"hand origin is {distance:.2f} m from the shoulder, outside the arm's reach [{lo}, {hi}] m")
    zlo, zhi = config.hand_height
    if not zlo <= point[2] <= zhi:
        raise ReachError(f"hand height {point[2]:.2f} m outside [{zlo}, {zhi}] m")
    bearing = abs(float(np.arctan2(local[1], local[0])))
    if bearing > config.max_bearing:
        raise ReachError(
            f"hand is {np.rad2deg(bearing):.0f} deg off the base's heading (max {np.rad2deg(config.max_bearing):.0f})"
        )


GRASP_MOTION = (("pre-grasp", (-0.10, 0.0)), ("grasp", (0.0, 0.0)), ("lift", (0.0, 0.15)))
"""The hand poses a grasp goes through: (name, (offset along the approach, rise)) in metres."""


def check_grasp_reach(base: np.ndarray, hand: np.ndarray, config: RobotConfig) -> None:
    """Raise ReachError, naming the pose, unless the pre-grasp, grasp and lift poses of a
    grasp whose hand pose is `hand` are all within the arm's reach from `base`."""
    for name, (along, rise) in GRASP_MOTION:
        pose = hand.copy()
        pose[:3, 3] += along * hand[:3, 0] + np.array([0.0, 0.0, rise])
        try:
            check_reach(base, pose, config)
        except ReachError as error:
            raise ReachError(f"{name} pose: {error}") from None


def grasps_within_reach(hand_poses: np.ndarray, base: np.ndarray, config: RobotConfig) -> np.ndarray:
    """(N,) bool: which grasps (by their (N, 4, 4) hand poses) the arm can execute from `base`."""
    ok = np.ones(len(hand_poses), dtype=bool)
    for k, pose in enumerate(hand_poses):
        try:
            check_grasp_reach(base, pose, config)
        except ReachError:
            ok[k] = False
    return ok
