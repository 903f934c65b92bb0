"""The arm's motions: straight when free, planned around a box, refused with the reason before
anything moves, deterministic, and timed within the joint limits on the checked path."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.kinematics import ArmConfig, hand_pose
from pcrgn.sim.arm.model import arm_world
from pcrgn.sim.arm.planning import (
    JIGGLE_DEPTH,
    JIGGLE_RADIUS,
    MotionRefused,
    PlannerSettings,
    farthest_in_sight,
    max_penetration_along,
    motion_resolution,
    plan_motion,
    segment_free,
)
from pcrgn.sim.arm.timing import time_path
from pcrgn.sim.robot import ReachError
from tests.arm_poses import HAND_FORWARD

CONFIG = ArmConfig()
LOW, HIGH = HAND_FORWARD.copy(), HAND_FORWARD.copy()
LOW[0], HIGH[0] = 0.0, 0.35
"""The hand forward with the lift at its lowest and 35 cm up: the straight motion between raises the hand."""
STEP = 0.002


@pytest.fixture(scope="module")
def blocked():
    """A 10 cm cube where the hand passes halfway up the lift's straight motion LOW -> HIGH."""
    centre = hand_pose((LOW + HIGH) / 2, CONFIG)[:3, 3]
    world = arm_world(boxes=((tuple(centre), (0.05, 0.05, 0.05)),))
    return world, CollisionChecker(world.model, world.data, world.qpos_index)


@pytest.fixture(scope="module")
def detour(blocked):
    _, checker = blocked
    return plan_motion(checker, CONFIG, LOW, HIGH)


def test_a_free_straight_motion_needs_no_planning() -> None:
    world = arm_world()
    checker = CollisionChecker(world.model, world.data, world.qpos_index)
    goal = CONFIG.rest + np.array([0.1, 0.3, 0.0, 0.0, 0.2, 0.0, -0.4])
    plan = plan_motion(checker, CONFIG, CONFIG.rest, goal)
    assert not plan.planned and len(plan.waypoints) == 2
    assert plan.length == pytest.approx(np.linalg.norm(goal - CONFIG.rest)) == plan.planned_length
    q = plan.trajectory.sample([0.0, plan.duration])[0]
    assert np.allclose(q[0], CONFIG.rest) and np.allclose(q[1], goal)


def test_a_motion_around_a_box_is_found_and_every_sampled_state_is_free(blocked, detour) -> None:
    _, checker = blocked
    assert not checker.in_collision(LOW) and not checker.in_collision(HIGH)
    assert checker.in_collision((LOW + HIGH) / 2)  # the straight way is blocked
    assert detour.planned and len(detour.waypoints) >= 3
    assert detour.length <= detour.planned_length + 1e-9
    assert max_penetration_along(checker, detour.trajectory, STEP) == 0.0
    # every segment between waypoints is free at the planner's resolution
    step = motion_resolution(checker, 0.01)
    for a, b in itertools.pairwise(detour.waypoints):
        count = int(np.ceil(np.linalg.norm(b - a) / step))
        assert not any(checker.in_collision(a + (b - a) * k / count) for k in range(count + 1))


def test_farthest_in_sight_skips_waypoints_only_where_the_straight_way_is_free(blocked, detour) -> None:
    _, checker = blocked
    step = motion_resolution(checker, 0.01)
    first, second = detour.waypoints[:2]
    padded = np.vstack([first, (first + second) / 2, detour.waypoints[1:]])  # a waypoint on a free segment
    kept = farthest_in_sight(checker, padded, step)
    assert 3 <= len(kept) <= len(detour.waypoints), "the padding goes, a corner round the box stays"
    assert np.array_equal(kept[0], LOW) and np.array_equal(kept[-1], HIGH)
    assert all(segment_free(checker, a, b, step) for a, b in itertools.pairwise(kept))
    world = arm_world()
    bare = CollisionChecker(world.model, world.data, world.qpos_index)
    zigzag = np.array([LOW, LOW + 0.1, LOW - 0.1, HIGH])
    assert np.array_equal(farthest_in_sight(bare, zigzag, step), zigzag[[0, 3]]), "in free space, start to goal"


def test_a_1_cm_plate_across_the_straight_way_is_not_skipped() -> None:
    centre = hand_pose((LOW + HIGH) / 2, CONFIG)[:3, 3]
    world = arm_world(boxes=((tuple(centre), (0.06, 0.06, 0.005)),))  # horizontal, 1 cm thick
    checker = CollisionChecker(world.model, world.data, world.qpos_index)
    assert not checker.in_collision(LOW) and not checker.in_collision(HIGH)
    plan = plan_motion(checker, CONFIG, LOW, HIGH)
    assert plan.planned and max_penetration_along(checker, plan.trajectory, STEP) == 0.0


def test_the_trajectory_stays_on_the_path_within_the_limits(detour) -> None:
    trajectory = detour.trajectory
    q, qd, qdd = trajectory.sample(trajectory.times(STEP))
    assert np.all(np.abs(qd) <= CONFIG.velocity * (1 + 1e-9))
    assert np.all(np.abs(qdd) <= CONFIG.acceleration * (1 + 1e-9))
    assert np.allclose(q[0], LOW) and np.allclose(q[-1], HIGH)
    _, at_waypoints, _ = trajectory.sample(trajectory.starts)
    assert np.allclose(at_waypoints, 0.0)  # at rest at every waypoint, so never off a segment
    times = trajectory.times(STEP)
    for k, (a, b) in enumerate(itertools.pairwise(trajectory.waypoints)):
        inside = q[(times >= trajectory.starts[k]) & (times <= trajectory.starts[k + 1])]
        along = (inside - a) @ (b - a) / ((b - a) @ (b - a))
        assert np.allclose(inside, a + along[:, None] * (b - a), atol=1e-9)
        assert np.all((along >= -1e-9) & (along <= 1 + 1e-9))


def test_planning_is_deterministic(blocked, detour) -> None:
    _, checker = blocked
    again = plan_motion(checker, CONFIG, LOW, HIGH)
    assert np.array_equal(again.waypoints, detour.waypoints) and again.duration == detour.duration


def test_a_goal_or_start_in_a_box_is_refused_with_the_reason(blocked) -> None:
    world, checker = blocked
    inside = (LOW + HIGH) / 2
    before = world.data.qpos.copy()
    with pytest.raises(MotionRefused, match=r"goal in collision: .* meets box_0") as refusal:
        plan_motion(checker, CONFIG, LOW, inside)
    assert refusal.value.reason == "goal in collision"
    with pytest.raises(MotionRefused, match="start in collision") as refusal:
        plan_motion(checker, CONFIG, inside, LOW)
    assert refusal.value.reason == "start in collision"
    assert np.array_equal(world.data.qpos, before)


def test_a_start_in_shallow_contact_is_moved_out_of_it_first(blocked) -> None:
    _, checker = blocked
    inside = (LOW + HIGH) / 2
    free, touching = 0.0, 1.0  # fractions of the way from LOW into the box
    for _ in range(30):
        middle = (free + touching) / 2
        if checker.in_collision(LOW + middle * (inside - LOW)):
            touching = middle
        else:
            free = middle
    start = LOW + touching * (inside - LOW)
    assert 0.0 < checker.max_penetration(start) <= JIGGLE_DEPTH
    plan = plan_motion(checker, CONFIG, start, HIGH)
    assert np.array_equal(plan.waypoints[0], start) and np.array_equal(plan.waypoints[-1], HIGH)
    assert not checker.in_collision(plan.waypoints[1])  # the escape: out of the contact at once
    assert np.abs(plan.waypoints[1] - start).max() <= JIGGLE_RADIUS
    step = motion_resolution(checker, PlannerSettings().resolution)
    assert all(segment_free(checker, a, b, step) for a, b in zip(plan.waypoints[1:-1], plan.waypoints[2:]))


def test_bad_joint_vectors_raise_before_anything_moves(blocked) -> None:
    world, checker = blocked
    before = world.data.qpos.copy()
    cases = [
        (np.array([*CONFIG.rest[:6], np.nan]), "non-finite"),
        (np.array([*CONFIG.rest[:6], np.inf]), "non-finite"),
        (CONFIG.rest[:6], "7 joint values"),
        (
            np.array([0.6, *CONFIG.rest[1:]]),
            r"goal outside joint limits: arm_lift 0\.6000 m outside \[0\.0000, 0\.4900\]",
        ),
        (np.array([-0.01, *CONFIG.rest[1:]]), "goal outside joint limits: arm_lift"),
        (np.array([*CONFIG.rest[:2], 0.1, *CONFIG.rest[3:]]), "goal outside joint limits: arm_joint_2"),
    ]
    for goal, message in cases:
        with pytest.raises(ValueError, match=message):
            plan_motion(checker, CONFIG, CONFIG.rest, goal)
    with pytest.raises(MotionRefused, match="start outside joint limits") as refusal:
        plan_motion(checker, CONFIG, np.array([0.5, *CONFIG.rest[1:]]), CONFIG.rest)
    assert isinstance(refusal.value, ReachError) and refusal.value.reason == "start outside joint limits"
    assert np.array_equal(world.data.qpos, before)


def test_a_planner_timeout_fails_only_that_motion(blocked, detour) -> None:
    _, checker = blocked
    with pytest.raises(MotionRefused, match="no plan within budget") as refusal:
        plan_motion(checker, CONFIG, LOW, HIGH, PlannerSettings(budget=1e-4, box_margin=0.0))
    assert refusal.value.reason == "no plan within budget"
    assert np.array_equal(plan_motion(checker, CONFIG, LOW, HIGH).waypoints, detour.waypoints)


def test_settings_are_validated() -> None:
    for field, value, message in (
        ("budget", 0.0, "budget"),
        ("resolution", 0.1, "resolution"),
        ("seed", -1, "seed"),
        ("box_margin", -1.0, "box_margin"),
        ("simplify", "smooth", "simplify"),
    ):
        with pytest.raises(ValueError, match=message):
            PlannerSettings(**{field: value})


def test_timing_a_segment_is_time_optimal_and_repeats_are_merged() -> None:
    lifted = CONFIG.rest.copy()
    lifted[0] += 0.3  # 0.3 m at 0.1 m/s and 0.5 m/s^2: 0.2 s up to speed, 2.8 s cruising, 0.2 s to stop
    trajectory = time_path(np.array([CONFIG.rest, CONFIG.rest, lifted]), CONFIG)
    assert trajectory.duration == pytest.approx(3.2) and len(trajectory.waypoints) == 2
    still = time_path(CONFIG.rest[None], CONFIG)
    q, qd, _ = still.sample([0.0, 1.0])
    assert still.duration == 0.0 and np.allclose(q, CONFIG.rest) and np.allclose(qd, 0.0)
    with pytest.raises(ValueError, match=r"\(K, 7\)"):
        time_path(np.zeros((3, 6)), CONFIG)
