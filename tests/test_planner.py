"""Grid path planner: optimality, smoothing, reachability and errors."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pcrgn.sim.costmap import CostMap, Footprint, build_costmap
from pcrgn.sim.planner import (
    UnreachableGoal,
    nearest_reachable,
    path_length,
    plan_path,
    reachable_mask,
)

RADIUS = 0.3


def wall_map() -> CostMap:
    """10 x 6 m, one 0.1 m wall at x = 5 from the floor edge up to y = 4."""
    return build_costmap((0, 0, 10, 6), [Footprint((5.0, 2.0), (0.1, 4.0))], robot_radius=RADIUS)


def two_rooms(door_open: bool) -> CostMap:
    """10 x 5 m split by a wall at x = 5 with a 1.2 m doorway at y in [2, 3.2] (or none)."""
    if door_open:
        walls = [Footprint((5.0, 1.0), (0.1, 2.0)), Footprint((5.0, 4.1), (0.1, 1.8))]
    else:
        walls = [Footprint((5.0, 2.5), (0.1, 5.0))]
    return build_costmap((0, 0, 10, 5), walls, robot_radius=RADIUS)


def assert_collision_free(costmap: CostMap, path: np.ndarray) -> None:
    for a, b in itertools.pairwise(path):
        n = int(np.ceil(np.linalg.norm(b - a) / (costmap.resolution / 8))) + 1
        for t in np.linspace(0.0, 1.0, n):
            assert costmap.is_free(a + t * (b - a)), f"segment {a} -> {b} hits an obstacle at t = {t:.3f}"


def around_disc_length(a: np.ndarray, b: np.ndarray, centre: np.ndarray, r: float) -> float:
    """Shortest a -> b path over the top of a disc, for a and b mirrored about the disc's vertical."""
    d = float(np.linalg.norm(a - centre))
    alpha = math.acos((a - centre)[1] / d)  # angle of centre->a from straight up
    beta = math.acos(r / d)  # angle between centre->a and centre->tangent point
    return 2.0 * (math.sqrt(d * d - r * r) + r * (alpha - beta))


@pytest.mark.parametrize(
    "start,goal",
    [((1.0, 1.0), (4.0, 3.0)), ((0.5, 4.5), (5.5, 0.5)), ((3.01, 2.02), (3.3, 2.02))],
)
def test_straight_line_in_free_space(start, goal) -> None:
    cm = build_costmap((0, 0, 6, 5), [], robot_radius=RADIUS)
    path = plan_path(cm, start, goal)
    np.testing.assert_array_equal(path, [start, goal])
    assert path_length(path) == pytest.approx(math.dist(start, goal))


def test_same_cell_start_and_goal() -> None:
    cm = build_costmap((0, 0, 6, 5), [], robot_radius=RADIUS)
    path = plan_path(cm, (2.01, 2.01), (2.04, 2.03))
    np.testing.assert_array_equal(path, [(2.01, 2.01), (2.04, 2.03)])


def test_around_a_wall_is_near_the_analytic_shortest_path() -> None:
    cm = wall_map()
    start, goal = np.array([2.0, 2.0]), np.array([8.0, 2.0])
    path = plan_path(cm, start, goal)
    np.testing.assert_array_equal(path[0], start)
    np.testing.assert_array_equal(path[-1], goal)
    assert_collision_free(cm, path)
    length = path_length(path)
    # By hand: the inflated wall top is two discs of radius 0.3 centred on the top occupied cell
    # centres (4.975, 3.975) and (5.025, 3.975), joined by a 0.05 m flat. The shortest path is
    # tangent, arc, flat, arc, tangent: 2 * (sqrt(d^2 - r^2) + r * (alpha - beta)) + 0.05 = 7.57 m.
    analytic = around_disc_length(start + [0.025, 0], goal - [0.025, 0], np.array([5.0, 3.975]), RADIUS) + 0.05
    assert analytic == pytest.approx(7.57, abs=0.005)
    assert length > math.dist(start, goal)
    assert abs(length - analytic) / analytic < 0.05
    assert len(path) < 10, "smoothing should leave only a few waypoints"


@pytest.mark.parametrize(
    "costmap,start,goal,message",
    [
        (wall_map(), (2.0, 2.0), (20.0, 2.0), r"goal \(20\.000, 2\.000\) is outside the map"),
        (wall_map(), (2.0, 2.0), (5.0, 2.0), r"goal \(5\.000, 2\.000\) is in an obstacle \(inflated cost map\)"),
        (wall_map(), (5.1, 2.0), (2.0, 2.0), r"start \(5\.100, 2\.000\) is not free"),
        (wall_map(), (-1.0, 2.0), (2.0, 2.0), r"start \(-1\.000, 2\.000\) is not free \(outside the map\)"),
        (
            two_rooms(False),
            (2.0, 2.5),
            (8.0, 2.5),
            r"no collision-free path from \(2\.000, 2\.500\) to \(8\.000, 2\.500\)",
        ),
        (
            build_costmap(
                (0, 0, 8, 8),
                [
                    Footprint((6.0, 5.0), (2.1, 0.1)),
                    Footprint((6.0, 7.0), (2.1, 0.1)),
                    Footprint((5.0, 6.0), (0.1, 2.1)),
                    Footprint((7.0, 6.0), (0.1, 2.1)),
                ],
                robot_radius=RADIUS,
            ),
            (1.0, 1.0),
            (6.0, 6.0),
            "no collision-free path",
        ),
    ],
)
def test_unreachable_goals(costmap: CostMap, start, goal, message: str) -> None:
    with pytest.raises(UnreachableGoal, match=message):
        plan_path(costmap, start, goal)


@pytest.mark.parametrize(
    "start,goal,message",
    [
        ((float("nan"), 1.0), (2.0, 2.0), "start_xy must be finite"),
        ((1.0, 1.0), (2.0, float("inf")), "goal_xy must be finite"),
        ((1.0, 1.0, 1.0), (2.0, 2.0), "start_xy must be an"),
    ],
)
def test_bad_inputs_raise_value_error(start, goal, message: str) -> None:
    cm = wall_map()
    with pytest.raises(ValueError, match=message) as info:
        plan_path(cm, start, goal)
    assert not isinstance(info.value, UnreachableGoal)


@pytest.mark.parametrize("door_open", [True, False])
def test_reachable_mask_two_rooms(door_open: bool) -> None:
    cm = two_rooms(door_open)
    mask = reachable_mask(cm, (2.0, 2.5))
    assert mask.shape == cm.shape and mask.dtype == bool
    assert not (mask & cm.inflated).any()
    right = cm.world_to_cell((8.0, 2.5))
    left = cm.world_to_cell((1.0, 4.0))
    assert mask[left]
    assert bool(mask[right]) == door_open
    free = ~cm.inflated
    if door_open:
        np.testing.assert_array_equal(mask, free)
        path = plan_path(cm, (2.0, 2.5), (8.0, 4.0))
        assert_collision_free(cm, path)
    else:
        np.testing.assert_array_equal(mask[:, : cm.shape[1] // 2], free[:, : cm.shape[1] // 2])
        assert not mask[:, cm.shape[1] // 2 :].any()
    with pytest.raises(UnreachableGoal, match="start"):
        reachable_mask(cm, (5.0, 1.0))


def test_reachable_mask_forbids_corner_cutting() -> None:
    # Two free cells touching only at a corner are not joined.
    inflated = np.ones((4, 4), dtype=bool)
    inflated[1, 1] = inflated[2, 2] = False
    cm = CostMap(np.zeros((4, 4), dtype=bool), inflated, 0.05, (0.0, 0.0), 0.0)
    mask = reachable_mask(cm, cm.cell_to_world(1, 1))
    assert mask.sum() == 1 and mask[1, 1]
    with pytest.raises(UnreachableGoal, match="no collision-free path"):
        plan_path(cm, cm.cell_to_world(1, 1), cm.cell_to_world(2, 2))


def test_segment_clipping_a_cell_corner_is_not_a_shortcut() -> None:
    # Cell (5, 5) spans [0.25, 0.30]^2. The line x + y = 0.505 clips its corner for only 7 mm, less
    # than a quarter cell, so only an exact cell traversal notices it.
    inflated = np.zeros((12, 12), dtype=bool)
    inflated[5, 5] = True
    cm = CostMap(np.zeros((12, 12), dtype=bool), inflated, 0.05, (0.0, 0.0), 0.0)
    start, goal = (0.03, 0.475), (0.475, 0.03)
    path = plan_path(cm, start, goal)
    assert len(path) > 2 and path_length(path) > math.dist(start, goal)
    for a, b in itertools.pairwise(path):
        for t in np.linspace(0.0, 1.0, 2001):
            assert cm.is_free(a + t * (b - a))
    assert not all(cm.is_free(np.array(start) + t * (np.array(goal) - start)) for t in np.linspace(0, 1, 2001))


def test_nearest_reachable() -> None:
    cm = two_rooms(door_open=False)
    reachable = reachable_mask(cm, (2.0, 2.5))
    # A free reachable target returns its own cell centre.
    assert nearest_reachable(cm, reachable, (2.01, 2.52), 0.5) == pytest.approx(cm.cell_to_world(50, 40))
    # A target on the wall: the nearest reachable centre is on the left, just outside the inflation.
    found = nearest_reachable(cm, reachable, (5.0, 2.5), 1.0)
    assert found is not None and found[0] < 5.0 and reachable[cm.world_to_cell(found)]
    # Wall cell centre 4.975 inflates centres down to 4.675, so the first free one is 4.625 (row centre 2.475).
    assert math.dist(found, (5.0, 2.5)) == pytest.approx(math.hypot(0.375, 0.025))
    # Brute force agrees.
    rows, cols = np.nonzero(reachable)
    xs, ys = cm.cell_to_world(rows, cols)
    assert math.dist(found, (5.0, 2.5)) == pytest.approx(np.hypot(xs - 5.0, ys - 2.5).min())
    # A target deep in the unreachable room: nothing within 1 m, something within 3.5 m.
    assert nearest_reachable(cm, reachable, (8.0, 2.5), 1.0) is None
    far = nearest_reachable(cm, reachable, (8.0, 2.5), 3.5)
    assert far is not None and far[0] < 5.0
    # Targets outside the map still work; negative distance is an error.
    assert nearest_reachable(cm, reachable, (-0.5, 2.5), 1.0) is not None
    with pytest.raises(ValueError, match="max_distance"):
        nearest_reachable(cm, reachable, (2.0, 2.0), -1.0)
    with pytest.raises(ValueError, match="reachable"):
        nearest_reachable(cm, reachable[:-1], (2.0, 2.0), 1.0)


def test_corner_to_corner_on_a_240_grid() -> None:
    walls = [Footprint((3.0, 5.0), (0.1, 10.0)), Footprint((6.0, 7.0), (0.1, 10.0)), Footprint((9.0, 5.0), (0.1, 10.0))]
    cm = build_costmap((0, 0, 12, 12), walls, robot_radius=RADIUS)
    assert cm.shape == (240, 240)
    path = plan_path(cm, (0.4, 0.4), (11.6, 11.6))
    assert_collision_free(cm, path)
    assert path_length(path) > math.dist((0.4, 0.4), (11.6, 11.6))
