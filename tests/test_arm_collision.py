"""The arm's collision checker: what counts against what, how deep, a carried object, and that
checking moves nothing in the world."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pcrgn.geometry.transforms import quat_from_matrix
from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.kinematics import ArmConfig, hand_pose
from pcrgn.sim.arm.model import add_arm, arm_world
from tests.arm_poses import HAND_FORWARD

CONFIG = ArmConfig()


@pytest.fixture(scope="module")
def bare():
    world = arm_world()
    return world, CollisionChecker(world.model, world.data, world.qpos_index)


def _box_around_hand(q: np.ndarray, half: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A cube of half-size `half` centred on the hand origin at `q` (base frame = world frame here)."""
    return tuple(hand_pose(q, CONFIG)[:3, 3]), (half, half, half)


def test_rest_is_free_and_checking_moves_nothing(bare) -> None:
    world, checker = bare
    before = world.data.qpos.copy()
    assert not checker.in_collision(CONFIG.rest)
    assert checker.contacts(CONFIG.rest) == [] and checker.max_penetration(CONFIG.rest) == 0.0
    far = CONFIG.rest.copy()
    far[2] = CONFIG.lower[2]
    checker.in_collision(far)
    assert np.array_equal(world.data.qpos, before)


def test_a_box_at_the_hand_collides_and_its_depth_is_reported() -> None:
    world = arm_world(boxes=(_box_around_hand(CONFIG.rest, 0.03),))
    checker = CollisionChecker(world.model, world.data, world.qpos_index)
    assert checker.in_collision(CONFIG.rest)
    contacts = checker.contacts(CONFIG.rest)
    assert {c.other for c in contacts} == {"box_0"}
    assert contacts[0].depth == pytest.approx(checker.max_penetration(CONFIG.rest)) and contacts[0].depth > 0.005
    assert [c.depth for c in contacts] == sorted((c.depth for c in contacts), reverse=True)
    ignoring = CollisionChecker(world.model, world.data, world.qpos_index, ignore=("box_0",))
    assert not ignoring.in_collision(CONFIG.rest)


def test_the_arm_meets_the_floor_its_own_body_and_itself(bare) -> None:
    world, checker = bare
    rng = np.random.default_rng(0)
    met: set[str] = set()
    arm_labels = {world.model.geom(int(g)).name for g in checker.arm_geoms}
    for _ in range(300):
        for contact in checker.contacts(rng.uniform(CONFIG.lower, CONFIG.upper)):
            assert contact.arm in arm_labels and contact.depth > -1e-9
            met.add("arm" if contact.other in arm_labels else contact.other)
    assert {"floor", "robot_base_body", "robot_mast", "arm"} <= met


def test_adjacent_links_never_count(bare) -> None:
    world, checker = bare
    rng = np.random.default_rng(1)
    body = {
        world.model.geom(int(g)).name: world.model.body(int(world.model.geom_bodyid[g])).name for g in checker.arm_geoms
    }
    excluded = {
        frozenset((world.model.body(int(s >> 16)).name, world.model.body(int(s & 0xFFFF)).name))
        for s in world.model.exclude_signature
    }
    for _ in range(300):
        for contact in checker.contacts(rng.uniform(CONFIG.lower, CONFIG.upper)):
            if contact.other in body:
                assert frozenset((body[contact.arm], body[contact.other])) not in excluded


def test_lever_arms_bound_how_far_any_arm_point_moves(bare) -> None:
    world, checker = bare
    arms = checker.lever_arms
    assert arms[0] == 1.0 and np.all(arms[1:] > 0.1) and np.all(np.diff(arms[1:]) < 0.05)
    data = mujoco.MjData(world.model)
    rng = np.random.default_rng(2)
    geoms = checker.arm_geoms
    for _ in range(50):
        q = rng.uniform(CONFIG.lower, CONFIG.upper)
        dq = rng.normal(size=7) * 0.05
        points = []
        for x in (q, q + dq):
            data.qpos[world.qpos_index] = x
            mujoco.mj_kinematics(world.model, data)
            points.append(data.geom_xpos[geoms].copy())
        moved = np.linalg.norm(points[1] - points[0], axis=1)
        assert np.all(moved <= arms @ np.abs(dq) + 1e-9)


def _world_with_a_free_box() -> tuple[mujoco.MjModel, mujoco.MjData, np.ndarray]:
    """The arm hand forward on a bare base, a 4 cm free cube centred between its fingertips, and a
    static wall 1 cm past the fingertips along the approach: the cube reaches into it, the hand not."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    add_arm(spec, spec.worldbody.add_body(name="robot_base"), CONFIG)
    hand = hand_pose(HAND_FORWARD, CONFIG)
    cube = spec.worldbody.add_body(name="cube", pos=hand[:3, 3].tolist())
    cube.add_freejoint(name="cube")
    cube.add_geom(name="cube", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02], mass=0.1)
    wall = hand @ np.array([0.01 + 0.05, 0.0, 0.0, 1.0])
    spec.worldbody.add_geom(
        name="wall",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=wall[:3].tolist(),
        size=[0.05, 0.2, 0.2],
        quat=quat_from_matrix(hand[:3, :3]).tolist(),
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    index = np.array([model.jnt_qposadr[model.joint(n).id] for n in CONFIG.joint_names])
    data.qpos[index] = HAND_FORWARD
    mujoco.mj_forward(model, data)
    return model, data, index


def test_a_carried_object_moves_with_the_hand_and_counts_as_arm() -> None:
    model, data, index = _world_with_a_free_box()
    free = CollisionChecker(model, data, index)
    carrying = CollisionChecker(model, data, index, carried="cube")
    assert {c.other for c in free.contacts(HAND_FORWARD)} == {"cube"}  # not held, the cube is in the fingers' way
    assert carrying.in_collision(HAND_FORWARD)
    assert {(c.arm, c.other) for c in carrying.contacts(HAND_FORWARD)} == {("cube", "wall")}  # not the grip
    raised = HAND_FORWARD.copy()
    raised[0] += 0.3  # the cube rises with the hand, clear of the wall
    assert not carrying.in_collision(raised)
    assert np.array_equal(data.qpos[index], HAND_FORWARD)


def test_bad_arguments_are_named() -> None:
    model, data, index = _world_with_a_free_box()
    with pytest.raises(ValueError, match="7 qpos addresses"):
        CollisionChecker(model, data, index[:6])
    with pytest.raises(ValueError, match="no body named 'sofa'"):
        CollisionChecker(model, data, index, ignore=("sofa",))
    with pytest.raises(ValueError, match="free joint"):
        CollisionChecker(model, data, index, carried="robot_base")
