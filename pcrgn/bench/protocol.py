"""What an agent may call: the MRGNC requests, and nothing of the simulator's internals.

`Client` states every request with its result types; agents are written against it. Two
clients implement it: `episode_client.EpisodeClient`, bound to an in-process episode, and
`pcrgn.mrgnc.client.RemoteClient`, each call a request to `pcrgn serve`. Nothing here imports
MuJoCo, so an agent that only talks to a server needs no simulator.

A refused request raises and changes nothing: `ReachError` (a hand pose out of the arm's reach),
`UnreachableGoal` (no path), `SegmentationRefused`, `PlacementError` or `ValueError` (bad input);
any request after the episode's end raises `EpisodeOver`. The arm's joint requests (`arm_joints`,
`set_arm_joints`, `set_lift`) raise ValueError with the free hand, which has no joints. A privileged
agent (the oracle) also gets `PrivilegedView`, and its results say so.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import Task
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GraspSet
from pcrgn.sim.assets.objects import ObjectModel
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house import HouseSpec
from pcrgn.sim.replies import Move
from pcrgn.sim.robot import RobotConfig


class EpisodeOver(RuntimeError):
    """A request arrived after the episode ended (finished, failed or killed)."""


class PrivilegedView(Protocol):
    """Ground truth for reference agents: the house, the target's pose and its model."""

    @property
    def house(self) -> HouseSpec: ...

    def target_pose(self) -> np.ndarray:
        """The target's current 4x4 pose in the world."""

    @property
    def target_model(self) -> ObjectModel: ...

    def grasp_refusals_from(self, stand: tuple[float, float, float], grasps: GraspSet) -> list[str]:
        """`Client.grasp_refusals` (world frame) as if the base stood at `stand` (x, y, yaw), with IK
        and the approach only: no plans, so that many stands can be tried."""


class Client(Protocol):
    """The agent's side of the protocol, for one episode."""

    @property
    def task(self) -> Task: ...

    @property
    def robot(self) -> RobotConfig:
        """The robot's geometry and arm limits (what an agent knows of its own body)."""

    @property
    def robot_kind(self) -> str:
        """The robot: "free-hand" (a floating hand in a reach envelope) or "moma" (MOMA's lift and
        Kinova arm: a submitted grasp counts only where the arm can take it, `grasp_refusals`)."""

    @property
    def rules(self) -> Rules: ...

    def rooms(self) -> dict[str, tuple[float, float, float, float]]:
        """Each room's floor rectangle (xmin, ymin, xmax, ymax): the map's room labels."""

    @property
    def segmentation_allowed(self) -> bool:
        """Whether `sensors` may be asked for ground-truth segmentation in this episode."""

    @property
    def state(self) -> str:
        """The episode's state: START_NAV, START_GSP, START_NAV_GOAL, FINISHED or FAILED."""

    @property
    def failure(self) -> str | None:
        """Why the episode failed, once it has (the referee's reason), else None."""

    def time(self) -> float:
        """Elapsed episode time on the episode's clock (s)."""

    def time_left(self) -> float:
        """Seconds left before the time terms reach 0."""

    def sensors(self, camera: str, segmentation: bool = False) -> Frame:
        """An RGB-D frame of the "head" or "hand" camera, with instance masks when asked and allowed."""

    def cost_map(self) -> CostMap:
        """The house's occupancy grid, inflated by the robot's radius."""

    def base_pose(self) -> tuple[float, float, float]:
        """The base's (x, y, yaw) in the world."""

    def head(self) -> tuple[float, float]:
        """The head's (pan, tilt) in radians."""

    def plan_path(self, goal_xy: tuple[float, float]) -> np.ndarray:
        """The challenge's planner, queried without moving: (K, 2) waypoints from the base."""

    def move_to(self, x: float, y: float, yaw: float) -> Move:
        """Drive the planner's path to (x, y) and turn to `yaw`."""

    def look(self, pan: float, tilt: float) -> float:
        """Point the head; the seconds it took."""

    def move_hand(self, pose: np.ndarray) -> float:
        """Move the hand to a 4x4 world pose within the arm's reach; the seconds it took."""

    def stow_hand(self) -> float:
        """Bring the hand back to its rest pose; the seconds it took."""

    def arm_joints(self) -> np.ndarray:
        """The arm's (7,) joint vector: the lift height (m), then joints 1-6 (rad) (GET_ARM_JOINT_VALUE)."""

    def set_arm_joints(self, q: np.ndarray) -> float:
        """Move the arm to joint vector `q` (as `arm_joints` gives it) along a collision-free plan; the
        seconds it took (SET_ARM_JOINT_VALUE)."""

    def set_lift(self, height: float) -> float:
        """Move the lift alone to `height` (m, within its travel); the seconds it took (SET_ARMBASE_JOINT_VALUE)."""

    def eef_pose(self) -> np.ndarray:
        """The hand's 4x4 world pose now (GET_EEF_POSE)."""

    def set_eef_pose(self, pose: np.ndarray) -> float:
        """Move the hand to a 4x4 world pose within MoveIt's tolerances (0.01 m, 0.5 rad), as the
        challenge's SET_EEF_POSE; the seconds it took. `move_hand` holds the grasp tolerance."""

    def grasp_refusals(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> list[str]:
        """Why the robot cannot take each grasp (at most 50, in the "world", "head" or "hand" frame)
        from where it stands, "" where it can: the arm's IK at the pre-grasp and grasp and a free
        approach (the free hand: its reach envelope); under the physical rules also the plans that
        executing it needs, so "" means it will not be refused. Nothing moves; no robot time passes."""

    def declare_arrival(self) -> bool:
        """Say the robot is at the target: True when within the search radius."""

    def submit_grasps(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> float:
        """Submit ranked grasps in the "world", "head" or "hand" frame; the grasp score."""

    def request_place(self) -> bool:
        """Ask to place the object: True when within the place radius of a goal-room table."""

    @property
    def privileged(self) -> PrivilegedView:
        """Ground truth; PermissionError unless the agent is privileged."""
