"""The robot's MuJoCo bodies, built from its plain description (`robot.py`).

The base and head are MuJoCo mocap bodies, driven kinematically as the challenge's motion
controllers are. The hand is a free, gravity-compensated body welded to a mocap target, so it
follows the arm's commands with real velocities; the two fingers slide on joints with
position actuators, so a grasp closes on the object through contact and friction lifts it.

The base's, head's and gripper's geometry are built by one function each (`add_base_geoms`,
`add_head_geoms`, `add_gripper`), which MOMA's arm (`pcrgn/sim/arm/model.py`) reuses, so both
robots carry the same gripper and camera.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pcrgn.sim.robot import BASE_DEPTH, FINGER_HEIGHT, FINGER_LENGTH, FINGER_WIDTH, GRIPPER_MAX_WIDTH, RobotConfig

WRIST_RADIUS = 0.03
WRIST_HALF_LENGTH = 0.04
"""The gripper's wrist cylinder behind the palm (m), along the approach axis."""
BODY_RGBA = [0.9, 0.9, 0.92, 1.0]
DARK_RGBA = [0.15, 0.15, 0.18, 1.0]
"""The robot's two colours: light body panels, dark mast, head and gripper."""


def add_robot(spec: mujoco.MjSpec, config: RobotConfig, head_fovy: float, hand_fovy: float) -> None:
    """Add the base, head and hand (mocap bodies), fingers and both cameras to `spec`."""
    world = spec.worldbody
    base = world.add_body(name="robot_base", mocap=True)
    add_base_geoms(base, config)
    base.add_geom(
        name="robot_shoulder",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[0.06, 0, 0],
        pos=list(config.shoulder),
        rgba=DARK_RGBA,
        contype=0,
        conaffinity=0,
    )
    add_head_geoms(world.add_body(name="robot_head", mocap=True), head_fovy)

    world.add_body(name="robot_hand_target", mocap=True)
    hand = world.add_body(name="robot_hand", gravcomp=1.0)
    hand.add_freejoint(name="robot_hand")
    add_gripper(spec, hand, hand_fovy)
    spec.add_equality(
        name="robot_hand_weld",
        type=mujoco.mjtEq.mjEQ_WELD,
        name1="robot_hand",
        name2="robot_hand_target",
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        solref=[0.005, 1.0],
        data=[0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0],
    )


def add_base_geoms(base: mujoco.MjsBody, config: RobotConfig, contype: int = 0, conaffinity: int = 0) -> None:
    """The base's drum and mast on `base` (the base frame). They collide with nothing by default:
    the free hand's base drives kinematically, and the arm's model gives them its own bits."""
    base.add_geom(
        name="robot_base_body",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[config.base_radius, 0.15, 0],
        pos=[0, 0, 0.18],
        rgba=BODY_RGBA,
        contype=contype,
        conaffinity=conaffinity,
    )
    base.add_geom(
        name="robot_mast",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.05, 0.05, 0.45],
        pos=[-0.1, 0, 0.78],
        rgba=DARK_RGBA,
        contype=contype,
        conaffinity=conaffinity,
    )


def add_head_geoms(head: mujoco.MjsBody, head_fovy: float, contype: int = 0, conaffinity: int = 0) -> None:
    """The head's box and camera on `head` (the head frame: x the view direction)."""
    head.add_geom(
        name="robot_head_box",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.05, 0.12, 0.05],
        pos=[-0.06, 0, 0],
        rgba=DARK_RGBA,
        contype=contype,
        conaffinity=conaffinity,
    )
    head.add_camera(name="head", pos=[0, 0, 0], xyaxes=[0, -1, 0, 0, 0, 1], fovy=head_fovy)


def add_gripper(
    spec: mujoco.MjSpec, hand: mujoco.MjsBody, hand_fovy: float, contype: int = 1, conaffinity: int = 1
) -> None:
    """The rules' parallel-jaw gripper on `hand`, whose frame is the hand frame (x the approach,
    y the closing axis, origin at the fingertips' centre): the palm, the wrist, the hand camera,
    and two fingers on slide joints with position actuators. The free hand and the arm share it,
    so what either executes is what the grasp metric scores. `contype`/`conaffinity` are those of
    the palm and fingers (the wrist only shows)."""
    plate_x = -FINGER_LENGTH - BASE_DEPTH / 4
    half_span = GRIPPER_MAX_WIDTH / 2 + FINGER_WIDTH
    hand.add_geom(
        name="robot_palm",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[BASE_DEPTH / 4, half_span, FINGER_HEIGHT / 2],
        pos=[plate_x, 0, 0],
        rgba=DARK_RGBA,
        mass=0.4,
        friction=[1.0, 0.02, 0.001],
        contype=contype,
        conaffinity=conaffinity,
    )
    hand.add_geom(
        name="robot_wrist",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[WRIST_RADIUS, WRIST_HALF_LENGTH, 0],
        pos=[plate_x - 0.045, 0, 0],
        quat=[np.sqrt(0.5), 0, np.sqrt(0.5), 0],
        rgba=BODY_RGBA,
        contype=0,
        conaffinity=0,
    )
    hand.add_camera(name="hand", pos=[plate_x - 0.02, 0, 0.05], xyaxes=[0, -1, 0, 0, 0, 1], fovy=hand_fovy)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        finger = hand.add_body(name=f"robot_finger_{side}", pos=[-FINGER_LENGTH / 2, 0, 0], gravcomp=1.0)
        finger.add_joint(
            name=f"robot_finger_{side}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0, sign, 0],
            range=[0.0, GRIPPER_MAX_WIDTH / 2],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=5.0,
            armature=0.01,
        )
        finger.add_geom(
            name=f"robot_finger_{side}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[FINGER_LENGTH / 2, FINGER_WIDTH / 2, FINGER_HEIGHT / 2],
            pos=[0, sign * FINGER_WIDTH / 2, 0],
            rgba=DARK_RGBA,
            mass=0.05,
            friction=[1.5, 0.05, 0.001],
            condim=4,
            solref=[0.005, 1.0],
            contype=contype,
            conaffinity=conaffinity,
        )
        spec.add_actuator(
            name=f"robot_finger_{side}",
            target=f"robot_finger_{side}",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gaintype=mujoco.mjtGain.mjGAIN_FIXED,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            gainprm=[2000.0] + [0.0] * 9,
            biasprm=[0.0, -2000.0, -40.0] + [0.0] * 7,
            forcerange=[-40.0, 40.0],
            forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[0.0, GRIPPER_MAX_WIDTH / 2],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
