"""The World with MOMA's arm (robot_kind "moma"): hand poses go through IK and a plan, refusals
change nothing, joint vectors are validated, and the free hand's world is unchanged."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from pcrgn.geometry.camera import Intrinsics
from pcrgn.sim.arm.ik import rotation_angle
from pcrgn.sim.arm.planning import MotionRefused
from pcrgn.sim.arm.requests import STOP_SHORT
from pcrgn.sim.planner import UnreachableGoal
from pcrgn.sim.robot import ReachError, base_pose
from pcrgn.sim.world import World, WorldConfig

CAMERA = Intrinsics.default(64, 48)
DOWN_45 = np.array([[np.sqrt(0.5), 0.0, np.sqrt(0.5)], [0.0, 1.0, 0.0], [-np.sqrt(0.5), 0.0, np.sqrt(0.5)]])
"""The hand's approach forward and 45 degrees down, in the base frame."""
FREE_HAND_MOVE_SECONDS = 0.7637626158259729
FREE_HAND_SHA256 = "11df5b29211f47415f5d78fe783e4704f22963d721fbb9ea44cd44d5076e1cfa"
"""The free hand's probe (`_free_hand_probe`) on the code before the arm was added (HEAD c0ff31c)."""


def _world(kind: str) -> World:
    return World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind=kind))


def _face_table(world: World) -> float:
    """Drive to 0.45 m in front of house 0's first reachable table edge, facing it; the table's height."""
    for surface in world.house.support_surfaces():
        if world.house.furniture[surface.furniture_index].category != "table":
            continue
        x0, y0, x1, y1 = surface.rect
        for side in ((0.0, -1.0), (0.0, 1.0), (-1.0, 0.0), (1.0, 0.0)):
            outward = np.array(side)
            edge = np.array([(x0 + x1) / 2 + side[0] * (x1 - x0) / 2, (y0 + y1) / 2 + side[1] * (y1 - y0) / 2])
            x, y = edge + 0.45 * outward
            try:
                world.move_to(float(x), float(y), float(np.arctan2(-side[1], -side[0])))
            except UnreachableGoal:
                continue
            return surface.height
    raise AssertionError("house 0 has no reachable table")


def _in_base(world: World, x: float, z: float, y: float = 0.0) -> np.ndarray:
    """The world pose of the hand at (x, y, z) in the base frame, pointing forward and down."""
    local = np.eye(4)
    local[:3, :3], local[:3, 3] = DOWN_45, (x, y, z)
    return base_pose(*world.base) @ local


@pytest.fixture(scope="module")
def moma() -> World:
    world = _world("moma")
    world.reset(0, 0)
    return world


@pytest.fixture
def at_table(moma: World) -> tuple[World, float]:
    moma.reset(0, 0)
    return moma, _face_table(moma)


def test_a_pose_above_a_table_is_reached_and_timed(at_table: tuple[World, float]) -> None:
    world, height = at_table
    target = _in_base(world, 0.55, height + 0.15)
    before, camera_in_hand = world.clock.now, np.linalg.inv(world.hand_pose()) @ world.camera_pose("hand")
    seconds = world.move_hand(target)
    reached = world.hand_pose()
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) <= 0.002
    assert rotation_angle(reached[:3, :3], target[:3, :3]) <= 0.02
    motion = world.arm_motions[-1]
    assert seconds == motion.duration > 0 and world.clock.now == pytest.approx(before + seconds)
    assert world.clock.log[-1] == ("move_hand", seconds)
    assert motion.max_penetration_m == world.max_penetration_m == 0.0
    assert motion.ik_seconds > 0 and motion.planning_seconds > 0
    assert np.allclose(np.linalg.inv(reached) @ world.camera_pose("hand"), camera_in_hand, atol=1e-9)


@pytest.mark.parametrize(
    ("where", "reason"),
    [("far", "out of reach"), ("inside the table", "collision")],
)
def test_unreachable_poses_are_refused_and_change_nothing(
    at_table: tuple[World, float], where: str, reason: str
) -> None:
    world, height = at_table
    target = _in_base(world, 3.0, 0.5) if where == "far" else _in_base(world, 0.7, height - 0.03)
    joints, now, hand = world.arm_joints(), world.clock.now, world.hand_pose()
    assert world.arm_can_reach(target)[0] is False
    with pytest.raises(ReachError, match=reason):
        world.move_hand(target)
    assert np.array_equal(world.arm_joints(), joints) and world.clock.now == now
    assert np.array_equal(world.hand_pose(), hand)


def test_bad_joint_vectors_raise_before_anything_moves(moma: World) -> None:
    joints, now = moma.arm_joints(), moma.clock.now
    lift_too_high = moma.arm_joints()
    lift_too_high[0] = 0.5
    past_a_limit = moma.arm_joints()
    past_a_limit[2] = 0.1
    for bad, message in (
        (np.zeros(6), "7 joint values"),
        (np.full(7, np.nan), "non-finite"),
        (lift_too_high, "arm_lift"),
        (past_a_limit, "arm_joint_2"),
    ):
        with pytest.raises(ValueError, match=message):
            moma.set_arm_joints(bad)
    with pytest.raises(ValueError, match="rotation"):
        moma.move_hand(np.diag([1.0, 1.0, -1.0, 1.0]))
    assert np.array_equal(moma.arm_joints(), joints) and moma.clock.now == now


def test_set_joints_then_stow_returns_to_rest(moma: World) -> None:
    moma.reset(0, 0)
    rest = moma.arm_joints()
    goal = rest + np.array([0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 0.3])
    first = moma.set_arm_joints(goal)
    assert np.allclose(moma.arm_joints(), goal)
    second = moma.stow_hand()
    assert np.array_equal(moma.arm_joints(), rest) and first > 0 and second > 0
    assert [what for what, _ in moma.clock.log] == ["set_arm_joints", "stow_hand"]


def _top_down_grasp(world: World, index: int, depth: float) -> np.ndarray:
    """A top-down hand pose closing across object `index`'s thin side, the fingertips `depth` below its top."""
    position, rotation = world.scene.object_pose(index)
    model = world.scene.object_models[index]
    approach = np.array([0.0, 0.0, -1.0])
    closing = rotation[:, 1] - rotation[:, 1] @ approach * approach
    closing /= np.linalg.norm(closing)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = approach, closing, np.cross(approach, closing)
    pose[:3, 3] = (*position[:2], position[2] + model.bottom_z + model.extents[2] - depth)
    return pose


def test_grasp_feasibility_needs_both_poses_and_the_approach(at_table: tuple[World, float]) -> None:
    world, height = at_table
    assert world.grasp_feasible(_in_base(world, 0.6, height + 0.1)) == (True, "")
    feasible, reason = world.grasp_feasible(_in_base(world, 2.5, height + 0.1))
    assert not feasible and reason.startswith("pre-grasp pose: out of reach")
    sugar_box = 15  # on that table, 0.75 m out; 4 cm thick across the fingers
    assert world.scene.house.objects[sugar_box].category == "sugar_box"
    deep = _top_down_grasp(world, sugar_box, 0.08)  # the palm reaches into the box
    assert world.grasp_feasible(deep) == (False, "approach: collision")  # on the way down, short of the grasp
    assert world.grasp_feasible(deep, target_object=sugar_box) == (True, "")
    with pytest.raises(ValueError, match="not a rotation matrix"):  # validated as the free hand's
        world.execute_grasp(np.zeros((1, 17)))


def test_driving_stows_the_arm_first_and_reset_clears_the_record(moma: World) -> None:
    moma.reset(0, 0)
    moma.set_arm_joints(moma.arm_joints() + np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3]))
    x, y, yaw = moma.base
    moma.move_to(x, y, yaw + 0.5)
    assert [what for what, _ in moma.clock.log] == ["set_arm_joints", "stow_hand", "move_to"]
    assert np.array_equal(moma.arm_joints(), moma.scene.arm.rest) and len(moma.arm_motions) == 2
    moma.reset(0, 0)
    assert moma.arm_motions == [] and moma.max_penetration_m == 0.0 and moma.clock.now == 0.0


def test_mrgnc_placement_teleports_and_the_arm_stays(at_table: tuple[World, float]) -> None:
    world, _ = at_table
    joints = world.arm_joints()
    placement = world.place(object_index=0)
    assert placement.seconds == world.clock.log[-1][1] and np.array_equal(world.arm_joints(), joints)
    with pytest.raises(ValueError, match="nothing is held"):  # physical placement: tests/test_world_moma_grasp.py
        world.place()


def test_moma_motions_are_deterministic(moma: World) -> None:
    def episode() -> tuple[np.ndarray, list[tuple[str, float]]]:
        moma.reset(0, 0)
        height = _face_table(moma)
        moma.move_hand(_in_base(moma, 0.6, height + 0.12))
        return moma.arm_joints(), list(moma.clock.log)

    first, second = episode(), episode()
    assert np.array_equal(first[0], second[0]) and first[1] == second[1]


def test_free_hand_world_has_no_arm_api_and_is_unchanged() -> None:
    world = _world("free-hand")
    world.reset(0, 0)
    head = world.sensors("head")
    seconds = world.move_hand(_in_base(world, 0.5, 0.8, y=0.1))
    hand = world.sensors("hand")
    digest = hashlib.sha256()
    for array in (head.rgb, head.depth, hand.rgb, hand.depth, world.hand_pose(), world.scene.data.qpos):
        digest.update(np.ascontiguousarray(array).tobytes())
    assert seconds == FREE_HAND_MOVE_SECONDS
    assert digest.hexdigest() == FREE_HAND_SHA256
    with pytest.raises(ValueError, match="needs the MOMA arm"):
        world.arm_joints()
    with pytest.raises(ValueError, match="robot_kind"):
        WorldConfig(robot_kind="floating")


def test_a_motion_records_when_it_began_and_a_refusal_where_the_base_stood(at_table: tuple[World, float]) -> None:
    world, height = at_table
    before = world.clock.now
    world.move_hand(_in_base(world, 0.55, height + 0.15))
    assert world.arm_motions[-1].started == before  # its start, not its end
    with pytest.raises(ReachError):
        world.move_hand(_in_base(world, 2.0, height))  # 2 m ahead: out of reach
    x, y, yaw = world.base
    refusal = world.refused_motions[-1]
    where = {"what": "move_hand", "t": world.clock.now, "x": x, "y": y, "yaw": yaw}
    assert refusal == where | {"reason": refusal["reason"]}
    assert refusal["reason"].startswith("out of reach") and len(world.refused_motions) == 1  # recorded once


def test_stow_retraces_the_way_it_came_when_the_planner_finds_none(at_table, monkeypatch) -> None:
    world, height = at_table
    world.move_hand(_in_base(world, 0.55, height + 0.15))
    trail = [q.copy() for q in world._trail]
    assert np.array_equal(trail[0], world._arm.config.rest) and np.array_equal(trail[-1], world.arm_joints())

    def no_plan(start, goal, settings=None):
        raise MotionRefused("no plan within budget", "refused for the test")

    monkeypatch.setattr(world._arm, "plan", no_plan)
    seconds = world.stow_hand()  # back along the trail, checked again
    assert np.array_equal(world.arm_joints(), world._arm.config.rest) and seconds > 0
    assert world.arm_motions[-1].what == "stow_hand" and world.arm_motions[-1].max_penetration_m == 0.0
    assert len(world._trail) == 1
    with pytest.raises(MotionRefused, match="refused for the test"):  # away from rest the refusal stands
        world.move_hand(_in_base(world, 0.55, height + 0.15))


FOLDED_ARM_CONTACT = (2.275, 0.925, -np.pi / 2)
"""A free cell of house 0 where the folded arm, facing -y, would be 22.6 mm inside a table (its
shoulder sticks out past the cost map's 0.3 m robot radius)."""


def test_the_base_stops_short_where_the_folded_arm_would_meet_furniture(moma: World) -> None:
    moma.reset(0, 0)
    goal = np.array(FOLDED_ARM_CONTACT)
    here = moma.base
    moma._base = goal.copy()  # the contact the goal itself would have
    moma._sync()
    assert moma._arm.resting_penetration(moma._arm.config.rest) > 0.02
    moma._base = np.array(here)
    moma._sync()
    moma.move_to(*FOLDED_ARM_CONTACT)
    stopped = np.array(moma.base)
    heading = np.array([np.cos(goal[2]), np.sin(goal[2])])
    short = float(np.dot(goal[:2] - stopped[:2], heading))
    assert moma.max_penetration_m == 0.0 and stopped[2] == pytest.approx(goal[2])
    assert 0.0 < short <= max(STOP_SHORT) + 1e-9 and np.allclose(stopped[:2] + short * heading, goal[:2])


def test_a_checked_grasp_is_executed_with_the_plans_the_check_found(moma: World, monkeypatch) -> None:
    """The planner's budget is wall time: what a check found must be what the execution uses."""
    moma.reset(0, 0)
    made = []
    monkeypatch.setattr(moma, "_plan_grasp", lambda target, index: made.append(index) or ("approach", "plans"))
    pose = np.eye(4)
    assert moma._grasp_plans(pose, 3) == moma._grasp_plans(pose.copy(), 3) == ("approach", "plans")
    assert made == [3]  # planned once, kept for the same pose from the same state
    moma._grasp_plans(pose, None)
    moma.set_arm_joints(moma.arm_joints() + np.array([0.1, 0, 0, 0, 0, 0, 0]))  # the lift rose: plans are stale
    moma._grasp_plans(pose, 3)
    assert made == [3, None, 3]
