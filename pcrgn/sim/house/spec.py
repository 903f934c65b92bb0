"""The HouseSpec: plain, frozen data describing one house, independent of MuJoCo.

Two houses built from the same seed compare equal with `==`. Instance ids (what the
segmentation images hold) are numbered objects first, then furniture, then walls; 0 is the
floor and the robot (background).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pcrgn.sim.assets.furniture import FurnitureModel, Surface

ROOM_TYPES = ("bedroom", "living_room", "parlor", "kitchen")
WALL_HEIGHT = 2.5
WALL_THICKNESS = 0.1

Rect = tuple[float, float, float, float]
"""An axis-aligned rectangle (xmin, ymin, xmax, ymax) in world metres."""


@dataclass(frozen=True)
class Room:
    """A room's type and its free floor rectangle (inside the walls)."""

    name: str
    bounds: Rect

    def contains(self, x: float, y: float) -> bool:
        xmin, ymin, xmax, ymax = self.bounds
        return xmin <= x <= xmax and ymin <= y <= ymax


@dataclass(frozen=True)
class Wall:
    """An axis-aligned wall box standing on the floor."""

    center: tuple[float, float]
    size: tuple[float, float]


@dataclass(frozen=True)
class Doorway:
    """An opening between two rooms: its centre, width, and the axis the wall runs along."""

    center: tuple[float, float]
    width: float
    wall_axis: str
    rooms: tuple[str, str]


@dataclass(frozen=True)
class PlacedFurniture:
    """A furniture instance in the world: its model, position and quarter-turn yaw."""

    model: FurnitureModel
    room: str
    position: tuple[float, float]
    quarter_turns: int

    @property
    def category(self) -> str:
        return self.model.category

    @property
    def yaw(self) -> float:
        return self.quarter_turns * np.pi / 2

    def to_world(self, x: float, y: float) -> tuple[float, float]:
        """A point of the furniture frame in world coordinates."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return (self.position[0] + c * x - s * y, self.position[1] + s * x + c * y)

    def world_size(self, sx: float, sy: float) -> tuple[float, float]:
        """An axis-aligned local size as seen in the world after the quarter turns."""
        return (sx, sy) if self.quarter_turns % 2 == 0 else (sy, sx)

    @property
    def footprint(self) -> Rect:
        """The world rectangle the furniture covers on the floor."""
        (cx, cy), (sx, sy) = self.position, self.world_size(*self.model.footprint)
        return (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)


@dataclass(frozen=True)
class SupportSurface:
    """A world rectangle at a height that objects stand on, and the furniture it belongs to."""

    furniture_index: int
    surface_index: int
    rect: Rect
    height: float
    clear_height: float

    @property
    def area(self) -> float:
        return (self.rect[2] - self.rect[0]) * (self.rect[3] - self.rect[1])


@dataclass(frozen=True)
class ObjectPlacement:
    """A graspable object instance: its model (category, seed) and resting pose.

    `position` is the object frame's origin (its bounding-box centre) in the world; the object
    stands upright in its canonical rest pose, turned by `yaw` about the vertical.
    """

    category: str
    seed: int
    room: str
    furniture_index: int
    surface_index: int
    position: tuple[float, float, float]
    yaw: float


@dataclass(frozen=True)
class Instance:
    """One entry of the segmentation table: id -> what it is."""

    instance_id: int
    kind: str
    category: str
    name: str


@dataclass(frozen=True)
class HouseSpec:
    """Everything that defines one house; built by `pcrgn.sim.house.house(seed)`."""

    seed: int
    bounds: Rect
    rooms: tuple[Room, ...]
    walls: tuple[Wall, ...]
    doorways: tuple[Doorway, ...]
    furniture: tuple[PlacedFurniture, ...]
    objects: tuple[ObjectPlacement, ...]

    def room(self, name: str) -> Room:
        for room in self.rooms:
            if room.name == name:
                return room
        raise ValueError(f"unknown room {name!r}; known: {', '.join(r.name for r in self.rooms)}")

    def support_surfaces(self) -> list[SupportSurface]:
        """Every support surface of every furniture piece, in world coordinates."""
        return [s for index in range(len(self.furniture)) for s in surfaces_of(self.furniture[index], index)]

    @cached_property
    def instances(self) -> tuple[Instance, ...]:
        """The segmentation table: objects first, then furniture, then walls (ids from 1)."""
        table: list[Instance] = []
        counts: dict[str, int] = {}

        def add(kind: str, category: str) -> None:
            counts[category] = counts.get(category, 0) + 1
            table.append(Instance(len(table) + 1, kind, category, f"{category}_{counts[category]}"))

        for obj in self.objects:
            add("object", obj.category)
        for piece in self.furniture:
            add("furniture", piece.category)
        for _ in self.walls:
            add("wall", "wall")
        return tuple(table)

    def object_instance_id(self, object_index: int) -> int:
        return object_index + 1

    def furniture_instance_id(self, furniture_index: int) -> int:
        return len(self.objects) + furniture_index + 1

    def wall_instance_id(self, wall_index: int) -> int:
        return len(self.objects) + len(self.furniture) + wall_index + 1


def surfaces_of(piece: PlacedFurniture, furniture_index: int) -> list[SupportSurface]:
    """The support surfaces of one placed furniture piece, in world coordinates."""
    result = []
    for index, surface in enumerate(piece.model.surfaces):
        result.append(_world_surface(piece, furniture_index, index, surface))
    return result


def _world_surface(piece: PlacedFurniture, furniture_index: int, index: int, surface: Surface) -> SupportSurface:
    cx, cy = piece.to_world(*surface.center)
    sx, sy = piece.world_size(*surface.size)
    rect = (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)
    return SupportSurface(furniture_index, index, rect, surface.height, surface.clear_height)
