"""MOMA's arm model: the numpy forward kinematics against MuJoCo, limits and names, the rest
configuration, the gripper, collision filtering, the position servos, and the free hand left as it was."""

from __future__ import annotations

import hashlib
import itertools

import mujoco
import numpy as np
import pytest

import pcrgn.sim  # noqa: F401  (sets MUJOCO_GL before MuJoCo renders)
from pcrgn.sim.arm.kinematics import ARM_JOINTS, ArmConfig, hand_pose
from pcrgn.sim.arm.model import ARM_BITS, EXCLUDED_PAIRS, HAND_BODIES, LINK_BODIES, ROBOT_BITS, ArmWorld, arm_world
from pcrgn.sim.robot import GRIPPER_MAX_WIDTH, RobotConfig
from pcrgn.sim.robot_model import add_robot
from pcrgn.viz.robot import REACH, robot_views

FREE_HAND_XML_SHA256 = "52aeb137506954cad281b14462eede4d4d07d6e071f8e237cc5a9f0513fd8ebe"
"""The free hand's MJCF (add_robot alone, MuJoCo 4.2.0) as it was before the gripper was shared with the arm."""
FOLDED_INTO_BASE = (0.0, -0.8, 5.29, 5.95, 0.28, 2.02, 0.86)
"""The hand folded down onto the base's drum."""
HAND_ON_UPPER_ARM = (0.0, 0.0, 4.0, 1.0, 0.0, 5.6, 0.0)
"""The wrist bent back so that the fingers lie on the upper arm (link 2)."""
SERVO_TARGETS = (
    (0.2, 0.3, 4.6, 5.0, 0.5, 2.5, 1.0),
    (0.45, -0.3, 4.2, 4.6, -0.4, 2.0, -1.0),
    (0.3, 0.0, np.pi, np.pi, 0.0, np.pi, 0.0),
)
"""Collision-free joint vectors for the servo test; the last holds the arm straight out in front."""


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    return arm_world()


def _contact_bodies(world: ArmWorld) -> set[tuple[str, str]]:
    model, data = world.model, world.data
    pairs = set()
    for contact in data.contact[: data.ncon]:
        names = sorted(model.body(model.geom_bodyid[g]).name for g in (contact.geom1, contact.geom2))
        pairs.add((names[0], names[1]))
    return pairs


def test_forward_kinematics_matches_mujoco(world: ArmWorld) -> None:
    config = world.config
    rng = np.random.default_rng(0)
    for q in rng.uniform(config.lower, config.upper, size=(50, 7)):
        world.set_q(q)
        assert np.allclose(world.hand_pose_world(), hand_pose(q, config), atol=1e-9, rtol=0)


def test_joint_names_limits_and_actuators(world: ArmWorld) -> None:
    model, config = world.model, world.config
    assert config.joint_names == ARM_JOINTS == ("arm_lift", *(f"arm_joint_{i}" for i in range(1, 7)))
    for k, name in enumerate(config.joint_names):
        joint, actuator = model.joint(name), model.actuator(name)
        assert np.allclose(model.jnt_range[joint.id], [config.lower[k], config.upper[k]])
        assert np.allclose(model.actuator_ctrlrange[actuator.id], [config.lower[k], config.upper[k]])
        assert model.actuator_forcerange[actuator.id][1] == pytest.approx(config.effort[k])
    assert config.lower[0] == 0.0 and config.upper[0] == pytest.approx(0.49)
    assert np.allclose(config.lower[[2, 3, 5]], [0.8203, 0.3316, 0.5236])
    assert np.allclose(config.upper[[1, 4, 6]], 2 * np.pi)
    assert model.joint("arm_lift").type == mujoco.mjtJoint.mjJNT_SLIDE
    assert np.all(model.body_gravcomp[[model.body(b).id for b in LINK_BODIES + HAND_BODIES]] == 1.0)


def test_config_rejects_bad_fields() -> None:
    with pytest.raises(ValueError, match="rest must lie within"):
        ArmConfig(rest=np.array([0.6, 0, 3, 3, 0, 3, 0]))
    with pytest.raises(ValueError, match="velocity must be 7 finite numbers"):
        ArmConfig(velocity=np.ones(6))
    with pytest.raises(ValueError, match="acceleration must be positive"):
        ArmConfig(acceleration=np.r_[0.0, np.ones(6)])
    with pytest.raises(ValueError, match="q must be a \\(7,\\) joint vector"):
        hand_pose(np.zeros(6), ArmConfig())


def test_rest_is_collision_free_with_the_hand_ahead_above_table_height(world: ArmWorld) -> None:
    world.set_q(world.config.rest)
    assert world.data.ncon == 0
    hand = world.hand_pose_world()
    assert 0.1 < hand[0, 3] < RobotConfig().base_radius and hand[2, 3] > 0.75, "the hand rests above the table tops"


def test_fingers_open_to_the_rules_width(world: ArmWorld) -> None:
    model, data = world.model, world.data
    world.set_q(world.config.rest)
    fingers = [model.actuator(f"robot_finger_{side}").id for side in ("left", "right")]
    joints = [model.jnt_qposadr[model.joint(f"robot_finger_{side}").id] for side in ("left", "right")]
    data.ctrl[fingers] = GRIPPER_MAX_WIDTH / 2
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert data.qpos[joints].sum() == pytest.approx(GRIPPER_MAX_WIDTH, abs=1e-3)
    assert np.allclose(world.q(), world.config.rest, atol=1e-3), "opening the fingers does not move the arm"
    data.ctrl[fingers] = 0.0


def test_adjacent_links_are_excluded_and_never_reported(world: ArmWorld) -> None:
    model = world.model
    excluded = {tuple(sorted((model.body(s >> 16).name, model.body(s & 0xFFFF).name))) for s in model.exclude_signature}
    assert {tuple(sorted(pair)) for pair in itertools.pairwise((*LINK_BODIES, "robot_hand"))} <= excluded
    assert tuple(sorted(("robot_base", "arm_carriage"))) in excluded
    assert {tuple(sorted(pair)) for pair in EXCLUDED_PAIRS} <= excluded
    rng = np.random.default_rng(1)
    for q in rng.uniform(world.config.lower, world.config.upper, size=(300, 7)):
        world.set_q(q)
        assert not (_contact_bodies(world) & excluded)


def test_self_contact_and_contact_with_the_base_are_detected(world: ArmWorld) -> None:
    world.set_q(np.array(FOLDED_INTO_BASE))
    assert any(
        "robot_base" in pair and ("robot_hand" in pair or "robot_finger_left" in pair)
        for pair in _contact_bodies(world)
    )
    world.set_q(np.array(HAND_ON_UPPER_ARM))
    assert ("arm_link_2", "robot_finger_left") in _contact_bodies(world)


def test_collision_bits_follow_the_scene_convention(world: ArmWorld) -> None:
    model = world.model
    arm = np.isin(model.geom_bodyid, [model.body(b).id for b in ("arm_carriage", *LINK_BODIES, *HAND_BODIES)])
    colliding_arm = arm & (model.geom_contype > 0)
    assert np.all(model.geom_contype[colliding_arm] == ARM_BITS) and np.all(
        model.geom_conaffinity[colliding_arm] == ARM_BITS
    )
    for name in ("robot_base_body", "robot_mast", "robot_head_box"):
        geom = model.geom(name)
        assert geom.contype == ROBOT_BITS and geom.conaffinity == ROBOT_BITS
        assert not (geom.contype & 1 or geom.conaffinity & 1), "the robot's body does not touch the house"
    world.set_q(world.config.rest)
    hand = world.hand_pose_world()
    boxed = arm_world(boxes=((tuple(hand[:3, 3]), (0.05, 0.05, 0.05)),))
    assert any("box_0" in (boxed.model.geom(c.geom1).name, boxed.model.geom(c.geom2).name) for c in boxed.data.contact)


def test_position_servos_settle_and_hold_against_gravity() -> None:
    world = arm_world()
    model, data = world.model, world.data
    for target in SERVO_TARGETS:
        world.set_q(world.config.rest)
        data.ctrl[world.actuator_index] = target
        for _ in range(2500):
            mujoco.mj_step(model, data)
        assert data.ncon == 0
        assert np.abs(world.q() - target).max() < 1e-3
        settled = world.q()
        for _ in range(1000):
            mujoco.mj_step(model, data)
        assert np.abs(world.q() - settled).max() < 1e-4, "the arm does not sag"
    model.body_gravcomp[:] = 0.0  # without gravity compensation the straight arm droops: the test above would see it
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert np.abs(world.q() - SERVO_TARGETS[-1]).max() > 1e-3


def test_free_hand_model_is_unchanged() -> None:
    spec = mujoco.MjSpec()
    add_robot(spec, RobotConfig(), 45.0, 45.0)
    spec.compile()
    assert hashlib.sha256(spec.to_xml().encode()).hexdigest() == FREE_HAND_XML_SHA256


def test_third_person_views_show_the_arm_move() -> None:
    world = arm_world()
    rest, reach = robot_views(world, {"rest": world.config.rest, "reach": np.array(REACH)}, size=(160, 120))
    assert rest.shape == reach.shape == (136, 160, 3)
    changed = np.abs(rest.astype(int) - reach.astype(int)).sum(axis=-1) > 30
    assert 0.01 < changed.mean() < 0.5, "the arm moved in the picture, the rest of the scene did not"
    assert np.allclose(world.q(), REACH), "the world is left at the last pose"
