"""Collision-free motions of the arm: OMPL's RRT-Connect in lift-plus-joint space, then timing.

A motion is planned before anything moves, and refused with its reason when it cannot be had:
a start or goal outside the joint limits or in collision, or no plan within the time budget.
A straight joint-space segment from start to goal that is already collision-free is used as is.
Otherwise RRT-Connect searches in lift-plus-joint space, first the box around start and goal,
then the whole box of the joint limits, with MuJoCo's contacts as the state validity check.
OMPL's path simplifier shortens what it finds (each change re-checked), and a last pass joins
each kept waypoint straight to the farthest later one in sight (`farthest_in_sight`), kept when
its trajectory is faster. Motions are checked at a resolution that no point of the arm moves
more than `PlannerSettings.resolution` between two checked states (from the checker's lever
arms), so a 1 cm obstacle cannot be skipped. OMPL's random generator is seeded per motion, so a
run on the simulated clock plans the same motions every time (unless a search runs out of time,
which depends on the machine).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.timing import Trajectory, time_path
from pcrgn.sim.robot import ReachError

REFUSALS = (
    "start outside joint limits",
    "goal outside joint limits",
    "start in collision",
    "goal in collision",
    "no plan within budget",
    "retraced path collides",
)
"""Why a motion is refused, in the order they are tested."""
JIGGLE_DEPTH = 0.005
"""A start in contact no deeper than this (m; physics leaves the arm touching what it just let go) is
first moved out of it to a free state nearby, as MoveIt's FixStartStateCollision adapter does..."""
JIGGLE_RADIUS, JIGGLE_ROUNDS, JIGGLE_SAMPLES = 0.05, 5, 20
"""...sampled up to this far on each joint (rad; m for the lift), in rounds of growing radius."""
Simplify = Literal["shortcut", "max", "bspline", "none"]
SIMPLIFY: tuple[str, ...] = ("shortcut", "max", "bspline", "none")
SHORTCUT_ROUNDS = 2
"""Rounds of vertex removal and partial shortcuts in "shortcut": a third gained little (the study)."""
LOCAL_SHARE = 0.5
"""The share of the budget the search within the box around start and goal may take before the
search of the whole joint-limit box takes the rest."""
LIMIT_SLACK = 1e-6
"""How far past a joint limit a start may lie (m, rad) and be clipped onto it: rounding of a
configuration that the arm reached."""

ou.setLogLevel(ou.LogLevel.LOG_NONE)  # refusals carry their reasons; OMPL's console chatter is noise


class MotionRefused(ReachError):
    """A motion the planner refuses before anything moves; `reason` is one of REFUSALS."""

    def __init__(self, reason: str, detail: str) -> None:
        if reason not in REFUSALS:
            raise ValueError(f"reason must be one of {REFUSALS}, got {reason!r}")
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


@dataclass(frozen=True)
class PlannerSettings:
    """How a motion is planned."""

    budget: float = 2.0
    """Seconds RRT-Connect may search for one motion before it is refused."""
    resolution: float = 0.01
    """The most any point of the arm moves between two checked states (m)."""
    seed: int = 0
    """Seeds OMPL's random generator for each motion."""
    box_margin: float = 1.0
    """RRT-Connect first searches the box spanned by start and goal, widened by this on every joint
    (rad; m for the lift) and cut to the limits, then the whole joint-limit box: joints 1, 4 and 6
    turn two full turns each way, where paths wander. 0 searches the whole box at once."""
    simplify: Simplify = "shortcut"
    """How OMPL's path simplifier treats a planned path: "shortcut" (two rounds of vertex removal
    and partial shortcuts, then vertex removal), "max" (`simplifyMax`: shortcuts until nothing
    improves, then B-spline smoothing), "bspline" ("shortcut", then B-spline smoothing) or "none";
    "shortcut" ends with `farthest_in_sight`.
    The trajectory rests at every waypoint, so smoothing's many waypoints make a motion slower;
    `studies/arm_planning` measured the choices."""

    def __post_init__(self) -> None:
        if not 0.0 < self.budget <= 60.0:
            raise ValueError(f"budget must be in (0, 60] s, got {self.budget}")
        if not 0.001 <= self.resolution <= 0.05:
            raise ValueError(f"resolution must be in [0.001, 0.05] m, got {self.resolution}")
        if not 0 <= self.seed < 2**31 - 1:
            raise ValueError(f"seed must be in [0, 2**31 - 1), got {self.seed}")
        if not 0.0 <= self.box_margin <= 10.0:
            raise ValueError(f"box_margin must be in [0, 10] rad, got {self.box_margin}")
        if self.simplify not in SIMPLIFY:
            raise ValueError(f"simplify must be one of {SIMPLIFY}, got {self.simplify!r}")


@dataclass(frozen=True)
class MotionPlan:
    """A collision-checked joint path from start to goal and its timed trajectory."""

    waypoints: np.ndarray
    """(K, 7) joint vectors; every straight segment between them was checked (but the first, where a
    start in shallow contact was first moved out of it: `JIGGLE_DEPTH`)."""
    trajectory: Trajectory
    planned: bool
    """False when the straight segment start -> goal was free and used as is."""
    planned_length: float
    """Joint-space length of RRT-Connect's path before simplification (the straight length when not planned)."""
    seconds: float
    """Wall time spent planning, simplifying and timing."""

    @property
    def duration(self) -> float:
        """Seconds the motion takes on the arm."""
        return self.trajectory.duration

    @property
    def length(self) -> float:
        """Joint-space length of the path."""
        return path_length(self.waypoints)


def path_length(waypoints: np.ndarray) -> float:
    """The summed joint-space length of the straight segments between `waypoints` ((K, 7))."""
    return float(np.sum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1)))


def check_joint_vector(q: np.ndarray, config: ArmConfig, name: str, slack: float = 0.0) -> np.ndarray:
    """`q` as a (7,) float array clipped onto the limits. ValueError if it is not 7 finite numbers;
    MotionRefused naming the joint if it lies more than `slack` outside the limits (the lift's
    0-0.49 m among them)."""
    array = np.asarray(q, dtype=float)
    if array.shape != (7,):
        raise ValueError(f"{name} must be 7 joint values (lift, joints 1-6), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} has non-finite entries: {array}")
    outside = np.flatnonzero((array < config.lower - slack) | (array > config.upper + slack))
    if len(outside):
        k = int(outside[0])
        unit, low, high = ("m" if k == 0 else "rad"), config.lower[k], config.upper[k]
        detail = f"{config.joint_names[k]} {array[k]:.4f} {unit} outside [{low:.4f}, {high:.4f}] {unit}"
        raise MotionRefused(f"{name} outside joint limits", detail)
    return np.clip(array, config.lower, config.upper)


def plan_motion(
    checker: CollisionChecker,
    config: ArmConfig,
    start: np.ndarray,
    goal: np.ndarray,
    settings: PlannerSettings | None = None,
) -> MotionPlan:
    """A collision-free motion from joint vector `start` to `goal`, or MotionRefused with the reason
    (ValueError for a malformed vector). Nothing in the world moves."""
    settings = settings or PlannerSettings()
    began = time.perf_counter()
    start = check_joint_vector(start, config, "start", LIMIT_SLACK)
    goal = check_joint_vector(goal, config, "goal")
    escape = None
    for name, q in (("start", start), ("goal", goal)):
        if checker.in_collision(q):
            contact = checker.contacts(q)[0]
            shallow = name == "start" and contact.depth <= JIGGLE_DEPTH
            escape = _free_nearby(checker, config, q, settings.seed) if shallow else None
            if escape is None:
                raise MotionRefused(
                    f"{name} in collision", f"{contact.arm} meets {contact.other} ({1000 * contact.depth:.1f} mm deep)"
                )
    if escape is not None:  # out of the shallow contact first, as MoveIt's FixStartStateCollision does
        plan = plan_motion(checker, config, escape, goal, settings)
        waypoints = np.array([start, *plan.waypoints])
        return MotionPlan(waypoints, time_path(waypoints, config), True, plan.planned_length, _since(began))
    step = motion_resolution(checker, settings.resolution)
    if segment_free(checker, start, goal, step):
        waypoints = np.array([start, goal])
        return MotionPlan(waypoints, time_path(waypoints, config), False, path_length(waypoints), _since(began))
    boxes = _search_boxes(start, goal, config, settings.box_margin)
    for k, box in enumerate(boxes):
        budget = settings.budget * LOCAL_SHARE if k < len(boxes) - 1 else settings.budget - _since(began)
        found = _search(checker, box, step, start, goal, max(budget, 0.0), settings)
        if found is not None:
            planned_length, waypoints = found
            trajectory = time_path(waypoints, config)
            if settings.simplify == "shortcut":
                shortcut = farthest_in_sight(checker, waypoints, step)
                waypoints, trajectory = _faster_of(waypoints, trajectory, shortcut, config)
            return MotionPlan(waypoints, trajectory, True, planned_length, _since(began))
    raise MotionRefused("no plan within budget", f"RRT-Connect found no path in {settings.budget:g} s")


def _free_nearby(checker: CollisionChecker, config: ArmConfig, q: np.ndarray, seed: int) -> np.ndarray | None:
    """A collision-free joint vector near `q`, which is in contact: seeded samples at growing
    distances up to JIGGLE_RADIUS on every joint (m for the lift), the nearest free one first
    found; None when none is free."""
    rng = np.random.default_rng(seed)
    for radius in np.linspace(JIGGLE_RADIUS / JIGGLE_ROUNDS, JIGGLE_RADIUS, JIGGLE_ROUNDS):
        for _ in range(JIGGLE_SAMPLES):
            nearby = np.clip(q + rng.uniform(-radius, radius, size=q.shape), config.lower, config.upper)
            if not checker.in_collision(nearby):
                return nearby
    return None


def plan_along(
    checker: CollisionChecker, config: ArmConfig, waypoints: np.ndarray, settings: PlannerSettings | None = None
) -> MotionPlan:
    """The timed motion through joint `waypoints` ((K, 7), a path known to have been free, such as the
    one that brought the arm where it is, reversed), each segment checked again and the path shortened
    where a straight segment is free (`farthest_in_sight`); MotionRefused when a segment collides now."""
    settings = settings or PlannerSettings()
    began = time.perf_counter()
    waypoints = np.asarray(waypoints, dtype=float)
    step = motion_resolution(checker, settings.resolution)
    for k, (start, goal) in enumerate(itertools.pairwise(waypoints)):
        if checker.in_collision(goal) or not segment_free(checker, start, goal, step):
            raise MotionRefused("retraced path collides", f"at its segment {k + 1} of {len(waypoints) - 1}")
    shortcut = farthest_in_sight(checker, waypoints, step)
    waypoints, trajectory = _faster_of(waypoints, time_path(waypoints, config), shortcut, config)
    return MotionPlan(waypoints, trajectory, True, path_length(waypoints), _since(began))


def _faster_of(
    waypoints: np.ndarray, trajectory: Trajectory, shortcut: np.ndarray, config: ArmConfig
) -> tuple[np.ndarray, Trajectory]:
    """(waypoints, trajectory) of the path that executes faster, `waypoints` or its `shortcut`: one
    straight segment in place of two is shorter, but its rest-to-rest time need not be (its
    direction may meet tighter limits), so both are timed."""
    timed = time_path(shortcut, config)
    return (shortcut, timed) if timed.duration < trajectory.duration else (waypoints, trajectory)


def _search_boxes(
    start: np.ndarray, goal: np.ndarray, config: ArmConfig, margin: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The (lower, upper) boxes RRT-Connect searches in turn: around start and goal, then the limits."""
    limits = (config.lower, config.upper)
    if margin == 0:
        return [limits]
    low, high = np.minimum(start, goal) - margin, np.maximum(start, goal) + margin
    return [(np.maximum(config.lower, low), np.minimum(config.upper, high)), limits]


def segment_free(checker: CollisionChecker, start: np.ndarray, goal: np.ndarray, step: float) -> bool:
    """Whether the straight joint-space segment start -> goal is collision-free, checked every
    `step` (joint space; `motion_resolution` gives the planner's). The planner's first test: an
    approach along a grasp's axis can ask it alone."""
    count = max(1, int(np.ceil(np.linalg.norm(goal - start) / step)))
    return not any(checker.in_collision(start + (goal - start) * (k / count)) for k in range(1, count))


def _search(
    checker: CollisionChecker,
    box: tuple[np.ndarray, np.ndarray],
    step: float,
    start: np.ndarray,
    goal: np.ndarray,
    budget: float,
    settings: PlannerSettings,
) -> tuple[float, np.ndarray] | None:
    """RRT-Connect within `box` ((lower, upper)) for `budget` seconds, then the simplifier: (the raw
    path's length, the simplified (K, 7) waypoints), or None when no path was found in time."""
    setup = _setup(checker, box, step, settings.seed)
    space_information = setup.getSpaceInformation()
    setup.setStartAndGoalStates(_state(space_information, start), _state(space_information, goal))
    setup.setPlanner(og.RRTConnect(space_information))
    if setup.solve(budget).getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        return None
    path = setup.getSolutionPath()
    planned_length = path.length()
    _simplify(setup.getPathSimplifier(), path, settings.simplify)
    waypoints = np.array([[state[i] for i in range(7)] for state in path.getStates()])
    waypoints[0], waypoints[-1] = start, goal
    return planned_length, waypoints


def farthest_in_sight(checker: CollisionChecker, waypoints: np.ndarray, step: float) -> np.ndarray:
    """`waypoints` ((K, 7)) with each kept waypoint joined straight to the farthest later one whose
    segment is collision-free (checked every `step`), skipping those between: fewer waypoints for
    the trajectory to rest at. OMPL's vertex removal tries random pairs; this pass, deterministic,
    tries every later waypoint."""
    kept, last = [0], len(waypoints) - 1
    while kept[-1] < last:
        i = kept[-1]
        j = next(j for j in range(last, i, -1) if j == i + 1 or segment_free(checker, waypoints[i], waypoints[j], step))
        kept.append(j)
    return waypoints[kept]


def max_penetration_along(checker: CollisionChecker, trajectory: Trajectory, step: float) -> float:
    """The deepest contact (m) of the arm over `trajectory` sampled every `step` seconds."""
    positions = trajectory.sample(trajectory.times(step))[0]
    return max(checker.max_penetration(q) for q in positions)


def motion_resolution(checker: CollisionChecker, resolution: float) -> float:
    """The longest joint-space step (Euclidean) over which no point of the arm moves more than
    `resolution` (m): a step d moves a point at most sum_i r_i |d_i| <= |r| |d| for lever arms r."""
    return resolution / float(np.linalg.norm(checker.lever_arms))


def _setup(checker: CollisionChecker, box: tuple[np.ndarray, np.ndarray], step: float, seed: int) -> og.SimpleSetup:
    """An OMPL problem over `box` with `checker` as the validity check and motions checked every
    `step` (joint space); the random generator is seeded first, so that every generator the setup
    makes draws the same numbers."""
    ou.RNG.setSeed(seed + 1)  # OMPL ignores a seed of 0
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for k in range(7):
        bounds.setLow(k, float(box[0][k]))
        bounds.setHigh(k, float(box[1][k]))
    space.setBounds(bounds)
    space.setLongestValidSegmentFraction(step / space.getMaximumExtent())
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda state: not checker.in_collision(np.array([state[i] for i in range(7)])))
    return setup


def _simplify(simplifier: og.PathSimplifier, path: og.PathGeometric, how: Simplify) -> None:
    """Shorten `path` in place as `how` says (PlannerSettings.simplify); every change is re-checked
    by OMPL at the motion resolution, so the path stays valid."""
    if how == "max":
        simplifier.simplifyMax(path)
        return
    if how in ("shortcut", "bspline"):
        for _ in range(SHORTCUT_ROUNDS):
            removed, shortened = simplifier.reduceVertices(path), simplifier.partialShortcutPath(path)
            if not (removed or shortened):
                break
        simplifier.reduceVertices(path)
    if how == "bspline":
        simplifier.smoothBSpline(path)


def _state(space_information: ob.SpaceInformation, q: np.ndarray) -> ob.State:
    state = space_information.allocState()
    for k in range(7):
        state[k] = float(q[k])
    return state


def _since(began: float) -> float:
    return time.perf_counter() - began
