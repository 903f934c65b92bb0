"""The house generator: determinism, rooms, furniture without overlap, objects on surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.sim.assets.objects import CATEGORIES, make_object
from pcrgn.sim.house import ROOM_TYPES, house
from pcrgn.sim.maps import SEARCH_RADIUS, house_costmap, reach_distance
from pcrgn.sim.planner import reachable_mask
from pcrgn.sim.splits import SPLITS, split_seeds

SMOKE_SEEDS = list(range(24)) + [80, 99, 12345, 2**31]


def test_same_seed_same_house_and_different_seed_different_house() -> None:
    assert house(7) == house(7)
    assert house(7) != house(8)
    assert house(7).furniture != house(8).furniture


@pytest.mark.parametrize("seed", [-1, 1.5, "3", None, True])
def test_bad_seeds_are_refused(seed) -> None:
    with pytest.raises(ValueError, match="non-negative integer"):
        house(seed)


def test_splits_are_disjoint_and_sized_as_mrgnc() -> None:
    train, val, test = (set(split_seeds(name)) for name in ("train", "val", "test"))
    assert len(train | val) == 80 and len(test) == 20
    assert not (train & val) and not (train & test) and not (val & test)
    with pytest.raises(ValueError, match="known: train, val, test"):
        split_seeds("dev")
    assert set(SPLITS) == {"train", "val", "test"}


@pytest.mark.parametrize("seed", SMOKE_SEEDS)
def test_house_is_valid(seed: int) -> None:
    spec = house(seed)
    assert sorted(r.name for r in spec.rooms) == sorted(ROOM_TYPES)
    # Rooms tile the house without overlapping.
    for a in spec.rooms:
        for b in spec.rooms:
            if a is not b:
                ax0, ay0, ax1, ay1 = a.bounds
                bx0, by0, bx1, by1 = b.bounds
                assert ax1 <= bx0 or bx1 <= ax0 or ay1 <= by0 or by1 <= ay0
    # Every room has a table (any room can be the placement goal).
    for room in spec.rooms:
        assert any(p.room == room.name and p.category == "table" for p in spec.furniture)
    # Floor furniture: inside its room, footprints disjoint.
    floor = [p for p in spec.furniture if not p.model.on_wall]
    for piece in floor:
        x0, y0, x1, y1 = piece.footprint
        rx0, ry0, rx1, ry1 = spec.room(piece.room).bounds
        assert rx0 - 1e-9 <= x0 and x1 <= rx1 + 1e-9 and ry0 - 1e-9 <= y0 and y1 <= ry1 + 1e-9
    for i, a in enumerate(floor):
        for b in floor[i + 1 :]:
            if {a.category, b.category} == {"table", "chair"}:
                continue  # chairs are tucked half under their table by design
            ax0, ay0, ax1, ay1 = a.footprint
            bx0, by0, bx1, by1 = b.footprint
            assert ax1 <= bx0 or bx1 <= ax0 or ay1 <= by0 or by1 <= ay0, (a.category, b.category)
    assert len(spec.objects) >= 8
    assert len({o.room for o in spec.objects}) >= 3


@pytest.mark.parametrize("seed", SMOKE_SEEDS[:8])
def test_objects_rest_on_their_surface_inside_it_and_apart(seed: int) -> None:
    spec = house(seed)
    surfaces = {(s.furniture_index, s.surface_index): s for s in spec.support_surfaces()}
    discs = []
    for obj in spec.objects:
        surface = surfaces[(obj.furniture_index, obj.surface_index)]
        model = make_object(obj.category, obj.seed)
        x, y, z = obj.position
        radius = np.hypot(*model.extents[:2]) / 2
        x0, y0, x1, y1 = surface.rect
        assert x0 + radius <= x <= x1 - radius and y0 + radius <= y <= y1 - radius
        assert z + model.bottom_z == pytest.approx(surface.height, abs=0.005)
        assert model.extents[2] < surface.clear_height
        assert obj.room == spec.furniture[obj.furniture_index].room
        for other in discs:
            if other[0] == (obj.furniture_index, obj.surface_index):
                assert np.hypot(x - other[1], y - other[2]) >= radius + other[3]
        discs.append(((obj.furniture_index, obj.surface_index), x, y, radius))


@pytest.mark.parametrize("seed", SMOKE_SEEDS[:12])
def test_every_object_is_reachable_within_the_search_radius(seed: int) -> None:
    spec = house(seed)
    costmap = house_costmap(spec.bounds, spec.walls, spec.furniture)
    reachable = reachable_mask(costmap, spec.doorways[0].center)
    distance = reach_distance(costmap, reachable)
    for obj in spec.objects:
        assert distance(*obj.position) < SEARCH_RADIUS, obj
    for room in spec.rooms:  # all four rooms are connected to each other
        xmin, ymin, xmax, ymax = room.bounds
        (r0, c0), (r1, c1) = costmap.world_to_cell((xmin, ymin)), costmap.world_to_cell((xmax, ymax))
        assert reachable[r0 : r1 + 1, c0 : c1 + 1].any()


def test_room_priors_show_in_the_training_scenes() -> None:
    """Fruit is mostly, not always, in the kitchen; toys and balls mostly elsewhere."""
    fruit_rooms, toy_rooms = [], []
    for seed in split_seeds("train")[:30]:
        for obj in house(seed).objects:
            if obj.category in ("apple", "orange", "banana", "pear", "peach", "plum", "lemon", "strawberry"):
                fruit_rooms.append(obj.room)
            if obj.category in ("ball", "toy"):
                toy_rooms.append(obj.room)
    kitchen_share = fruit_rooms.count("kitchen") / len(fruit_rooms)
    assert 0.5 < kitchen_share < 0.95
    assert toy_rooms.count("kitchen") / len(toy_rooms) < 0.3


def test_every_category_appears_across_the_splits() -> None:
    seen = {o.category for seed in range(30) for o in house(seed).objects}
    assert seen == set(CATEGORIES)


def test_houses_contain_distractors_of_the_same_category() -> None:
    """Some category appears in two different rooms of a house, so the room matters."""
    repeated = 0
    for seed in range(10):
        rooms_by_category: dict[str, set[str]] = {}
        for obj in house(seed).objects:
            rooms_by_category.setdefault(obj.category, set()).add(obj.room)
        repeated += any(len(rooms) > 1 for rooms in rooms_by_category.values())
    assert repeated >= 8
