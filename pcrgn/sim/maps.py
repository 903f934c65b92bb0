"""The house's cost map as MRGNC gives it to the agent, and reach distances on it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.ndimage import distance_transform_edt

from pcrgn.sim.costmap import CostMap, Footprint, build_costmap
from pcrgn.sim.house.spec import PlacedFurniture, Rect, Wall

SEARCH_RADIUS = 1.5
"""Arrival counts when the base origin (on the floor) is this close, in 3-D, to the target centre."""

ROBOT_RADIUS = 0.3
COSTMAP_RESOLUTION = 0.05


def house_costmap(bounds: Rect, walls: tuple[Wall, ...], furniture: tuple[PlacedFurniture, ...]) -> CostMap:
    """Walls and floor-standing furniture footprints, inflated by the robot radius."""
    footprints = [Footprint(w.center, w.size) for w in walls]
    for piece in furniture:
        if piece.model.on_wall:
            continue
        x0, y0, x1, y1 = piece.footprint
        footprints.append(Footprint(((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0)))
    xmin, ymin, xmax, ymax = bounds
    pad = 0.2
    return build_costmap((xmin - pad, ymin - pad, xmax + pad, ymax + pad), footprints, COSTMAP_RESOLUTION, ROBOT_RADIUS)


def reach_distance(costmap: CostMap, reachable: np.ndarray) -> Callable[[float, float, float], float]:
    """A function giving, for a point (x, y, z), the 3-D distance from the nearest reachable
    base position (on the floor) to it, up to one cell of rasterisation."""
    to_reachable = distance_transform_edt(~reachable) * costmap.resolution

    def distance(x: float, y: float, z: float) -> float:
        if not costmap.in_bounds((x, y)):
            return float("inf")
        horizontal = float(to_reachable[costmap.world_to_cell((x, y))]) + costmap.resolution
        return float(np.hypot(horizontal, z))

    return distance
