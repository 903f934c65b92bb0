"""`pcrgn demo`: one full PCRGN episode in a default scene, with pictures of what it did.

Writes the map with the trajectory, the camera views with their masks, the target cloud with
the chosen grasps, and a short animation of everything the robot saw; returns the result.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from pcrgn.agents.pcrgn_agent import PcrgnAgent
from pcrgn.bench.run import EvalConfig, run_episode
from pcrgn.geometry.frame import Frame
from pcrgn.sim.world import World
from pcrgn.viz.frames import save_frame_strip, segmentation_overlay
from pcrgn.viz.grasps import save_grasp_view
from pcrgn.viz.topdown import save_map

DEFAULT_SCENE, DEFAULT_EPISODE = 80, 0
"""The demo's embedded default: the first test scene."""


def run_demo(
    out: Path,
    scene_seed: int = DEFAULT_SCENE,
    episode_seed: int = DEFAULT_EPISODE,
    track: str = "easy",
    clock: str = "sim",
) -> dict:
    """Run the episode and write the pictures into `out`; returns the episode's result."""
    out.mkdir(parents=True, exist_ok=True)
    frames: list[Frame] = []
    agent = PcrgnAgent()
    world = World()
    result = run_episode(
        EvalConfig("pcrgn", track, clock=clock, segmentation=True),
        scene_seed,
        episode_seed,
        world,
        agent=agent,
        observer=frames.append,
    )
    house = world.house
    save_map(
        out / "map.png",
        house,
        world.cost_map(),
        robot=world.base,
        trajectory=np.array(result["trajectory"]),
        title=f"{result['instruction']}\ntotal {result['total']:.1f} ({result['state']})",
    )
    for name in ("head", "hand"):
        seen = [f for f in frames if f.camera == name]
        if seen:
            save_frame_strip(out / f"{name}_view.png", max(seen, key=lambda f: _target_pixels(f, result)))
    if getattr(agent, "last_grasps", None) is not None:
        request, grasps, scores = agent.last_grasps
        save_grasp_view(
            out / "grasps.png",
            request.target,
            grasps[:5],
            scores[:5],
            request.scene,
            title=f"{result['target']['category']}: best predicted grasps",
        )
    _animation(out / "episode.gif", frames)
    return result


def _target_pixels(frame: Frame, result: dict) -> int:
    if frame.segmentation is None or not frame.instances:
        return 0
    wanted = result["target"]["category"]
    return int(sum((frame.segmentation == i).sum() for i, (c, _) in frame.instances.items() if c == wanted))


def _animation(path: Path, frames: list[Frame], width: int = 320) -> Path:
    """Every captured frame (masks tinted where present), downscaled, at 4 frames a second."""
    images = []
    for frame in frames:
        image = frame.rgb if frame.segmentation is None else segmentation_overlay(frame.rgb, frame.segmentation, 0.35)
        step = max(1, image.shape[1] // width)
        images.append(image[::step, ::step])
    imageio.mimsave(path, images, duration=0.25, loop=0)
    return path
