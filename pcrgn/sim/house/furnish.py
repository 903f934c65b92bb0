"""Furniture placement by room type, without overlap, keeping walkways and doorways free.

Wall pieces (beds, counters, cabinets, shelves, sofas, ...) stand flush against a wall with
their back to it; tables stand free with chairs around them. Every footprint keeps
`WALKWAY` metres from every other one on its open sides, so the robot (0.6 m wide) can pass
between any two pieces, and nothing stands in front of a doorway.
"""

from __future__ import annotations

import numpy as np

from pcrgn.sim.assets.furniture import make_furniture
from pcrgn.sim.house.spec import Doorway, PlacedFurniture, Rect, Room

WALKWAY = 0.75
"""Clear floor kept between furniture pieces (m): the robot's diameter plus a margin."""

DOOR_CLEARANCE = 1.1
"""How far in front of a doorway, on both sides, the floor stays clear (m)."""

WALL_GAP = 0.02
"""Gap between a wall piece's back and the wall (m)."""

ROOM_CONTENTS: dict[str, tuple[tuple[str, int, int], ...]] = {
    "kitchen": (
        ("bar_counter", 1, 2),
        ("table", 1, 1),
        ("cabinet", 1, 2),
        ("shelf", 0, 1),
        ("potted_plant", 0, 1),
        ("painting", 0, 1),
    ),
    "bedroom": (
        ("bed", 1, 1),
        ("cabinet", 1, 2),
        ("table", 1, 1),
        ("shelf", 0, 1),
        ("floor_lamp", 0, 1),
        ("painting", 0, 2),
    ),
    "living_room": (
        ("sofa", 1, 1),
        ("table", 1, 1),
        ("cabinet", 0, 1),
        ("shelf", 0, 1),
        ("armchair", 0, 2),
        ("floor_lamp", 0, 1),
        ("potted_plant", 0, 1),
        ("painting", 0, 2),
    ),
    "parlor": (
        ("table", 1, 2),
        ("sofa", 0, 1),
        ("armchair", 1, 2),
        ("cabinet", 0, 1),
        ("flowers", 0, 1),
        ("potted_plant", 0, 1),
        ("painting", 0, 2),
    ),
}
"""Per room type: (furniture category, fewest, most). Every room has a table, so any room can
be the placement goal."""

TRIES = 40


def furnish_room(room: Room, doorways: tuple[Doorway, ...], rng: np.random.Generator) -> list[PlacedFurniture] | None:
    """Place the furniture of one room, the required pieces first.

    An optional piece with no valid spot after TRIES is left out; a required one (fewest >= 1)
    that finds none makes the whole room fail (None), and the caller furnishes again.
    """
    placed: list[PlacedFurniture] = []
    keep_out = [_door_zone(door) for door in doorways if room.name in door.rooms]
    contents = ROOM_CONTENTS[room.name]
    counts = [int(rng.integers(fewest, most + 1)) for _, fewest, most in contents]
    required = [(category, fewest) for category, fewest, _ in contents]
    optional = [(category, count - fewest) for (category, fewest, _), count in zip(contents, counts)]
    for must, batch in ((True, required), (False, optional)):
        for category, count in batch:
            for _ in range(count):
                piece = _place_one(category, room, placed, keep_out, rng)
                if piece is None and must:
                    return None
                placed.extend(piece or [])
    return placed


def _place_one(
    category: str, room: Room, placed: list[PlacedFurniture], keep_out: list[Rect], rng: np.random.Generator
) -> list[PlacedFurniture] | None:
    model = make_furniture(category, rng)
    for _ in range(TRIES):
        if model.on_wall:
            piece = _against_wall(model, room, rng, gap=0.0)
            hung = [p.footprint for p in placed if p.model.on_wall]
            if not _overlaps_any(piece.footprint, hung + keep_out, 0.2):
                return [piece]
            continue
        if model.against_wall or rng.random() < 0.3:
            piece = _against_wall(model, room, rng, gap=WALL_GAP)
            group = [piece]
        else:
            piece = _free_standing(model, room, rng)
            if piece is None:
                continue
            group = [piece] + _chairs_around(piece, rng)
        if all(_fits(p, room, placed, keep_out) for p in group):
            return group
    return None


def _against_wall(model, room: Room, rng: np.random.Generator, gap: float) -> PlacedFurniture:
    """A pose flush against one of the room's four walls, back to the wall."""
    xmin, ymin, xmax, ymax = room.bounds
    sx, sy = model.footprint
    side = int(rng.integers(0, 4))
    # Quarter turns that point local +y (the back) at the chosen wall: 0 +y, 1 -x, 2 -y, 3 +x.
    turns = side
    wx, wy = (sx, sy) if turns % 2 == 0 else (sy, sx)
    if side == 0:
        pos = (rng.uniform(xmin + wx / 2, max(xmin + wx / 2, xmax - wx / 2)), ymax - wy / 2 - gap)
    elif side == 2:
        pos = (rng.uniform(xmin + wx / 2, max(xmin + wx / 2, xmax - wx / 2)), ymin + wy / 2 + gap)
    elif side == 1:
        pos = (xmin + wx / 2 + gap, rng.uniform(ymin + wy / 2, max(ymin + wy / 2, ymax - wy / 2)))
    else:
        pos = (xmax - wx / 2 - gap, rng.uniform(ymin + wy / 2, max(ymin + wy / 2, ymax - wy / 2)))
    return PlacedFurniture(model, room.name, (float(pos[0]), float(pos[1])), turns)


def _free_standing(model, room: Room, rng: np.random.Generator) -> PlacedFurniture | None:
    """A pose away from the walls, keeping a walkway and room for chairs all around."""
    xmin, ymin, xmax, ymax = room.bounds
    turns = int(rng.integers(0, 2))
    sx, sy = model.footprint if turns == 0 else model.footprint[::-1]
    margin = WALKWAY + 0.45
    lo_x, hi_x = xmin + sx / 2 + margin, xmax - sx / 2 - margin
    lo_y, hi_y = ymin + sy / 2 + margin, ymax - sy / 2 - margin
    if lo_x > hi_x or lo_y > hi_y:
        return None
    return PlacedFurniture(model, room.name, (float(rng.uniform(lo_x, hi_x)), float(rng.uniform(lo_y, hi_y))), turns)


def _chairs_around(table: PlacedFurniture, rng: np.random.Generator) -> list[PlacedFurniture]:
    """One to four chairs at a free-standing table's long sides, facing it, half tucked in."""
    chairs = []
    sx, sy = table.model.footprint
    for side in rng.permutation(4)[: int(rng.integers(1, 5))]:
        chair = make_furniture("chair", rng)
        c = chair.footprint[0]
        offset = {
            0: (0.0, -sy / 2 - c / 2 + 0.12),
            1: (0.0, sy / 2 + c / 2 - 0.12),
            2: (-sx / 2 - c / 2 + 0.12, 0.0),
            3: (sx / 2 + c / 2 - 0.12, 0.0),
        }[int(side)]
        # The chair's back (+y local) faces away from the table.
        turns = {0: 2, 1: 0, 2: 1, 3: 3}[int(side)]
        chairs.append(PlacedFurniture(chair, table.room, table.to_world(*offset), (table.quarter_turns + turns) % 4))
    return chairs


def _fits(piece: PlacedFurniture, room: Room, placed: list[PlacedFurniture], keep_out: list[Rect]) -> bool:
    x0, y0, x1, y1 = piece.footprint
    rx0, ry0, rx1, ry1 = room.bounds
    if x0 < rx0 - 1e-9 or y0 < ry0 - 1e-9 or x1 > rx1 + 1e-9 or y1 > ry1 + 1e-9:
        return False
    if _overlaps_any(piece.footprint, keep_out, 0.0):
        return False
    return not _overlaps_any(piece.footprint, [p.footprint for p in placed if not p.model.on_wall], WALKWAY)


def _overlaps_any(rect: Rect, others: list[Rect], clearance: float) -> bool:
    """Whether `rect`, grown by `clearance` on every side, overlaps any of `others`."""
    x0, y0, x1, y1 = rect
    for a0, b0, a1, b1 in others:
        if x0 - clearance < a1 and a0 < x1 + clearance and y0 - clearance < b1 and b0 < y1 + clearance:
            return True
    return False


def _door_zone(door: Doorway) -> Rect:
    """The floor in front of a doorway, on both sides, that furniture must leave clear."""
    cx, cy = door.center
    half = door.width / 2 + 0.3
    if door.wall_axis == "y":  # a wall at x = cx: the door is passed along x
        return (cx - DOOR_CLEARANCE, cy - half, cx + DOOR_CLEARANCE, cy + half)
    return (cx - half, cy - DOOR_CLEARANCE, cx + half, cy + DOOR_CLEARANCE)
