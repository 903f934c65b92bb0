"""Navigation helpers shared by agents: the cheapest reachable pose that satisfies a condition."""

from __future__ import annotations

import numpy as np

from pcrgn.sim.costmap import CostMap
from pcrgn.sim.planner import path_distances


def closest_pose(costmap: CostMap, start_xy: tuple[float, float], accept: np.ndarray) -> tuple[float, float] | None:
    """The free cell, among those where `accept` (H, W) holds, with the shortest path from the
    start; None when no accepted cell is reachable."""
    distances = np.where(accept & ~costmap.inflated, path_distances(costmap, start_xy), np.inf)
    best = int(np.argmin(distances))
    row, col = divmod(best, costmap.shape[1])
    if not np.isfinite(distances[row, col]):
        return None
    x, y = costmap.cell_to_world(row, col)
    return float(x), float(y)


def cell_centres(costmap: CostMap) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) world x and y of every cell centre."""
    rows, cols = np.indices(costmap.shape)
    return costmap.cell_to_world(rows, cols)


def near_point(costmap: CostMap, point: np.ndarray, radius: float) -> np.ndarray:
    """Cells whose 3-D distance from a base on the floor to `point` is below `radius`."""
    xs, ys = cell_centres(costmap)
    return np.hypot(np.hypot(xs - point[0], ys - point[1]), point[2]) < radius


def near_rectangle(costmap: CostMap, rect: tuple[float, float, float, float], radius: float) -> np.ndarray:
    """Cells within 2-D distance `radius` of an axis-aligned rectangle."""
    xs, ys = cell_centres(costmap)
    x0, y0, x1, y1 = rect
    dx = np.maximum(np.maximum(x0 - xs, 0.0), xs - x1)
    dy = np.maximum(np.maximum(y0 - ys, 0.0), ys - y1)
    return np.hypot(dx, dy) < radius


def facing(from_xy: tuple[float, float], to_xy) -> float:
    """The yaw that looks from one point towards another."""
    return float(np.arctan2(to_xy[1] - from_xy[1], to_xy[0] - from_xy[0]))
