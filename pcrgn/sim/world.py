"""The simulator's narrow API, the server side of the MRGNC protocol (in-process).

`World.reset(scene_seed, episode_seed)` builds (or reuses) the house and puts the robot at a
random free start pose. The agent then asks for sensor frames and the cost map, moves the
base through the planner, points the head, moves the hand, executes grasps and places. Every
action advances the simulated clock (`MotionTimes`). Bad input raises a clear error before
anything changes, so a refused request leaves the world as it was.

`WorldConfig.robot_kind` picks the robot: "free-hand" (the default: a floating hand inside a
reach shell, moved in straight lines) or "moma" (MOMA's lift and Kinova arm: hand poses go
through IK and a collision-free plan, whose trajectory's duration enters the clock; see
`arm/motion.py`). Under "moma", a grasp and the placement of a held object move through planned
motions where the arm is free, and by the physics (`arm/servo.py`) where it touches the object.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pcrgn.geometry.camera import Intrinsics, cv_pose_from_mujoco
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import (
    invert_pose,
    make_pose,
    quat_from_matrix,
    wrap_angle,
)
from pcrgn.sim.arm.ik import GRASP_TOLERANCE
from pcrgn.sim.arm.motion import ArmMotion, SceneArm
from pcrgn.sim.arm.requests import ArmRequests
from pcrgn.sim.clock import MotionTimes, SimClock
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house import HouseSpec, house
from pcrgn.sim.house.generate import validate_seed
from pcrgn.sim.inputs import finite_array, rigid_pose
from pcrgn.sim.manipulation import (
    GraspOutcome,
    Hand,
    execute_grasp,
    release,
)
from pcrgn.sim.maps import SEARCH_RADIUS, house_costmap
from pcrgn.sim.planner import UnreachableGoal, path_length, plan_path, reachable_mask
from pcrgn.sim.replies import Move, Placement, PlacementError, SegmentationRefused
from pcrgn.sim.robot import (
    GRIPPER_MAX_WIDTH,
    ReachError,
    RobotConfig,
    base_pose,
    check_camera,
    check_grasp_reach,
    check_reach,
    head_pose,
    stowed_hand_pose,
)
from pcrgn.sim.scene import ROBOT_KINDS, Scene, build_scene
from pcrgn.sim.sensors import CameraRig

START_CLEARANCE = 0.5
"""The start pose keeps at least this much from any obstacle (m)."""


@dataclass(frozen=True)
class WorldConfig:
    """Robot, timing and camera settings of the simulator."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    """Robot geometry and arm limits."""
    times: MotionTimes = field(default_factory=MotionTimes)
    """The simulated clock's cost of each action."""
    head_camera: Intrinsics = field(default_factory=Intrinsics.default)
    """Head RGB-D camera intrinsics."""
    hand_camera: Intrinsics = field(default_factory=Intrinsics.default)
    """Hand RGB-D camera intrinsics."""
    robot_kind: str = "free-hand"
    """The robot: "free-hand" (today's floating hand) or "moma" (MOMA's lift and Kinova arm)."""

    def __post_init__(self) -> None:
        if self.robot_kind not in ROBOT_KINDS:
            raise ValueError(f"robot_kind must be one of {ROBOT_KINDS}, got {self.robot_kind!r}")


class World(ArmRequests):
    """One simulated house with the robot in it."""

    def __init__(self, config: WorldConfig | None = None):
        self.config = config or WorldConfig()
        self._scene: Scene | None = None
        self._settled_qpos: np.ndarray | None = None
        self._rig: CameraRig | None = None
        self._arm: SceneArm | None = None

    # ----- episode set-up -------------------------------------------------------------------
    def reset(self, scene_seed: int, episode_seed: int, allow_segmentation: bool = False) -> None:
        """Build the house of `scene_seed` (reused when unchanged) and start an episode.

        The episode seed draws the robot's start: a free, reachable floor position at least
        START_CLEARANCE from obstacles, with a random heading.
        """
        episode_seed = validate_seed(episode_seed, "episode_seed")
        self.load(scene_seed)
        scene = self.scene
        # A full reset (solver warm start, time, controls) so that an episode never depends on
        # the episodes before it; then the settled object poses.
        mujoco.mj_resetData(scene.model, scene.data)
        scene.data.qpos[:] = self._settled_qpos
        self.allow_segmentation = bool(allow_segmentation)
        self.clock = SimClock()
        self.held: int | None = None
        self._held_offset: np.ndarray | None = None
        x, y, yaw = self._start_pose(episode_seed)
        self._base = np.array([x, y, yaw])
        self._pan, self._tilt = 0.0, 0.35
        if self._arm is None:
            self._hand = Hand(scene)
            self._hand_pose = stowed_hand_pose(base_pose(x, y, yaw), self.config.robot)
            self._hand.open_to(GRIPPER_MAX_WIDTH)
        else:
            self._arm_q = self._arm.config.rest.copy()
            self._trail = [self._arm_q.copy()]
            """The joints the arm passed through since it last rested (`ArmRequests._plan_to_rest`)."""
            self._checked_grasps: dict = {}
            """The grasp plans found from the arm's and base's state now (`ArmRequests._grasp_plans`)."""
            self._arm.open_fingers()
        self.arm_motions: list[ArmMotion] = []
        """The arm motions executed this episode (MOMA only), in order."""
        self.refused_motions: list[dict] = []
        """The arm motions refused this episode (MOMA only): what asked, the clock, where the base
        stood and the reason (`ArmRequests._refused`)."""
        self.max_penetration_m = 0.0
        """The deepest contact of the arm with anything during this episode's motions, and where the
        base stopped (m; MOMA only)."""
        self._sync()

    def load(self, scene_seed: int) -> HouseSpec:
        """Build the house of `scene_seed` unless it is the one already built; its spec."""
        scene_seed = validate_seed(scene_seed, "scene_seed")
        if self._scene is None or self._scene.house.seed != scene_seed:
            self._build(scene_seed)
        return self.scene.house

    def _build(self, scene_seed: int) -> None:
        if self._rig is not None:
            self._rig.close()
        spec = house(scene_seed)
        head, hand = self.config.head_camera, self.config.hand_camera
        largest = (max(head.width, hand.width), max(head.height, hand.height))
        kind = self.config.robot_kind
        self._scene = build_scene(spec, self.config.robot, head.fovy_deg, hand.fovy_deg, largest, kind)
        self._arm = SceneArm(self._scene.model, self._scene.data, self._scene.arm) if kind == "moma" else None
        self._settled_qpos = self._scene.data.qpos.copy()
        self._costmap = house_costmap(spec.bounds, spec.walls, spec.furniture)
        self._reachable = reachable_mask(self._costmap, spec.doorways[0].center)
        self._rig = CameraRig(self._scene.model, {"head": head, "hand": hand}, self._scene.geom_instance)

    def _start_pose(self, episode_seed: int) -> tuple[float, float, float]:
        rng = np.random.default_rng([self.house.seed, episode_seed, 0x57A27])
        costmap = self._costmap
        rows, cols = np.nonzero(self._reachable)
        for _ in range(10_000):
            k = int(rng.integers(len(rows)))
            x, y = costmap.cell_to_world(rows[k], cols[k])
            if costmap.clearance((x, y)) >= START_CLEARANCE + costmap.robot_radius:
                return float(x), float(y), float(rng.uniform(-np.pi, np.pi))
        raise RuntimeError(f"house {self.house.seed}: no free start pose")

    # ----- state ----------------------------------------------------------------------------
    @property
    def scene(self) -> Scene:
        if self._scene is None:
            raise RuntimeError("call reset(scene_seed, episode_seed) before anything else")
        return self._scene

    @property
    def house(self) -> HouseSpec:
        return self.scene.house

    def cost_map(self) -> CostMap:
        """The house's occupancy grid, inflated by the robot radius, as MRGNC gives it."""
        if self._scene is None:
            raise RuntimeError("call reset(scene_seed, episode_seed) before anything else")
        return self._costmap

    @property
    def base(self) -> tuple[float, float, float]:
        """The base's (x, y, yaw) in the world."""
        x, y, yaw = self._base
        return float(x), float(y), float(yaw)

    @property
    def head(self) -> tuple[float, float]:
        """The head's (pan, tilt) in radians."""
        return self._pan, self._tilt

    def hand_pose(self) -> np.ndarray:
        return self._hand_pose.copy()

    def camera_pose(self, camera: str) -> np.ndarray:
        """The camera-to-world pose (OpenCV convention) of `camera` now, without capturing."""
        check_camera(camera)
        camera_id = self.scene.model.camera(camera).id
        data = self.scene.data
        return cv_pose_from_mujoco(data.cam_xpos[camera_id], data.cam_xmat[camera_id].reshape(3, 3))

    def object_position(self, index: int) -> np.ndarray:
        """The centre of object `index` (server side: the rules and privileged agents use it)."""
        return self.scene.object_pose(index)[0]

    def _base_matrix(self) -> np.ndarray:
        return base_pose(*self._base)

    def _sync(self) -> None:
        """Push the robot's state into the MuJoCo mocap bodies and recompute kinematics."""
        scene, data = self.scene, self.scene.data
        base = self._base_matrix()
        for name, pose in (
            ("robot_base", base),
            ("robot_head", head_pose(base, self._pan, self._tilt, self.config.robot)),
        ):
            mocap = scene.model.body(name).mocapid[0]
            data.mocap_pos[mocap] = pose[:3, 3]
            data.mocap_quat[mocap] = quat_from_matrix(pose[:3, :3])
        if self._arm is None:
            self._hand.teleport(self._hand_pose)
        else:
            self._arm.put(self._arm_q)
            mujoco.mj_kinematics(scene.model, data)
            self._hand_pose = self._arm.hand_pose_world()
        if self.held is not None:
            self._carry()
        mujoco.mj_forward(scene.model, data)

    def _carry(self) -> None:
        """Keep the held object fixed in the hand while the robot moves kinematically."""
        scene = self.scene
        pose = self._hand_pose @ self._held_offset
        address, dof = scene.object_qpos[self.held], scene.object_dof[self.held]
        scene.data.qpos[address : address + 3] = pose[:3, 3]
        scene.data.qpos[address + 3 : address + 7] = quat_from_matrix(pose[:3, :3])
        scene.data.qvel[dof : dof + 6] = 0.0

    # ----- sensing --------------------------------------------------------------------------
    def sensors(self, camera: str, segmentation: bool = False) -> Frame:
        """One RGB-D frame of `camera` ("head" or "hand"); segmentation only where allowed."""
        check_camera(camera)
        if segmentation and not self.allow_segmentation:
            raise SegmentationRefused("ground-truth segmentation is not allowed in this episode (normal mode)")
        rgb, depth, pose, instance = self._rig.capture(self.scene.data, camera, segmentation)
        self.clock.advance(self.config.times.capture, f"capture:{camera}")
        table = None
        if instance is not None:
            entries = self.house.instances
            table = {int(i): (entries[i - 1].category, entries[i - 1].name) for i in np.unique(instance) if i > 0}
        return Frame(camera, rgb, depth, self._rig.intrinsics(camera), pose, self.clock.now, instance, table)

    # ----- motion ---------------------------------------------------------------------------
    def move_to(self, x: float, y: float, yaw: float) -> Move:
        """Drive the base along the planner's path to (x, y), then turn to `yaw`."""
        goal = finite_array("move_to pose", (x, y, yaw))
        costmap = self.cost_map()
        if not costmap.in_bounds(goal[:2]):
            raise UnreachableGoal(f"goal ({goal[0]:.2f}, {goal[1]:.2f}) is outside the map")
        if self._arm is not None:
            goal = self._short_of_contact(goal, costmap)
        path = plan_path(costmap, self._base[:2], goal[:2])
        seconds = self._drive_time(path, float(goal[2]))
        if self._arm is not None and not np.array_equal(self._arm_q, self._arm.config.rest):
            self.stow_hand()  # the arm drives folded; a refused stow refuses the drive
        self._base = goal.copy()
        self._base[2] = wrap_angle(goal[2])
        if self._arm is None:
            self._hand_pose = stowed_hand_pose(self._base_matrix(), self.config.robot)
        self._sync()
        if self._arm is not None:  # the folded arm sticks out past the cost map's robot radius
            self.max_penetration_m = max(self.max_penetration_m, self._arm.resting_penetration(self._arm_q))
        self.clock.advance(seconds, "move_to")
        return Move(path, path_length(path), seconds)

    def _drive_time(self, path: np.ndarray, final_yaw: float) -> float:
        """Turn to each segment, drive it, and turn to the final heading, at the robot's limits."""
        times = self.config.times
        heading, turning, length = float(self._base[2]), 0.0, 0.0
        for a, b in itertools.pairwise(path):
            step = b - a
            if np.linalg.norm(step) < 1e-9:
                continue
            direction = float(np.arctan2(step[1], step[0]))
            turning += abs(wrap_angle(direction - heading))
            heading, length = direction, length + float(np.linalg.norm(step))
        turning += abs(wrap_angle(final_yaw - heading))
        return length / times.base_speed + turning / times.base_turn_rate

    def look(self, pan: float, tilt: float) -> float:
        """Point the head camera; returns the seconds it took."""
        pan, tilt = finite_array("look angles", (pan, tilt))
        robot = self.config.robot
        if abs(pan) > robot.pan_limit:
            raise ValueError(f"pan {pan:.2f} rad outside +-{robot.pan_limit}")
        if not robot.tilt_range[0] <= tilt <= robot.tilt_range[1]:
            raise ValueError(f"tilt {tilt:.2f} rad outside {robot.tilt_range}")
        seconds = max(abs(pan - self._pan), abs(tilt - self._tilt)) / self.config.times.head_rate
        self._pan, self._tilt = float(pan), float(tilt)
        self._sync()
        self.clock.advance(seconds, "look")
        return seconds

    def move_hand(self, pose: np.ndarray, tolerance: tuple[float, float] = GRASP_TOLERANCE) -> float:
        """Move the hand (gripper frame, fingertips' origin) to a world pose within reach.

        With the MOMA arm: IK from the current joints to within `tolerance` (m, rad; MoveIt's is
        `arm.ik.MOVEIT_TOLERANCE`), a collision-free plan to the solution and its execution; ReachError
        (UnreachablePose, MotionRefused) with the reason, nothing moved, when there is none. The free
        hand reaches the pose exactly."""
        pose = rigid_pose("hand pose", pose)
        if self._arm is not None:
            with self._refusals_noted("move_hand"):
                goal = self._arm.goal(invert_pose(self._base_matrix()) @ pose, self._arm_q, tolerance=tolerance)
                return self._move_arm(goal.q, "move_hand", goal.seconds)
        check_reach(self._base_matrix(), pose, self.config.robot)
        seconds = self._hand_time(pose)
        self._hand_pose = pose
        self._sync()
        self.clock.advance(seconds, "move_hand")
        return seconds

    def stow_hand(self) -> float:
        """Bring the hand back to its rest pose in front of the base (MOMA: the arm's rest joints)."""
        if self._arm is not None:
            return self._move_arm(self._arm.config.rest, "stow_hand")
        return self.move_hand(stowed_hand_pose(self._base_matrix(), self.config.robot))

    def _hand_time(self, target: np.ndarray) -> float:
        times = self.config.times
        distance = float(np.linalg.norm(target[:3, 3] - self._hand_pose[:3, 3]))
        relative = self._hand_pose[:3, :3].T @ target[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(relative) - 1) / 2, -1.0, 1.0)))
        return max(distance / times.hand_speed, angle / times.hand_turn_rate)

    # ----- manipulation ---------------------------------------------------------------------
    def execute_grasp(self, grasps: GraspSet | np.ndarray, frame: np.ndarray | None = None) -> GraspOutcome:
        """Physically execute the first grasp of `grasps` (world frame, or `frame`-to-world).

        Refused (ReachError / ValueError) before anything moves when the grasp is malformed or
        its pre-grasp, grasp or lift pose is out of the arm's reach (with the MOMA arm: IK, the
        straight approach and the plans, `_arm_grasp`).
        """
        if self.held is not None:
            raise ValueError("the gripper already holds an object; place it first")
        grasps = grasps if isinstance(grasps, GraspSet) else GraspSet(grasps)
        if len(grasps) == 0:
            raise ValueError("no grasp given")
        grasp = grasps[0] if frame is None else grasps[0].transformed(rigid_pose("grasp frame", frame))
        grasp.validate(GRIPPER_MAX_WIDTH)
        target = grasp.hand_poses()[0]
        if self._arm is not None:
            with self._refusals_noted("execute_grasp"):
                return self._arm_grasp(target, float(grasp.widths[0]))
        check_grasp_reach(self._base_matrix(), target, self.config.robot)
        reach_seconds = self._hand_time(target)
        outcome = execute_grasp(self._hand, target, float(grasp.widths[0]))
        self._hand_pose = self._hand.pose()
        if outcome.lifted:
            self._take_hold(outcome.object_index)
        else:
            release(self._hand)
        self.clock.advance(reach_seconds + outcome.seconds + self.config.times.grasp_close, "grasp")
        return outcome

    def grasp_refusals(self, hand_poses: np.ndarray, executed: bool = False) -> list[str]:
        """Why the robot cannot take each grasp (its (N, 4, 4) world hand poses) from where it stands,
        "" where it can; nothing moves. The free hand: its reach envelope at the pre-grasp, grasp and
        lift (`check_grasp_reach`). The MOMA arm: `grasp_feasible`, the object the grasp closes on
        (`_object_at`) not counted as an obstacle, as when the grasp is executed; with `executed`
        (the physical rules) its plans too, so that "" means `execute_grasp` will not refuse it."""
        reasons = []
        for pose in np.asarray(hand_poses, dtype=float).reshape(-1, 4, 4):
            pose = rigid_pose("grasp hand pose", pose)
            if self._arm is not None:
                reasons.append(self.grasp_feasible(pose, self._object_at(pose[:3, 3]), executed)[1])
                continue
            try:
                check_grasp_reach(self._base_matrix(), pose, self.config.robot)
                reasons.append("")
            except ReachError as refusal:
                reasons.append(str(refusal))
        return reasons

    def grasp_refusals_from(self, stand: tuple[float, float, float], hand_poses: np.ndarray) -> list[str]:
        """`grasp_refusals` as if the base stood at `stand` (x, y, yaw): the base is put there for
        the check and back after, so nothing changes (the oracle's choice of where to stand)."""
        here = self._base.copy()
        self._base = finite_array("stand", stand)
        self._sync()
        try:
            return self.grasp_refusals(hand_poses)
        finally:
            self._base = here
            self._sync()

    def _take_hold(self, index: int) -> None:
        """Object `index` is held: it rides in the hand as it sits now, and motion checks carry it."""
        self.held = index
        position, rotation = self.scene.object_pose(index)
        hand = self._hand_pose if self._arm is None else self._arm.hand_pose_world()  # the arm's, after physics
        self._held_offset = invert_pose(hand) @ make_pose(rotation, position)
        if self._arm is not None:
            self._arm.carry(index)

    def place(self, object_index: int | None = None, room: str | None = None) -> Placement:
        """Put an object on the nearest table within SEARCH_RADIUS (2-D) of the base.

        With no `object_index` the held object is put down; with one, that object is teleported
        onto the table instead, as the MRGNC server does after a scored grasp. `room` limits the
        tables to that room's.
        """
        if object_index is None:
            if self.held is None:
                raise PlacementError("nothing is held: grasp an object first or name the object to place")
            if self._arm is not None:
                with self._refusals_noted("place"):
                    return self._arm_place(room)
            index = self.held
        else:
            if not 0 <= object_index < len(self.house.objects):
                raise PlacementError(f"object index {object_index} out of range 0..{len(self.house.objects) - 1}")
            index = int(object_index)
        surface, spot = self._free_table_spot(index, room)
        scene = self.scene
        model = scene.object_models[index]
        position = np.array([spot[0], spot[1], surface.height - model.bottom_z + 0.002])
        address, dof = scene.object_qpos[index], scene.object_dof[index]
        scene.data.qpos[address : address + 3] = position
        _, rotation = scene.object_pose(index)
        yaw = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
        scene.data.qpos[address + 3 : address + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        scene.data.qvel[dof : dof + 6] = 0.0
        if self.held is not None:
            self.held, self._held_offset = None, None
        if self._arm is None:
            self._hand.open_to(GRIPPER_MAX_WIDTH)
            self._hand_pose = stowed_hand_pose(self._base_matrix(), self.config.robot)
            self._sync()
            self._hand.wait(0.3)
        else:
            self._sync()  # the arm stays where it is; the teleported object settles on the table
            for _ in range(int(np.ceil(0.3 / scene.model.opt.timestep))):
                mujoco.mj_step(scene.model, scene.data)
            self._sync()
        self.clock.advance(self.config.times.place, "place")
        return Placement(index, surface.furniture_index, tuple(float(v) for v in position), self.config.times.place)

    def table_distances(self, room: str | None = None) -> list[tuple[float, int]]:
        """(2-D distance from the base to the table's rectangle, furniture index) for each table."""
        base_xy = self._base[:2]
        result = []
        for index, piece in enumerate(self.house.furniture):
            if piece.category == "table" and (room is None or piece.room == room):
                x0, y0, x1, y1 = piece.footprint
                result.append((float(np.linalg.norm(np.clip(base_xy, [x0, y0], [x1, y1]) - base_xy)), index))
        return result

    def _free_table_spot(self, index: int, room: str | None):
        """The nearest table surface in reach and the free spot on it closest to the base."""
        surface, spots = self._free_table_spots(index, room, self._base[:2])
        return surface, spots[0]

    def _free_table_spots(self, index: int, room: str | None, near: np.ndarray):
        """The nearest table surface in reach (SEARCH_RADIUS of the base, 2-D) with room for object
        `index`, and its free spots for it, those closest to `near` (x, y) first."""
        base_xy = self._base[:2]
        tables = []
        for surface in self.house.support_surfaces():
            piece = self.house.furniture[surface.furniture_index]
            if piece.category != "table" or (room is not None and piece.room != room):
                continue
            x0, y0, x1, y1 = surface.rect
            nearest = np.clip(base_xy, [x0, y0], [x1, y1])
            distance = float(np.linalg.norm(nearest - base_xy))
            if distance < SEARCH_RADIUS:
                tables.append((distance, surface))
        if not tables:
            raise PlacementError(
                f"no table within {SEARCH_RADIUS} m of the base at ({base_xy[0]:.2f}, {base_xy[1]:.2f})"
            )
        model = self.scene.object_models[index]
        radius = float(np.hypot(*model.extents[:2]) / 2)
        others = [
            (self.object_position(i), float(np.hypot(*m.extents[:2]) / 2))
            for i, m in enumerate(self.scene.object_models)
            if i != index
        ]
        for _, surface in sorted(tables, key=lambda item: item[0]):
            x0, y0, x1, y1 = surface.rect
            xs = np.arange(x0 + radius + 0.03, x1 - radius - 0.03, 0.02)
            ys = np.arange(y0 + radius + 0.03, y1 - radius - 0.03, 0.02)
            if len(xs) == 0 or len(ys) == 0:
                continue
            grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
            free = np.ones(len(grid), dtype=bool)
            for position, other_radius in others:
                if abs(position[2] - surface.height) < 0.3:
                    free &= np.linalg.norm(grid - position[:2], axis=1) > radius + other_radius + 0.03
            if free.any():
                candidates = grid[free]
                return surface, candidates[np.argsort(np.linalg.norm(candidates - near, axis=1), kind="stable")]
        raise PlacementError("every table in reach is full")
