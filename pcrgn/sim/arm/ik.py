"""Inverse kinematics of the arm: the lift and the six joints that put the hand at a pose.

Two step rules share one search (`ArmIK`): a damped least squares (DLS) step on MuJoCo's site
Jacobian, with the joints at a limit frozen and the others clamped to theirs, and mink's
differential IK, a quadratic program per step with the joint limits and a collision-avoidance
limit that keeps the arm clear of the scene (solved with daqp). Each search tries first from
`q_start`, then from seeded random configurations within the limits; a converged solution counts
only if the collision checker (`collision.py`) passes it. `studies/arm_ik` measured both on the
issue's test: DLS solves as many poses in half the time, so it is the default; mink stays
selectable for that comparison.

A failure says why: "out of reach" (no try gets within tolerance, not even without the limits),
"joint limits" (only a try that ignores the limits gets there) or "collision" (the pose is
reached only by solutions that collide). The solver works on its own MjData, copied from the
world's at each call, so solving moves nothing in the world; one solve at a time per solver.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal, Protocol

import mink
import mujoco
import numpy as np
import qpsolvers

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.kinematics import ArmConfig

Method = Literal["mink", "dls"]
METHODS: tuple[str, ...] = ("mink", "dls")
REASONS = ("out of reach", "joint limits", "collision")
"""Why IK failed, in the order the diagnosis tests them (last first): see `ArmIK.solve`."""
GRASP_TOLERANCE = (0.002, 0.02)
"""(position m, orientation rad) for grasps: the grasp executed must be the grasp scored."""
MOVEIT_TOLERANCE = (0.01, 0.5)
"""(position m, orientation rad) of the challenge server's MoveIt, the acceptance of SET_EEF_POSE."""
HAND_SITE = "arm_hand"
STALL_LEVER = 0.1
"""Metres per radian when a try's position and orientation errors add up into one (about the hand's lever)."""
STALL_RATIO = 0.8
"""A try stalls when its error is above this fraction of its error `stall_steps` steps before."""
RIGID_TOLERANCE = 1e-5
"""How far a target's rotation may be from orthonormal, and its last row from 0 0 0 1."""
_IDENTITY, _LAST_ROW = np.eye(3), np.array([0.0, 0.0, 0.0, 1.0])
DETECTION_MARGIN = 0.03
"""mink: how far beyond the clearance a geom pair enters the collision-avoidance limit (m)."""


class ArmWorldLike(Protocol):
    """What IK needs of a world: the compiled model, its state, the arm and its 7 qpos addresses."""

    model: mujoco.MjModel
    data: mujoco.MjData
    config: ArmConfig
    qpos_index: np.ndarray


@dataclass(frozen=True)
class IKSettings:
    """How the solver searches: the step rule, the tries and their length, and the seed."""

    method: Method = "dls"
    restarts: int = 16
    """Random starts within the limits after the first try from q_start."""
    max_iterations: int = 50
    """Steps per try."""
    seed: int = 0
    """Seed of the random starts; the same inputs and seed give the same q."""
    damping: float = 0.01
    """DLS's lambda (and, squared, mink's Levenberg-Marquardt damping)."""
    max_step: float = 0.8
    """Largest change of any joint in one step (rad, or m for the lift)."""
    posture_cost: float = 0.001
    """mink: weight of the posture task's pull toward the rest configuration (1/rad)."""
    stall_steps: int = 5
    """A try ends early when its error has not shrunk by a fifth over this many steps (0: never)."""
    clearance: float = 0.005
    """mink: the distance the collision-avoidance limit keeps between the arm and the scene (m)."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not 0 <= self.restarts <= 1000:
            raise ValueError(f"restarts must be in [0, 1000], got {self.restarts}")
        if not 1 <= self.max_iterations <= 10_000:
            raise ValueError(f"max_iterations must be in [1, 10000], got {self.max_iterations}")
        if not 0 <= self.stall_steps <= self.max_iterations:
            raise ValueError(f"stall_steps must be in [0, max_iterations], got {self.stall_steps}")
        for name in ("damping", "max_step", "posture_cost", "clearance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0) or (name == "max_step" and value == 0.0):
                raise ValueError(f"{name} must be a finite number >= 0 (max_step > 0), got {value}")


@dataclass(frozen=True)
class IKResult:
    """The joint vector that puts the hand at the target, or None and the reason it failed."""

    q: np.ndarray | None
    """(7,) lift and joints 1-6 within the limits, read-only; None on failure."""
    reason: str | None
    """None on success, else one of REASONS."""
    position_error: float
    """Distance (m) from the hand origin to the target's at the best try's end."""
    orientation_error: float
    """Angle (rad) between the hand's and the target's rotations there."""
    iterations: int
    """Steps taken over all tries."""
    restarts: int
    """Random starts used after the first try."""
    seconds: float

    def __post_init__(self) -> None:
        if (self.q is None) == (self.reason is None):
            raise ValueError(f"IKResult needs exactly one of q and reason, got q={self.q} reason={self.reason!r}")
        if self.reason is not None and self.reason not in REASONS:
            raise ValueError(f"reason must be one of {REASONS}, got {self.reason!r}")

    @property
    def ok(self) -> bool:
        return self.q is not None


@dataclass
class _Try:
    """One descent's end: the configuration, its errors and the steps it took."""

    q: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int
    converged: bool = False


def check_target(target: np.ndarray) -> np.ndarray:
    """`target` as a float (4, 4) rigid pose; ValueError if it is not finite, rigid and homogeneous.
    (The test of `geometry.transforms.is_rotation`, written out: np.allclose costs a solve's tenth.)"""
    pose = np.asarray(target, dtype=float)
    if pose.shape != (4, 4):
        raise ValueError(f"target must be a 4x4 pose, got shape {pose.shape}")
    if not np.isfinite(pose).all():
        raise ValueError("target must be finite, got NaN or infinite entries")
    rotation = pose[:3, :3]
    orthonormal = float(np.abs(rotation @ rotation.T - _IDENTITY).max()) <= RIGID_TOLERANCE
    homogeneous = float(np.abs(pose[3] - _LAST_ROW).max()) <= RIGID_TOLERANCE
    if not (orthonormal and homogeneous and np.linalg.det(rotation) > 0.0):
        raise ValueError("target must be a rigid pose: an orthonormal rotation (det +1) and a last row 0 0 0 1")
    return pose


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad) of the rotation taking 3x3 rotation `a` to `b`."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


class ArmIK:
    """IK bound to one world's model: its tasks, limits and collision pairs are built once, so a
    solve costs only its steps. The world's state (objects, base pose) is copied at each solve."""

    def __init__(
        self, world: ArmWorldLike, settings: IKSettings | None = None, checker: CollisionChecker | None = None
    ):
        self.world = world
        self.config = world.config
        self.settings = settings or IKSettings()
        self.checker = checker or CollisionChecker(world.model, world.data, world.qpos_index)
        model = world.model
        self.model = model
        self.qpos_index = np.asarray(world.qpos_index, dtype=int)
        joints = [_joint_at(model, address) for address in self.qpos_index]
        self.dof_index = np.array([model.jnt_dofadr[j] for j in joints], dtype=int)
        self.revolute = np.array([model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE for j in joints])
        self.site = model.site(HAND_SITE).id
        self.base_body = _root_body(model, model.jnt_bodyid[joints[0]])
        self.configuration = mink.Configuration(model)
        self._jacobian = np.zeros((6, model.nv))
        self._regulariser = self.settings.damping**2 * np.eye(6)
        self._upper = self.config.upper.copy()
        """The upper joint limits of the solve in progress (`solve`'s lift_top)."""
        if self.settings.method == "mink":
            self.frame_task = mink.FrameTask(HAND_SITE, "site", position_cost=1.0, orientation_cost=1.0)
            posture_cost = np.zeros(model.nv)
            posture_cost[self.dof_index] = self.settings.posture_cost
            self.posture_task = mink.PostureTask(model, cost=posture_cost)
            self.limits = [
                mink.ConfigurationLimit(model),
                mink.CollisionAvoidanceLimit(
                    self.checker.model,
                    [([a], [b]) for a, b in collision_pairs(self.checker)],
                    minimum_distance_from_collisions=self.settings.clearance,
                    collision_detection_distance=self.settings.clearance + DETECTION_MARGIN,
                ),
            ]

    def solve(
        self,
        target: np.ndarray,
        q_start: np.ndarray,
        position_tolerance: float = GRASP_TOLERANCE[0],
        orientation_tolerance: float = GRASP_TOLERANCE[1],
        lift_top: float | None = None,
    ) -> IKResult:
        """Joint vector putting the hand at `target` (4x4, base frame) within the tolerances (m, rad).

        Tries from `q_start`, then from `settings.restarts` seeded random starts, stopping at the
        first collision-free solution within the limits. When none is found, tries the same starts
        without limits and collision terms to tell "joint limits" and "collision" from "out of reach".
        `lift_top` (m) lowers the lift's upper limit for this solve, so that the lift keeps travel
        for a motion after it (a grasp's lift); a start above it keeps its own height as the limit."""
        clock = time.perf_counter()
        target = check_target(target)
        q_start = self._check_q(q_start)
        if not (position_tolerance > 0 and orientation_tolerance > 0):
            raise ValueError(f"tolerances must be > 0, got {position_tolerance} m and {orientation_tolerance} rad")
        self._upper = self.config.upper.copy()
        if lift_top is not None:
            if not self.config.lower[0] <= lift_top <= self.config.upper[0]:
                raise ValueError(f"lift_top must lie within the lift's limits, got {lift_top} m")
            self._upper[0] = max(lift_top, q_start[0])
        tolerance = (float(position_tolerance), float(orientation_tolerance))
        self._sync_state()
        world_target = self._base_pose() @ target
        if self.settings.method == "mink":
            self.frame_task.set_target(mink.SE3.from_matrix(world_target))
        tries: list[_Try] = []
        reason = "out of reach"
        for bounded in (True, False):
            for start in self._starts(q_start):
                attempt = self._descend(start, world_target, tolerance, bounded)
                tries.append(attempt)
                if not attempt.converged:
                    continue
                q = attempt.q if bounded else self._wrap_into_limits(attempt.q)
                if q is not None and q[0] > self._upper[0]:  # mink's limits are the model's: lift_top is checked here
                    q = None
                if q is None:
                    reason = "joint limits" if reason == "out of reach" else reason
                elif self.checker.in_collision(q):
                    reason = "collision"
                else:
                    return self._result(self._nearest_turn(q, q_start), None, attempt, tries, len(tries) - 1, clock)
            if reason != "out of reach":
                break
        best = min(tries, key=lambda t: (not t.converged, t.position_error + STALL_LEVER * t.orientation_error))
        return self._result(None, reason, best, tries, self.settings.restarts, clock)

    def _starts(self, q_start: np.ndarray) -> Iterator[np.ndarray]:
        """`q_start`, then the seeded random starts within the limits, drawn only once a try has failed."""
        yield q_start
        if self.settings.restarts:
            rng = np.random.default_rng(self.settings.seed)
            yield from rng.uniform(self.config.lower, self._upper, size=(self.settings.restarts, len(q_start)))

    def _nearest_turn(self, q: np.ndarray, q_start: np.ndarray) -> np.ndarray:
        """`q` with each revolute joint turned by whole turns, within the limits, to the value nearest
        its `q_start`'s: the same hand pose and geometry, and no extra turns for a motion from q_start
        to unwind (a restart's solution can lie a turn or two away on joints 1, 4 and 6)."""
        turns = np.round((q_start - q) / (2.0 * np.pi))
        nearest = q.copy()
        for k in np.flatnonzero(self.revolute & (turns != 0)):
            for n in sorted(range(int(min(turns[k], 0)), int(max(turns[k], 0)) + 1), key=lambda n: abs(turns[k] - n)):
                turned = q[k] + 2.0 * np.pi * n
                if self.config.lower[k] <= turned <= self._upper[k]:
                    nearest[k] = turned
                    break
        return nearest

    def _result(
        self, q: np.ndarray | None, reason: str | None, best: _Try, tries: list[_Try], restarts: int, clock: float
    ) -> IKResult:
        if q is not None:
            q = q.copy()
            q.flags.writeable = False
        return IKResult(
            q,
            reason,
            best.position_error,
            best.orientation_error,
            sum(t.iterations for t in tries),
            min(restarts, self.settings.restarts),
            time.perf_counter() - clock,
        )

    def _descend(self, start: np.ndarray, target: np.ndarray, tolerance: tuple[float, float], bounded: bool) -> _Try:
        """Step from `start` until the hand is within `tolerance` of `target` (world) or the steps run out."""
        q = start.copy()
        data = self.configuration.data
        history: list[float] = []
        for iteration in range(self.settings.max_iterations + 1):
            data.qpos[self.qpos_index] = q
            self._kinematics()
            position = data.site_xpos[self.site]
            rotation = data.site_xmat[self.site].reshape(3, 3)
            errors = float(np.linalg.norm(target[:3, 3] - position)), rotation_angle(target[:3, :3], rotation)
            if errors[0] <= tolerance[0] and errors[1] <= tolerance[1]:
                return _Try(q, *errors, iteration, converged=True)
            history.append(errors[0] + STALL_LEVER * errors[1])
            window = self.settings.stall_steps
            if iteration == self.settings.max_iterations or (
                window and len(history) > window and history[-1] > STALL_RATIO * history[-1 - window]
            ):
                break
            if self.settings.method == "mink":
                step = self._mink_step(bounded)
            else:
                step = self._dls_step(target, q if bounded else None)
            if step is None:
                break
            largest = float(np.max(np.abs(step)))
            if largest > self.settings.max_step:
                step *= self.settings.max_step / largest
            q = q + step
            if bounded:
                q = np.clip(q, self.config.lower, self._upper)
        return _Try(q, *errors, iteration)

    def _dls_step(self, target: np.ndarray, q: np.ndarray | None) -> np.ndarray:
        """Damped least squares, dq = J^T (J J^T + lambda^2 I)^-1 e on the world-frame site error.
        Given `q`, joints at a limit that the step would push past are frozen and the step re-solved,
        so a clamped joint does not stall the others."""
        data = self.configuration.data
        mujoco.mj_jacSite(self.model, data, self._jacobian[:3], self._jacobian[3:], self.site)
        jacobian = self._jacobian[:, self.dof_index]
        rotation = data.site_xmat[self.site].reshape(3, 3)
        error = np.concatenate(
            [target[:3, 3] - data.site_xpos[self.site], rotation @ _rotation_vector(rotation.T @ target[:3, :3])]
        )
        free = np.ones(len(self.dof_index), dtype=bool)
        while True:
            active = jacobian * free
            step = active.T @ np.linalg.solve(active @ active.T + self._regulariser, error)
            if q is None:
                return step
            blocked = free & (((q <= self.config.lower) & (step < 0.0)) | ((q >= self._upper) & (step > 0.0)))
            if not blocked.any():
                return step
            free &= ~blocked

    def _mink_step(self, bounded: bool) -> np.ndarray | None:
        """mink's QP step over the arm's dofs alone (the objects and fingers stay where they are)."""
        problem = mink.build_ik(
            self.configuration,
            [self.frame_task, self.posture_task],
            dt=1.0,
            damping=self.settings.damping**2,
            limits=self.limits if bounded else [],
        )
        dofs = self.dof_index
        if problem.G is None:
            rows, bounds = None, None
        else:
            rows, bounds = problem.G[:, dofs], problem.h
            active = np.any(rows != 0.0, axis=1)
            rows, bounds = rows[active], bounds[active]
        return qpsolvers.solve_qp(problem.P[np.ix_(dofs, dofs)], problem.q[dofs], rows, bounds, solver="daqp")

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if not self.config.within_limits(q):
            raise ValueError(f"q_start must be a finite (7,) joint vector within the arm's limits, got {q}")
        return q.copy()

    def _kinematics(self) -> None:
        """Frame poses and the quantities Jacobians need (mink's Configuration.update without its
        equality constraints, which IK has none of)."""
        mujoco.mj_kinematics(self.model, self.configuration.data)
        mujoco.mj_comPos(self.model, self.configuration.data)

    def _sync_state(self) -> None:
        """Copy the world's state (objects, mocap base) into the solver's data; mink's posture pulls to rest."""
        data, world = self.configuration.data, self.world.data
        data.qpos[:] = world.qpos
        data.mocap_pos[:] = world.mocap_pos
        data.mocap_quat[:] = world.mocap_quat
        data.qpos[self.qpos_index] = self.config.rest
        if self.settings.method == "mink":
            self.posture_task.set_target(data.qpos.copy())

    def _base_pose(self) -> np.ndarray:
        """The robot base's 4x4 pose in the world, from the solver's data."""
        self._kinematics()
        data = self.configuration.data
        pose = np.eye(4)
        pose[:3, :3] = data.xmat[self.base_body].reshape(3, 3)
        pose[:3, 3] = data.xpos[self.base_body]
        return pose

    def _wrap_into_limits(self, q: np.ndarray) -> np.ndarray | None:
        """`q` with each revolute joint turned by whole turns into its limits, or None if some joint cannot be."""
        lower, upper = self.config.lower, self._upper
        wrapped = np.where(self.revolute, lower + np.mod(q - lower, 2.0 * np.pi), q)
        return wrapped if bool(np.all((lower <= wrapped) & (wrapped <= upper))) else None


_SOLVERS: OrderedDict[int, ArmIK] = OrderedDict()
"""The solvers of the few worlds `solve_ik` served last (id(world) -> solver), so a call pays only its steps."""
_CACHED_WORLDS = 4


def solve_ik(
    world: ArmWorldLike,
    target: np.ndarray,
    q_start: np.ndarray,
    position_tolerance: float = GRASP_TOLERANCE[0],
    orientation_tolerance: float = GRASP_TOLERANCE[1],
    settings: IKSettings | None = None,
) -> IKResult:
    """Joint vector putting the hand at `target` (4x4 hand pose in the base frame) from `q_start`,
    or the reason it failed (`ArmIK.solve`). The solver built for `world` is kept for its next calls."""
    settings = settings or IKSettings()
    solver = _SOLVERS.pop(id(world), None)
    if solver is None or solver.world is not world or solver.settings != settings:
        solver = ArmIK(world, settings)
    _SOLVERS[id(world)] = solver
    while len(_SOLVERS) > _CACHED_WORLDS:
        _SOLVERS.popitem(last=False)
    return solver.solve(target, q_start, position_tolerance, orientation_tolerance)


def collision_pairs(checker: CollisionChecker) -> list[tuple[int, int]]:
    """The geom pairs mink keeps apart: those the checker counts (each arm geom against the scene, the
    robot's body and the arm beyond its excluded pairs), less a carried object's, which mink's copy
    of the state does not move with the hand. Ids hold in the checker's model and the world's alike."""
    model = checker.model
    excluded = {int(s) for s in model.exclude_signature}
    arm = [g for g in checker.arm_geoms if model.geom_bodyid[g] != checker.carried_body]
    pairs = set()
    for a in arm:
        for b in range(model.ngeom):
            contact = (model.geom_contype[a] & model.geom_conaffinity[b]) | (
                model.geom_contype[b] & model.geom_conaffinity[a]
            )
            bodies = sorted((int(model.geom_bodyid[a]), int(model.geom_bodyid[b])))
            if a != b and contact and (bodies[0] << 16) + bodies[1] not in excluded:
                pairs.add((min(a, int(b)), max(a, int(b))))
    return sorted(pairs)


def _joint_at(model: mujoco.MjModel, address: int) -> int:
    joints = np.flatnonzero(model.jnt_qposadr == address)
    if len(joints) != 1:
        raise ValueError(f"qpos address {address} is not the address of one joint")
    return int(joints[0])


def _root_body(model: mujoco.MjModel, body: int) -> int:
    """The ancestor of `body` that hangs from the world body: the robot's base."""
    while model.body_parentid[body] != 0:
        body = int(model.body_parentid[body])
    return body


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """The axis-angle vector of a 3x3 rotation (rad)."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    vector = np.zeros(3)
    mujoco.mju_quat2Vel(vector, quat, 1.0)
    return vector
