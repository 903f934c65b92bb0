"""Tests for pcrgn.perception.object_map and the Perception pipeline on a simulated frame."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.perception.object_map import ObjectMap
from pcrgn.perception.pipeline import Perception
from pcrgn.perception.segmenter import GroundTruthSegmenter
from pcrgn.sim.navigation import closest_pose, facing, near_point
from pcrgn.sim.world import World


def sphere(n: int, centre=(0.0, 0.0, 0.8), radius: float = 0.04, seed: int = 0) -> np.ndarray:
    directions = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(centre) + radius * directions / np.linalg.norm(directions, axis=1, keepdims=True)


def table_top(x_from: float, x_to: float) -> np.ndarray:
    """Part of a 1.5 x 0.8 m table top at 0.75 m, on a 1 cm grid."""
    xs, ys = np.meshgrid(np.arange(x_from, x_to, 0.01), np.arange(0.0, 0.8, 0.01))
    return np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.75)], axis=1)


def test_two_views_of_one_object_fuse_with_the_cap() -> None:
    objects = ObjectMap(max_points=300)
    first, second = sphere(2000, seed=0), sphere(2000, centre=(0.01, 0.0, 0.8), seed=1)
    before = first.copy()
    a = objects.add("mug", first, 1.0)
    b = objects.add("mug", second, 2.5)
    assert a is b and len(objects) == 1
    assert b.views == 2 and b.last_seen == 2.5 and len(b.points) <= 300
    np.testing.assert_allclose(b.centroid, [0.005, 0.0, 0.8], atol=0.01)
    np.testing.assert_array_equal(first, before)


def test_same_category_one_metre_apart_stays_separate() -> None:
    objects = ObjectMap()
    a = objects.add("mug", sphere(500), 0.0)
    b = objects.add("mug", sphere(500, centre=(1.0, 0.0, 0.8)), 0.0)
    assert a.key != b.key and [o.key for o in objects.objects("mug")] == [a.key, b.key]
    assert objects.nearest("mug", np.array([0.9, 0.1])) is b  # 2-D query
    assert objects.nearest("mug", np.array([0.5, 0.0, 0.8]), within=0.3) is None


def test_different_categories_never_merge() -> None:
    objects = ObjectMap()
    objects.add("mug", sphere(500), 0.0)
    objects.add("bowl", sphere(500), 0.0)
    assert len(objects) == 2 and len(objects.objects("bowl")) == 1
    assert objects.nearest("plate", np.zeros(3)) is None


def test_long_table_seen_from_its_two_ends_merges_by_overlap() -> None:
    left, right = table_top(0.0, 0.9), table_top(0.6, 1.5)
    assert np.linalg.norm(left.mean(axis=0) - right.mean(axis=0)) > 0.5  # far beyond merge_distance
    objects = ObjectMap()
    objects.add("table", left, 0.0)
    table = objects.add("table", right, 1.0)
    assert len(objects) == 1 and table.views == 2
    np.testing.assert_allclose(table.centroid[:2], [0.75, 0.4], atol=0.02)


def test_a_view_that_bridges_two_fragments_merges_them() -> None:
    objects = ObjectMap()
    first = objects.add("table", table_top(0.0, 0.4), 0.0)
    objects.add("table", table_top(1.1, 1.5), 1.0)
    assert len(objects) == 2
    merged = objects.add("table", table_top(0.3, 1.2), 2.0)
    assert len(objects) == 1 and merged.key == first.key and merged.views == 3


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError):
        ObjectMap().add("mug", np.zeros((0, 3)), 0.0)
    with pytest.raises(ValueError):
        ObjectMap(min_overlap=0.0)


def test_perception_locates_the_graspable_objects_in_view(world: World) -> None:
    world.reset(0, 0, allow_segmentation=True)
    target = world.object_position(1)
    goal = closest_pose(world.cost_map(), world.base[:2], near_point(world.cost_map(), target, 2.0))
    world.move_to(goal[0], goal[1], facing(goal, target))
    world.look(0.0, float(np.arctan2(1.3 - target[2], np.hypot(*(target[:2] - np.array(goal))))))
    frame = world.sensors("head", segmentation=True)
    perception = Perception(GroundTruthSegmenter())
    updated = perception.observe(frame, frame.time)
    assert updated and all(o.category != "wall" for o in perception.map.objects())
    checked = 0
    for index, placement in enumerate(world.house.objects):
        position = world.object_position(index)
        pixels = int((frame.segmentation == world.house.object_instance_id(index)).sum())
        if pixels < 50 or np.hypot(*(position[:2] - np.array(world.base[:2]))) > 3.0:
            continue
        found = perception.map.nearest(placement.category, position)
        assert found is not None and np.linalg.norm(found.centroid[:2] - position[:2]) < 0.1
        checked += 1
    assert checked >= 3
