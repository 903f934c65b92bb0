"""Shared fixtures: worlds are expensive to build (about half a second), so tests share them."""

from __future__ import annotations

import pytest

from pcrgn.geometry.camera import Intrinsics
from pcrgn.sim.world import World, WorldConfig

SMALL_CAMERA = Intrinsics.default(320, 240)


@pytest.fixture(scope="session")
def world() -> World:
    """A world on house 0 with 320x240 cameras; tests reset it to the episode they need."""
    world = World(WorldConfig(head_camera=SMALL_CAMERA, hand_camera=SMALL_CAMERA))
    world.reset(0, 0, allow_segmentation=True)
    return world
