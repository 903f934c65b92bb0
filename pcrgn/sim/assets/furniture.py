"""Procedural furniture: static boxes, a floor footprint, and the surfaces objects stand on.

Every piece is built in its own frame: footprint centred on the origin, floor at z = 0, its
back towards +y (the side that goes against a wall) and its front towards -y. Sizes are
real-world ranges, varied per instance from the house generator's random stream.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

FURNITURE_CATEGORIES = (
    "table",
    "bar_counter",
    "cabinet",
    "shelf",
    "bed",
    "sofa",
    "armchair",
    "chair",
    "potted_plant",
    "floor_lamp",
    "flowers",
    "painting",
)
"""The furniture classes of MRGNC (walls aside), plus shelves as a support-surface class."""

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the furniture frame: centre, half-sizes, colour."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    rgba: RGBA


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle objects may stand on, in the furniture frame.

    `clear_height` is the free space above it (the next shelf board), inf when open.
    """

    center: tuple[float, float]
    size: tuple[float, float]
    height: float
    clear_height: float = float("inf")


@dataclass(frozen=True)
class FurnitureModel:
    """One furniture instance in its own frame."""

    category: str
    footprint: tuple[float, float]
    boxes: tuple[Box, ...]
    surfaces: tuple[Surface, ...] = ()
    against_wall: bool = True
    on_wall: bool = False
    """Hung on a wall (a painting): it has no floor footprint."""


def _shade(rng: np.random.Generator, base: tuple[float, float, float], spread: float = 0.08) -> RGBA:
    """A colour near `base`, varied per instance."""
    rgb = np.clip(np.asarray(base) + rng.uniform(-spread, spread, 3), 0.0, 1.0)
    return (float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0)


def _box(x: float, y: float, z: float, hx: float, hy: float, hz: float, rgba: RGBA) -> Box:
    return Box((x, y, z), (hx, hy, hz), rgba)


def _legs(sx: float, sy: float, top: float, leg: float, rgba: RGBA) -> list[Box]:
    """Four square legs under a top of size sx x sy whose underside is at `top`."""
    hx, hy, h = sx / 2 - leg, sy / 2 - leg, leg / 2
    return [_box(x, y, top / 2, h, h, top / 2, rgba) for x in (-hx, hx) for y in (-hy, hy)]


def table(rng: np.random.Generator) -> FurnitureModel:
    """A four-legged table; also desks and coffee tables by size."""
    sx, sy = rng.uniform(0.9, 1.5), rng.uniform(0.65, 0.9)
    height = rng.uniform(0.70, 0.78)
    wood = _shade(rng, (0.55, 0.38, 0.22))
    slab = 0.04
    boxes = [_box(0, 0, height - slab / 2, sx / 2, sy / 2, slab / 2, wood)]
    boxes += _legs(sx, sy, height - slab, 0.05, wood)
    surface = Surface((0.0, 0.0), (sx, sy), height)
    return FurnitureModel("table", (sx, sy), tuple(boxes), (surface,), against_wall=False)


def bar_counter(rng: np.random.Generator) -> FurnitureModel:
    """A solid kitchen counter with a slightly overhanging top."""
    sx, sy, height = rng.uniform(1.2, 2.0), rng.uniform(0.55, 0.65), rng.uniform(0.88, 0.95)
    body, top = _shade(rng, (0.85, 0.85, 0.8)), _shade(rng, (0.3, 0.3, 0.32))
    boxes = (
        _box(0, 0.02, (height - 0.04) / 2, sx / 2 - 0.02, sy / 2 - 0.02, (height - 0.04) / 2, body),
        _box(0, 0, height - 0.02, sx / 2, sy / 2, 0.02, top),
    )
    return FurnitureModel("bar_counter", (sx, sy), boxes, (Surface((0.0, 0.0), (sx, sy), height),))


def cabinet(rng: np.random.Generator) -> FurnitureModel:
    """A closed cabinet or nightstand: a box with a top surface."""
    sx, sy, height = rng.uniform(0.45, 1.0), rng.uniform(0.4, 0.5), rng.uniform(0.5, 0.85)
    body = _shade(rng, (0.7, 0.6, 0.45))
    boxes = (_box(0, 0, height / 2, sx / 2, sy / 2, height / 2, body),)
    return FurnitureModel("cabinet", (sx, sy), boxes, (Surface((0.0, 0.0), (sx, sy), height),))


def shelf(rng: np.random.Generator) -> FurnitureModel:
    """An open shelf unit: two sides, a back, and boards at two or three levels."""
    sx, sy = rng.uniform(0.7, 1.0), rng.uniform(0.35, 0.42)
    levels = int(rng.integers(2, 4))
    gap = rng.uniform(0.38, 0.45)
    board, side = 0.03, 0.03
    height = levels * gap + board
    wood = _shade(rng, (0.6, 0.45, 0.3))
    boxes = [
        _box(-sx / 2 + side / 2, 0, height / 2, side / 2, sy / 2, height / 2, wood),
        _box(sx / 2 - side / 2, 0, height / 2, side / 2, sy / 2, height / 2, wood),
        _box(0, sy / 2 - 0.01, height / 2, sx / 2, 0.01, height / 2, wood),
    ]
    surfaces = []
    inner = (sx - 2 * side, sy - 0.02)
    for level in range(levels + 1):
        z = level * gap + board
        boxes.append(_box(0, 0, z - board / 2, sx / 2 - side, sy / 2, board / 2, wood))
        if level > 0:
            clear = gap - board if level < levels else float("inf")
            surfaces.append(Surface((0.0, -0.01), inner, z, clear))
    return FurnitureModel("shelf", (sx, sy), tuple(boxes), tuple(surfaces))


def bed(rng: np.random.Generator) -> FurnitureModel:
    """A bed: frame, mattress (a support surface) and headboard against the wall."""
    sx, sy = rng.uniform(1.4, 1.8), rng.uniform(1.95, 2.1)
    top = rng.uniform(0.5, 0.58)
    frame, sheet = _shade(rng, (0.45, 0.3, 0.2)), _shade(rng, (0.85, 0.85, 0.92), 0.1)
    boxes = (
        _box(0, 0, 0.15, sx / 2, sy / 2, 0.15, frame),
        _box(0, -0.03, (0.3 + top) / 2, sx / 2 - 0.02, sy / 2 - 0.05, (top - 0.3) / 2, sheet),
        _box(0, sy / 2 - 0.03, 0.5, sx / 2, 0.03, 0.5, frame),
    )
    surface = Surface((0.0, -0.15), (sx - 0.1, sy - 0.5), top)
    return FurnitureModel("bed", (sx, sy), boxes, (surface,))


def sofa(rng: np.random.Generator) -> FurnitureModel:
    """A sofa: seat (a support surface), back and arms."""
    sx, sy = rng.uniform(1.7, 2.3), rng.uniform(0.8, 0.95)
    seat = rng.uniform(0.42, 0.48)
    cloth = _shade(rng, (0.35, 0.4, 0.55), 0.15)
    arm, back = 0.18, 0.2
    boxes = (
        _box(0, -back / 2, seat / 2, sx / 2 - arm, (sy - back) / 2, seat / 2, cloth),
        _box(0, sy / 2 - back / 2, 0.42, sx / 2, back / 2, 0.42, cloth),
        _box(-sx / 2 + arm / 2, -back / 2, 0.3, arm / 2, (sy - back) / 2, 0.3, cloth),
        _box(sx / 2 - arm / 2, -back / 2, 0.3, arm / 2, (sy - back) / 2, 0.3, cloth),
    )
    surface = Surface((0.0, -back / 2), (sx - 2 * arm, sy - back), seat)
    return FurnitureModel("sofa", (sx, sy), boxes, (surface,))


def armchair(rng: np.random.Generator) -> FurnitureModel:
    """A single-seat armchair; too small to hold objects."""
    s = rng.uniform(0.75, 0.9)
    cloth = _shade(rng, (0.55, 0.3, 0.25), 0.15)
    boxes = (
        _box(0, -0.08, 0.22, s / 2 - 0.15, s / 2 - 0.08, 0.22, cloth),
        _box(0, s / 2 - 0.08, 0.45, s / 2, 0.08, 0.45, cloth),
        _box(-s / 2 + 0.075, -0.08, 0.3, 0.075, s / 2 - 0.08, 0.3, cloth),
        _box(s / 2 - 0.075, -0.08, 0.3, 0.075, s / 2 - 0.08, 0.3, cloth),
    )
    return FurnitureModel("armchair", (s, s), boxes)


def chair(rng: np.random.Generator) -> FurnitureModel:
    """A dining chair: legs, seat and back; placed at tables."""
    s, seat = rng.uniform(0.42, 0.48), rng.uniform(0.44, 0.47)
    wood = _shade(rng, (0.5, 0.35, 0.2))
    boxes = [
        _box(0, 0, seat - 0.02, s / 2, s / 2, 0.02, wood),
        _box(0, s / 2 - 0.02, seat + 0.22, s / 2, 0.02, 0.22, wood),
    ]
    boxes += _legs(s, s, seat - 0.04, 0.04, wood)
    return FurnitureModel("chair", (s, s), tuple(boxes), against_wall=False)


def potted_plant(rng: np.random.Generator) -> FurnitureModel:
    """A pot with a block of foliage."""
    s, h = rng.uniform(0.3, 0.45), rng.uniform(0.8, 1.3)
    pot, leaves = _shade(rng, (0.6, 0.35, 0.25)), _shade(rng, (0.2, 0.5, 0.2), 0.1)
    boxes = (
        _box(0, 0, 0.15, s / 3, s / 3, 0.15, pot),
        _box(0, 0, 0.3 + (h - 0.3) / 2, s / 2, s / 2, (h - 0.3) / 2, leaves),
    )
    return FurnitureModel("potted_plant", (s, s), boxes)


def floor_lamp(rng: np.random.Generator) -> FurnitureModel:
    """A pole lamp with a base and a shade."""
    h = rng.uniform(1.4, 1.7)
    metal, shade = _shade(rng, (0.2, 0.2, 0.2)), _shade(rng, (0.95, 0.9, 0.75))
    boxes = (
        _box(0, 0, 0.02, 0.15, 0.15, 0.02, metal),
        _box(0, 0, h / 2, 0.015, 0.015, h / 2, metal),
        _box(0, 0, h - 0.12, 0.18, 0.18, 0.12, shade),
    )
    return FurnitureModel("floor_lamp", (0.36, 0.36), boxes)


def flowers(rng: np.random.Generator) -> FurnitureModel:
    """A tall floor vase with flowers."""
    h = rng.uniform(0.6, 0.9)
    vase, petals = _shade(rng, (0.3, 0.5, 0.7), 0.15), _shade(rng, (0.9, 0.3, 0.5), 0.15)
    boxes = (_box(0, 0, h / 3, 0.1, 0.1, h / 3, vase), _box(0, 0, h * 2 / 3 + 0.12, 0.17, 0.17, 0.12, petals))
    return FurnitureModel("flowers", (0.34, 0.34), boxes)


def painting(rng: np.random.Generator) -> FurnitureModel:
    """A framed picture hung on a wall: no floor footprint."""
    sx, sz = rng.uniform(0.5, 1.2), rng.uniform(0.4, 0.8)
    canvas = _shade(rng, (0.5, 0.5, 0.5), 0.4)
    boxes = (_box(0, 0, rng.uniform(1.4, 1.6), sx / 2, 0.015, sz / 2, canvas),)
    return FurnitureModel("painting", (sx, 0.03), boxes, on_wall=True)


FURNITURE_BUILDERS: dict[str, Callable[[np.random.Generator], FurnitureModel]] = {
    "table": table,
    "bar_counter": bar_counter,
    "cabinet": cabinet,
    "shelf": shelf,
    "bed": bed,
    "sofa": sofa,
    "armchair": armchair,
    "chair": chair,
    "potted_plant": potted_plant,
    "floor_lamp": floor_lamp,
    "flowers": flowers,
    "painting": painting,
}


def make_furniture(category: str, rng: np.random.Generator) -> FurnitureModel:
    """Build one furniture instance of `category` from the caller's random stream."""
    try:
        builder = FURNITURE_BUILDERS[category]
    except KeyError:
        raise ValueError(f"unknown furniture category {category!r}; known: {', '.join(FURNITURE_CATEGORIES)}") from None
    return builder(rng)
