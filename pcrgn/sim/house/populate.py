"""Object placement: a category, a room by its room prior, a surface by its furniture prior, a free spot.

Each object stands upright in its rest pose at a random yaw, at least `SPACING` from its
neighbours on the same surface and inside the surface by its own radius, and only where the
robot can stand within the search distance of it (checked on the house's cost map).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pcrgn.sim.assets.objects import CATEGORIES, make_object
from pcrgn.sim.house.priors import FALLBACK_WEIGHT, FURNITURE_PRIOR, ROOM_PRIOR
from pcrgn.sim.house.spec import ObjectPlacement, PlacedFurniture, Room, SupportSurface

SPACING = 0.04
"""Free gap between two objects on one surface (m)."""

EDGE_MARGIN = 0.03
"""How far inside a surface's edge an object's footprint stays (m)."""

DROP = 0.002
"""Objects start this far above their surface and settle onto it (m)."""

OBJECTS_PER_HOUSE = (18, 28)

Reachable = Callable[[float, float, float], bool]
"""Whether the robot can stand within the search distance of the point (x, y, z)."""


def populate_house(
    rooms: tuple[Room, ...],
    furniture: tuple[PlacedFurniture, ...],
    surfaces: list[SupportSurface],
    reachable: Reachable,
    rng: np.random.Generator,
) -> list[ObjectPlacement]:
    """The house's objects: each a uniformly drawn category, put in a room drawn from that
    category's room prior, on a surface drawn from its furniture prior."""
    taken: dict[tuple[int, int], list[tuple[float, float, float]]] = {}
    placements = []
    for _ in range(int(rng.integers(OBJECTS_PER_HOUSE[0], OBJECTS_PER_HOUSE[1] + 1))):
        category = CATEGORIES[int(rng.integers(len(CATEGORIES)))]
        prior = ROOM_PRIOR[category]
        weights = np.array([prior[room.name] for room in rooms])
        room = rooms[int(rng.choice(len(rooms), p=weights / weights.sum()))]
        in_room = [s for s in surfaces if furniture[s.furniture_index].room == room.name]
        seed = int(rng.integers(0, 2**31 - 1))
        placement = _place_object(category, seed, room, furniture, in_room, reachable, rng, taken)
        if placement is not None:
            placements.append(placement)
    return placements


def _place_object(category, seed, room, furniture, surfaces, reachable, rng, taken) -> ObjectPlacement | None:
    model = make_object(category, seed)
    radius = float(np.hypot(model.extents[0], model.extents[1]) / 2)
    fits = [s for s in surfaces if s.clear_height > model.extents[2] + 0.03 and _room_for(s, radius)]
    if not fits:
        return None
    prior = FURNITURE_PRIOR[category]
    weights = np.array([prior.get(furniture[s.furniture_index].category, FALLBACK_WEIGHT) * s.area for s in fits])
    surface = fits[int(rng.choice(len(fits), p=weights / weights.sum()))]
    key = (surface.furniture_index, surface.surface_index)
    discs = taken.setdefault(key, [])
    x0, y0, x1, y1 = surface.rect
    lo = radius + EDGE_MARGIN
    z = surface.height - model.bottom_z + DROP
    for _ in range(20):
        x, y = rng.uniform(x0 + lo, x1 - lo), rng.uniform(y0 + lo, y1 - lo)
        if any(np.hypot(x - dx, y - dy) < radius + dr + SPACING for dx, dy, dr in discs):
            continue
        if not reachable(x, y, z):
            continue
        discs.append((x, y, radius))
        return ObjectPlacement(
            category,
            seed,
            room.name,
            surface.furniture_index,
            surface.surface_index,
            (float(x), float(y), float(z)),
            float(rng.uniform(-np.pi, np.pi)),
        )
    return None


def _room_for(surface: SupportSurface, radius: float) -> bool:
    x0, y0, x1, y1 = surface.rect
    return min(x1 - x0, y1 - y0) > 2 * (radius + EDGE_MARGIN)
