"""Shared fixtures: worlds are expensive to build (about half a second), so tests share them."""

from __future__ import annotations

import time

import pytest

from pcrgn.geometry.camera import Intrinsics
from pcrgn.grasp.dataset.collect import CollectConfig, collect, labels_dir
from pcrgn.grasp.labels.driver import PROTOTYPES_FILE
from pcrgn.grasp.labels.grid import LabelSettings
from pcrgn.grasp.labels.sharing import choose_prototypes, instances_of, save_prototypes
from pcrgn.perception.learned import collect as seg_collect
from pcrgn.sim.world import World, WorldConfig
from pcrgn.training import Run

SMALL_CAMERA = Intrinsics.default(320, 240)
TINY_LABELS = LabelSettings(views=12, angles=2, depths=(0.02,), min_points=4, max_points=4)
"""A grid small enough to label in seconds: 12 views, 2 angles, 1 depth, 4 label points."""


@pytest.fixture(scope="session")
def world() -> World:
    """A world on house 0 with 320x240 cameras; tests reset it to the episode they need."""
    world = World(WorldConfig(head_camera=SMALL_CAMERA, hand_camera=SMALL_CAMERA))
    world.reset(0, 0, allow_segmentation=True)
    return world


@pytest.fixture(scope="session")
def tiny_grasp_data(tmp_path_factory):
    """A grasp dataset of two pieces of house 0's first object (a mug) on the tiny grid:
    (folder, collect config, collect stats, collect seconds)."""
    out = tmp_path_factory.mktemp("grasp_data")
    save_prototypes(labels_dir(out) / PROTOTYPES_FILE, choose_prototypes(instances_of([0]), 10), {"scene_seeds": [0]})
    config = CollectConfig(pieces_per_object=2, objects_per_scene=1, camera=(160, 120), settings=TINY_LABELS)
    start = time.perf_counter()
    stats = collect([0], out, config)
    return out, config, stats, time.perf_counter() - start


@pytest.fixture(scope="session")
def two_views(tmp_path_factory):
    """Two segmenter views of house 0 at full resolution, collected as `pcrgn seg collect --scale 1` does."""
    folder = tmp_path_factory.mktemp("views")
    seg_collect.collect([0], folder, seg_collect.CollectConfig(views=2, scale=1))
    return folder


@pytest.fixture
def interrupt_after_checkpoint(monkeypatch):
    """Call it with a step: from then on a run's `Run.save` raises KeyboardInterrupt right after it
    writes that step's checkpoint (a Ctrl-C there); `monkeypatch.undo()` ends it."""
    save = Run.save

    def arm(step: int) -> None:
        def save_then_die(self, name, payload):
            save(self, name, payload)
            if name == "checkpoint.pt" and payload["state"]["step"] == step:
                raise KeyboardInterrupt

        monkeypatch.setattr(Run, "save", save_then_die)

    return arm
