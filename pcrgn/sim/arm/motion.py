"""MOMA's arm in a built house: IK, planning and the execution of its motions for the World.

`SceneArm` binds the arm's solvers to one house scene (`scene.py` with robot_kind "moma"): a
collision checker over the whole house, an IK solver sharing it, and the planner's settings.
Nothing here moves the world until the World writes a motion's goal (`put`).

Execution. A planned trajectory is executed kinematically: the World puts the arm at the
trajectory's goal once it is accepted, as the free hand is teleported along its straight line,
and the trajectory's duration is charged to the clock. The trajectory was planned and checked
collision-free at 1 cm resolution, and the deepest contact of the states it passes through is
measured at its samples every `PENETRATION_STEP` s (`max_penetration_m`). Objects are not pushed:
the arm's geoms do not step the physics on the way. Where the arm handles an object (a grasp's
approach, closing and lift, a placement's lowering), `servo.py` executes it by the physics instead.
A held object is attached to the motion checks (`carry`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import mujoco
import numpy as np

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.ik import GRASP_TOLERANCE, ArmIK, IKResult, IKSettings
from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.planning import (
    MotionPlan,
    PlannerSettings,
    max_penetration_along,
    motion_resolution,
    plan_along,
    plan_motion,
    segment_free,
)
from pcrgn.sim.robot import GRIPPER_MAX_WIDTH, ReachError

PENETRATION_STEP = 0.02
"""Seconds between the trajectory samples at which an executed motion's deepest contact is measured."""
FINGERS = ("robot_finger_left", "robot_finger_right")


class UnreachablePose(ReachError):
    """A hand pose IK cannot solve; `reason` is one of ik.REASONS."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


@dataclass(frozen=True)
class ArmMotion:
    """One executed arm motion: what asked for it, its solve and plan times and what it swept."""

    what: str
    started: float
    """The episode's clock when it began (s)."""
    ik_seconds: float
    """Wall time of the IK solve (0 for a joint-space goal)."""
    planning_seconds: float
    """Wall time of planning, simplification and timing."""
    duration: float
    """Seconds of robot time charged to the clock."""
    planned: bool
    """False when the straight joint-space segment was free and used as is."""
    max_penetration_m: float
    """The deepest contact of the arm along the trajectory (m)."""


class SceneArm:
    """The arm of a MOMA scene, with its IK solver and collision checker bound to the house.

    Satisfies `ik.ArmWorldLike` (model, data, config, qpos_index), so the solver reads the
    world's state (objects, base pose) at each query."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: ArmConfig) -> None:
        self.model, self.data, self.config = model, data, config
        joints = [model.joint(name).id for name in config.joint_names]
        self.qpos_index = np.array([model.jnt_qposadr[j] for j in joints], dtype=int)
        self.dof_index = np.array([model.jnt_dofadr[j] for j in joints], dtype=int)
        self.actuator_index = np.array([model.actuator(name).id for name in config.joint_names], dtype=int)
        self.finger_qpos = np.array([model.jnt_qposadr[model.joint(name).id] for name in FINGERS], dtype=int)
        self.finger_actuators = np.array([model.actuator(name).id for name in FINGERS], dtype=int)
        self.finger_geoms = {model.geom(name).id for name in FINGERS}
        self.hand_site = model.site("arm_hand").id
        self.planner = PlannerSettings()
        self._solvers: dict[int | None, tuple[CollisionChecker, ArmIK]] = {}
        self._carrying: CollisionChecker | None = None
        self.solver()  # built with the scene, so that a motion's time is its own

    # ----- state ----------------------------------------------------------------------------
    def put(self, q: np.ndarray) -> None:
        """Put the arm at `q`, at rest, its servos commanded there (the caller runs mj_forward)."""
        self.data.qpos[self.qpos_index] = q
        self.data.qvel[self.dof_index] = 0.0
        self.data.ctrl[self.actuator_index] = q

    def open_fingers(self, width: float = GRIPPER_MAX_WIDTH) -> None:
        """Set the fingers `width` apart at once, their servos commanded there."""
        half = float(np.clip(width, 0.0, GRIPPER_MAX_WIDTH)) / 2
        self.data.qpos[self.finger_qpos] = half
        self.data.ctrl[self.finger_actuators] = half

    def hand_pose_world(self) -> np.ndarray:
        """The hand frame's 4x4 pose in the world now (the `arm_hand` site)."""
        pose = np.eye(4)
        pose[:3, :3] = self.data.site_xmat[self.hand_site].reshape(3, 3)
        pose[:3, 3] = self.data.site_xpos[self.hand_site]
        return pose

    # ----- queries (nothing moves) ----------------------------------------------------------
    def solver(self, target_object: int | None = None) -> tuple[CollisionChecker, ArmIK]:
        """The collision checker and IK solver, ignoring object `target_object`'s geoms when given
        (a grasp's fingers reach around their target); each is built once per scene."""
        if target_object not in self._solvers:
            ignore = () if target_object is None else (f"object_{target_object}",)
            checker = CollisionChecker(self.model, self.data, self.qpos_index, ignore=ignore)
            self._solvers[target_object] = (checker, ArmIK(self, IKSettings(), checker))
        return self._solvers[target_object]

    def solve(
        self,
        target_base: np.ndarray,
        q_start: np.ndarray,
        target_object: int | None = None,
        tolerance: tuple[float, float] = GRASP_TOLERANCE,
        lift_top: float | None = None,
    ) -> IKResult:
        """IK for the hand at `target_base` (base frame) from `q_start`, within `tolerance` (m, rad;
        the grasp tolerance unless told), the lift no higher than `lift_top` when given (`ArmIK.solve`)."""
        return self.solver(target_object)[1].solve(target_base, q_start, *tolerance, lift_top=lift_top)

    def goal(
        self,
        target_base: np.ndarray,
        q_start: np.ndarray,
        target_object: int | None = None,
        tolerance: tuple[float, float] = GRASP_TOLERANCE,
    ) -> IKResult:
        """`solve`, raising UnreachablePose with IK's reason when it fails."""
        result = self.solve(target_base, q_start, target_object, tolerance)
        if result.q is None:
            raise UnreachablePose(
                result.reason,
                f"IK got the hand within {1000 * result.position_error:.1f} mm and "
                f"{result.orientation_error:.3f} rad at best (tolerance {1000 * tolerance[0]:.0f} mm, "
                f"{tolerance[1]} rad)",
            )
        return result

    def carry(self, object_index: int | None) -> None:
        """Attach object `object_index` to the hand for the motion checks from now on, at its pose in
        the hand now (the arm holds it); None detaches it."""
        carried = None if object_index is None else f"object_{object_index}"
        self._carrying = (
            None if carried is None else CollisionChecker(self.model, self.data, self.qpos_index, carried=carried)
        )

    def checker(self) -> CollisionChecker:
        """The motion checker: the arm, with the carried object when one is attached (`carry`)."""
        return self._carrying if self._carrying is not None else self.solver()[0]

    def plan(self, start: np.ndarray, goal: np.ndarray, settings: PlannerSettings | None = None) -> MotionPlan:
        """A collision-free timed motion start -> goal (with the carried object), or MotionRefused with the reason."""
        return plan_motion(self.checker(), self.config, start, goal, settings or self.planner)

    def retrace(self, waypoints: np.ndarray) -> MotionPlan:
        """The timed motion back along joint `waypoints` (`planning.plan_along`, with the carried object)."""
        return plan_along(self.checker(), self.config, waypoints, self.planner)

    def penetration(self, plan: MotionPlan) -> float:
        """The deepest contact (m) of the arm along `plan`'s trajectory, sampled every PENETRATION_STEP s."""
        return max_penetration_along(self.checker(), plan.trajectory, PENETRATION_STEP)

    def resting_penetration(self, q: np.ndarray) -> float:
        """The deepest contact (m) of the arm at `q` where it stands now (after the base drove)."""
        return self.checker().max_penetration(q)

    def approach_free(self, path: np.ndarray, target_object: int | None) -> bool:
        """Whether a grasp's approach, the joint `path` from its pre-grasp to its grasp (IK solutions
        along the approach axis), is collision-free segment by segment at the planner's resolution,
        `target_object` not counted (a detour is no approach along the axis, so nothing is planned)."""
        checker = self.solver(target_object)[0]
        step = motion_resolution(checker, self.planner.resolution)
        return all(segment_free(checker, a, b, step) for a, b in itertools.pairwise(path))
