"""The World's grasp and placement with MOMA's arm under the physical rules: the oracle's best
feasible grasp is executed by the physics and lifts, nothing penetrates, a refused grasp changes
nothing, a held object is set down on a table and the arm stows; the free hand is unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.bench.tasks import make_task
from pcrgn.geometry.grasps import GraspSet
from pcrgn.sim.arm.ik import rotation_angle
from pcrgn.sim.arm.requests import _straight
from pcrgn.sim.arm.servo import ServoTracker
from pcrgn.sim.manipulation import CLOSE_SPEED, LIFTED_RISE
from pcrgn.sim.navigation import closest_pose, facing, near_rectangle
from pcrgn.sim.robot import GRASP_MOTION, GRIPPER_MAX_WIDTH, ReachError
from pcrgn.sim.world import World, WorldConfig
from studies.arm_lift.arm_lift import CAMERA, oracle_grasp, stand_by

PENETRATION_LIMIT = 0.005
"""The issue's bound on the arm's deepest contact with anything but the target (m)."""


def _snapshot(world: World) -> tuple:
    data = world.scene.data
    return (data.qpos.tobytes(), data.ctrl.tobytes(), world.clock.now, world.held, len(world.arm_motions))


def _drive_to_goal_table(world: World, goal_room: str) -> None:
    """Drive next to the goal room's nearest table, facing it, as the oracle does before placing."""
    tables = [p.footprint for p in world.house.furniture if p.category == "table" and p.room == goal_room]
    costmap = world.cost_map()
    accept = np.zeros(costmap.shape, dtype=bool)
    for rect in tables:
        accept |= near_rectangle(costmap, rect, 0.8)
    goal = closest_pose(costmap, world.base[:2], accept)
    x0, y0, x1, y1 = min(tables, key=lambda r: np.hypot((r[0] + r[2]) / 2 - goal[0], (r[1] + r[3]) / 2 - goal[1]))
    world.move_to(goal[0], goal[1], facing(goal, ((x0 + x1) / 2, (y0 + y1) / 2)))


def _grip_depth(world: World) -> float:
    """The deepest contact of the arm when the held object counts too: the fingers squeezing it."""
    tracker = ServoTracker(world.scene, world._arm, handled_body=-1)
    tracker.hold(0.01)
    return tracker.max_penetration_m


@pytest.fixture(scope="module")
def episode() -> dict:
    """House 0, episode 0 with the arm: the oracle's grasp of the target, then the placement."""
    world = World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind="moma"))
    world.reset(0, 0)
    task, index = make_task(world.house, 0)
    assert stand_by(world, index)
    grasp = oracle_grasp(world, index)
    lift = world._grasp_plans(grasp.hand_poses()[0], index)[1].lift  # what the execution will follow
    checker = world._arm.checker()
    lift_hands = []
    for q in lift.trajectory.sample(lift.trajectory.times(0.05))[0]:
        checker._pose(q)
        lift_hands.append(
            (
                checker.data.site_xpos[checker.hand_site].copy(),
                checker.data.site_xmat[checker.hand_site].reshape(3, 3).copy(),
            )
        )
    clock = world.clock.now
    outcome = world.execute_grasp(grasp)
    record = {
        "world": world,
        "index": index,
        "outcome": outcome,
        "grasp_seconds": world.clock.now - clock,
        "motions": list(world.arm_motions),
        "held": world.held,
        "joints_after_grasp": world.arm_joints(),
        "penetration_after_grasp": world.max_penetration_m,
        "grip_depth": _grip_depth(world),
        "lift": lift,
        "lift_hands": lift_hands,
    }
    _drive_to_goal_table(world, task.goal_room)
    record["placement"] = world.place()
    record["joints_after_place"] = world.arm_joints()
    record["refused"] = list(world.refused_motions)
    return record


def test_the_oracles_grasp_is_lifted_by_the_arm(episode: dict) -> None:
    outcome = episode["outcome"]
    assert outcome.lifted and outcome.object_index == episode["index"], outcome
    assert episode["held"] == episode["index"]
    assert outcome.rise > LIFTED_RISE
    whats = [m.what for m in episode["motions"]]
    assert whats[-4:] == ["grasp:pre-grasp", "grasp:approach", "grasp:lift", "stow_hand"]
    np.testing.assert_array_equal(episode["joints_after_grasp"], episode["world"]._arm.config.rest)


def test_the_grasps_time_holds_its_trajectories_and_the_bounded_closing(episode: dict) -> None:
    motions = {m.what: m for m in episode["motions"]}
    closing = GRIPPER_MAX_WIDTH / CLOSE_SPEED  # at the least, from fully open
    moved = sum(motions[w].duration for w in ("grasp:pre-grasp", "grasp:approach", "grasp:lift", "stow_hand"))
    assert episode["grasp_seconds"] > moved + 0.5 * closing
    assert motions["grasp:approach"].duration > 0 and motions["grasp:lift"].duration > 0


def test_the_lift_raises_the_hand_straight_up_15_cm_without_turning_it(episode: dict) -> None:
    assert not episode["lift"].planned  # IK poses straight up, not a planned detour
    (start, rotation), (end, _) = episode["lift_hands"][0], episode["lift_hands"][-1]
    assert end[2] - start[2] == pytest.approx(GRASP_MOTION[2][1][1], abs=0.003)
    for position, turned in episode["lift_hands"]:
        assert np.linalg.norm(position[:2] - start[:2]) < 0.005
        assert rotation_angle(turned, rotation) < 0.03


def test_a_lift_path_straight_in_joint_space_is_one_segment() -> None:
    line = np.linspace(np.zeros(7), np.arange(7.0), 5)
    assert _straight(line)
    bent = line.copy()
    bent[2, 3] += 0.01
    assert not _straight(bent)


def test_nothing_but_the_target_is_penetrated(episode: dict) -> None:
    assert episode["grip_depth"] > 0.0  # the measure sees contacts: the grip itself, were it counted
    assert episode["penetration_after_grasp"] < PENETRATION_LIMIT
    assert episode["world"].max_penetration_m < PENETRATION_LIMIT


def test_the_held_object_is_set_down_on_a_table_and_the_arm_stows(episode: dict) -> None:
    world, index, placement = episode["world"], episode["index"], episode["placement"]
    assert world.held is None and placement.object_index == index
    assert world.house.furniture[placement.furniture_index].category == "table"
    surface = next(s for s in world.house.support_surfaces() if s.furniture_index == placement.furniture_index)
    bottom = world.object_position(index)[2] + world.scene.object_models[index].bottom_z
    assert bottom == pytest.approx(surface.height, abs=0.005)
    assert [m.what for m in world.arm_motions][-3:] == ["place:over", "place:lower", "stow_hand"]
    np.testing.assert_array_equal(episode["joints_after_place"], world._arm.config.rest)
    assert episode["refused"] == []


def test_an_infeasible_grasp_is_refused_and_changes_nothing(episode: dict) -> None:
    world = episode["world"]
    world.reset(0, 0)
    far = max(
        range(len(world.house.objects)), key=lambda i: np.linalg.norm(world.object_position(i)[:2] - world.base[:2])
    )
    position = world.object_position(far)
    top_down = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    before = _snapshot(world)
    with pytest.raises(ReachError, match=r"pre-grasp pose|grasp pose|approach|lift"):
        world.execute_grasp(GraspSet.from_poses(top_down, position, 0.05, 0.02))
    assert _snapshot(world) == before


def test_placing_with_nothing_held_is_refused(episode: dict) -> None:
    world = episode["world"]
    world.reset(0, 0)
    with pytest.raises(Exception, match="nothing is held"):
        world.place()
