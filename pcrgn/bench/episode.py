"""The server side of one MRGNC episode: the state machine, the clocks and the scores.

States: START_NAV -> (declare_arrival) -> START_GSP -> (submit_grasps) -> START_NAV_GOAL ->
(request_place) -> FINISHED. A request out of order, or a failed check (arrival too far, a
grasp scoring 0, placement too far from a goal-room table), ends the episode in FAILED and
keeps the score earned so far. Sensing and motion requests are allowed in any running state;
a refused motion raises to the agent and changes nothing. Any request after the kill time
fails the episode.

Clocks: `sim` counts simulated robot time only (exactly reproducible); `realtime` adds the
agent's measured compute time between requests, as the challenge's wall clock did.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pcrgn.bench.protocol import EpisodeOver
from pcrgn.bench.rules import CLOCKS, Rules, check_choice
from pcrgn.bench.tasks import Task
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasp_quality import (
    GraspScores,
    ObjectModelPoints,
    mean_grasp_score,
)
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import make_pose
from pcrgn.sim.arm.ik import MOVEIT_TOLERANCE
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.planner import UnreachableGoal, path_distances, path_length, plan_path
from pcrgn.sim.replies import Move, PlacementError
from pcrgn.sim.robot import ReachError
from pcrgn.sim.world import World

START_NAV, START_GSP, START_NAV_GOAL, FINISHED, FAILED = (
    "START_NAV",
    "START_GSP",
    "START_NAV_GOAL",
    "FINISHED",
    "FAILED",
)
GRASP_FRAMES = ("world", "head", "hand")
MAX_CHECKED_GRASPS = 50
"""The most grasps one `grasp_refusals` request checks."""


def _request(method: Callable) -> Callable:
    """Make `method` a protocol request: the agent's compute time before it is accounted, a
    finished or overdue episode refuses it, and the agent's clock restarts when it returns."""

    @functools.wraps(method)
    def request(self: Episode, *args, **kwargs):
        self._begin(method.__name__)
        try:
            return method(self, *args, **kwargs)
        finally:
            self._end()

    return request


@dataclass
class EpisodeLog:
    """Everything measured during one episode, for the result record."""

    state: str = START_NAV
    stage: str = START_NAV
    """The furthest state reached."""
    failure: str | None = None
    t_search: float | None = None
    arrival_distance: float | None = None
    t_grasp: float | None = None
    grasp: float = 0.0
    grasp_terms: list[dict] = field(default_factory=list)
    lift: bool | None = None
    lift_reason: str | None = None
    t_place: float | None = None
    place_distance: float | None = None
    compute_seconds: float = 0.0
    path_length: float = 0.0
    path_at_arrival: float = 0.0
    """Path driven until arrival was declared: SPL compares it with the shortest path."""
    trajectory: list[tuple[float, float]] = field(default_factory=list)
    trajectory_times: list[float] = field(default_factory=list)
    """Episode time (s) at each trajectory point, spread along a move by distance."""
    requests: int = 0


class Episode:
    """One episode on a world: the protocol the agent talks to, and the referee."""

    def __init__(self, world: World, task: Task, target_index: int, rules: Rules, clock: str, segmentation: bool):
        self.world, self.task, self.rules = world, task, rules
        self.clock = check_choice(clock, CLOCKS, "clock")
        self.target_index = target_index
        world.reset(task.scene_seed, task.episode_seed, allow_segmentation=segmentation)
        self.segmentation = segmentation
        self.log = EpisodeLog()
        x, y, _ = world.base
        self.log.trajectory.append((x, y))
        self.log.trajectory_times.append(0.0)
        self.start = (x, y)
        self.shortest_path = self._shortest_search_path()
        points, normals = world.scene.object_models[target_index].surface_points()
        self._target_model = (points, normals)
        self._last_return = time.perf_counter()

    # ----- clocks ----------------------------------------------------------------------------
    def now(self) -> float:
        """Elapsed episode time on this episode's clock (s)."""
        return self.world.clock.now + (self.log.compute_seconds if self.clock == "realtime" else 0.0)

    def _begin(self, request: str) -> None:
        """Account the agent's compute time, then refuse requests on a finished or overdue episode."""
        self.log.compute_seconds += time.perf_counter() - self._last_return
        self.log.requests += 1
        if self.log.state in (FINISHED, FAILED):
            raise EpisodeOver(f"{request}: the episode is over ({self.log.state}: {self.log.failure or 'finished'})")
        if self.now() > self.rules.kill_time:
            self.fail(f"killed at {self.rules.kill_time:.0f} s (elapsed {self.now():.1f} s)")
            raise EpisodeOver(self.log.failure)

    def _end(self) -> None:
        self._last_return = time.perf_counter()

    def start_agent_clock(self) -> None:
        """Agent compute counts from now (after the agent's own reset)."""
        self._end()

    def fail(self, reason: str) -> None:
        """End the episode in FAILED with `reason`, keeping the score earned."""
        self.log.state, self.log.failure = FAILED, reason

    def _advance(self, state: str) -> None:
        self.log.state = self.log.stage = state

    def _expect(self, request: str, state: str) -> bool:
        if self.log.state != state:
            self.fail(f"{request} out of order: the episode is in {self.log.state}, it needs {state}")
            return False
        return True

    # ----- sensing and motion (any running state) --------------------------------------------
    @_request
    def sensors(self, camera: str, segmentation: bool = False) -> Frame:
        return self.world.sensors(camera, segmentation)

    @_request
    def cost_map(self) -> CostMap:
        return self.world.cost_map()

    @_request
    def base_pose(self) -> tuple[float, float, float]:
        return self.world.base

    @_request
    def move_to(self, x: float, y: float, yaw: float) -> Move:
        started = self.now()
        move = self.world.move_to(x, y, yaw)
        self.log.path_length += move.length
        self.log.trajectory.extend((float(px), float(py)) for px, py in move.path[1:])
        along = np.cumsum(np.linalg.norm(np.diff(move.path, axis=0), axis=1))
        share = along / along[-1] if len(along) and along[-1] > 0 else np.ones(len(along))
        self.log.trajectory_times.extend((started + share * (self.now() - started)).tolist())
        return move

    @_request
    def look(self, pan: float, tilt: float) -> float:
        return self.world.look(pan, tilt)

    @_request
    def move_hand(self, pose: np.ndarray) -> float:
        return self.world.move_hand(pose)

    @_request
    def stow_hand(self) -> float:
        return self.world.stow_hand()

    # ----- the arm's requests (MRGNC's [MOVEIT] arm commands) ----------------------------------
    @_request
    def arm_joints(self) -> np.ndarray:
        return self._arm("arm_joints").arm_joints()

    @_request
    def set_arm_joints(self, q: np.ndarray) -> float:
        return self._arm("set_arm_joints").set_arm_joints(q)

    @_request
    def set_lift(self, height: float) -> float:
        """The lift alone to `height` (m), the six joints held where they are."""
        world = self._arm("set_lift")
        q = world.arm_joints()
        q[0] = _finite_number(height, "lift height")
        return world.set_arm_joints(q)

    @_request
    def eef_pose(self) -> np.ndarray:
        return self.world.hand_pose()

    @_request
    def set_eef_pose(self, pose: np.ndarray) -> float:
        """The hand to `pose` within MoveIt's tolerances, as the challenge's SET_EEF_POSE (the free hand
        reaches it exactly, as with move_hand)."""
        return self.world.move_hand(pose, tolerance=MOVEIT_TOLERANCE)

    @_request
    def grasp_refusals(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> list[str]:
        """Why the robot cannot take each grasp from where it stands ("" where it can), as MoveIt's
        IK and planning scene would tell it; under the physical rules, whether executing it would be
        refused (its plans too). Nothing moves, and no robot time passes. At most
        `MAX_CHECKED_GRASPS` grasps a request."""
        grasps = self._to_world(grasps, frame)
        if len(grasps) > MAX_CHECKED_GRASPS:
            raise ValueError(f"at most {MAX_CHECKED_GRASPS} grasps a check, got {len(grasps)}")
        return self.world.grasp_refusals(grasps.hand_poses(), executed=self.rules.physical)

    def _arm(self, request: str) -> World:
        """The world, when its robot has joints; ValueError naming `request` with the free hand."""
        if self.world.config.robot_kind == "free-hand":
            raise ValueError(f"{request}: the free hand has no joints (run with --robot moma)")
        return self.world

    # ----- the scored requests ----------------------------------------------------------------
    @_request
    def declare_arrival(self) -> bool:
        """The agent says it is at the target: scored when within the search radius."""
        if not self._expect("declare_arrival", START_NAV):
            return False
        x, y, _ = self.world.base
        target = self.world.object_position(self.target_index)
        distance = float(np.linalg.norm(np.array([x, y, 0.0]) - target))
        self.log.arrival_distance = distance
        if distance >= self.rules.search_radius:
            self.fail(f"arrival declared {distance:.2f} m from the target (needs < {self.rules.search_radius} m)")
            return False
        self.log.t_search = self.now()
        self.log.path_at_arrival = self.log.path_length
        self._advance(START_GSP)
        return True

    @_request
    def submit_grasps(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> float:
        """Score the grasps (first `max_grasps`) on the target's model; returns the grasp score."""
        if not self._expect("submit_grasps", START_GSP):
            return 0.0
        grasps = self._to_world(grasps, frame)[: self.rules.max_grasps]
        position, rotation = self.world.scene.object_pose(self.target_index)
        model = ObjectModelPoints.posed(*self._target_model, rotation, position)
        score, terms = mean_grasp_score(grasps, model, self.rules.max_grasps)
        self.log.grasp_terms = _records(terms)
        if self.world.config.robot_kind != "free-hand" and len(grasps):
            score = self._arm_counted(grasps, terms)
        if self.rules.physical and score > 0:
            score = self._lift(grasps, score)
        self.log.grasp = score
        if score <= 0:
            self.fail(self.log.lift_reason if self.log.lift is False else self._zero_reason())
            return score
        self.log.t_grasp = self.now()
        self._advance(START_NAV_GOAL)
        return score

    def _to_world(self, grasps: GraspSet | np.ndarray, frame: str) -> GraspSet:
        check_choice(frame, GRASP_FRAMES, "grasp frame")
        grasps = grasps if isinstance(grasps, GraspSet) else GraspSet(grasps)
        if frame == "world":
            return grasps
        return grasps.transformed(self.world.camera_pose(frame))

    def _zero_reason(self) -> str:
        """Why the grasps scored 0: the arm's first refusal when it could take none of them."""
        refusals = [record.get("arm_refusal", "") for record in self.log.grasp_terms]
        if refusals and all(refusals):
            return f"the arm can take none of the grasps from here (the first: {refusals[0]})"
        return "the grasps scored 0"

    def _arm_counted(self, grasps: GraspSet, terms: GraspScores) -> float:
        """With the arm, a submitted grasp counts only where the arm can take it from here
        (`World.grasp_refusals`); the others score 0 in the mean, their reason in `grasp_terms`."""
        refusals = self.world.grasp_refusals(grasps[: len(terms.score)].hand_poses())  # those read
        counted = [0.0 if refusal else float(value) for value, refusal in zip(terms.score, refusals)]
        for record, refusal in zip(self.log.grasp_terms, refusals):
            record["arm_refusal"] = refusal
        return float(np.mean(counted))

    def _lift(self, grasps: GraspSet, score: float) -> float:
        """Physical rules: the first grasp must also lift the target for real."""
        try:
            outcome = self.world.execute_grasp(grasps[0])
        except (ReachError, ValueError) as error:
            self.log.lift, self.log.lift_reason = False, f"physical grasp refused: {error}"
            return 0.0
        held = outcome.lifted and outcome.object_index == self.target_index
        self.log.lift = held
        self.log.lift_reason = outcome.reason if held or not outcome.lifted else "lifted another object"
        if not held:
            self.log.lift_reason = f"physical grasp failed: {self.log.lift_reason}"
        return score if held else 0.0

    @_request
    def request_place(self) -> bool:
        """The agent asks to place: scored within the place radius of a goal-room table."""
        if not self._expect("request_place", START_NAV_GOAL):
            return False
        distances = self.world.table_distances(self.task.goal_room)
        distance = min(d for d, _ in distances)
        self.log.place_distance = distance
        if distance >= self.rules.place_radius:
            self.fail(
                f"placement requested {distance:.2f} m from the nearest {self.task.goal_room} table "
                f"(needs < {self.rules.place_radius} m)"
            )
            return False
        requested = self.now()  # T_place ends at the request; the placement's own time is not in it
        try:
            self.world.place(None if self.rules.physical else self.target_index, room=self.task.goal_room)
        except PlacementError as error:
            self.fail(f"placement failed: {error}")
            return False
        self.log.t_place = requested - self.log.t_grasp
        self._advance(FINISHED)
        return True

    # ----- reference quantities ---------------------------------------------------------------
    def _shortest_search_path(self) -> float:
        """Length of the shortest path from the start to any pose that counts as arrived."""
        world, costmap = self.world, self.world.cost_map()
        target = world.object_position(self.target_index)
        distances = path_distances(costmap, self.start)
        rows, cols = np.nonzero(np.isfinite(distances))
        xs, ys = costmap.cell_to_world(rows, cols)
        arrived = np.hypot(np.hypot(xs - target[0], ys - target[1]), target[2]) < self.rules.search_radius
        if not arrived.any():
            raise UnreachableGoal(
                f"episode {self.task}: no reachable pose within {self.rules.search_radius} m of the target"
            )
        best = int(np.argmin(np.where(arrived, distances[rows, cols], np.inf)))
        return path_length(plan_path(costmap, self.start, (xs[best], ys[best])))

    def target_pose(self) -> np.ndarray:
        """The target's current 4x4 pose (privileged: the rules and the oracle only)."""
        position, rotation = self.world.scene.object_pose(self.target_index)
        return make_pose(rotation, position)


def _finite_number(value: object, what: str) -> float:
    """`value` as a float; ValueError naming `what` unless it is one finite number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if not np.isfinite(number):
        raise ValueError(f"{what} must be finite, got {number}")
    return number


def _records(terms: GraspScores) -> list[dict]:
    """Per-grasp metric terms as plain JSON-able dicts."""
    return [
        {"collision_free": bool(c), "s_fc": float(f), "s_n": int(n), "score": float(v)}
        for c, f, n, v in zip(terms.collision_free, terms.s_fc, terms.s_n, terms.score)
    ]
