"""Running one episode end to end: task, episode, agent, and the result record."""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

from pcrgn.agents import make_agent
from pcrgn.agents.base import Agent
from pcrgn.bench.episode import FAILED, FINISHED, Episode, EpisodeOver
from pcrgn.bench.protocol import Client
from pcrgn.bench.rules import (
    CLOCKS,
    RULES,
    SEGMENTATION_BY_TRACK,
    TRACKS,
    Rules,
    check_choice,
    place_score,
    search_score,
    track_scores,
)
from pcrgn.bench.tasks import make_task
from pcrgn.geometry.frame import Frame
from pcrgn.grasp.registry import check_detector
from pcrgn.perception.registry import check_segmenter
from pcrgn.sim.house.generate import validate_seed
from pcrgn.sim.world import World
from pcrgn.weights import read_manifest


@dataclass(frozen=True)
class EvalConfig:
    """What an evaluation run measures; recorded at the top of every results file."""

    agent: str
    """Registered agent name."""
    track: str = "easy"
    """easy | normal | grasp | search: which total is reported."""
    rules: str = "mrgnc"
    """mrgnc (the challenge's) | physical (grasp and placement executed for real)."""
    clock: str = "realtime"
    """realtime (simulated + agent compute time) | sim (simulated only, reproducible)."""
    segmentation: bool | None = None
    """Ground-truth segmentation allowed; None takes the track's MRGNC channel default."""
    segmenter: str | None = None
    """A registered segmenter for agents that take one; None lets the agent choose by the track."""
    detector: str | None = None
    """A registered grasp detector for agents that take one; None: the agent's default."""

    def __post_init__(self) -> None:
        check_choice(self.track, TRACKS, "track")
        check_choice(self.rules, RULES, "rules")
        check_choice(self.clock, CLOCKS, "clock")
        if self.segmenter is not None:
            check_segmenter(self.segmenter)
        if self.detector is not None:
            check_detector(self.detector)

    @property
    def segmentation_allowed(self) -> bool:
        return SEGMENTATION_BY_TRACK[self.track] if self.segmentation is None else self.segmentation

    def header(self) -> dict:
        """What a results file's episodes were run with: a rerun resumes a file only if it matches,
        the shipped weights included (new weights would otherwise finish an old run)."""
        return (
            {
                "agent": self.agent,
                "track": self.track,
                "rules": self.rules,
                "clock": self.clock,
                "segmentation": self.segmentation_allowed,
            }
            | {k: v for k, v in (("segmenter", self.segmenter), ("detector", self.detector)) if v is not None}
            | {"weights": shipped_weights()}
        )


def shipped_weights() -> dict[str, str | None]:
    """The SHA-256 (first 16 hex digits, from the manifests) of the shipped segmenter and grasp
    detector weights, and the segmenter's default backend (float or 8-bit graphs detect a little
    differently); None for a file without a manifest. `segmenter_verifier` too where a verifier
    is shipped beside the segmenter (`verifier.py`)."""
    from pcrgn.grasp.learned.weights import SHIPPED as GRASP
    from pcrgn.perception.learned.verifier import SHIPPED_VERIFIER
    from pcrgn.perception.learned.weights import SHIPPED as SEGMENTER

    def digest(recorded: dict) -> str | None:
        return recorded["sha256"][:16] if recorded else None

    segmenter = read_manifest(SEGMENTER)
    found = {
        "segmenter": digest(segmenter),
        "segmenter_backend": segmenter.get("backend"),
        "grasp_detector": digest(read_manifest(GRASP)),
    }
    if SHIPPED_VERIFIER.is_file():
        found["segmenter_verifier"] = digest(read_manifest(SHIPPED_VERIFIER))
    return found


def run_episode(
    config: EvalConfig,
    scene_seed: int,
    episode_seed: int,
    world: World | None = None,
    agent: Agent | None = None,
    observer: Callable[[Frame], None] | None = None,
) -> dict:
    """Run one episode and return its result record (JSON-able).

    `agent` overrides the registered one (the demo inspects it afterwards); `observer` sees
    every frame the agent receives.
    """
    scene_seed, episode_seed = validate_seed(scene_seed, "scene_seed"), validate_seed(episode_seed, "episode_seed")
    world = world or World()
    agent = agent or make_agent(config.agent, config.segmenter, config.detector)
    task, target = make_task(world.load(scene_seed), episode_seed)
    rules = Rules(config.rules)
    episode = Episode(world, task, target, rules, config.clock, config.segmentation_allowed)
    error = None
    started = time.perf_counter()
    try:
        agent.reset(task)
        episode.start_agent_clock()
        agent.run(Client(episode, privileged=agent.privileged, observer=observer))
    except EpisodeOver:
        pass
    except Exception as exc:  # an agent's bug must not stop the evaluation
        error = f"{type(exc).__name__}: {exc}"
        if episode.log.state not in (FINISHED, FAILED):
            episode.fail(f"agent raised {error}")
        error = error + "\n" + traceback.format_exc(limit=4)
    log = episode.log
    if log.state not in (FINISHED, FAILED):
        log.failure = f"the agent stopped in {log.state}"
    scores = track_scores(log.t_search, log.grasp, log.t_place, rules)
    found = log.t_search is not None
    spl = episode.shortest_path / max(log.path_at_arrival, episode.shortest_path, 1e-9) if found else 0.0
    return {
        "scene_seed": scene_seed,
        "episode_seed": episode_seed,
        "instruction": task.instruction,
        "target": {"category": task.target_category, "room": task.target_room, "index": target},
        "goal_room": task.goal_room,
        "privileged": agent.privileged,
        "segmenter": getattr(getattr(agent, "segmenter", None), "name", None),
        "detector": config.detector,
        "total": scores[config.track],
        "tracks": scores,
        "search": search_score(log.t_search, rules),
        "grasp": log.grasp,
        "place": place_score(log.t_place, rules),
        "state": log.state,
        "stage": log.stage,
        "failure": log.failure,
        "error": error,
        "t_search": log.t_search,
        "t_grasp": log.t_grasp,
        "t_place": log.t_place,
        "t_end": episode.now(),
        "arrival_distance": log.arrival_distance,
        "place_distance": log.place_distance,
        "path_length": log.path_length,
        "shortest_path": episode.shortest_path,
        "spl": spl,
        "lift": log.lift,
        "lift_reason": log.lift_reason,
        "grasp_terms": log.grasp_terms,
        "compute_s": log.compute_seconds,
        "wall_s": time.perf_counter() - started,
        "requests": log.requests,
        "trajectory": [[round(x, 3), round(y, 3)] for x, y in log.trajectory],
        "trajectory_t": [round(t, 2) for t in log.trajectory_times],
    }
