"""Simulator speed: house generation, scene build and settle, frames, physics steps.

Absolute times on a shared 2-core machine are noisy, so each figure is a median over
repeats, and rendering is also given as a ratio against MuJoCo's stock `Renderer` (three
draws per frame) measured in the same run.
"""

from __future__ import annotations

import functools
import platform
import statistics
import time
from collections.abc import Callable

import mujoco
import numpy as np
from rich.table import Table

from pcrgn.geometry.camera import Intrinsics
from pcrgn.sim.house import house
from pcrgn.sim.scene import build_scene
from pcrgn.sim.world import World, WorldConfig


def _median_seconds(run: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _stock_renderer_seconds(world: World, k: Intrinsics, repeats: int) -> float:
    """RGB + depth + segmentation with mujoco.Renderer, shadows and reflections off."""
    renderer = mujoco.Renderer(world.scene.model, k.height, k.width)
    camera = world.scene.model.camera("head").id

    def frame() -> None:
        renderer.update_scene(world.scene.data, camera=camera)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        renderer.render()
        renderer.enable_depth_rendering()
        renderer.render()
        renderer.disable_depth_rendering()
        renderer.enable_segmentation_rendering()
        renderer.render()
        renderer.disable_segmentation_rendering()

    frame()
    seconds = _median_seconds(frame, repeats)
    renderer.close()
    return seconds


def benchmark_simulator(seeds: list[int], repeats: int = 20) -> dict:
    """Timings (seconds, medians) for the simulator on `seeds`, as a JSON-able dict."""
    world = World()
    generate = [_median_seconds(lambda s=s: house(s), 3) for s in seeds]
    builds, settles = [], []
    for seed in seeds:
        spec = house(seed)
        start = time.perf_counter()
        scene = build_scene(spec, world.config.robot, 45.0, 45.0)
        builds.append(time.perf_counter() - start)
        settles.append(scene.settle_report)
    result: dict = {
        "machine": (
            f"{platform.machine()}, {platform.processor() or 'cpu'}, "
            f"python {platform.python_version()}, mujoco {mujoco.__version__}"
        ),
        "seeds": seeds,
        "house_spec_s": statistics.median(generate),
        "build_and_settle_s": statistics.median(builds),
        "build_and_settle_max_s": max(builds),
        "worst_settle_displacement_m": max(r["max_displacement_m"] for r in settles),
        "frames": {},
    }
    for width, height in ((320, 240), (640, 480)):
        k = Intrinsics.default(width, height)
        world = World(WorldConfig(head_camera=k, hand_camera=k))
        world.reset(seeds[0], 0, allow_segmentation=True)
        rig, data = world._rig, world.scene.data
        rig.capture(data, "head", True)
        ours_rgbd = _median_seconds(functools.partial(rig.capture, data, "head", False), repeats)
        ours_full = _median_seconds(functools.partial(rig.capture, data, "head", True), repeats)
        stock = _stock_renderer_seconds(world, k, repeats)
        result["frames"][f"{width}x{height}"] = {
            "rgb_depth_s": ours_rgbd,
            "rgb_depth_segmentation_s": ours_full,
            "stock_renderer_three_pass_s": stock,
            "speedup_vs_stock": stock / ours_full,
        }
    model, data = world.scene.model, world.scene.data
    steps = 2000
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    result["physics_steps_per_s"] = steps / (time.perf_counter() - start)
    result["physics_contacts"] = int(data.ncon)
    result["reset_same_house_s"] = _median_seconds(lambda: world.reset(seeds[0], 1), 5)
    result["numpy_reference_s"] = _median_seconds(lambda: np.linalg.eigh(np.eye(300) + 1e-3), 5)
    return result


def timings_table(result: dict) -> Table:
    """`benchmark_simulator`'s result as a table: one row per figure, with its unit."""
    table = Table(title=f"Simulator speed, scenes {result['seeds']} ({result['machine']})")
    table.add_column("what")
    table.add_column("value", justify="right")
    table.add_column("unit")
    rows = [
        ("house spec (generate)", result["house_spec_s"] * 1e3, "ms"),
        ("scene build and settle (median)", result["build_and_settle_s"], "s"),
        ("scene build and settle (worst)", result["build_and_settle_max_s"], "s"),
        ("worst settle displacement", result["worst_settle_displacement_m"] * 1e3, "mm"),
    ]
    for size, frames in result["frames"].items():
        rows += [
            (f"{size} frame: RGB + depth", frames["rgb_depth_s"] * 1e3, "ms"),
            (f"{size} frame: RGB + depth + masks", frames["rgb_depth_segmentation_s"] * 1e3, "ms"),
            (f"{size} frame: mujoco.Renderer (3 passes)", frames["stock_renderer_three_pass_s"] * 1e3, "ms"),
            (f"{size} frame: speed-up over it", frames["speedup_vs_stock"], "x"),
        ]
    rows += [
        ("physics", result["physics_steps_per_s"], f"steps/s ({result['physics_contacts']} contacts)"),
        ("reset in the same house", result["reset_same_house_s"] * 1e3, "ms"),
        ("numpy reference (300x300 eigh)", result["numpy_reference_s"] * 1e3, "ms"),
    ]
    for name, value, unit in rows:
        table.add_row(name, f"{value:.3g}" if value < 1000 else f"{value:,.0f}", unit)
    return table
