"""The World's requests that only MOMA's arm serves (`WorldConfig.robot_kind` "moma"): its joints,
reachability and grasp feasibility, and the grasp and placement executed through the arm.

`ArmRequests` is a part of `pcrgn.sim.world.World`, kept apart so that the World's module stays
readable: its methods use the World's state (the arm `_arm` and its joints `_arm_q`, the clock,
the held object, `_sync`, `_base_matrix`, `_free_table_spot`) and are called only on a World.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import mujoco
import numpy as np

from pcrgn.geometry.transforms import invert_pose, make_pose, rotation_z
from pcrgn.sim.arm.motion import ArmMotion, SceneArm
from pcrgn.sim.arm.planning import (
    MotionPlan,
    MotionRefused,
    check_joint_vector,
    motion_resolution,
    plan_motion,
    segment_free,
)
from pcrgn.sim.arm.servo import ServoTracker
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.inputs import rigid_pose
from pcrgn.sim.manipulation import (
    HOLD_SECONDS,
    PREGRASP_DISTANCE,
    GraspOutcome,
    finger_touches,
    lift_outcome,
    object_heights,
)
from pcrgn.sim.replies import Placement
from pcrgn.sim.robot import GRASP_MOTION, GRIPPER_MAX_WIDTH, ReachError

PLACE_HOVER = 0.05
"""The arm brings a held object this far above its placing height, then lowers it (m)."""
PLACE_CLEARANCE = 0.005
"""The lowered object's bottom stays this far above the table when the fingers open (m)."""
PLACE_SETTLE_SECONDS = 0.3
"""The fingers open and the object settles this long before the hand withdraws (s)."""
STOP_SHORT = (0.0, 0.02, 0.04, 0.06, 0.08, 0.10)
"""How far (m) the base may stop short of a drive's goal, along its heading, to keep the folded arm
off the furniture in front..."""
STOP_TURNS = (0.0, 0.15, -0.15, 0.3, -0.3)
"""...and how far (rad) it may turn from the goal's heading, tried after every STOP_SHORT at the
heading asked for (the shoulder sticks out on one side)."""
PLACE_YAWS = tuple(np.deg2rad(d) for d in (0, 45, -45, 90, -90, 135, -135, 180))
"""Turns of a held object about the vertical that a placement tries, in order, until the arm reaches."""


class ArmRequests:
    """The arm's part of the World (see the module's docstring)."""

    def arm_joints(self) -> np.ndarray:
        """The arm's joint vector: the lift height (m), then joints 1-6 (rad)."""
        self._require_arm("arm_joints")
        return self._arm_q.copy()

    def set_arm_joints(self, q: np.ndarray) -> float:
        """Move the arm to joint vector `q` along a collision-free plan; returns the seconds it took.
        ValueError before anything moves for a vector of the wrong length, non-finite or outside the
        limits (the lift's 0-0.49 m among them); MotionRefused when no plan is found."""
        arm = self._require_arm("set_arm_joints")
        return self._move_arm(check_joint_vector(q, arm.config, "goal"), "set_arm_joints")

    def arm_can_reach(self, pose: np.ndarray) -> tuple[bool, str]:
        """Whether the hand can be moved to world `pose` now (IK and a plan from the current
        joints), and the reason when not. Nothing moves."""
        arm = self._require_arm("arm_can_reach")
        pose = rigid_pose("hand pose", pose)
        try:
            arm.plan(self._arm_q, arm.goal(invert_pose(self._base_matrix()) @ pose, self._arm_q).q)
        except ReachError as refusal:
            return False, str(refusal)
        return True, ""

    def grasp_feasible(self, hand_pose: np.ndarray, target_object: int | None = None) -> tuple[bool, str]:
        """Whether the arm can take the grasp whose hand pose (world) is `hand_pose` from where the
        robot stands: IK at its pre-grasp and at the grasp (GRASP_MOTION), and a collision-free
        straight approach between them. `target_object` (an object index), which the fingers reach
        around, is not counted as an obstacle at the grasp and on the approach (it is at the
        pre-grasp). The reason when not; nothing moves."""
        self._require_arm("grasp_feasible")
        try:
            self._grasp_joints(rigid_pose("grasp hand pose", hand_pose), target_object)
        except ReachError as refusal:
            return False, str(refusal)
        return True, ""

    def _grasp_joints(self, hand_pose: np.ndarray, target_object: int | None) -> tuple[np.ndarray, np.ndarray, float]:
        """(pre-grasp joints, grasp joints, IK seconds) of the grasp at world `hand_pose`, or ReachError
        naming the pose or the approach (`grasp_feasible`)."""
        arm = self._arm
        grasp = invert_pose(self._base_matrix()) @ hand_pose
        (_, (pregrasp_offset, _)), (_, (grasp_offset, _)) = GRASP_MOTION[:2]
        q, solutions, seconds = self._arm_q, [], 0.0
        for name, offset, ignored in (("pre-grasp", pregrasp_offset, None), ("grasp", grasp_offset, target_object)):
            pose = grasp.copy()
            pose[:3, 3] += offset * grasp[:3, 0]
            result = arm.solve(pose, q, ignored)
            seconds += result.seconds
            if result.q is None:
                raise ReachError(f"{name} pose: {result.reason}")
            q = result.q
            solutions.append(q)
        if not arm.approach_free(*solutions, target_object):
            raise ReachError("approach: the straight approach collides")
        return solutions[0], solutions[1], seconds

    def _require_arm(self, what: str) -> SceneArm:
        """The MOMA arm; ValueError naming `what` when this world has the free hand."""
        if self._arm is None:
            raise ValueError(f"{what} needs the MOMA arm (WorldConfig.robot_kind 'moma'); this world has the free hand")
        return self._arm

    def _move_arm(self, goal: np.ndarray, what: str, ik_seconds: float = 0.0) -> float:
        """Plan from the current joints to `goal` (to rest: `_plan_to_rest`; MotionRefused before
        anything moves), execute the trajectory (kinematically: `arm/motion.py`) and charge its
        duration to the clock."""
        with self._refusals_noted(what):
            rest = np.array_equal(goal, self._arm.config.rest)
            plan = self._plan_to_rest() if rest else self._arm.plan(self._arm_q, goal)
        return self._execute_plan(plan, what, ik_seconds)

    def _plan_to_rest(self) -> MotionPlan:
        """A plan from the current joints to rest; where the planner finds none within its budget,
        the path the arm came by since it last rested (`_trail`), retraced and checked again (the
        held object or a moved one may block it now); else the planner's refusal."""
        arm = self._arm
        try:
            return arm.plan(self._arm_q, arm.config.rest)
        except MotionRefused:
            if len(self._trail) < 2:
                raise
            return arm.retrace(np.array([self._arm_q, *reversed(self._trail)]))

    def _extend_trail(self, *joints: np.ndarray) -> None:
        """The arm went through `joints` (from where it was): the path back to rest grows; at rest it restarts."""
        for q in joints:
            at_rest = np.array_equal(q, self._arm.config.rest)
            self._trail = [np.array(q, dtype=float)] if at_rest else [*self._trail, np.array(q, dtype=float)]

    def _short_of_contact(self, goal: np.ndarray, costmap: CostMap) -> np.ndarray:
        """The drive's goal (x, y, yaw), moved back along its heading by one of STOP_SHORT and turned by
        one of STOP_TURNS, the first that leaves the folded arm clear of the house (its shoulder
        sticks out past the cost map's robot radius) on a free cell; where none does, the one where
        the arm goes least deep (the episode records that depth)."""
        here, best, deepest = self._base.copy(), goal, np.inf
        try:
            for turn in STOP_TURNS:
                for back in STOP_SHORT:
                    stop = goal - back * np.array([np.cos(goal[2]), np.sin(goal[2]), 0.0]) + [0.0, 0.0, turn]
                    if back and not costmap.is_free(stop[:2]):
                        continue
                    self._base = stop
                    self._sync()
                    depth = self._arm.resting_penetration(self._arm.config.rest)
                    if depth == 0.0:
                        return stop
                    if depth < deepest:
                        best, deepest = stop, depth
            return best
        finally:
            self._base = here
            self._sync()

    @contextlib.contextmanager
    def _refusals_noted(self, what: str) -> Iterator[None]:
        """Record in `refused_motions` a ReachError raised inside (what asked, when, where the base
        stood, why), then let it go on; the innermost record of one refusal is kept."""
        try:
            yield
        except ReachError as refusal:
            if not getattr(refusal, "noted", False):
                x, y, yaw = (float(v) for v in self._base)
                self.refused_motions.append(
                    {"what": what, "t": self.clock.now, "x": x, "y": y, "yaw": yaw, "reason": str(refusal)}
                )
                refusal.noted = True
            raise

    def _execute_plan(self, plan: MotionPlan, what: str, ik_seconds: float = 0.0) -> float:
        """Put the arm at `plan`'s goal (kinematically), charge its duration and record the motion."""
        arm, goal = self._arm, plan.waypoints[-1]
        penetration = arm.penetration(plan)
        self._extend_trail(*plan.waypoints[1:])
        self._arm_q = np.array(goal, dtype=float)
        self._sync()
        self.arm_motions.append(
            ArmMotion(what, self.clock.now, ik_seconds, plan.seconds, plan.duration, plan.planned, penetration)
        )
        self.clock.advance(plan.duration, what)
        self.max_penetration_m = max(self.max_penetration_m, penetration)
        return plan.duration

    def _arm_grasp(self, target: np.ndarray, width: float) -> GraspOutcome:
        """The arm's grasp at world hand pose `target`: IK at the pre-grasp, grasp and lift and a plan to
        the pre-grasp (ReachError with the reason before anything moves), the planned motion to the
        pre-grasp, then the approach, closing, lift and hold executed by the physics (`arm/servo.py`),
        and the retreat to rest (kept at the lift when no plan is found)."""
        arm = self._arm
        target_object = self._object_at(target[:3, 3])
        q_pregrasp, q_grasp, ik_seconds = self._grasp_joints(target, target_object)
        lift = invert_pose(self._base_matrix()) @ target
        lift[2, 3] += GRASP_MOTION[2][1][1]
        lifted = arm.solve(lift, q_grasp, target_object)
        if lifted.q is None:
            raise ReachError(f"lift pose: {lifted.reason}")
        try:  # the fingers around the target: it is no obstacle, and it is not carried yet
            lift_plan = plan_motion(arm.solver(target_object)[0], arm.config, q_grasp, lifted.q, arm.planner)
        except ReachError as refusal:
            raise ReachError(f"lift: {refusal}") from None
        pregrasp_plan = arm.plan(self._arm_q, q_pregrasp)
        self._execute_plan(pregrasp_plan, "grasp:pre-grasp", ik_seconds + lifted.seconds)

        arm.open_fingers(min(GRIPPER_MAX_WIDTH, width + 0.02))
        mujoco.mj_forward(self.scene.model, self.scene.data)
        handled = -1 if target_object is None else int(self.scene.object_bodies[target_object])
        tracker = ServoTracker(self.scene, arm, handled)
        heights = object_heights(self.scene)
        approach = tracker.move(q_pregrasp, q_grasp)
        closing = tracker.close()
        rise = tracker.track(lift_plan.trajectory)
        seconds = approach + closing + rise + tracker.hold(HOLD_SECONDS)
        outcome = lift_outcome(self.scene, finger_touches(self.scene, arm.finger_geoms), heights, seconds)
        now, deepest = self.clock.now, tracker.max_penetration_m
        self.arm_motions += [
            ArmMotion("grasp:approach", now, 0.0, 0.0, approach, False, deepest),
            ArmMotion("grasp:lift", now + approach + closing, 0.0, lift_plan.seconds, rise, lift_plan.planned, deepest),
        ]
        self.max_penetration_m = max(self.max_penetration_m, tracker.max_penetration_m)
        self._arm_q = tracker.joints()
        self._extend_trail(q_grasp, *lift_plan.waypoints[1:], self._arm_q)
        if outcome.lifted:
            self._take_hold(outcome.object_index)
        else:
            arm.open_fingers()
        self._sync()
        self.clock.advance(outcome.seconds + self.config.times.grasp_close, "grasp")
        self._retreat()
        return outcome

    def _retreat(self) -> None:
        """Stow the arm after a grasp or placement; where no plan is found it stays where it is (the
        refusal is recorded in `refused_motions`), and a later drive stows it or refuses."""
        with contextlib.suppress(ReachError):  # `_move_arm` has recorded the refusal
            self.stow_hand()

    def _object_at(self, point: np.ndarray) -> int | None:
        """The object whose centre is nearest `point` (a grasp's centre), if `point` lies within its
        bounding sphere: the target whose contact with the fingers is the grasp itself."""
        distances = [np.linalg.norm(self.object_position(i) - point) for i in range(len(self.scene.object_bodies))]
        nearest = int(np.argmin(distances))
        radius = float(np.linalg.norm(self.scene.object_models[nearest].extents) / 2)
        return nearest if distances[nearest] <= radius else None

    def _arm_place(self, room: str | None) -> Placement:
        """Put the held object down with the arm: upright over the free table spot `place` picks (turned
        about the vertical as IK needs, `PLACE_YAWS`), planned with the object attached
        (ReachError / PlacementError before anything moves), then lowered, released and withdrawn by
        the physics, and the arm stowed (`_retreat`)."""
        arm, scene, index = self._arm, self.scene, self.held
        surface, spot = self._free_table_spot(index, room)
        q_above, q_down, q_withdrawn, ik_seconds, plan = self._place_joints(index, surface.height, spot)
        self._execute_plan(plan, "place:over", ik_seconds)
        tracker = ServoTracker(scene, arm, int(scene.object_bodies[index]))
        self.held, self._held_offset = None, None  # from here the fingers hold it, then the table
        seconds = tracker.move(q_above, q_down)
        arm.carry(None)
        scene.data.ctrl[arm.finger_actuators] = GRIPPER_MAX_WIDTH / 2
        seconds += tracker.hold(PLACE_SETTLE_SECONDS)
        seconds += tracker.move(q_down, q_withdrawn)
        self.arm_motions.append(
            ArmMotion("place:lower", self.clock.now, 0.0, 0.0, seconds, False, tracker.max_penetration_m)
        )
        self.max_penetration_m = max(self.max_penetration_m, tracker.max_penetration_m)
        self._arm_q = tracker.joints()
        self._extend_trail(q_down, q_withdrawn, self._arm_q)
        self._sync()
        self.clock.advance(seconds, "place")
        self._retreat()
        position = self.object_position(index)
        return Placement(index, surface.furniture_index, tuple(float(v) for v in position), seconds)

    def _place_joints(
        self, index: int, height: float, spot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, MotionPlan]:
        """(joints over the spot, joints with the object just above the table, joints with the hand
        withdrawn from it along its approach, IK seconds, the plan over the spot from now) for the
        held object `index` set down at `spot` on a surface at `height`; the first turn of
        `PLACE_YAWS` that IK, the straight lowering and the planner all accept, else ReachError
        with the last reason."""
        arm = self._arm
        _, rotation = self.scene.object_pose(index)
        heading = float(np.arctan2(rotation[1, 0], rotation[0, 0]))  # set down upright, as `place` teleports
        bottom = float(self.scene.object_models[index].bottom_z)
        checker, step = arm.checker(), motion_resolution(arm.checker(), arm.planner.resolution)
        to_base, reason, ik_seconds = invert_pose(self._base_matrix()), "", 0.0
        for yaw in PLACE_YAWS:
            turn = make_pose(rotation_z(heading + yaw), [spot[0], spot[1], height - bottom + PLACE_CLEARANCE])
            down = to_base @ turn @ invert_pose(self._held_offset)
            above = down.copy()
            above[2, 3] += PLACE_HOVER
            solved_above = arm.solve(above, self._arm_q)
            ik_seconds += solved_above.seconds
            if solved_above.q is None:
                reason = f"over the spot: {solved_above.reason}"
                continue
            solved_down = arm.solve(down, solved_above.q)
            ik_seconds += solved_down.seconds
            if solved_down.q is None:
                reason = f"lowered: {solved_down.reason}"
                continue
            if not segment_free(checker, solved_above.q, solved_down.q, step):
                reason = "lowering: the straight lowering collides"
                continue
            withdrawn = down.copy()
            withdrawn[:3, 3] -= PREGRASP_DISTANCE * down[:3, 0]
            solved_withdrawn = arm.solve(withdrawn, solved_down.q)
            ik_seconds += solved_withdrawn.seconds
            if solved_withdrawn.q is None:
                reason = f"withdrawn: {solved_withdrawn.reason}"
                continue
            try:
                plan = arm.plan(self._arm_q, solved_above.q)
                return solved_above.q, solved_down.q, solved_withdrawn.q, ik_seconds, plan
            except ReachError as refusal:
                reason = f"to the spot: {refusal}"
        raise ReachError(f"place at ({spot[0]:.2f}, {spot[1]:.2f}): {reason}")
