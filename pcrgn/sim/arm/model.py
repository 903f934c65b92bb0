"""MOMA's arm as MuJoCo bodies: the lift, the J2s6s200's six links and the rules' gripper on the
robot's base, and a small standalone world around them for tests and studies.

Collision bits. The house's floor, walls, furniture and objects keep MuJoCo's default bits
(contype = conaffinity = 1). The arm's geoms carry `ARM_BITS` (1 | 2): they touch the house and
one another. The robot's own base, mast and head carry `ROBOT_BITS` (2): they touch the arm and
nothing else, so the kinematic base still drives as before. The links' collision geometry is
capsules (`LINK_CAPSULES`); the pairs that Kinova's MoveIt collision matrix disables (adjacent
links, and pairs it found never in contact) are excluded, as is the lift carriage against the
base it slides on.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from pcrgn.geometry.transforms import quat_from_matrix
from pcrgn.sim.arm.kinematics import (
    LINK_COMS,
    LINK_MASSES,
    MOUNT_ROTATION,
    ArmConfig,
    hand_in_link6,
    joint_origin,
)
from pcrgn.sim.robot import RobotConfig, head_pose
from pcrgn.sim.robot_model import BODY_RGBA, DARK_RGBA, add_base_geoms, add_gripper, add_head_geoms

ARM_BITS = 3
"""contype and conaffinity of the arm's and gripper's geoms: the house's bit 1 and the robot's bit 2."""
ROBOT_BITS = 2
"""contype and conaffinity of the robot's base, mast and head when an arm is fitted."""
CARRIAGE_BODY = "arm_carriage"
"""The lift's moving body: a plate on the mast carrying the arm base."""
LINK_BODIES = ("arm_base", *(f"arm_link_{i}" for i in range(1, 7)))
"""Bodies of Kinova's base link (fixed on the carriage) and links 1-6; the hand and fingers follow."""
HAND_BODIES = ("robot_hand", "robot_finger_left", "robot_finger_right")
"""The gripper's bodies, named as on the free hand so that grasp execution reads the same names."""
LINK_INERTIAS = (
    (0.000951270861568, 0.000951270861568, 0.000374272),
    (0.00152031725204, 0.00152031725204, 0.00059816),
    (0.010502207991, 0.000792, 0.010502207991),
    (0.00142022431908, 0.000304335, 0.00142022431908),
    (0.0004321316048, 0.0004321316048, 9.26e-05),
    (0.0004321316048, 9.26e-05, 0.0004321316048),
    (0.000370498518, 0.000370498518, 0.000624),
)
"""Principal inertias (kg m^2) of Kinova's base and links 1-6 about their centres of mass, from the URDF."""
LINK_CAPSULES = (
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.15675), 0.044),
    ((0.0, 0.0, 0.0), (0.0, 0.0, -0.11875), 0.044),
    ((0.0, 0.0, 0.0), (0.0, -0.41, 0.0), 0.040),
    ((0.0, 0.0, 0.0), (0.0, 0.2073, -0.0114), 0.035),
    ((0.0, 0.0, 0.0), (0.0, 0.0, -0.10375), 0.032),
    ((0.0, 0.0, 0.0), (0.0, 0.10375, 0.0), 0.032),
    ((0.0, 0.0, 0.0), (0.0, 0.0, -0.09), 0.035),
)
"""Collision capsules (from, to, radius; m) of Kinova's base and links 1-6, each in its link's frame:
joint to joint, link 6's up to the gripper's palm."""
CARRIAGE_HALF_SIZE = (0.042, 0.06, 0.055)
"""The lift carriage's box (m), between the mast's front face and the arm base, in the base frame."""
CARRIAGE_MASS = 0.713
"""The carriage's mass (kg): MOMA's `ArmBase` link."""
CAMERA_FOVY = 45.0
"""The cameras' field of view at build time (degrees); the sensors set each camera's own at run time."""
STANDALONE_HEAD_TILT = 0.5
"""The standalone world's head tilt (rad, looking down at a table in front): the head is static there."""
EXCLUDED_PAIRS = (
    ("arm_base", "arm_link_1"),
    ("arm_link_1", "arm_link_2"),
    ("arm_link_2", "arm_link_3"),
    ("arm_link_3", "arm_link_4"),
    ("arm_link_4", "arm_link_5"),
    ("arm_link_5", "arm_link_6"),
    ("arm_link_6", "robot_hand"),
    ("arm_link_1", "arm_link_3"),
    ("arm_link_2", "arm_link_4"),
    ("arm_base", "arm_link_2"),
    ("arm_base", "arm_link_3"),
    ("arm_link_5", "robot_hand"),
    ("robot_finger_left", "robot_finger_right"),
    *(
        (link, finger)
        for link in ("arm_link_3", "arm_link_4", "arm_link_5", "arm_link_6")
        for finger in HAND_BODIES[1:]
    ),
)
"""Body pairs never checked: the J2s6s200 collision matrix's disabled pairs (kinova-ros MoveIt
config: 'Adjacent' and 'Never'), with the rules' hand in place of Kinova's; and the two fingers,
which meet at the centre when the gripper closes on nothing."""
POSITION_GAINS = (20000.0, 800.0, 800.0, 500.0, 100.0, 100.0, 60.0)
"""Stiffness of each joint's position actuator (N/m, N m/rad)."""
DAMPING_RATIO = 1.0
"""Each actuator's damping as a fraction of critical for its joint's armature alone."""
ARMATURE = (1.0, 0.2, 0.2, 0.1, 0.02, 0.02, 0.02)
"""Reflected rotor inertia of each joint (kg, kg m^2), an estimate: the URDF's transmissions give
Kinova's drives a 160:1 reduction, which multiplies a rotor's inertia by 160^2. It also keeps the
stiff servos stable at the scene's 2 ms step."""


def _add_link(parent: mujoco.MjsBody, name: str, pose: np.ndarray, index: int) -> mujoco.MjsBody:
    """A body at `pose` in `parent` with link `index`'s URDF inertia and capsule."""
    body = parent.add_body(name=name, pos=pose[:3, 3].tolist(), quat=quat_from_matrix(pose[:3, :3]).tolist())
    body.gravcomp = 1.0
    body.explicitinertial = True
    body.mass = LINK_MASSES[index]
    body.ipos = list(LINK_COMS[index])
    body.inertia = list(LINK_INERTIAS[index])
    start, end, radius = LINK_CAPSULES[index]
    body.add_geom(
        name=f"{name}_capsule",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[*start, *end],
        size=[radius, 0, 0],
        rgba=BODY_RGBA if index % 2 else DARK_RGBA,
        contype=ARM_BITS,
        conaffinity=ARM_BITS,
        mass=0.0,
    )
    return body


def _add_actuator(spec: mujoco.MjSpec, joint: str, index: int, config: ArmConfig) -> None:
    kp = POSITION_GAINS[index]
    kv = 2.0 * DAMPING_RATIO * np.sqrt(kp * ARMATURE[index])
    spec.add_actuator(
        name=joint,
        target=joint,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        gainprm=[kp] + [0.0] * 9,
        biasprm=[0.0, -kp, -kv] + [0.0] * 7,
        ctrlrange=[float(config.lower[index]), float(config.upper[index])],
        ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        forcerange=[-float(config.effort[index]), float(config.effort[index])],
        forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )


def add_arm(spec: mujoco.MjSpec, base_body: mujoco.MjsBody, config: ArmConfig, hand_fovy: float = CAMERA_FOVY) -> None:
    """Add the lift, links 1-6, the gripper with the hand camera, the `arm_hand` site at the hand
    frame, the joints' position actuators and the collision exclusions, on `base_body` (whose
    frame is the base frame). `spec` is the model being built (actuators and exclusions live there)."""
    carriage = base_body.add_body(name=CARRIAGE_BODY, pos=list(config.mount))
    carriage.gravcomp = 1.0
    carriage.add_joint(
        name=config.joint_names[0],
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0, 0, 1],
        range=[float(config.lower[0]), float(config.upper[0])],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=ARMATURE[0],
    )
    carriage.add_geom(
        name=CARRIAGE_BODY,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(CARRIAGE_HALF_SIZE),
        pos=[-CARRIAGE_HALF_SIZE[0], 0, 0],
        rgba=DARK_RGBA,
        contype=ARM_BITS,
        conaffinity=ARM_BITS,
        mass=CARRIAGE_MASS,
    )
    angle_unit = 180.0 / np.pi if spec.compiler.degree else 1.0  # MJCF's default reads joint ranges in degrees
    mount = np.eye(4)
    mount[:3, :3] = MOUNT_ROTATION
    parent = _add_link(carriage, LINK_BODIES[0], mount, 0)
    for i, (rpy, xyz) in enumerate(config.joint_origins, start=1):
        parent = _add_link(parent, LINK_BODIES[i], joint_origin(rpy, xyz), i)
        parent.add_joint(
            name=config.joint_names[i],
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=(np.array([config.lower[i], config.upper[i]]) * angle_unit).tolist(),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=ARMATURE[i],
        )
    hand_pose = hand_in_link6()
    hand = parent.add_body(
        name=HAND_BODIES[0], pos=hand_pose[:3, 3].tolist(), quat=quat_from_matrix(hand_pose[:3, :3]).tolist()
    )
    hand.gravcomp = 1.0
    hand.add_site(name="arm_hand", pos=[0, 0, 0], size=[0.005, 0, 0], rgba=[1, 0, 0, 1])
    add_gripper(spec, hand, hand_fovy, contype=ARM_BITS, conaffinity=ARM_BITS)
    for i, joint in enumerate(config.joint_names):
        _add_actuator(spec, joint, i, config)
    for first, second in EXCLUDED_PAIRS:
        spec.add_exclude(bodyname1=first, bodyname2=second)
    spec.add_exclude(bodyname1=base_body.name, bodyname2=CARRIAGE_BODY)


@dataclass
class ArmWorld:
    """A compiled standalone arm world: the robot at the origin, its arm, a floor and static boxes."""

    model: mujoco.MjModel
    data: mujoco.MjData
    config: ArmConfig
    qpos_index: np.ndarray
    """(7,) qpos addresses of the arm's joints, in `config.joint_names` order."""
    dof_index: np.ndarray
    """(7,) qvel addresses of the arm's joints."""
    actuator_index: np.ndarray
    """(7,) ids of the arm's position actuators."""
    hand_site: int
    base_pose: np.ndarray
    """The base's 4x4 pose in the world: identity here."""

    def set_q(self, q: np.ndarray) -> None:
        """Put the arm at joint vector `q` (and command it there), at rest, and run mj_forward."""
        q = np.asarray(q, dtype=float)
        if q.shape != (7,):
            raise ValueError(f"q must be a (7,) joint vector, got shape {q.shape}")
        self.data.qpos[self.qpos_index] = q
        self.data.qvel[self.dof_index] = 0.0
        self.data.ctrl[self.actuator_index] = q
        mujoco.mj_forward(self.model, self.data)

    def q(self) -> np.ndarray:
        """The arm's joint vector now."""
        return self.data.qpos[self.qpos_index].copy()

    def hand_pose_world(self) -> np.ndarray:
        """The hand frame's 4x4 pose in the world (the `arm_hand` site)."""
        pose = np.eye(4)
        pose[:3, :3] = self.data.site_xmat[self.hand_site].reshape(3, 3)
        pose[:3, 3] = self.data.site_xpos[self.hand_site]
        return pose


def arm_world(
    config: ArmConfig = ArmConfig(),
    boxes: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (),
    robot: RobotConfig = RobotConfig(),
) -> ArmWorld:
    """Compile the robot (base and head as in the house, both static here) with its arm at the
    origin, a floor and static `boxes` ((centre xyz, half-size xyz), m), and put the arm at rest."""
    spec = mujoco.MjSpec()
    spec.modelname = "arm_world"
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], rgba=[0.6, 0.6, 0.6, 1])
    spec.worldbody.add_light(pos=[0, 0, 4], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7])
    for index, (centre, half_size) in enumerate(boxes):
        spec.worldbody.add_geom(
            name=f"box_{index}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(centre),
            size=list(half_size),
            rgba=[0.72, 0.56, 0.4, 1.0],
        )
    base = spec.worldbody.add_body(name="robot_base")
    add_base_geoms(base, robot, contype=ROBOT_BITS, conaffinity=ROBOT_BITS)
    head = head_pose(np.eye(4), 0.0, STANDALONE_HEAD_TILT, robot)
    head_body = spec.worldbody.add_body(
        name="robot_head", pos=head[:3, 3].tolist(), quat=quat_from_matrix(head[:3, :3]).tolist()
    )
    add_head_geoms(head_body, CAMERA_FOVY, contype=ROBOT_BITS, conaffinity=ROBOT_BITS)
    add_arm(spec, base, config)
    model = spec.compile()
    data = mujoco.MjData(model)
    joints = [model.joint(name).id for name in config.joint_names]
    world = ArmWorld(
        model,
        data,
        config,
        np.array([model.jnt_qposadr[j] for j in joints], dtype=int),
        np.array([model.jnt_dofadr[j] for j in joints], dtype=int),
        np.array([model.actuator(name).id for name in config.joint_names], dtype=int),
        model.site("arm_hand").id,
        np.eye(4),
    )
    world.set_q(config.rest)
    return world
