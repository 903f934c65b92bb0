"""`house(seed)`: layout, then furniture, then objects, all from one seeded random stream.

A furnished house that lacks a required piece, or whose rooms the robot cannot all reach
(furniture closing a passage), is furnished again from the same stream; a layout that fails
FURNISH_ATTEMPTS times is drawn anew. The result stays a pure function of the seed.
"""

from __future__ import annotations

import numpy as np

from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house.furnish import furnish_room
from pcrgn.sim.house.layout import make_layout
from pcrgn.sim.house.populate import populate_house
from pcrgn.sim.house.spec import HouseSpec
from pcrgn.sim.maps import SEARCH_RADIUS, house_costmap, reach_distance
from pcrgn.sim.planner import reachable_mask

FURNISH_ATTEMPTS = 8
LAYOUT_ATTEMPTS = 10
REACH_MARGIN = 0.1
"""Objects are placed only where the robot can stand this much closer than SEARCH_RADIUS."""


def validate_seed(seed: object, name: str = "seed") -> int:
    """A scene or episode seed must be a non-negative integer; anything else is refused."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {seed!r}")
    return int(seed)


def house(seed: int) -> HouseSpec:
    """The house of `seed`: four rooms, furniture by room type, objects on support surfaces."""
    seed = validate_seed(seed)
    rng = np.random.default_rng([seed, 0x40C5E])
    for _ in range(LAYOUT_ATTEMPTS * FURNISH_ATTEMPTS):
        if _ % FURNISH_ATTEMPTS == 0:
            layout = make_layout(rng)
        rooms = [furnish_room(room, layout.doorways, rng) for room in layout.rooms]
        if any(pieces is None for pieces in rooms):
            continue
        furniture = tuple(p for pieces in rooms for p in pieces)
        costmap = house_costmap(layout.bounds, layout.walls, furniture)
        reachable = _connected_floor(costmap, layout)
        if reachable is not None:
            break
    else:
        raise RuntimeError(f"house {seed}: no layout and furnishing left every room reachable")

    distance = reach_distance(costmap, reachable)

    def can_reach(x: float, y: float, z: float) -> bool:
        return distance(x, y, z) < SEARCH_RADIUS - REACH_MARGIN

    spec = HouseSpec(seed, layout.bounds, layout.rooms, layout.walls, layout.doorways, furniture, ())
    objects = tuple(populate_house(layout.rooms, furniture, spec.support_surfaces(), can_reach, rng))
    return HouseSpec(seed, layout.bounds, layout.rooms, layout.walls, layout.doorways, furniture, objects)


def _connected_floor(costmap: CostMap, layout) -> np.ndarray | None:
    """The free floor reachable from the first doorway, if it spans every doorway and room."""
    start = layout.doorways[0].center
    if not costmap.is_free(start):
        return None
    reachable = reachable_mask(costmap, start)
    for door in layout.doorways:
        if not costmap.is_free(door.center) or not reachable[costmap.world_to_cell(door.center)]:
            return None
    for room in layout.rooms:
        xmin, ymin, xmax, ymax = room.bounds
        (r0, c0), (r1, c1) = costmap.world_to_cell((xmin, ymin)), costmap.world_to_cell((xmax, ymax))
        if reachable[r0 : r1 + 1, c0 : c1 + 1].sum() * costmap.resolution**2 < 2.0:
            return None
    return reachable
