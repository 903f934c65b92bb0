"""`pcrgn demo`: one full PCRGN episode in a default scene, with pictures of what it did.

Writes the map with the trajectory, the camera views with their masks, the target cloud with
the chosen grasps, and an animation of everything the robot saw, each frame captioned with its
camera, episode time and stage; returns the result. With MOMA's arm it also pictures the robot
in the house at the start, after the grasps and after the placement (`robot.png`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import imageio.v2 as imageio

from pcrgn.bench.results import stage_at, stage_times
from pcrgn.geometry.frame import Frame
from pcrgn.runner.recording import Capture, record_episode
from pcrgn.runner.run import EvalConfig
from pcrgn.sim.robot import DEFAULT_ROBOT
from pcrgn.viz.frames import captioned, frame_picture, save_frame_strip
from pcrgn.viz.grasps import save_grasp_view
from pcrgn.viz.robot import save_house_picture
from pcrgn.viz.topdown import save_episode_map

DEFAULT_SCENE, DEFAULT_EPISODE = 80, 0
"""The demo's embedded default: the first test scene."""
FRAME_SECONDS = 0.25
"""How long the animation shows each frame."""


def run_demo(
    out: Path,
    scene_seed: int = DEFAULT_SCENE,
    episode_seed: int = DEFAULT_EPISODE,
    track: str = "easy",
    clock: str = "sim",
    agent_options: Mapping[str, object] | None = None,
    robot: str = DEFAULT_ROBOT,
) -> dict:
    """Run the episode and write the pictures into `out`; returns the episode's result.
    `agent_options` set fields of PCRGN's config (`PcrgnConfig`); ValueError for a bad one.
    `robot`: free-hand | moma (`EvalConfig.robot`)."""
    options = dict(agent_options or {})
    config = EvalConfig("pcrgn", track, clock=clock, segmentation=True, agent_options=options, robot=robot)
    out.mkdir(parents=True, exist_ok=True)
    world = config.build_world()
    result, recording = record_episode(config, scene_seed, episode_seed, world)
    save_episode_map(out / "map.png", world.house, world.cost_map(), result, f"pcrgn: {result['instruction']}")
    for name in ("head", "hand"):
        seen = [c.frame for c in recording.captures if c.frame.camera == name]
        if seen:
            save_frame_strip(out / f"{name}_view.png", max(seen, key=lambda f: _target_pixels(f, result)))
    if getattr(recording.agent, "last_grasps", None) is not None:
        request, grasps, scores = recording.agent.last_grasps
        save_grasp_view(
            out / "grasps.png",
            request.target,
            grasps,
            scores,
            request.scene,
            title=f"{result['target']['category']}: best predicted grasps",
        )
    _animation(out / "episode.gif", recording.captures, result)
    if recording.moments:
        save_house_picture(out / "robot.png", world, recording.moments)
    return result


def _target_pixels(frame: Frame, result: dict) -> int:
    if frame.segmentation is None or not frame.instances:
        return 0
    wanted = result["target"]["category"]
    return int(sum((frame.segmentation == i).sum() for i, (c, _) in frame.instances.items() if c == wanted))


def _animation(path: Path, captures: list[Capture], result: dict) -> Path:
    """Every captured frame (masks tinted where present), downscaled and captioned, looping."""
    times = stage_times(result)
    images = [
        captioned(frame_picture(c.frame), f"{c.frame.camera} camera  t = {c.time:5.1f} s  {stage_at(times, c.time)}")
        for c in captures
    ]
    imageio.mimsave(path, images, duration=FRAME_SECONDS * 1000, loop=0)  # imageio 2.3x reads milliseconds
    return path
