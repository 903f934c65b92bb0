"""The World's requests that only MOMA's arm serves (`WorldConfig.robot_kind` "moma"): its joints,
reachability and grasp feasibility, and the grasp and placement executed through the arm.

`ArmRequests` is a part of `pcrgn.sim.world.World`, kept apart so that the World's module stays
readable: its methods use the World's state (the arm `_arm` and its joints `_arm_q`, the clock,
the held object, `_sync`, `_base_matrix`, `_free_table_spots`) and are called only on a World.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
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
    path_length,
    segment_free,
)
from pcrgn.sim.arm.servo import ServoTracker
from pcrgn.sim.arm.timing import time_path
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


@dataclasses.dataclass(frozen=True)
class GraspPlans:
    """What executing a grasp plans before anything moves: the motion to its pre-grasp, the lift
    from the grasp (the target no obstacle), and the IK seconds they took."""

    pregrasp: MotionPlan
    lift: MotionPlan
    ik_seconds: float


STOP_SHORT = (0.0, 0.02, 0.04, 0.06, 0.08, 0.10)
"""How far (m) the base may stop short of a drive's goal, along its heading, to keep the folded arm
off the furniture in front..."""
STOP_TURNS = (0.0, 0.15, -0.15, 0.3, -0.3)
"""...and how far (rad) it may turn from the goal's heading, tried after every STOP_SHORT at the
heading asked for (the shoulder sticks out on one side)."""
APPROACH_STEPS = 5
"""IK poses along a grasp's 10 cm approach after its pre-grasp, the grasp the last: the hand follows
the approach axis within about a centimetre, where one joint-space segment could bow into the target."""
LIFT_STEPS = 10
"""IK poses of a grasp's lift straight up, the top the last (`_plan_lift`)."""
UP = np.array([0.0, 0.0, 1.0])
APPROACH_JOINT_STEP = 0.5
"""The most any joint may turn between two of those poses (rad): more, and IK has flipped the arm."""
REST_BUDGET = 6.0
"""Seconds the last try of a plan back to rest may search (`_plan_to_rest`)."""
PLACE_AHEAD = 0.45
"""The arm places nearest a point this far (m) in front of the base centre, where it reaches down
most easily (its shoulder is 0.31 m in front), rather than nearest the base."""
PLACE_SPOTS, PLACE_SPOT_SPACING = 4, 0.08
"""The free table spots a placement tries at most, at least this far apart (m), before it is refused."""
PLACE_DROPS = (0.0, 0.01, 0.02, 0.03)
"""Heights (m) above PLACE_CLEARANCE a placement lets go from, lowest first, tried until the fingers
can open without meeting the table."""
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

    def grasp_feasible(
        self, hand_pose: np.ndarray, target_object: int | None = None, executed: bool = False
    ) -> tuple[bool, str]:
        """Whether the arm can take the grasp whose hand pose (world) is `hand_pose` from where the
        robot stands: IK at its pre-grasp and at the grasp (GRASP_MOTION), and a collision-free
        straight approach between them. `target_object` (an object index), which the fingers reach
        around, is not counted as an obstacle at the grasp and on the approach (it is at the
        pre-grasp). With `executed` (the physical rules), also what `execute_grasp` plans before
        anything moves: IK at the lift, a plan to the pre-grasp and a plan of the lift. The reason
        when not; nothing moves."""
        self._require_arm("grasp_feasible")
        pose = rigid_pose("grasp hand pose", hand_pose)
        try:
            if executed:
                self._grasp_plans(pose, target_object)
            else:
                self._grasp_joints(pose, target_object)
        except ReachError as refusal:
            return False, str(refusal)
        return True, ""

    def _grasp_plans(self, target: np.ndarray, target_object: int | None) -> tuple[np.ndarray, GraspPlans]:
        """(the approach's joint path, and the plans) of executing the grasp at world hand pose
        `target`: `_grasp_joints`, IK at the lift and the planned lift, and the plan from the joints
        now to the pre-grasp; ReachError naming what failed. The planner's budget is wall time, so
        what a check found is kept for the execution from the same state (`_checked_grasps`)."""
        state = (self._arm_q.tobytes(), self._base.tobytes())
        if self._checked_grasps.get("state") != state:  # the arm or the base moved: plans from before are stale
            self._checked_grasps = {"state": state}
        key = (target.tobytes(), target_object)
        if key not in self._checked_grasps:
            self._checked_grasps[key] = self._plan_grasp(target, target_object)
        return self._checked_grasps[key]

    def _plan_grasp(self, target: np.ndarray, target_object: int | None) -> tuple[np.ndarray, GraspPlans]:
        """`_grasp_plans`, computed."""
        arm = self._arm
        try:  # the lift keeps the travel to raise the grasp alone, straight up, if the arm reaches so
            approach, ik_seconds = self._grasp_joints(
                target, target_object, arm.config.upper[0] - GRASP_MOTION[2][1][1]
            )
        except ReachError:
            approach, ik_seconds = self._grasp_joints(target, target_object)
        q_pregrasp, q_grasp = approach[0], approach[-1]
        lift_plan, lift_seconds = self._plan_lift(invert_pose(self._base_matrix()) @ target, q_grasp, target_object)
        pregrasp_plan = arm.plan(self._arm_q, q_pregrasp)
        return approach, GraspPlans(pregrasp_plan, lift_plan, ik_seconds + lift_seconds)

    def _plan_lift(self, grasp: np.ndarray, q_grasp: np.ndarray, target_object: int | None) -> tuple[MotionPlan, float]:
        """(the lift's motion, IK seconds) from the grasp at base-frame `grasp` (joints `q_grasp`) to
        GRASP_MOTION's rise above it, object `target_object` in the fingers and no obstacle: straight
        up through LIFT_STEPS IK poses, as the free hand lifts, so that the grip keeps its
        orientation (a planned detour swings the held object about). ReachError naming what failed."""
        arm, rise = self._arm, GRASP_MOTION[2][1][1]
        up = [rise * k / LIFT_STEPS for k in range(1, LIFT_STEPS + 1)]
        path, seconds = self._along_axis(
            grasp, q_grasp, up, target_object, ["lift pose"] * LIFT_STEPS, "lift: the arm cannot lift straight up", UP
        )
        path = np.array([q_grasp, *path])
        if not arm.approach_free(path, target_object):
            raise ReachError("lift: the straight lift collides")
        if _straight(path):  # one motion, not a halt at every pose (the lift alone raised the hand)
            path = path[[0, -1]]
        return MotionPlan(path, time_path(path, arm.config), False, path_length(path), 0.0), seconds

    def _grasp_joints(
        self, hand_pose: np.ndarray, target_object: int | None, lift_top: float | None = None
    ) -> tuple[np.ndarray, float]:
        """(the approach's joint path, IK seconds) of the grasp at world `hand_pose`: IK at its
        pre-grasp, then at APPROACH_STEPS poses along the approach axis down to the grasp, each from
        the one before, so that the hand moves along the axis; or ReachError naming the pose or the
        approach (`grasp_feasible`). The path runs from the pre-grasp (row 0) to the grasp (last).
        `lift_top`: the highest lift the path may use (m)."""
        grasp = invert_pose(self._base_matrix()) @ hand_pose
        offset = GRASP_MOTION[0][1][0]  # the pre-grasp's, along the approach
        pregrasp, seconds = self._along_axis(
            grasp, self._arm_q, [offset], None, ["pre-grasp pose"], "", lift_top=lift_top
        )
        steps = range(1, APPROACH_STEPS + 1)
        path, more = self._along_axis(
            grasp,
            pregrasp[0],
            [offset * (1 - k / APPROACH_STEPS) for k in steps],
            target_object,
            ["grasp pose" if k == APPROACH_STEPS else "approach" for k in steps],
            "approach: the arm cannot follow the approach axis without turning over",
            lift_top=lift_top,
        )
        path = np.array([*pregrasp, *path])
        if not self._arm.approach_free(path, target_object):
            raise ReachError("approach: the straight approach collides")
        return path, seconds + more

    def _along_axis(
        self,
        pose: np.ndarray,
        q: np.ndarray,
        offsets: list[float],
        ignored: int | None,
        names: list[str],
        turn_over: str,
        axis: np.ndarray | None = None,
        lift_top: float | None = None,
    ) -> tuple[list[np.ndarray], float]:
        """(the joint vectors, IK seconds) with the hand at base-frame `pose` moved by each of `offsets`
        (m) along `axis` (base frame; the hand's x axis, the approach, unless given), each solved from
        the one before (from `q` first), object `ignored` not counted: the hand follows the axis.
        ReachError "name: reason" when IK fails at a pose (its name in `names`), and `turn_over` when
        a joint turns by more than APPROACH_JOINT_STEP between two of them (IK flipped the arm; not
        checked from `q` when `turn_over` is empty). `lift_top`: the highest lift IK may use (m)."""
        direction = pose[:3, 0] if axis is None else axis
        path, seconds = [], 0.0
        for offset, name in zip(offsets, names):
            moved = pose.copy()
            moved[:3, 3] += offset * direction
            result = self._arm.solve(moved, q, ignored, lift_top=lift_top)
            seconds += result.seconds
            if result.q is None:
                raise ReachError(f"{name}: {result.reason}")
            if turn_over and np.abs(result.q - q).max() > APPROACH_JOINT_STEP:
                raise ReachError(turn_over)
            q = result.q
            path.append(q)
        return path, seconds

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
        held object or a moved one may block it now: a lifted object retraced down to where it lay
        meets its table); else a plan with REST_BUDGET and another seed, or its refusal."""
        arm = self._arm
        try:
            return arm.plan(self._arm_q, arm.config.rest)
        except MotionRefused:
            if len(self._trail) >= 2:
                with contextlib.suppress(MotionRefused):
                    return arm.retrace(np.array([self._arm_q, *reversed(self._trail)]))
            longer = dataclasses.replace(arm.planner, budget=REST_BUDGET, seed=arm.planner.seed + 1)
            return arm.plan(self._arm_q, arm.config.rest, longer)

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
        approach_path, plans = self._grasp_plans(target, target_object)
        lift_plan = plans.lift
        self._execute_plan(plans.pregrasp, "grasp:pre-grasp", plans.ik_seconds)

        arm.open_fingers(min(GRIPPER_MAX_WIDTH, width + 0.02))
        mujoco.mj_forward(self.scene.model, self.scene.data)
        handled = -1 if target_object is None else int(self.scene.object_bodies[target_object])
        tracker = ServoTracker(self.scene, arm, handled)
        heights = object_heights(self.scene)
        approach = tracker.follow(approach_path)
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
        self._extend_trail(*approach_path[1:], *lift_plan.waypoints[1:], self._arm_q)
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
        heading = np.array([np.cos(self._base[2]), np.sin(self._base[2])])
        surface, spots = self._free_table_spots(index, room, self._base[:2] + PLACE_AHEAD * heading)
        q_above, q_down, withdrawal, ik_seconds, plan = self._first_placeable(index, surface.height, spots)
        self._execute_plan(plan, "place:over", ik_seconds)
        tracker = ServoTracker(scene, arm, int(scene.object_bodies[index]))
        self.held, self._held_offset = None, None  # from here the fingers hold it, then the table
        seconds = tracker.move(q_above, q_down)
        arm.carry(None)
        scene.data.ctrl[arm.finger_actuators] = GRIPPER_MAX_WIDTH / 2
        seconds += tracker.hold(PLACE_SETTLE_SECONDS)
        seconds += tracker.follow(withdrawal)
        self.arm_motions.append(
            ArmMotion("place:lower", self.clock.now, 0.0, 0.0, seconds, False, tracker.max_penetration_m)
        )
        self.max_penetration_m = max(self.max_penetration_m, tracker.max_penetration_m)
        self._arm_q = tracker.joints()
        self._extend_trail(q_down, *withdrawal[1:], self._arm_q)
        self._sync()
        self.clock.advance(seconds, "place")
        self._retreat()
        position = self.object_position(index)
        return Placement(index, surface.furniture_index, tuple(float(v) for v in position), seconds)

    def _first_placeable(
        self, index: int, height: float, spots: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, MotionPlan]:
        """`_place_joints` at the first of up to PLACE_SPOTS of `spots` (best first), each at least
        PLACE_SPOT_SPACING from those tried, that the arm can place at; else the last ReachError."""
        tried: list[np.ndarray] = []
        for spot in spots:
            if len(tried) == PLACE_SPOTS:
                break
            if any(np.linalg.norm(spot - other) < PLACE_SPOT_SPACING for other in tried):
                continue
            tried.append(spot)
            try:
                return self._place_joints(index, height, spot)
            except ReachError as refusal:
                last = refusal
        raise last

    def _opened_fingers_collide(self, q: np.ndarray, index: int) -> bool:
        """Whether the arm at `q` with its fingers opened wide, as a placement releases object `index`
        (not counted), touches anything: a tilted hand's opening fingers can reach down into the table."""
        with self._fingers_opened():
            return self._arm.solver(index)[0].in_collision(q)

    def _withdrawal(self, down: np.ndarray, q_down: np.ndarray, index: int) -> tuple[np.ndarray, float]:
        """(the joint path of the open hand backing out of a placement along its approach axis, from
        `q_down`; IK seconds): IK at APPROACH_STEPS poses along the axis (`_along_axis`), each
        segment checked with the fingers open and the placed object `index` not counted; ReachError
        with the reason where it cannot."""
        steps = range(1, APPROACH_STEPS + 1)
        path, seconds = self._along_axis(
            down,
            q_down,
            [-PREGRASP_DISTANCE * k / APPROACH_STEPS for k in steps],
            index,
            ["withdrawn"] * APPROACH_STEPS,
            "withdrawn: the arm cannot back out along the approach axis",
        )
        path = np.array([q_down, *path])
        with self._fingers_opened():
            if not self._arm.approach_free(path, index):
                raise ReachError("withdrawal: the open fingers would meet the table")
        return path, seconds

    @contextlib.contextmanager
    def _fingers_opened(self) -> Iterator[None]:
        """The world's fingers set wide open for the collision checks inside (the checker copies them)."""
        arm = self._arm
        held = self.scene.data.qpos[arm.finger_qpos].copy()
        self.scene.data.qpos[arm.finger_qpos] = GRIPPER_MAX_WIDTH / 2
        try:
            yield
        finally:
            self.scene.data.qpos[arm.finger_qpos] = held

    def _place_joints(
        self, index: int, height: float, spot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, MotionPlan]:
        """(joints over the spot, joints with the object just above the table, the joint path of the
        open hand backing out along its approach (`_withdrawal`), IK seconds, the plan over the spot from now) for the
        held object `index` set down at `spot` on a surface at `height`; the first turn of
        `PLACE_YAWS` that IK, the straight lowering and the planner all accept, else ReachError
        with the last reason."""
        arm = self._arm
        _, rotation = self.scene.object_pose(index)
        heading = float(np.arctan2(rotation[1, 0], rotation[0, 0]))  # set down upright, as `place` teleports
        bottom = float(self.scene.object_models[index].bottom_z)
        checker, step = arm.checker(), motion_resolution(arm.checker(), arm.planner.resolution)
        to_base, reason, ik_seconds = invert_pose(self._base_matrix()), "", 0.0
        for drop, yaw in itertools.product(PLACE_DROPS, PLACE_YAWS):
            turn = make_pose(rotation_z(heading + yaw), [spot[0], spot[1], height - bottom + PLACE_CLEARANCE + drop])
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
            if self._opened_fingers_collide(solved_down.q, index):
                reason = "release: the opening fingers would meet the table"
                continue
            try:
                withdrawal, seconds = self._withdrawal(down, solved_down.q, index)
            except ReachError as refusal:
                reason = str(refusal)
                continue
            ik_seconds += seconds
            try:
                plan = arm.plan(self._arm_q, solved_above.q)
                return solved_above.q, solved_down.q, withdrawal, ik_seconds, plan
            except ReachError as refusal:
                reason = f"to the spot: {refusal}"
        raise ReachError(f"place at ({spot[0]:.2f}, {spot[1]:.2f}): {reason}")


def _straight(path: np.ndarray, tolerance: float = 1e-3) -> bool:
    """Whether every waypoint of joint `path` ((K, 7)) lies within `tolerance` (m, rad) of the straight
    segment from its first to its last."""
    chord = path[-1] - path[0]
    along = np.clip((path - path[0]) @ chord / max(float(chord @ chord), 1e-12), 0.0, 1.0)
    return bool(np.all(np.abs(path - (path[0] + along[:, None] * chord)) <= tolerance))
