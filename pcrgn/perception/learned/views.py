"""Where the segmenter's training and evaluation frames are taken from: the robot's own views.

`plan_views(layout, count)` gives `count` camera set-ups in a house, each deterministic from
(scene seed, view index) alone. Four kinds, as the agents take frames (with PCRGN's pans, tilts
and hand viewpoints, from `pcrgn.search.viewpoints`):

- ``room``: the head camera at a random reachable free pose in a room, at one of PCRGN's
  look-around pans (`ROOM_PANS`) and its room tilt (`ROOM_TILT`), jittered a little.
- ``furniture``: a pose facing a furniture piece as RSPC inspects it (the free cell nearest the
  piece with RSPC's clearance delta, or another free cell of its room within 2.5 m), at the
  inspection pans and tilt (`FURNITURE_PANS`, `FURNITURE_TILT`) or aimed at the piece.
- ``approach``: a pose 0.55-2.2 m from an object, facing it as the agent arrives, the head aimed
  at it with jitter that often puts it at an image border, or at the agents' fixed tilts.
- ``hand``: a base pose within reach of an object and the hand camera at one of PCRGN's close
  viewpoints around it (`HAND_VIEWS`: the robot's side, the two flanks, and beyond), jittered in
  turn, height, distance and aim; only hand poses the arm can take (`check_reach`).

Rooms, furniture pieces and objects are taken in turn in a per-scene shuffled order, so every
piece and object of a house is the subject of some views when the count allows; whatever else
lies in the field of view (occluders, neighbours, distractors) comes with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pcrgn.search.related import DELTA
from pcrgn.search.viewpoints import FURNITURE_PANS, FURNITURE_TILT, HAND_VIEWS, ROOM_PANS, ROOM_TILT, hand_view_pose
from pcrgn.sim.assets.objects import CATEGORIES as OBJECT_CATEGORIES
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house.spec import HouseSpec
from pcrgn.sim.planner import reachable_mask
from pcrgn.sim.robot import ReachError, RobotConfig, base_pose, check_reach

KIND_CYCLE = (
    "approach",
    "hand",
    "approach",
    "furniture",
    "approach",
    "approach",
    "hand",
    "approach",
    "room",
    "approach",
)
"""The kind of view `index` is `KIND_CYCLE[index % len(KIND_CYCLE)]`."""
KINDS = ("room", "furniture", "approach", "hand")
MAX_VIEW_DISTANCE = 2.5
"""Farthest (m) a furniture view stands from the piece's centre (RSPC's limit)."""
DEFAULT_DELTA = 0.5
"""Clearance (m) for inspecting furniture RSPC does not visit (chairs, lamps, paintings...)."""
_TAG = 0x5E6


@dataclass(frozen=True)
class ViewSpec:
    """One camera set-up: the base pose, the head's pan and tilt, and the hand pose (hand views)."""

    index: int
    kind: str
    """room | furniture | approach | hand (a hand or approach view may fall back to another kind)."""
    target: str
    """What the view is about: a room name, ``furniture_<i>`` or ``object_<i>``."""
    base: tuple[float, float, float]
    head: tuple[float, float]
    hand: np.ndarray | None = None
    """4x4 world pose of the hand (gripper frame) for hand views; None leaves the hand stowed."""

    @property
    def camera(self) -> str:
        return "hand" if self.hand is not None else "head"

    def to_json(self) -> dict:
        """Plain JSON, at full precision (the pose replays the frame exactly)."""
        return {
            "kind": self.kind,
            "target": self.target,
            "base": [float(v) for v in self.base],
            "head": [float(v) for v in self.head],
            "hand": None if self.hand is None else self.hand.tolist(),
        }


@dataclass(frozen=True, eq=False)
class SceneLayout:
    """What the view sampler reads of a house: its spec, cost map, the reachable free cells, the
    room of each cell, and the objects' settled centres."""

    house: HouseSpec
    costmap: CostMap
    object_centres: np.ndarray
    """(N, 3) settled centre of each object, in HouseSpec order."""
    robot: RobotConfig = field(default_factory=RobotConfig)

    def __post_init__(self) -> None:
        costmap = self.costmap
        rows, cols = np.indices(costmap.shape)
        xs, ys = costmap.cell_to_world(rows, cols)
        room = np.full(costmap.shape, -1, dtype=int)
        for k, r in enumerate(self.house.rooms):
            x0, y0, x1, y1 = r.bounds
            room[(xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)] = k
        reachable = reachable_mask(costmap, self.house.doorways[0].center) & ~costmap.inflated
        object.__setattr__(self, "xs", xs)
        object.__setattr__(self, "ys", ys)
        object.__setattr__(self, "room_of_cell", room)
        object.__setattr__(self, "reachable", reachable)

    def room_index(self, name: str) -> int:
        return [r.name for r in self.house.rooms].index(name)


def view_kind(index: int) -> str:
    return KIND_CYCLE[index % len(KIND_CYCLE)]


def plan_views(layout: SceneLayout, count: int) -> list[ViewSpec]:
    """The first `count` views of the house; view i depends only on (scene seed, i)."""
    return [plan_view(layout, i) for i in range(count)]


def plan_view(layout: SceneLayout, index: int) -> ViewSpec:
    """View `index` of the house (see the module docstring for the kinds)."""
    if index < 0:
        raise ValueError(f"view index must be >= 0, got {index}")
    seed = layout.house.seed
    rng = np.random.default_rng([seed, index, _TAG])
    kind = view_kind(index)
    turn = _turn_of_kind(index)
    if kind == "room":
        return _room_view(layout, index, rng, _pick(seed, "room", turn, len(layout.house.rooms)))
    if kind == "furniture":
        return _furniture_view(layout, index, rng, _furniture_subject(layout, turn))
    obj = _object_subject(layout, turn)
    if kind == "hand":
        view = _hand_view(layout, index, rng, obj)
        if view is not None:
            return view
    return _approach_view(layout, index, rng, obj)


def _turn_of_kind(index: int) -> int:
    """How many views of the same kind come before view `index`."""
    cycle = len(KIND_CYCLE)
    kind = view_kind(index)
    per_cycle = KIND_CYCLE.count(kind)
    return (index // cycle) * per_cycle + KIND_CYCLE[: index % cycle].count(kind)


def _furniture_subject(layout: SceneLayout, turn: int) -> int:
    """Two furniture views in three face a piece that holds objects (as RSPC visits supports);
    the third takes every piece in turn (chairs, lamps, paintings... too)."""
    house = layout.house
    holders = sorted({o.furniture_index for o in house.objects})
    if turn % 3 == 2 or not holders:
        return _pick(house.seed, "furniture", turn // 3, len(house.furniture))
    return holders[_pick(house.seed, "holder", 2 * (turn // 3) + turn % 3, len(holders))]


def _object_subject(layout: SceneLayout, turn: int) -> int:
    """Object categories of the house in turn, then that category's instances in turn: each
    category present gets its share of close views, however many instances it has."""
    house = layout.house
    categories = sorted({o.category for o in house.objects})
    category = categories[_pick(house.seed, "object", turn, len(categories))]
    instances = [i for i, o in enumerate(house.objects) if o.category == category]
    tag = 16 + OBJECT_CATEGORIES.index(category)
    return instances[_pick(house.seed, tag, turn // len(categories), len(instances))]


_SUBJECT_TAGS = {"room": 1, "furniture": 2, "object": 3, "holder": 4}


def _pick(seed: int, what: str | int, turn: int, n: int) -> int:
    """The turn-th subject of a kind: a fresh shuffled order of the n subjects for every round."""
    if n == 0:
        raise ValueError(f"house {seed} has no {what} to view")
    tag = _SUBJECT_TAGS[what] if isinstance(what, str) else what
    order = np.random.default_rng([seed, tag, turn // n, _TAG]).permutation(n)
    return int(order[turn % n])


# ----- the four kinds ---------------------------------------------------------------------------
def _room_view(layout: SceneLayout, index: int, rng: np.random.Generator, room: int) -> ViewSpec:
    r = layout.house.rooms[room]
    cells = layout.reachable & (layout.room_of_cell == room)
    roomy = cells & (layout.costmap.distance_field >= 0.5)
    x, y = _random_cell(layout, roomy if roomy.any() else cells, rng)
    centre = ((r.bounds[0] + r.bounds[2]) / 2, (r.bounds[1] + r.bounds[3]) / 2)
    yaw = _facing((x, y), centre) if rng.random() < 0.5 else rng.uniform(-np.pi, np.pi)
    pan = rng.choice(ROOM_PANS) + rng.normal(0.0, 0.08)
    tilt = ROOM_TILT + rng.normal(0.0, 0.05)
    return ViewSpec(index, "room", r.name, (x, y, _wrap(yaw)), _head(layout, pan, tilt))


def _furniture_view(layout: SceneLayout, index: int, rng: np.random.Generator, piece_index: int) -> ViewSpec:
    piece = layout.house.furniture[piece_index]
    centre = np.array([*piece.position])
    room = layout.room_index(piece.room)
    distance = np.hypot(layout.xs - centre[0], layout.ys - centre[1])
    in_room = layout.reachable & (layout.room_of_cell == room)
    delta = DELTA.get(piece.category, DEFAULT_DELTA)
    ok = in_room & (layout.costmap.distance_field >= delta - 1e-9) & (distance <= MAX_VIEW_DISTANCE)
    if not ok.any():
        ok = in_room & (distance <= MAX_VIEW_DISTANCE + 0.5)
    if not ok.any():
        return _room_view(layout, index, rng, room)
    if rng.random() < 0.4:  # RSPC's own pose: the allowed cell nearest the piece
        row, col = np.unravel_index(np.argmin(np.where(ok, distance, np.inf)), distance.shape)
        x, y = float(layout.xs[row, col]), float(layout.ys[row, col])
    else:
        x, y = _random_cell(layout, ok, rng)
    yaw = _facing((x, y), centre) + rng.normal(0.0, 0.1)
    if rng.random() < 0.7:
        pan = rng.choice(FURNITURE_PANS) + rng.normal(0.0, 0.08)
        tilt = FURNITURE_TILT + rng.normal(0.0, 0.06)
    else:
        top = max(box.center[2] + box.half_size[2] for box in piece.model.boxes)
        pan, tilt = _aim(layout, (x, y, yaw), (*centre, 0.6 * top))
        pan, tilt = pan + rng.normal(0.0, 0.15), tilt + rng.normal(0.0, 0.08)
    return ViewSpec(index, "furniture", f"furniture_{piece_index}", (x, y, _wrap(yaw)), _head(layout, pan, tilt))


def _approach_view(layout: SceneLayout, index: int, rng: np.random.Generator, obj: int) -> ViewSpec:
    centre = layout.object_centres[obj]
    placement = layout.house.objects[obj]
    distance = np.hypot(layout.xs - centre[0], layout.ys - centre[1])
    in_room = layout.reachable & (layout.room_of_cell == layout.room_index(placement.room))
    ok = in_room & (distance >= 0.55) & (distance <= 2.2)
    if not ok.any():
        ok = layout.reachable & (distance <= 3.0)
    if not ok.any():
        return _furniture_view(layout, index, rng, placement.furniture_index)
    # Nearer cells are likelier (the agent stops within 1.2 m), farther ones give small instances.
    x, y = _random_cell(layout, ok, rng, weights=1.0 / np.maximum(distance, 0.3))
    yaw = _facing((x, y), centre) + rng.normal(0.0, 0.15)
    pose = (x, y, _wrap(yaw))
    draw = rng.random()
    if draw < 0.2:  # the agents' fixed tilts, wherever the object then falls
        pan = rng.normal(0.0, 0.2)
        tilt = rng.choice([ROOM_TILT, FURNITURE_TILT]) + rng.normal(0.0, 0.05)
    else:
        pan, tilt = _aim(layout, pose, centre)
        if draw < 0.5:  # towards an image border (partial views)
            pan += rng.choice([-1, 1]) * rng.uniform(0.3, 0.55)
            tilt += rng.choice([-1, 1]) * rng.uniform(0.15, 0.4)
        else:
            pan += rng.normal(0.0, 0.12)
            tilt += rng.normal(0.0, 0.08)
    return ViewSpec(index, "approach", f"object_{obj}", pose, _head(layout, pan, tilt))


def _hand_view(layout: SceneLayout, index: int, rng: np.random.Generator, obj: int) -> ViewSpec | None:
    """A close view of an object by the hand camera, from a base pose the arm reaches it from;
    None when no tried base pose reaches any tried viewpoint."""
    centre = layout.object_centres[obj]
    placement = layout.house.objects[obj]
    surface = [s for s in layout.house.support_surfaces() if s.furniture_index == placement.furniture_index][
        placement.surface_index
    ]
    ceiling = surface.height + surface.clear_height - 0.03  # stay under the shelf board above
    distance = np.hypot(layout.xs - centre[0], layout.ys - centre[1])
    ok = layout.reachable & (distance >= 0.4) & (distance <= 1.05)
    if not ok.any():
        return None
    first = int(_turn_of_kind(index) // max(1, len(layout.house.objects))) % len(HAND_VIEWS)
    for attempt in range(24):
        x, y = _random_cell(layout, ok, rng)
        yaw = _wrap(_facing((x, y), centre) + rng.normal(0.0, 0.1))
        turn, height, out = HAND_VIEWS[(first + attempt) % len(HAND_VIEWS)]
        turn += rng.normal(0.0, 0.25)
        height = min(height * rng.uniform(0.7, 1.6), max(ceiling - centre[2], 0.06))
        out *= rng.uniform(0.8, 1.8)
        aim = centre + rng.normal(0.0, [0.03, 0.03, 0.015])
        hand = hand_view_pose(centre, (x, y), turn, height, out, aim)
        if hand is None:
            continue
        try:
            check_reach(base_pose(x, y, yaw), hand, layout.robot)
        except ReachError:
            continue
        head = _head(layout, 0.0, FURNITURE_TILT)
        return ViewSpec(index, "hand", f"object_{obj}", (x, y, yaw), head, hand)
    return None


# ----- geometry ---------------------------------------------------------------------------------
def _aim(layout: SceneLayout, pose, point) -> tuple[float, float]:
    """Head (pan, tilt) that centres `point` from the base `pose` (positive tilt looks down)."""
    x, y, yaw = pose
    dx, dy = point[0] - x, point[1] - y
    pan = _wrap(math.atan2(dy, dx) - yaw)
    tilt = math.atan2(layout.robot.head_height - point[2], math.hypot(dx, dy))
    return pan, tilt


def _head(layout: SceneLayout, pan: float, tilt: float) -> tuple[float, float]:
    """(pan, tilt) clipped into the head's range."""
    robot = layout.robot
    limit = robot.pan_limit - 1e-6
    return float(np.clip(_wrap(pan), -limit, limit)), float(np.clip(tilt, *robot.tilt_range))


def _random_cell(layout: SceneLayout, mask: np.ndarray, rng: np.random.Generator, weights=None) -> tuple[float, float]:
    rows, cols = np.nonzero(mask)
    if weights is None:
        k = int(rng.integers(len(rows)))
    else:
        p = np.asarray(weights)[rows, cols]
        k = int(rng.choice(len(rows), p=p / p.sum()))
    return float(layout.xs[rows[k], cols[k]]), float(layout.ys[rows[k], cols[k]])


def _facing(from_xy, to_xy) -> float:
    return float(math.atan2(to_xy[1] - from_xy[1], to_xy[0] - from_xy[0]))


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)
