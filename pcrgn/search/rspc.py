"""Robot Search based on the Point Cloud (RSPC, paper Algorithm 1): where to go next.

Before each move the robot visits the highest-priority related object (furniture the target
usually stands on) that has been seen, lies in the target room and is not yet visited, at the
pose `calculate_pose` gives (the paper's CalculatePose). With no such object known it explores
the target room on a coarse grid of stops. Once the target itself is seen, `approach_pose` gives
the pose to declare arrival from.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pcrgn.search.priors import support_prior
from pcrgn.search.related import ObjectMapLike, RelatedObject, related_objects
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.navigation import cell_centres, closest_pose, facing, near_point
from pcrgn.sim.planner import nearest_reachable, path_distances, reachable_mask

Rect = tuple[float, float, float, float]
Pose = tuple[float, float, float]

MAX_VIEW_DISTANCE = 2.5
"""Farthest (m, 2-D) an inspection pose may be from the furniture's centre: beyond it the
top is seen too small and too obliquely to find an object on it."""

EXPLORE_CLEARANCE = 0.5
"""Clearance (m) an exploration stop prefers, so the robot does not look around from against a wall."""


class Goal(NamedTuple):
    """A pose to drive to and why: ``"related:<category>"`` or ``"explore"``."""

    x: float
    y: float
    yaw: float
    reason: str


def next_related(
    related: Sequence[RelatedObject], room_bounds: Rect, robot_xy: Sequence[float] | None = None
) -> RelatedObject | None:
    """Algorithm 1, line 4: the unvisited, seen related object in the room with the highest P.

    "In the room" means its cloud's centroid lies in ``room_bounds``; ties in P go to the one
    whose centroid is nearest to ``robot_xy`` (when given).
    """
    xmin, ymin, xmax, ymax = room_bounds
    best, best_key = None, None
    for r in related:
        centre = r.centroid
        if r.visited or centre is None or not (xmin <= centre[0] <= xmax and ymin <= centre[1] <= ymax):
            continue
        distance = 0.0 if robot_xy is None else math.hypot(centre[0] - robot_xy[0], centre[1] - robot_xy[1])
        key = (-r.priority, distance)
        if best_key is None or key < best_key:
            best, best_key = r, key
    return best


def calculate_pose(
    costmap: CostMap,
    target_xy: Sequence[float],
    delta: float,
    robot_xy: Sequence[float],
    max_distance: float = MAX_VIEW_DISTANCE,
) -> Pose | None:
    """The paper's CalculatePose: the pose nearest the target whose delta-neighbourhood is free.

    Precisely: among cells reachable from ``robot_xy`` (free on the inflated map, same component)
    whose clearance (distance from the cell centre to the nearest occupied cell centre,
    `CostMap.distance_field`, not inflated) is >= ``delta``, the one whose centre is nearest
    (2-D) to ``target_xy``; exact ties go to the shorter path from the robot. None when no such
    cell lies within ``max_distance`` of the target. The yaw faces the target. Raises
    `UnreachableGoal` when the robot itself is not on a free cell.
    """
    reachable = reachable_mask(costmap, robot_xy)
    xs, ys = cell_centres(costmap)
    dist = np.hypot(xs - target_xy[0], ys - target_xy[1])
    ok = reachable & (costmap.distance_field >= delta - 1e-9) & (dist <= max_distance)
    dist = np.where(ok, dist, np.inf)
    nearest = float(dist.min())
    if not math.isfinite(nearest):
        return None
    ties = dist <= nearest + 1e-9
    if ties.sum() > 1:
        paths = np.where(ties, path_distances(costmap, robot_xy), np.inf)
        ties = paths <= paths.min()
    row, col = np.argwhere(ties)[0]
    x, y = float(xs[row, col]), float(ys[row, col])
    return x, y, facing((x, y), target_xy)


def exploration_waypoints(
    costmap: CostMap, room_bounds: Rect, robot_xy: Sequence[float], spacing: float = 1.5
) -> list[tuple[float, float]]:
    """Stops that cover the room: where the agent halts and looks around when no clue is known.

    The room is split into an even grid of at most ``spacing`` x ``spacing`` blocks; each block
    contributes the reachable free cell in the room nearest its centre (within ``spacing / 2``),
    preferring cells with clearance >= `EXPLORE_CLEARANCE` (a view not blocked by the nearest obstacle),
    dropping any stop closer than ``spacing / 2`` to an earlier one. They are ordered as a greedy
    nearest-neighbour tour by path length, starting from ``robot_xy``.
    """
    if not spacing > 0:
        raise ValueError(f"spacing must be > 0, got {spacing!r}")
    xmin, ymin, xmax, ymax = room_bounds
    xs, ys = cell_centres(costmap)
    in_room = (xs >= xmin) & (xs <= xmax) & (ys >= ymin) & (ys <= ymax)
    allowed = reachable_mask(costmap, robot_xy) & in_room
    roomy = allowed & (costmap.distance_field >= EXPLORE_CLEARANCE)
    stops: list[tuple[float, float]] = []
    for cy in _block_centres(ymin, ymax, spacing):
        for cx in _block_centres(xmin, xmax, spacing):
            stop = nearest_reachable(costmap, roomy, (cx, cy), spacing / 2)
            stop = stop or nearest_reachable(costmap, allowed, (cx, cy), spacing / 2)
            if stop is not None and all(math.dist(stop, s) >= spacing / 2 for s in stops):
                stops.append(stop)
    return _greedy_tour(costmap, stops, robot_xy)


def approach_pose(
    costmap: CostMap,
    target_point: Sequence[float],
    robot_xy: Sequence[float],
    radius: float = 1.5,
    margin: float = 0.3,
    clearance: float = 0.0,
) -> Pose | None:
    """Once the target is seen: the reachable pose with the shortest path from ``robot_xy`` whose
    3-D distance (base on the floor, z = 0) to ``target_point`` is < ``radius - margin``, facing it.

    ``margin`` keeps the pose safely inside the arrival radius despite the target cloud's error.
    ``clearance`` (m) keeps the base centre at least that far from every obstacle cell (an arm folded
    in front of the base then stays out from under a table top). None when no such pose is reachable.
    """
    point = np.asarray(target_point, dtype=np.float64)
    if point.shape != (3,):
        raise ValueError(f"target_point must be (x, y, z), got shape {point.shape}")
    accept = near_point(costmap, point, radius - margin)
    if clearance > 0.0:
        accept &= costmap.distance_field >= clearance
    xy = closest_pose(costmap, tuple(robot_xy), accept)
    if xy is None:
        return None
    return xy[0], xy[1], facing(xy, point)


class RSPC:
    """Algorithm 1 as a state machine: `update` with the object map, then ask `next_goal`."""

    def __init__(
        self,
        target_category: str,
        target_room_bounds: Rect,
        priors: dict,
        costmap: CostMap,
        spacing: float = 1.5,
        max_distance: float = MAX_VIEW_DISTANCE,
    ):
        support_prior(priors, target_category)  # an unknown category fails here, listing the known ones
        self.target_category = target_category
        self.room_bounds = tuple(float(v) for v in target_room_bounds)
        self.priors = priors
        self.costmap = costmap
        self.spacing = spacing
        self.max_distance = max_distance
        self.related: list[RelatedObject] = []
        self._waypoints: list[tuple[float, float]] | None = None

    def update(self, object_map: ObjectMapLike) -> None:
        """Algorithm 1, line 3: refresh the related objects' clouds (visited flags kept by key)."""
        self.related = related_objects(self.target_category, self.priors, object_map, self.related)

    def next_goal(self, robot_xy: Sequence[float]) -> Goal | None:
        """The next pose to visit: a related object (marked visited as it is handed out), else the
        nearest (by path) unused exploration stop; None when both are exhausted.

        Related objects with no valid inspection pose are marked visited and skipped. The
        exploration stops are computed on first need, from the robot's position then.
        """
        while (r := next_related(self.related, self.room_bounds, robot_xy)) is not None:
            r.visited = True
            pose = calculate_pose(self.costmap, r.centroid[:2], r.delta, robot_xy, self.max_distance)
            if pose is not None:
                return Goal(*pose, f"related:{r.category}")
        if self._waypoints is None:
            self._waypoints = exploration_waypoints(self.costmap, self.room_bounds, robot_xy, self.spacing)
        if not self._waypoints:
            return None
        distances = path_distances(self.costmap, robot_xy)
        costs = [distances[self.costmap.world_to_cell(w)] for w in self._waypoints]
        x, y = self._waypoints.pop(int(np.argmin(costs)))
        xmin, ymin, xmax, ymax = self.room_bounds
        centre = ((xmin + xmax) / 2, (ymin + ymax) / 2)
        yaw = facing((x, y), centre) if math.dist((x, y), centre) > 1e-6 else 0.0
        return Goal(x, y, yaw, "explore")


def _block_centres(low: float, high: float, spacing: float) -> np.ndarray:
    """Centres of the fewest equal blocks, each at most ``spacing`` long, that tile [low, high]."""
    count = max(1, math.ceil((high - low) / spacing - 1e-9))
    return low + (np.arange(count) + 0.5) * (high - low) / count


def _greedy_tour(
    costmap: CostMap, stops: list[tuple[float, float]], start_xy: Sequence[float]
) -> list[tuple[float, float]]:
    """Order stops by repeatedly going to the nearest (by path length) remaining one."""
    remaining, tour, here = list(stops), [], tuple(start_xy)
    while remaining:
        distances = path_distances(costmap, here)
        costs = [distances[costmap.world_to_cell(s)] for s in remaining]
        here = remaining.pop(int(np.argmin(costs)))
        tour.append(here)
    return tour
