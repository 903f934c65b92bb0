"""Appearance randomisation: it changes lights and colours, never geometry, and undoes itself."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest

from pcrgn.sim.appearance import APPEARANCES, AppearanceConfig, ColourJitter, colour_groups, object_groups, randomized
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
    assert object_groups(world.scene) == {i.name for i in world.house.instances[: len(world.house.objects)]}
    with pytest.raises(ValueError, match="saturation"):
        ColourJitter(saturation=(1.2, 0.8))
    with pytest.raises(ValueError, match="light"):
        AppearanceConfig(light=(2.0, 1.0))
    with pytest.raises(ValueError, match="far_probability"):
        ColourJitter(far_probability=1.5)


def _hue_changes(before: np.ndarray, after: np.ndarray, geoms: np.ndarray) -> np.ndarray:
    """Circular hue distance per geom, for geoms whose default colour has a hue (saturation > 0.2)."""
    out = []
    for geom in geoms:
        h0, s0, _ = colorsys.rgb_to_hsv(*before[geom, :3])
        h1, _, _ = colorsys.rgb_to_hsv(*after[geom, :3])
        if s0 > 0.2:
            out.append(min(abs(h1 - h0), 1 - abs(h1 - h0)))
    return np.array(out)


def test_mild_moves_only_the_objects_colours_less():
    """With the same draws, "mild" gives the surroundings and lights exactly "wide"'s colours,
    and keeps far more object hues within 0.05 of the house's."""
    world = World()
    world.load(3)
    scene, model = world.scene, world.scene.model
    objects = np.concatenate([g for n, g in colour_groups(scene).items() if n in object_groups(scene)])
    others = np.setdiff1d(np.arange(model.ngeom), objects)
    before = model.geom_rgba.copy()
    wide_states, share_near = {}, {}
    for name in ("wide", "mild"):
        changes = []
        for seed in range(12):
            with randomized(scene, np.random.default_rng(seed), APPEARANCES[name]):
                state = _state(model)
                changes.append(_hue_changes(before, state[0], objects))
                if name == "wide":
                    wide_states[seed] = state
                else:
                    assert np.array_equal(state[0][others], wide_states[seed][0][others])
                    assert all(np.array_equal(a, b) for a, b in zip(state[1:], wide_states[seed][1:]))
        share_near[name] = float(np.mean(np.concatenate(changes) < 0.05))
    assert share_near["mild"] > 0.95 and share_near["wide"] < 0.8
