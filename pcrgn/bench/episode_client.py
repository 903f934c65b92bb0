"""The in-process `Client`: each request a call on one `Episode` (and so on the simulator)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pcrgn.bench.episode import Episode
from pcrgn.bench.protocol import PrivilegedView
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import Task
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GraspSet
from pcrgn.sim.assets.objects import ObjectModel
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house import HouseSpec
from pcrgn.sim.planner import plan_path
from pcrgn.sim.replies import Move
from pcrgn.sim.robot import RobotConfig


class EpisodePrivilegedView:
    """`protocol.PrivilegedView` read from the episode's world."""

    def __init__(self, episode: Episode):
        self._episode = episode

    @property
    def house(self) -> HouseSpec:
        return self._episode.world.house

    def target_pose(self) -> np.ndarray:
        return self._episode.target_pose()

    @property
    def target_model(self) -> ObjectModel:
        return self._episode.world.scene.object_models[self._episode.target_index]

    def grasp_refusals_from(self, stand: tuple[float, float, float], grasps: GraspSet) -> list[str]:
        return self._episode.world.grasp_refusals_from(stand, grasps.hand_poses())


class EpisodeClient:
    """`protocol.Client` bound to one episode."""

    def __init__(self, episode: Episode, privileged: bool = False, observer: Callable[[Frame], None] | None = None):
        self._episode = episode
        self._privileged = EpisodePrivilegedView(episode) if privileged else None
        self._observer = observer
        """Called with every frame the agent receives (the demo records them)."""

    @property
    def task(self) -> Task:
        return self._episode.task

    @property
    def robot(self) -> RobotConfig:
        return self._episode.world.config.robot

    @property
    def robot_kind(self) -> str:
        return self._episode.world.config.robot_kind

    @property
    def rules(self) -> Rules:
        return self._episode.rules

    def rooms(self) -> dict[str, tuple[float, float, float, float]]:
        return {room.name: room.bounds for room in self._episode.world.house.rooms}

    @property
    def segmentation_allowed(self) -> bool:
        return self._episode.segmentation

    @property
    def state(self) -> str:
        return self._episode.log.state

    @property
    def failure(self) -> str | None:
        return self._episode.log.failure

    def time(self) -> float:
        return self._episode.now()

    def time_left(self) -> float:
        return self._episode.rules.time_budget - self._episode.now()

    def sensors(self, camera: str, segmentation: bool = False) -> Frame:
        frame = self._episode.sensors(camera, segmentation)
        if self._observer is not None:
            self._observer(frame)
        return frame

    def cost_map(self) -> CostMap:
        return self._episode.cost_map()

    def base_pose(self) -> tuple[float, float, float]:
        return self._episode.base_pose()

    def head(self) -> tuple[float, float]:
        return self._episode.world.head

    def plan_path(self, goal_xy: tuple[float, float]) -> np.ndarray:
        x, y, _ = self._episode.world.base
        return plan_path(self._episode.world.cost_map(), (x, y), goal_xy)

    def move_to(self, x: float, y: float, yaw: float) -> Move:
        return self._episode.move_to(x, y, yaw)

    def look(self, pan: float, tilt: float) -> float:
        return self._episode.look(pan, tilt)

    def move_hand(self, pose: np.ndarray) -> float:
        return self._episode.move_hand(pose)

    def stow_hand(self) -> float:
        return self._episode.stow_hand()

    def arm_joints(self) -> np.ndarray:
        return self._episode.arm_joints()

    def set_arm_joints(self, q: np.ndarray) -> float:
        return self._episode.set_arm_joints(q)

    def set_lift(self, height: float) -> float:
        return self._episode.set_lift(height)

    def eef_pose(self) -> np.ndarray:
        return self._episode.eef_pose()

    def set_eef_pose(self, pose: np.ndarray) -> float:
        return self._episode.set_eef_pose(pose)

    def grasp_refusals(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> list[str]:
        return self._episode.grasp_refusals(grasps, frame)

    def declare_arrival(self) -> bool:
        return self._episode.declare_arrival()

    def submit_grasps(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> float:
        return self._episode.submit_grasps(grasps, frame)

    def request_place(self) -> bool:
        return self._episode.request_place()

    @property
    def privileged(self) -> PrivilegedView:
        if self._privileged is None:
            raise PermissionError("this agent is not privileged: ground truth is for the oracle only")
        return self._privileged
