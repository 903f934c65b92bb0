"""Appearance randomisation: it changes lights and colours, never geometry, and undoes itself."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.sim.appearance import AppearanceConfig, colour_groups, randomized
from pcrgn.sim.world import World


def _state(model):
    return (
        model.geom_rgba.copy(),
        model.light_dir.copy(),
        model.light_diffuse.copy(),
        np.array(model.vis.headlight.ambient),
        np.array(model.vis.headlight.diffuse),
    )


def test_randomized_changes_then_restores_exactly():
    world = World()
    world.reset(3, 0, allow_segmentation=True)
    model = world.scene.model
    before, frame = _state(model), world.sensors("head", segmentation=True)
    with randomized(world.scene, np.random.default_rng(1)):
        inside = world.sensors("head", segmentation=True)
        changed = _state(model)
    assert all(not np.array_equal(a, b) for a, b in zip(before, changed))
    assert np.array_equal(inside.segmentation, frame.segmentation)
    assert np.array_equal(inside.depth, frame.depth)
    assert not np.array_equal(inside.rgb, frame.rgb)
    assert np.all(changed[0] >= 0) and np.all(changed[0] <= 1) and np.all(changed[1][:, 2] < 0)
    assert all(np.array_equal(a, b) for a, b in zip(before, _state(model)))
    assert np.array_equal(world.sensors("head").rgb, frame.rgb)

    with pytest.raises(RuntimeError), randomized(world.scene, np.random.default_rng(2)):
        raise RuntimeError("restored on errors too")
    assert all(np.array_equal(a, b) for a, b in zip(before, _state(model)))


def test_groups_leave_the_robot_alone_and_config_is_checked():
    world = World()
    world.load(3)
    groups = colour_groups(world.scene)
    grouped = np.concatenate(list(groups.values()))
    model = world.scene.model
    robot = [g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name.startswith("robot")]
    assert robot and len(grouped) == len(set(grouped.tolist())) and not set(robot) & set(grouped.tolist())
    assert "walls" in groups and world.house.instances[0].name in groups
    with pytest.raises(ValueError, match="saturation"):
        AppearanceConfig(saturation=(1.2, 0.8))
