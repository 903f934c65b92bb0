"""Running one episode end to end: task, episode, agent, and the result record."""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from pcrgn.agents import make_agent, recorded_options
from pcrgn.agents.base import Agent
from pcrgn.bench.episode import FAILED, FINISHED, Episode
from pcrgn.bench.episode_client import EpisodeClient
from pcrgn.bench.protocol import EpisodeOver
from pcrgn.bench.rules import (
    CLOCKS,
    RULES,
    RULES_VERSION,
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
from pcrgn.runner.provenance import run_provenance
from pcrgn.sim.arm.motion import ArmMotion
from pcrgn.sim.house.generate import validate_seed
from pcrgn.sim.robot import DEFAULT_ROBOT
from pcrgn.sim.scene import ROBOT_KINDS
from pcrgn.sim.world import World, WorldConfig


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
    agent_options: dict[str, object] = field(default_factory=dict)
    """Fields of the agent's config to set (`--agent-option name=value`), as text or values; kept
    as the results file records them (`agents.recorded_options`)."""
    robot: str = DEFAULT_ROBOT
    """moma (MOMA's lift and Kinova arm, the default) | free-hand (the floating hand): the World's robot_kind."""

    def __post_init__(self) -> None:
        check_choice(self.robot, ROBOT_KINDS, "robot")
        check_choice(self.track, TRACKS, "track")
        check_choice(self.rules, RULES, "rules")
        check_choice(self.clock, CLOCKS, "clock")
        if self.segmenter is not None:
            check_segmenter(self.segmenter)
        if self.detector is not None:
            check_detector(self.detector)
        object.__setattr__(self, "agent_options", recorded_options(self.agent, self.agent_options))

    @property
    def segmentation_allowed(self) -> bool:
        return SEGMENTATION_BY_TRACK[self.track] if self.segmentation is None else self.segmentation

    def build_world(self) -> World:
        """A World with this run's robot (default cameras)."""
        return World(WorldConfig(robot_kind=self.robot))

    def build_agent(self) -> Agent:
        """A fresh agent of this run: its name, modules and options."""
        return make_agent(self.agent, self.segmenter, self.detector, self.agent_options)

    def header(self, agent_provenance: Mapping[str, str | None] | None = None) -> dict:
        """What a results file's episodes were run with, then the session's `provenance`. A rerun
        resumes a file only if all but the provenance match (`results.load`): the agent's options
        and its own provenance (its weights: new weights would otherwise finish an old run) and
        the rules version included. `agent_provenance`: the agent's, None for that of the agent
        this config builds."""
        if agent_provenance is None:
            agent_provenance = self.build_agent().provenance()
        return {
            "agent": self.agent,
            "robot": self.robot,
            "track": self.track,
            "rules": self.rules,
            "clock": self.clock,
            "segmentation": self.segmentation_allowed,
            "segmenter": self.segmenter,
            "detector": self.detector,
            "agent_options": self.agent_options,
            "agent_provenance": dict(agent_provenance),
            "rules_version": RULES_VERSION,
            "provenance": run_provenance(),
        }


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
    every frame the agent receives. A given `world` must carry the run's robot (ValueError).
    """
    scene_seed, episode_seed = validate_seed(scene_seed, "scene_seed"), validate_seed(episode_seed, "episode_seed")
    world = world or config.build_world()
    if world.config.robot_kind != config.robot:
        raise ValueError(f"the world carries the {world.config.robot_kind} robot, the run the {config.robot}")
    agent = agent or config.build_agent()
    task, target = make_task(world.load(scene_seed), episode_seed)
    rules = Rules(config.rules)
    episode = Episode(world, task, target, rules, config.clock, config.segmentation_allowed)
    error = None
    started = time.perf_counter()
    try:
        agent.reset(task)
        episode.start_agent_clock()
        agent.run(EpisodeClient(episode, privileged=agent.privileged, observer=observer))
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
        "max_penetration_m": world.max_penetration_m,
        **arm_times(world),
        "arm_motions": [arm_motion_record(m) for m in world.arm_motions],
        "arm_refusals": list(world.refused_motions),
        "trajectory": [[round(x, 3), round(y, 3)] for x, y in log.trajectory],
        "trajectory_t": [round(t, 2) for t in log.trajectory_times],
    }


def arm_motion_record(motion: ArmMotion) -> dict:
    """One executed arm motion for the results file: what asked, when (s), its robot time (s),
    whether it was planned (False: one straight joint-space segment) and its deepest contact (m)."""
    return {
        "what": motion.what,
        "t": round(motion.started, 3),
        "duration": round(motion.duration, 3),
        "planned": motion.planned,
        "penetration_m": motion.max_penetration_m,
    }


def arm_times(world: World) -> dict[str, float | None]:
    """Wall seconds the episode's arm motions spent in IK and in planning (None without an arm)."""
    if world.config.robot_kind == "free-hand":
        return {"arm_ik_s": None, "arm_planning_s": None}
    motions = world.arm_motions
    return {
        "arm_ik_s": float(sum(m.ik_seconds for m in motions)),
        "arm_planning_s": float(sum(m.planning_seconds for m in motions)),
    }
