"""MOMA's arm as plain data: a vertical lift carrying a Kinova J2s6s200, its limits and its
forward kinematics, with numpy alone (no MuJoCo), so IK, planning and tests share one chain.

Sources. The six joints' origins, axes, position and velocity limits, efforts and link masses
are Kinova's (`Kinovarobotics/kinova-ros`, `kinova_description/urdf/j2s6s200_standalone.urdf`).
The lift and the arm's mount are MOMA's (`robotgnchallenge/challenge2023_server`,
`src/minnav_moma_description/urdf/v3/minnav_moma_j2s6s200.urdf` and `MOMA_V3_SIMP.proto`): the
prismatic `JT_ArmBase` at (0.034, -0.001, 0.3335) m on the base with 0-0.49 m of travel, the arm
base pitched by pi/2 so that joint 1's axis points forward. The mount here is raised by 0.06 m
to clear today's base cylinder (its top is at 0.33 m; see `MOUNT_RAISE`).

Joint angles are the URDF's own (so the challenge's `SET_ARM_JOINT_VALUE` vectors mean the
same). Joints 1, 4 and 6 are continuous on the real arm; here they get the URDF's finite range
of +-2 pi, so that IK and planning search a bounded box. The hand frame is GraspNet's grasp
frame (x the approach, y the closing axis, z the height axis, origin at the fingertips' centre),
placed at the URDF's end effector (0.16 m past link 6, on its axis), so a grasp's hand pose can
be handed to IK unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ARM_JOINTS = ("arm_lift", *(f"arm_joint_{i}" for i in range(1, 7)))
"""The arm's joints, in the order of every joint vector: the lift, then Kinova's joints 1-6."""
LIFT_TRAVEL = 0.49
"""The lift's travel (m), MOMA's `JT_ArmBase` range."""
MOUNT_RAISE = 0.06
"""How far above MOMA's lift origin (z 0.3335 m) the arm base sits here (m): MOMA's base is lower
in front than this project's base cylinder (top at 0.33 m), and the J2s6s200's base and
shoulder (about 0.045 m in radius) must clear it at the lift's lowest."""
TWO_PI = 2.0 * np.pi

J2S6S200_JOINTS = (
    ((0.0, np.pi, 0.0), (0.0, 0.0, 0.15675)),
    ((-np.pi / 2, 0.0, np.pi), (0.0, 0.0016, -0.11875)),
    ((0.0, np.pi, 0.0), (0.0, -0.410, 0.0)),
    ((-np.pi / 2, 0.0, np.pi), (0.0, 0.2073, -0.0114)),
    ((np.pi / 2, 0.0, np.pi), (0.0, 0.0, -0.10375)),
    ((-np.pi / 2, 0.0, np.pi), (0.0, 0.10375, 0.0)),
)
"""Kinova's joint origins ((roll, pitch, yaw), (x, y, z)), each in its parent link; all axes z."""
HAND_IN_LINK6 = (
    ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0)),
    (0.0, 0.0, -0.16),
)
"""The hand frame in link 6: (rotation rows, origin). The URDF's end effector point, 0.16 m along
link 6's -z; the approach (hand x) is link 6's -z, the closing axis (hand y) link 6's y, along
which the J2s6s200's two fingers sit."""
LINK_MASSES = (0.46784, 0.7477, 0.99, 0.6763, 0.463, 0.463, 0.78)
"""Masses (kg) of Kinova's base and links 1-6 (link 6 with its hand), from the URDF."""
LINK_COMS = (
    (0.0, 0.0, 0.1255),
    (0.0, -0.002, -0.0605),
    (0.0, -0.2065, -0.01),
    (0.0, 0.081, -0.0086),
    (0.0, 0.0028848942, -0.0541932613),
    (0.0, 0.0497208855, -0.0028562765),
    (0.0, 0.0, -0.06),
)
"""Centres of mass (m) of the base and links 1-6 in their own frames, from the URDF."""


@dataclass(frozen=True, eq=False)
class ArmConfig:
    """The lift plus the J2s6s200: names, limits, the rest configuration and the mount.

    Every joint vector is (7,) in `joint_names` order: the lift height (m) above its lowest,
    then joints 1-6 (rad). Arrays are read-only; configs compare by identity, as arrays do not
    compare to one bool."""

    joint_names: tuple[str, ...] = ARM_JOINTS
    lower: np.ndarray = field(
        default_factory=lambda: np.array((0.0, -TWO_PI, 0.8203, 0.3316, -TWO_PI, 0.5236, -TWO_PI))
    )
    """Lower joint limits (m, rad): the lift's 0, Kinova's revolute limits, -2 pi for the continuous ones."""
    upper: np.ndarray = field(
        default_factory=lambda: np.array((LIFT_TRAVEL, TWO_PI, 5.4629, 5.9516, TWO_PI, 5.7596, TWO_PI))
    )
    """Upper joint limits (m, rad)."""
    velocity: np.ndarray = field(
        default_factory=lambda: np.array((0.1, 0.9844, 0.9844, 0.9844, 1.5708, 1.5708, 1.5708))
    )
    """Velocity limits (m/s, rad/s): Kinova's URDF for joints 1-6; the lift's 0.1 m/s is an assumption
    (MOMA gives none; a Fetch torso lift's is 0.1 m/s)."""
    acceleration: np.ndarray = field(default_factory=lambda: np.array((0.5, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0)))
    """Acceleration limits (m/s^2, rad/s^2), an assumption: neither Kinova's URDF nor its MoveIt
    joint_limits.yaml gives one (has_acceleration_limits: false); each joint reaches its top speed
    in about 0.5 s, the lift in 0.2 s."""
    effort: np.ndarray = field(default_factory=lambda: np.array((400.0, 30.5, 30.5, 30.5, 6.8, 6.8, 6.8)))
    """Force and torque limits (N, N m): Kinova's URDF for joints 1-6; the lift's is an assumption."""
    rest: np.ndarray = field(default_factory=lambda: np.array((0.0, 0.42, 5.45, 4.54, -2.26, 5.35, -2.84)))
    """The folded start of every motion and the drive pose: the lift lowest, the upper arm up, the
    forearm folded down beside it, the hand 0.24 m in front of the base and 0.78 m high (above the
    ~0.71-0.75 m table tops), pointing right and 27 degrees down. Every link lies within 0.354 m of
    the base's axis: the shoulder, fixed by the mount at the lift's lowest, sticks 5.4 cm past the
    base's 0.3 m radius, the rest folds inside. The arm's top is at 0.93 m, out of the head camera's
    frame at pan 0, tilt 0.45. Chosen by `studies/arm_world`: most moves to a table top are one
    straight segment from here."""
    mount: tuple[float, float, float] = (0.034, -0.001, 0.3335 + MOUNT_RAISE)
    """The arm base's origin at the lift's lowest, in the base frame (m)."""
    joint_origins: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = J2S6S200_JOINTS
    """Origins ((roll, pitch, yaw), (x, y, z)) of joints 1-6, each in its parent link."""

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        if n != 7 or self.joint_names[0] != "arm_lift":
            raise ValueError(f"joint_names must be 7 names starting with 'arm_lift', got {self.joint_names}")
        for name in ("lower", "upper", "velocity", "acceleration", "effort", "rest"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be {n} finite numbers, got {getattr(self, name)}")
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        if not np.all(self.lower < self.upper):
            raise ValueError(f"lower must be below upper for every joint, got {self.lower} and {self.upper}")
        for name in ("velocity", "acceleration", "effort"):
            if not np.all(getattr(self, name) > 0):
                raise ValueError(f"{name} must be positive for every joint, got {getattr(self, name)}")
        if not np.all((self.lower <= self.rest) & (self.rest <= self.upper)):
            raise ValueError(f"rest must lie within [lower, upper], got {self.rest}")
        if len(self.joint_origins) != 6:
            raise ValueError(f"joint_origins must hold 6 (rpy, xyz) pairs, got {len(self.joint_origins)}")

    def within_limits(self, q: np.ndarray) -> bool:
        """Whether `q` is a finite (7,) vector inside [lower, upper]."""
        q = np.asarray(q, dtype=float)
        return q.shape == (7,) and bool(np.all(np.isfinite(q))) and bool(np.all((self.lower <= q) & (q <= self.upper)))


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw rotation: Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


MOUNT_ROTATION = rpy_matrix(0.0, np.pi / 2, 0.0)
"""The arm base's rotation in the base frame (MOMA's `arm_mount_joint`): joint 1's axis forward."""


def joint_origin(rpy: tuple[float, float, float], xyz: tuple[float, float, float]) -> np.ndarray:
    """A URDF joint origin as a 4x4 pose in its parent link."""
    pose = np.eye(4)
    pose[:3, :3] = rpy_matrix(*rpy)
    pose[:3, 3] = xyz
    return pose


def _rotation_about_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    pose = np.eye(4)
    pose[:2, :2] = [[c, -s], [s, c]]
    return pose


def mount_pose(lift: float, config: ArmConfig) -> np.ndarray:
    """The arm base's 4x4 pose in the base frame with the lift at `lift` (m)."""
    pose = np.eye(4)
    pose[:3, :3] = MOUNT_ROTATION
    pose[:3, 3] = np.asarray(config.mount) + np.array([0.0, 0.0, lift])
    return pose


def hand_in_link6() -> np.ndarray:
    """The hand frame's 4x4 pose in link 6."""
    rows, origin = HAND_IN_LINK6
    pose = np.eye(4)
    pose[:3, :3] = rows
    pose[:3, 3] = origin
    return pose


def link_poses(q: np.ndarray, config: ArmConfig) -> list[np.ndarray]:
    """4x4 poses in the base frame of the arm base and links 1-6 (7 poses) at joint vector `q`."""
    q = np.asarray(q, dtype=float)
    if q.shape != (7,):
        raise ValueError(f"q must be a (7,) joint vector (lift, joints 1-6), got shape {q.shape}")
    pose = mount_pose(q[0], config)
    poses = [pose]
    for angle, (rpy, xyz) in zip(q[1:], config.joint_origins):
        pose = pose @ joint_origin(rpy, xyz) @ _rotation_about_z(angle)
        poses.append(pose)
    return poses


def hand_pose(q: np.ndarray, config: ArmConfig) -> np.ndarray:
    """Forward kinematics: the hand frame's 4x4 pose in the base frame at joint vector `q`."""
    return link_poses(q, config)[-1] @ hand_in_link6()
