"""Room layout: four rooms on a 2x2 grid of varied size, walls, and doorways between them.

The house is cut once along x and then, independently in each column, along y, so the two
columns' rooms differ in depth and the interior walls do not line up. Every pair of rooms that
shares a wall gets a doorway; one of the four may be left out, which still keeps every room
connected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcrgn.sim.house.spec import ROOM_TYPES, WALL_THICKNESS, Doorway, Rect, Room, Wall

DOOR_MARGIN = 0.4
"""Minimum wall left on either side of a doorway (m)."""


@dataclass(frozen=True)
class Layout:
    bounds: Rect
    rooms: tuple[Room, ...]
    walls: tuple[Wall, ...]
    doorways: tuple[Doorway, ...]


def make_layout(rng: np.random.Generator) -> Layout:
    """A random four-room layout, with room types permuted over the grid cells."""
    width, depth = rng.uniform(8.5, 11.5), rng.uniform(7.5, 10.0)
    split_x = width * rng.uniform(0.42, 0.58)
    split_left, split_right = depth * rng.uniform(0.4, 0.6), depth * rng.uniform(0.4, 0.6)
    cells = {
        "left_bottom": (0.0, 0.0, split_x, split_left),
        "left_top": (0.0, split_left, split_x, depth),
        "right_bottom": (split_x, 0.0, width, split_right),
        "right_top": (split_x, split_right, width, depth),
    }
    names = dict(zip(cells, rng.permutation(ROOM_TYPES).tolist()))
    half = WALL_THICKNESS / 2
    rooms = tuple(
        Room(names[cell], (x0 + half, y0 + half, x1 - half, y1 - half)) for cell, (x0, y0, x1, y1) in cells.items()
    )

    # Doorways: (wall axis, fixed coordinate, span along the wall, the two cells).
    candidates = [
        ("y", split_x, (0.0, min(split_left, split_right)), ("left_bottom", "right_bottom")),
        ("y", split_x, (max(split_left, split_right), depth), ("left_top", "right_top")),
        ("x", split_left, (0.0, split_x), ("left_bottom", "left_top")),
        ("x", split_right, (split_x, width), ("right_bottom", "right_top")),
    ]
    dropped = int(rng.integers(0, 4)) if rng.random() < 0.5 else -1
    doorways = []
    for index, (axis, fixed, (lo, hi), pair) in enumerate(candidates):
        if index == dropped:
            continue
        door = rng.uniform(0.95, 1.15)
        along = rng.uniform(lo + DOOR_MARGIN + half + door / 2, hi - DOOR_MARGIN - half - door / 2)
        center = (fixed, along) if axis == "y" else (along, fixed)
        doorways.append(Doorway(center, door, axis, (names[pair[0]], names[pair[1]])))

    walls = _outer_walls(width, depth)
    walls += _wall_line("y", split_x, 0.0, depth, [d for d in doorways if d.wall_axis == "y"])
    walls += _wall_line(
        "x", split_left, 0.0, split_x, [d for d in doorways if d.wall_axis == "x" and d.center[0] < split_x]
    )
    walls += _wall_line(
        "x", split_right, split_x, width, [d for d in doorways if d.wall_axis == "x" and d.center[0] > split_x]
    )
    return Layout((0.0, 0.0, width, depth), rooms, tuple(walls), tuple(doorways))


def _outer_walls(width: float, depth: float) -> list[Wall]:
    t = WALL_THICKNESS
    return [
        Wall((width / 2, 0.0), (width + t, t)),
        Wall((width / 2, depth), (width + t, t)),
        Wall((0.0, depth / 2), (t, depth + t)),
        Wall((width, depth / 2), (t, depth + t)),
    ]


def _wall_line(axis: str, fixed: float, lo: float, hi: float, doors: list[Doorway]) -> list[Wall]:
    """Wall boxes along one line from lo to hi, with a gap at each doorway.

    `axis` is the direction the wall runs in: "y" is a wall at x = fixed.
    """
    coordinate = 1 if axis == "y" else 0
    gaps = sorted((d.center[coordinate] - d.width / 2, d.center[coordinate] + d.width / 2) for d in doors)
    walls, start = [], lo
    for gap_lo, gap_hi in gaps + [(hi, hi)]:
        if gap_lo - start > 1e-6:
            middle, length = (start + gap_lo) / 2, gap_lo - start
            if axis == "y":
                walls.append(Wall((fixed, middle), (WALL_THICKNESS, length)))
            else:
                walls.append(Wall((middle, fixed), (length, WALL_THICKNESS)))
        start = gap_hi
    return walls
