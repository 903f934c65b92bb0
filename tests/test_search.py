"""Search module: training-set priors, related objects, CalculatePose, exploration, approach, RSPC."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest
from scipy import ndimage

from pcrgn.search.priors import PRIORS_PATH, estimate_priors, load_priors
from pcrgn.search.related import DELTA, RelatedObject, related_objects
from pcrgn.search.rspc import (
    RSPC,
    Goal,
    approach_pose,
    calculate_pose,
    exploration_waypoints,
    next_related,
)
from pcrgn.sim.costmap import CostMap, Footprint, build_costmap
from pcrgn.sim.house import house
from pcrgn.sim.planner import path_distances
from pcrgn.sim.splits import split_seeds

FRUIT = ("banana", "strawberry", "apple", "lemon", "peach", "pear", "orange", "plum")
ROBOT = (1.0, 1.0)


@dataclass
class Observed:
    """Stand-in for `pcrgn.perception.object_map.ObservedObject`."""

    key: int
    category: str
    points: np.ndarray

    @property
    def centroid(self) -> np.ndarray:
        return self.points.mean(axis=0)


class FakeMap:
    """Stand-in for `ObjectMap`: only `objects(category)`."""

    def __init__(self, objects: list[Observed]):
        self.items = objects

    def objects(self, category: str | None = None) -> list[Observed]:
        return [o for o in self.items if category is None or o.category == category]


def top(center, size, z=0.75, n=7) -> np.ndarray:
    """A grid of points over a furniture top."""
    gx, gy = np.meshgrid(np.linspace(-0.5, 0.5, n) * size[0], np.linspace(-0.5, 0.5, n) * size[1])
    return np.stack([gx.ravel() + center[0], gy.ravel() + center[1], np.full(n * n, z)], axis=1)


def box_map() -> CostMap:
    """8 x 6 m, one 1.2 x 0.8 m box at (4, 3)."""
    return build_costmap((0, 0, 8, 6), [Footprint((4.0, 3.0), (1.2, 0.8))])


def ring_map() -> CostMap:
    """8 x 6 m with a closed 2 x 2 m walled square around (4, 3)."""
    walls = [
        Footprint((4.0, 2.0), (2.1, 0.1)),
        Footprint((4.0, 4.0), (2.1, 0.1)),
        Footprint((3.0, 3.0), (0.1, 2.1)),
        Footprint((5.0, 3.0), (0.1, 2.1)),
    ]
    return build_costmap((0, 0, 8, 6), walls)


def brute_reachable(cm: CostMap, start) -> np.ndarray:
    """Flood fill of the free cells 4-connected to the start cell."""
    labels, _ = ndimage.label(~cm.inflated)
    return labels == labels[cm.world_to_cell(start)]


def brute_clearance(cm: CostMap) -> np.ndarray:
    """Distance from each cell centre to the nearest occupied cell centre, by exhaustive search."""
    rows, cols = np.indices(cm.shape)
    xs, ys = cm.cell_to_world(rows, cols)
    ox, oy = cm.cell_to_world(*np.nonzero(cm.occupied))
    d = np.hypot(xs.ravel()[:, None] - ox[None, :], ys.ravel()[:, None] - oy[None, :])
    return d.min(axis=1).reshape(cm.shape)


# --- priors ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def shipped() -> dict:
    return load_priors()


def test_shipped_priors_equal_a_fresh_train_estimate(shipped) -> None:
    assert shipped["seeds"] == split_seeds("train") and shipped["split"] == "train"
    assert shipped["command"].startswith("python -m pcrgn.search.priors") and shipped["date"]
    fresh = estimate_priors(shipped["seeds"])
    assert {key: shipped[key] for key in fresh} == fresh, f"{PRIORS_PATH} was edited or is stale"


@pytest.mark.parametrize("table", ["support", "room"])
def test_priors_are_distributions(shipped, table) -> None:
    labels = {tuple(sorted(v)) for v in shipped[table].values()}
    assert len(labels) == 1, "every category is smoothed over the same labels"
    for category, dist in shipped[table].items():
        assert math.isclose(sum(dist.values()), 1.0), category
        assert all(p > 0 for p in dist.values()), category


@pytest.mark.parametrize("fruit", FRUIT)
def test_fruit_stands_mostly_on_tables_or_counters(shipped, fruit) -> None:
    support = shipped["support"][fruit]
    assert max(support, key=support.get) in {"table", "bar_counter"}


def test_laplace_smoothing_on_one_scene() -> None:
    spec = house(0)
    counts = Counter((o.category, spec.furniture[o.furniture_index].category) for o in spec.objects)
    supports = sorted({s for _, s in counts})
    priors = estimate_priors([0])
    category = spec.objects[0].category
    n = sum(v for (c, _), v in counts.items() if c == category)
    for s in supports:
        assert priors["support"][category][s] == pytest.approx((counts[category, s] + 1) / (n + len(supports)))


# --- related objects -----------------------------------------------------------------------------


def test_related_objects_take_map_clouds_and_keep_visited() -> None:
    priors = {"support": {"apple": {"table": 0.7, "sofa": 0.3}}}
    fmap = FakeMap(
        [
            Observed(3, "table", top((2, 2), (1, 1))),
            Observed(5, "table", top((5, 2), (1, 1))),
            Observed(8, "chair", top((1, 1), (0.4, 0.4))),
        ]
    )
    related = related_objects("apple", priors, fmap)
    assert [(r.key, r.category, r.priority, r.delta, r.visited) for r in related] == [
        (3, "table", 0.7, DELTA["table"], False),
        (5, "table", 0.7, DELTA["table"], False),
    ]
    related[1].visited = True
    again = related_objects("apple", priors, fmap, related)
    assert [r.visited for r in again] == [False, True]
    with pytest.raises(ValueError, match="known: apple"):
        related_objects("drill", priors, fmap)


def rel(key, priority, centre, visited=False, seen=True) -> RelatedObject:
    points = top(centre, (0.5, 0.5)) if seen else None
    return RelatedObject(key, "table", priority, 0.6, points, visited)


ROOM = (0.0, 0.0, 5.0, 5.0)


@pytest.mark.parametrize(
    "related,expected",
    [
        ([rel(1, 0.2, (1, 1)), rel(2, 0.5, (4, 4)), rel(3, 0.3, (2, 2))], 2),
        ([rel(1, 0.2, (1, 1)), rel(2, 0.5, (4, 4), visited=True), rel(3, 0.3, (2, 2))], 3),
        ([rel(1, 0.2, (1, 1)), rel(2, 0.5, (4, 4), seen=False)], 1),
        ([rel(1, 0.2, (1, 1)), rel(2, 0.5, (6, 4))], 1),  # 2 is outside the room
        ([rel(1, 0.5, (4, 4)), rel(2, 0.5, (1.5, 1))], 2),  # tie: nearer to the robot
        ([rel(1, 0.5, (4, 4), visited=True), rel(2, 0.5, (7, 1)), rel(3, 0.1, (1, 1), seen=False)], None),
    ],
)
def test_next_related(related, expected) -> None:
    chosen = next_related(related, ROOM, ROBOT)
    assert (None if chosen is None else chosen.key) == expected


# --- CalculatePose -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "target,delta",
    [((4.0, 3.0), 0.6), ((4.0, 3.0), 0.7), ((3.3, 3.5), 0.5), ((0.2, 0.2), 0.5), ((6.5, 1.5), 0.6)],
)
def test_calculate_pose_is_the_closest_clear_reachable_cell(target, delta) -> None:
    cm = box_map()
    pose = calculate_pose(cm, target, delta, ROBOT)
    assert pose is not None
    x, y, yaw = pose
    assert cm.is_free((x, y)) and cm.clearance((x, y)) >= delta - 1e-9
    rows, cols = np.indices(cm.shape)
    xs, ys = cm.cell_to_world(rows, cols)
    ok = brute_reachable(cm, ROBOT) & (brute_clearance(cm) >= delta - 1e-9)
    best = np.hypot(xs - target[0], ys - target[1])[ok].min()
    assert math.hypot(x - target[0], y - target[1]) == pytest.approx(best, abs=1e-9)
    if best > 1e-6:
        assert yaw == pytest.approx(math.atan2(target[1] - y, target[0] - x))


def test_calculate_pose_none_when_the_target_region_is_unreachable() -> None:
    cm = ring_map()
    assert calculate_pose(cm, (4.0, 3.0), 0.6, ROBOT, max_distance=1.0) is None
    inside = calculate_pose(cm, (4.0, 3.0), 0.6, (4.2, 3.1), max_distance=1.0)
    assert inside is not None and math.hypot(inside[0] - 4.0, inside[1] - 3.0) < cm.resolution


# --- exploration ---------------------------------------------------------------------------------


def two_rooms() -> CostMap:
    """10 x 5 m, a wall at x = 5 with a doorway at y in [2, 3.2], a box in the right room."""
    walls = [Footprint((5.0, 1.0), (0.1, 2.0)), Footprint((5.0, 4.1), (0.1, 1.8)), Footprint((7.5, 2.5), (1.0, 1.0))]
    return build_costmap((0, 0, 10, 5), walls)


@pytest.mark.parametrize("spacing", [1.0, 1.5, 2.5])
def test_exploration_waypoints_cover_the_room_in_a_greedy_tour(spacing) -> None:
    cm, room = two_rooms(), (5.05, 0.0, 10.0, 5.0)
    stops = exploration_waypoints(cm, room, ROBOT, spacing)
    reach = brute_reachable(cm, ROBOT)
    assert len(stops) >= 2
    for x, y in stops:
        assert room[0] <= x <= room[2] and room[1] <= y <= room[3]
        assert cm.is_free((x, y)) and reach[cm.world_to_cell((x, y))]
    assert min(math.dist(a, b) for i, a in enumerate(stops) for b in stops[:i]) >= spacing / 2
    here = ROBOT
    for i, stop in enumerate(stops):  # each stop is the nearest remaining one by path
        d = path_distances(cm, here)
        assert d[cm.world_to_cell(stop)] == pytest.approx(min(d[cm.world_to_cell(s)] for s in stops[i:]))
        here = stop
    rows, cols = np.nonzero(reach)
    xs, ys = cm.cell_to_world(rows, cols)
    inside = (xs >= room[0]) & (xs <= room[2])
    gaps = np.min(
        np.hypot(xs[inside, None] - np.array(stops)[None, :, 0], ys[inside, None] - np.array(stops)[None, :, 1]), axis=1
    )
    assert gaps.max() <= 1.5 * spacing


def test_exploration_of_a_closed_room_is_empty() -> None:
    assert exploration_waypoints(ring_map(), (3.1, 2.1, 4.9, 3.9), ROBOT) == []


# --- approach ------------------------------------------------------------------------------------


@pytest.mark.parametrize("point", [(4.0, 3.0, 0.75), (4.5, 3.2, 0.9), (6.0, 5.0, 0.4)])
def test_approach_pose_is_within_radius_and_shortest(point) -> None:
    cm, radius, margin = box_map(), 1.5, 0.3
    x, y, yaw = approach_pose(cm, point, ROBOT, radius, margin)
    assert math.hypot(math.hypot(x - point[0], y - point[1]), point[2]) < radius - margin
    assert yaw == pytest.approx(math.atan2(point[1] - y, point[0] - x))
    rows, cols = np.indices(cm.shape)
    xs, ys = cm.cell_to_world(rows, cols)
    within = np.hypot(np.hypot(xs - point[0], ys - point[1]), point[2]) < radius - margin
    d = path_distances(cm, ROBOT)
    assert d[cm.world_to_cell((x, y))] == pytest.approx(d[within & ~cm.inflated].min())


def test_approach_pose_with_clearance_stands_that_far_from_every_obstacle() -> None:
    cm, point = box_map(), (4.0, 3.0, 0.75)
    near = approach_pose(cm, point, ROBOT, 1.5, 0.3)
    clear = approach_pose(cm, point, ROBOT, 1.5, 0.3, clearance=0.5)
    assert cm.clearance(near[:2]) < 0.5 <= cm.clearance(clear[:2])
    assert math.hypot(math.hypot(clear[0] - point[0], clear[1] - point[1]), point[2]) < 1.5 - 0.3
    assert approach_pose(cm, point, ROBOT, 1.5, 0.3, clearance=5.0) is None


def test_approach_pose_none_when_unreachable() -> None:
    assert approach_pose(ring_map(), (4.0, 3.0, 0.75), ROBOT, 1.0, 0.3) is None


# --- RSPC ----------------------------------------------------------------------------------------

FURNITURE = {  # key: (category, centre, size)
    1: ("table", (2.0, 4.5), (1.0, 0.6)),
    2: ("table", (4.5, 1.5), (1.2, 0.8)),
    3: ("bar_counter", (4.5, 4.5), (1.5, 0.5)),
    4: ("sofa", (7.2, 3.0), (0.8, 1.6)),  # outside the target room
}
PRIORS = {"support": {"apple": {"table": 0.5, "bar_counter": 0.3, "cabinet": 0.1, "sofa": 0.1}}}
TARGET_ROOM = (0.0, 0.0, 6.0, 6.0)


def furnished() -> tuple[CostMap, FakeMap]:
    cm = build_costmap((0, 0, 8, 6), [Footprint(c, s) for _, c, s in FURNITURE.values()])
    return cm, FakeMap([Observed(k, cat, top(c, s)) for k, (cat, c, s) in FURNITURE.items()])


def test_rspc_related_in_priority_order_then_exploration_then_none() -> None:
    cm, fmap = furnished()
    search = RSPC("apple", TARGET_ROOM, PRIORS, cm)
    search.update(fmap)
    here, reasons, goals = ROBOT, [], []
    for _ in range(100):
        goal = search.next_goal(here)
        if goal is None:
            break
        assert isinstance(goal, Goal) and cm.is_free((goal.x, goal.y))
        reasons.append(goal.reason)
        goals.append(goal)
        here = (goal.x, goal.y)
        search.update(fmap)  # re-observing must not re-open visited objects
    related = ["related:table", "related:table", "related:bar_counter"]
    assert reasons[:3] == related
    expected = calculate_pose(cm, (4.5, 1.5), DELTA["table"], ROBOT)  # table 2 is nearer the robot
    assert goals[0][:3] == pytest.approx(expected)
    stops = exploration_waypoints(cm, TARGET_ROOM, (goals[2].x, goals[2].y))
    assert reasons[3:] == ["explore"] * len(stops) and len(stops) > 0
    assert [g[:2] for g in goals[3:]] == stops
    assert search.next_goal(here) is None


def test_rspc_hands_out_a_newly_seen_related_object_before_exploring_on() -> None:
    cm, fmap = furnished()
    search = RSPC("apple", TARGET_ROOM, PRIORS, cm)
    search.update(FakeMap([]))
    assert search.next_goal(ROBOT).reason == "explore"
    search.update(FakeMap([o for o in fmap.items if o.key == 3]))
    assert search.next_goal(ROBOT).reason == "related:bar_counter"
    assert search.next_goal(ROBOT).reason == "explore"


def test_rspc_unknown_category_lists_known() -> None:
    with pytest.raises(ValueError, match="known: apple"):
        RSPC("drill", TARGET_ROOM, PRIORS, box_map())
