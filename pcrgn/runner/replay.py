"""What the report's replay page shows of each episode, as JSON-able data.

Every episode gets its map (one picture per house, shared by its episodes), its path with the
episode time at each point, its task marks, stages and outcome, and with MOMA's arm its arm
motions (a timeline) and where the base stood when one was refused (crosses on the map). A results file holds no camera
frames, so the first `replays` episodes of each run are run again, exactly as `pcrgn eval` ran
them but on the sim clock, to record the frames and the grasps; the sim clock is reproducible,
so on a sim-clock run the re-run is the recorded episode (the page says whether the scores match).
A run whose agent this process cannot build (a `pcrgn serve` run's remote client, a plug-in
that is not importable here) keeps its map and path, and the page says why it has no frames.
"""

from __future__ import annotations

import base64
import functools
import io
import math
from collections import Counter
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from pcrgn.bench.results import stage_times
from pcrgn.runner.recording import Recorder, record_episode
from pcrgn.runner.run import EvalConfig
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house import HouseSpec, house
from pcrgn.sim.maps import house_costmap
from pcrgn.sim.world import World
from pcrgn.viz.frames import frame_picture
from pcrgn.viz.grasps import save_grasp_view
from pcrgn.viz.topdown import (
    PAGE_STYLE,
    episode_keys,
    finish_map,
    goal_tables,
    house_keys,
    new_map,
    outcome,
    to_pixels,
)

MAX_FRAMES = 240
"""At most this many camera frames per replay (evenly thinned beyond it), to bound the page."""
BASE_SPEED = 0.5
"""m/s: spreads an untimed path (results files before `trajectory_t`) over the episode."""


def data_uri(image: np.ndarray | bytes, kind: str = "jpeg") -> str:
    """An RGB array (encoded as JPEG) or encoded PNG bytes as a `data:` URI."""
    if isinstance(image, np.ndarray):
        buffer = io.BytesIO()
        Image.fromarray(image).save(buffer, format="JPEG", quality=80)
        image = buffer.getvalue()
    return f"data:image/{kind};base64," + base64.b64encode(image).decode("ascii")


def figure_uri(fig: plt.Figure) -> str:
    """The figure as a PNG data URI, at its own dpi (so `to_pixels` coordinates hold); closes it."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return data_uri(buffer.getvalue(), "png")


@functools.lru_cache(maxsize=64)
def scene(seed: int) -> tuple[HouseSpec, CostMap]:
    """House `seed` and its cost map, built once: a report draws each house for every episode in it
    and again for the replay page (read only)."""
    spec = house(seed)
    return spec, house_costmap(spec.bounds, spec.walls, spec.furniture)


def scene_map(seed: int) -> dict:
    """House `seed`'s map picture and the affine (ax, bx, ay, by) from world metres to its pixels:
    column = ax * x + bx, row = ay * y + by."""
    spec, costmap = scene(seed)
    fig, ax = new_map(spec, costmap, PAGE_STYLE)
    finish_map(fig, ax, spec, episode_keys() + house_keys(), f"house {seed}", PAGE_STYLE)
    (c0, r0), (c1, r1) = to_pixels(fig, ax, np.array([[0.0, 0.0], [1.0, 1.0]]))
    return {"src": figure_uri(fig), "affine": [c1 - c0, c0, r1 - r0, r0]}


def path_times(episode: dict) -> tuple[list[float], bool]:
    """The episode time at each trajectory point, and whether the file recorded them (else they
    are spread along the path at `BASE_SPEED`, clamped to the episode's end)."""
    if episode.get("trajectory_t"):
        return list(episode["trajectory_t"]), True
    points = np.array(episode["trajectory"], dtype=float)
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    return np.minimum(along / BASE_SPEED, episode["t_end"]).round(2).tolist(), False


def grasp_text(episode: dict) -> str:
    """The grasp's scores in words, from the record's metric terms."""
    terms = episode.get("grasp_terms") or []
    if not terms:
        return "no grasp scored"
    counts = Counter(round(t["score"], 1) for t in terms)
    each = ", ".join(f"{score:.1f}" + (f" x{n}" if n > 1 else "") for score, n in sorted(counts.items(), reverse=True))
    collide = sum(not t["collision_free"] for t in terms)
    lift = f"; {episode['lift_reason']}" if episode.get("lift_reason") else ""
    return (
        f"grasp points {episode['grasp']:.1f}: the mean over {len(terms)} grasps scoring {each} "
        f"({collide} in collision){lift}"
    )


def grasp_time(episode: dict) -> float | None:
    """When the grasps were scored: the accepted grasp, or the end of an episode that failed there."""
    if episode.get("t_grasp") is not None:
        return episode["t_grasp"]
    return episode["t_end"] if episode.get("stage") == "START_GSP" else None


def arm_replay(episode: dict) -> dict:
    """The arm's motions and refusals of a record, rounded for the page; empty lists for the free
    hand and for results files from before MOMA's arm."""
    refusals = [
        {**r, "t": round(r["t"], 2), "x": round(r["x"], 3), "y": round(r["y"], 3), "yaw": round(r["yaw"], 3)}
        for r in episode.get("arm_refusals") or []
    ]
    return {"arm_motions": list(episode.get("arm_motions") or []), "arm_refusals": refusals}


def episode_replay(episode: dict, recorder: Recorder | None = None, note: str = "") -> dict:
    """The page's data for one episode; with a recording, also its frames and grasp picture."""
    spec, _ = scene(episode["scene_seed"])
    times, timed = path_times(episode)
    data = {
        "title": f"scene {episode['scene_seed']}, episode {episode['episode_seed']}",
        "instruction": episode["instruction"],
        "outcome": outcome(episode),
        "map": f"scene{episode['scene_seed']}",
        "path": episode["trajectory"],
        "times": times,
        "timed": timed,
        "target": list(spec.objects[episode["target"]["index"]].position[:2]),
        "goals": [list(footprint) for footprint in goal_tables(spec, episode["goal_room"])],
        "stages": stage_times(episode),
        "t_end": episode["t_end"],
        "grasp": {"t": grasp_time(episode), "text": grasp_text(episode), "src": None},
        **arm_replay(episode),
        "frames": [],
        "note": note,
    }
    if recorder is not None:
        captures = recorder.captures[:: max(1, math.ceil(len(recorder.captures) / MAX_FRAMES))]
        data["frames"] = [[round(c.time, 2), c.frame.camera, data_uri(frame_picture(c.frame))] for c in captures]
        if getattr(recorder.agent, "last_grasps", None) is not None:
            request, grasps, scores = recorder.agent.last_grasps
            buffer = io.BytesIO()
            title = f"{episode['target']['category'].replace('_', ' ')}: predicted grasps"
            save_grasp_view(buffer, request.target, grasps, scores, request.scene, title=title, dpi=60)
            data["grasp"]["src"] = data_uri(buffer.getvalue(), "png")
    return data


def _rerun_note(recorded: dict, rerun: dict, clock: str) -> str:
    if clock != "sim":
        return "Re-simulated on the sim clock (the run used the realtime clock, which does not repeat exactly)."
    if abs(recorded["total"] - rerun["total"]) < 1e-6 and recorded["state"] == rerun["state"]:
        return "Re-simulated on the sim clock: the same scores as the results file."
    return f"Re-simulated on the sim clock: total {rerun['total']:.1f}, the results file says {recorded['total']:.1f}."


@dataclass(frozen=True)
class RunReplays:
    """The page's data for every episode of one results file."""

    episodes: list[dict]
    not_rebuilt: str | None = None
    """Why no episode was re-simulated: the run's agent cannot be built here; None when it can."""


def _replay_config(data: dict) -> EvalConfig:
    """A results file's run on the sim clock, its agent built once to check that this process can
    build it; ValueError (one line) where it cannot."""
    header = {key: data.get(key) for key in ("agent", "track", "rules", "segmentation", "segmenter", "detector")}
    robot = data.get("robot") or "free-hand"  # results files before MOMA's arm
    config = EvalConfig(**header, agent_options=data.get("agent_options") or {}, clock="sim", robot=robot)
    config.build_agent()
    return config


def run_replays(data: dict, replays: int, world: World | None = None) -> RunReplays:
    """The page's data for every episode of one results file; the first `replays` re-simulated
    where its agent can be built here, in `world` where it carries the run's robot."""
    config, not_rebuilt = None, None
    if replays > 0 and data["episodes"]:
        try:
            config = _replay_config(data)
        except ValueError as error:
            not_rebuilt = f"agent {data['agent']!r} cannot be rebuilt here ({error})"
    skipped = f"Not re-simulated: {not_rebuilt or 'the map, path and clock only'}."
    episodes = []
    for k, episode in enumerate(data["episodes"]):
        if config is not None and k < replays:
            if world is None or world.config.robot_kind != config.robot:
                world = config.build_world()
            rerun, recorder = record_episode(config, episode["scene_seed"], episode["episode_seed"], world)
            episodes.append(episode_replay(rerun, recorder, _rerun_note(episode, rerun, data["clock"])))
        else:
            episodes.append(episode_replay(episode, note=skipped))
    return RunReplays(episodes, not_rebuilt)
