"""The arm's inverse kinematics (pcrgn/sim/arm/ik.py) on the standalone arm world: a pose the arm
reaches is solved to tolerance, and a pose it cannot take fails with the reason why."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from pcrgn.geometry.transforms import make_pose, quat_from_matrix, rotation_z
from pcrgn.sim.arm.ik import GRASP_TOLERANCE, MOVEIT_TOLERANCE, ArmIK, IKResult, IKSettings, rotation_angle, solve_ik
from pcrgn.sim.arm.kinematics import ArmConfig, hand_pose
from pcrgn.sim.arm.model import add_arm, arm_world
from tests.arm_poses import HAND_FORWARD

CONFIG = ArmConfig()
REACHED = np.array([0.2, 0.4, 3.6, 1.2, 0.3, 2.5, -0.8])
"""A collision-free configuration with the hand in front of the base (checked below)."""


@pytest.fixture(scope="module")
def world():
    return arm_world(CONFIG)


@pytest.fixture(scope="module")
def ik(world) -> ArmIK:
    return ArmIK(world)


def test_the_reached_configuration_is_collision_free(ik: ArmIK) -> None:
    assert not ik.checker.in_collision(REACHED)
    assert hand_pose(REACHED, CONFIG)[0, 3] > 0.3  # the hand in front of the base


@pytest.mark.parametrize("method", ["dls", "mink"])
def test_a_forward_kinematics_pose_is_solved_to_tolerance_from_rest(world, method: str) -> None:
    target = hand_pose(REACHED, CONFIG)
    result = ArmIK(world, IKSettings(method=method)).solve(target, CONFIG.rest)
    assert result.ok and result.reason is None, result
    assert result.position_error <= GRASP_TOLERANCE[0] and result.orientation_error <= GRASP_TOLERANCE[1]
    assert CONFIG.within_limits(result.q)
    reached = hand_pose(result.q, CONFIG)
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) <= GRASP_TOLERANCE[0]
    assert rotation_angle(reached[:3, :3], target[:3, :3]) <= GRASP_TOLERANCE[1]
    world.set_q(result.q)  # MuJoCo's hand site agrees with the numpy chain
    assert np.allclose(world.hand_pose_world(), reached, atol=1e-9)


def test_the_solution_collides_with_nothing_and_leaves_the_world_as_it_was(world, ik: ArmIK) -> None:
    world.set_q(CONFIG.rest)
    before = world.data.qpos.copy()
    result = ik.solve(hand_pose(REACHED, CONFIG), CONFIG.rest)
    assert result.ok and not ik.checker.in_collision(result.q)
    assert np.array_equal(world.data.qpos, before)


@dataclass
class HouseLike:
    """A world as the house holds the robot: a free object first in qpos, the base a mocap body away
    from the origin."""

    model: mujoco.MjModel
    data: mujoco.MjData
    config: ArmConfig
    qpos_index: np.ndarray


def house_like(base: np.ndarray) -> HouseLike:
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
    item = spec.worldbody.add_body(name="object_0", pos=[3.0, 1.6, 0.5])
    item.add_freejoint()
    item.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03] * 3, mass=0.1)
    robot_base = spec.worldbody.add_body(name="robot_base", mocap=True)
    spec.worldbody.add_body(name="robot_head", mocap=True)
    add_arm(spec, robot_base, CONFIG)
    model = spec.compile()
    data = mujoco.MjData(model)
    data.mocap_pos[0], data.mocap_quat[0] = base[:3, 3], quat_from_matrix(base[:3, :3])
    qpos_index = np.array([model.jnt_qposadr[model.joint(name).id] for name in CONFIG.joint_names])
    data.qpos[qpos_index] = CONFIG.rest
    mujoco.mj_forward(model, data)
    return HouseLike(model, data, CONFIG, qpos_index)


@pytest.mark.parametrize("method", ["dls", "mink"])
def test_a_base_frame_target_is_solved_wherever_the_base_stands(method: str) -> None:
    base = make_pose(rotation_z(0.7), np.array([2.0, 1.0, 0.0]))
    world = house_like(base)
    before = world.data.qpos.copy()
    result = ArmIK(world, IKSettings(method=method)).solve(hand_pose(REACHED, CONFIG), CONFIG.rest)
    assert result.ok, result
    world.data.qpos[world.qpos_index] = result.q
    mujoco.mj_kinematics(world.model, world.data)
    site = world.model.site("arm_hand").id
    expected = base @ hand_pose(REACHED, CONFIG)
    assert np.linalg.norm(world.data.site_xpos[site] - expected[:3, 3]) <= GRASP_TOLERANCE[0]
    untouched = np.setdiff1d(np.arange(world.model.nq), world.qpos_index)
    assert np.array_equal(world.data.qpos[untouched], before[untouched])  # IK moved the arm's joints alone


def test_moveit_s_tolerance_is_looser_than_the_grasp_s(ik: ArmIK) -> None:
    target = hand_pose(REACHED, CONFIG)
    tight = ik.solve(target, CONFIG.rest)
    loose = ik.solve(target, CONFIG.rest, *MOVEIT_TOLERANCE)
    assert loose.ok and loose.iterations <= tight.iterations
    assert loose.position_error <= MOVEIT_TOLERANCE[0] and loose.orientation_error <= MOVEIT_TOLERANCE[1]


def test_a_pose_three_metres_away_is_out_of_reach(ik: ArmIK) -> None:
    target = hand_pose(CONFIG.rest, CONFIG)
    target[:3, 3] += [3.0, 0.0, 0.0]
    result = ik.solve(target, CONFIG.rest)
    assert not result.ok and result.q is None and result.reason == "out of reach"
    assert result.position_error > 1.5 and result.restarts == IKSettings().restarts


def test_a_pose_only_the_lift_past_its_travel_reaches_fails_on_the_joint_limits(ik: ArmIK) -> None:
    beyond = REACHED.copy()
    beyond[0] = CONFIG.upper[0] + 1.0  # a metre above the lift's top, out of the arm's reach from it
    result = ik.solve(hand_pose(beyond, CONFIG), CONFIG.rest)
    assert result.reason == "joint limits", result


def test_a_pose_inside_a_box_fails_on_collision() -> None:
    target = hand_pose(REACHED, CONFIG)
    boxed = arm_world(CONFIG, boxes=[(tuple(target[:3, 3]), (0.05, 0.05, 0.05))])
    result = solve_ik(boxed, target, CONFIG.rest)
    assert result.reason == "collision", result


@pytest.mark.parametrize(
    "broken",
    [
        lambda pose: pose.__setitem__((0, 3), np.nan),
        lambda pose: pose.__setitem__((1, 1), np.inf),
        lambda pose: pose.__setitem__((slice(0, 3), 0), 2.0 * pose[:3, 0]),  # a scaled axis: not rigid
        lambda pose: pose.__setitem__((3, 0), 0.1),  # not homogeneous
    ],
)
def test_a_non_finite_or_non_rigid_target_raises_before_anything_runs(ik: ArmIK, broken) -> None:
    target = hand_pose(REACHED, CONFIG)
    broken(target)
    with pytest.raises(ValueError, match="target"):
        ik.solve(target, CONFIG.rest)


def test_a_start_outside_the_limits_or_bad_tolerances_raise(ik: ArmIK) -> None:
    target = hand_pose(REACHED, CONFIG)
    with pytest.raises(ValueError, match="q_start"):
        ik.solve(target, CONFIG.upper + 0.1)
    with pytest.raises(ValueError, match="tolerance"):
        ik.solve(target, CONFIG.rest, position_tolerance=0.0)


@pytest.mark.parametrize("method", ["dls", "mink"])
def test_lift_top_keeps_the_solution_s_lift_below_it(world, method: str) -> None:
    target = hand_pose(REACHED, CONFIG)  # reached with the lift at 0.2 m
    result = ArmIK(world, IKSettings(method=method)).solve(target, CONFIG.rest, lift_top=0.1)
    assert result.ok, result
    assert result.q[0] <= 0.1 + 1e-12
    assert np.linalg.norm(hand_pose(result.q, CONFIG)[:3, 3] - target[:3, 3]) <= GRASP_TOLERANCE[0]


def test_a_pose_that_needs_the_lift_above_lift_top_fails_on_the_joint_limits(ik: ArmIK) -> None:
    high = REACHED.copy()
    high[0] = CONFIG.upper[0]
    assert ik.solve(hand_pose(high, CONFIG), CONFIG.rest).ok
    assert ik.solve(hand_pose(high, CONFIG), CONFIG.rest, lift_top=0.0).reason in ("joint limits", "out of reach")
    with pytest.raises(ValueError, match="lift_top"):
        ik.solve(hand_pose(REACHED, CONFIG), CONFIG.rest, lift_top=CONFIG.upper[0] + 0.1)


def test_the_same_inputs_and_seed_give_the_same_q(world) -> None:
    far = np.array([0.13, 4.77, 1.12, 4.15, 4.65, 1.71, 4.97])  # the try from there fails: restarts decide
    target = hand_pose(far, CONFIG)
    first = ArmIK(world, IKSettings(seed=0)).solve(target, HAND_FORWARD)
    again = ArmIK(world, IKSettings(seed=0)).solve(target, HAND_FORWARD)
    other = ArmIK(world, IKSettings(seed=1)).solve(target, HAND_FORWARD)
    assert first.ok and first.restarts > 0
    assert np.array_equal(first.q, again.q) and first.iterations == again.iterations
    assert other.ok and not np.allclose(other.q, first.q)  # another seed, other starts: another solution


def test_a_restart_s_solution_is_turned_to_the_turn_nearest_the_start(world) -> None:
    far = np.array([0.13, 4.77, 1.12, 4.15, 4.65, 1.71, 4.97])  # solved only from a restart
    result = ArmIK(world, IKSettings(seed=0)).solve(hand_pose(far, CONFIG), HAND_FORWARD)
    assert result.ok and result.restarts > 0
    for k in (1, 4, 6):  # the joints that turn two full turns each way
        nearer = [result.q[k] + n * 2 * np.pi for n in (-1, 1)]
        closer = [v for v in nearer if abs(v - HAND_FORWARD[k]) < abs(result.q[k] - HAND_FORWARD[k])]
        assert all(not CONFIG.lower[k] <= v <= CONFIG.upper[k] for v in closer), (k, result.q)
    assert np.allclose(hand_pose(result.q, CONFIG), hand_pose(far, CONFIG), atol=2 * GRASP_TOLERANCE[1])


def test_settings_and_results_are_validated() -> None:
    with pytest.raises(ValueError, match="method"):
        IKSettings(method="newton")
    with pytest.raises(ValueError, match="restarts"):
        IKSettings(restarts=-1)
    with pytest.raises(ValueError, match="max_step"):
        IKSettings(max_step=0.0)
    with pytest.raises(ValueError, match="reason"):
        IKResult(None, "tired", 0.0, 0.0, 0, 0, 0.0)
