"""The agent's side of the socket: `Connection` speaks the framing, `RemoteClient` implements
`bench.protocol.Client` with every call a request to `pcrgn serve`. Nothing here imports MuJoCo.

Any agent written against `Client` runs unchanged against a server with `drive(agent, host,
port)`. Every request asks for a pickled reply (--pickle), read through the restricted
unpickler, and floats travel as float64 or as exact decimal text, so the agent sees bit for
bit what it would see in process. A refused motion raises the same exception type as in
process (ReachError, UnreachableGoal, ...), so agents that catch them behave the same.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from types import TracebackType

import numpy as np

from pcrgn.agents.base import Agent
from pcrgn.bench.protocol import EpisodeOver, PrivilegedView
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import Task
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GraspSet
from pcrgn.mrgnc import payloads
from pcrgn.mrgnc.commands import DISCONNECT, GRASP_TOLERANCE_FLAG, PICKLE_FLAG
from pcrgn.mrgnc.safe_pickle import loads
from pcrgn.mrgnc.wire import MAX_REPLY, WireError, read_frame, write_frame, write_pickle
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.planner import UnreachableGoal
from pcrgn.sim.replies import Move, PlacementError, SegmentationRefused
from pcrgn.sim.robot import ReachError, RobotConfig, check_camera

ERRORS: dict[str, type[Exception]] = {
    error.__name__: error
    for error in (ReachError, UnreachableGoal, SegmentationRefused, PlacementError, EpisodeOver, ValueError)
} | {
    "PermissionError": PermissionError,
    "BadCommand": ValueError,
    "MotionRefused": ReachError,
    "UnreachablePose": ReachError,
}
"""Error replies raised as the exception the in-process call raises: the arm's refusals as their base
ReachError (their own classes live with the simulator), a request the server could not parse (a
non-finite number) as the ValueError bad input raises in process."""


def _text(values: object) -> str:
    """Numbers as the challenge's bracketed list, each float written exactly (repr round-trips)."""
    return "[" + ",".join(repr(float(v)) for v in np.ravel(values)) + "]"


class Connection:
    """One TCP connection to the task server, framed as the challenge's client framed it."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, timeout: float = 120.0):
        self.socket = socket.create_connection((host, port), timeout=timeout)

    def request(self, command: str) -> dict:
        """Send `command` and return its pickled reply; the error reply's exception is raised."""
        return self._exchange(lambda: write_frame(self.socket, f"{command} {PICKLE_FLAG}".encode()))

    def send_grasps(self, rows: np.ndarray) -> None:
        """The challenge's upload: the count, then each grasp pickle (here one, all rows)."""

        def send() -> None:
            write_frame(self.socket, f"1 {PICKLE_FLAG}".encode())
            write_pickle(self.socket, np.asarray(rows, dtype=np.float64))

        self._exchange(send)

    def _exchange(self, send: Callable[[], None]) -> dict:
        """Send, then read the pickled reply; the server's closing the connection (it does at the
        episode's end) raises EpisodeOver, as a request after the end does in process."""
        try:
            send()
            reply = loads(read_frame(self.socket, MAX_REPLY))
        except OSError as error:  # WireError included
            raise EpisodeOver(f"the server closed the connection ({error})") from None
        if not isinstance(reply, dict):
            raise WireError(f"the server replied {type(reply).__name__}, not a dict")
        if "error" in reply:
            raise ERRORS.get(reply["error"], RuntimeError)(reply["message"])
        return reply

    def close(self) -> None:
        try:
            write_frame(self.socket, DISCONNECT.encode())
        except OSError:
            pass  # the server may have closed first, after the episode's end
        self.socket.close()

    def __enter__(self) -> Connection:
        return self

    def __exit__(self, kind: type | None, error: BaseException | None, trace: TracebackType | None) -> None:
        self.close()


class RemoteClient:
    """`bench.protocol.Client` over a `Connection`: the episode's description read once, every
    other member one request."""

    task: Task
    rules: Rules
    robot: RobotConfig
    robot_kind: str
    segmentation_allowed: bool

    def __init__(self, connection: Connection):
        self._connection = connection
        info = connection.request("REQUEST_EPISODE_INFO")
        self.task = payloads.task_from_info(info)
        self.rules = payloads.rules_from_info(info)
        self.robot = payloads.robot_from_info(info)
        self.robot_kind = info["robot_kind"]
        self.segmentation_allowed = info["segmentation"]
        self._rooms: dict[str, tuple[float, float, float, float]] = info["rooms"]

    def _request(self, command: str) -> dict:
        return self._connection.request(command)

    def rooms(self) -> dict[str, tuple[float, float, float, float]]:
        return dict(self._rooms)

    @property
    def state(self) -> str:
        return self._request("REQUEST_STATUS")["state"]

    @property
    def failure(self) -> str | None:
        return self._request("REQUEST_STATUS")["failure"]

    def time(self) -> float:
        return self._request("REQUEST_STATUS")["time"]

    def time_left(self) -> float:
        return self._request("REQUEST_STATUS")["time_left"]

    def sensors(self, camera: str, segmentation: bool = False) -> Frame:
        check_camera(camera)
        flags = "--rgb --depth" + (" --seg" if segmentation else "")
        return payloads.frame_from_entries(self._request(f"REQUEST_SENSOR_INFO {flags} --{camera}"), camera)

    def cost_map(self) -> CostMap:
        return payloads.costmap_from_entries(self._request("REQUEST_MAP"))

    def base_pose(self) -> tuple[float, float, float]:
        return tuple(self._request("[MOVEIT]GET_ROBOT_POSE")["base"])

    def head(self) -> tuple[float, float]:
        return tuple(self._request("[MOVEIT]GET_PANTILT_JOINT_VALUE")["head"])

    def plan_path(self, goal_xy: tuple[float, float]) -> np.ndarray:
        return self._request(f"REQUEST_PLAN_PATH --goal {_text(goal_xy)}")["path"]

    def move_to(self, x: float, y: float, yaw: float) -> Move:
        reply = self._request(f"[CONTROL]MOVE_TO_TARGET_POSE --trans {_text([x, y, 0.0])} --yaw {float(yaw)!r}")
        return payloads.move_from_fields(reply)

    def look(self, pan: float, tilt: float) -> float:
        return self._request(f"[MOVEIT]SET_PANTILT_JOINT_VALUE --pose {_text([pan, tilt])}")["seconds"]

    def move_hand(self, pose: np.ndarray) -> float:
        return self._request(f"[MOVEIT]SET_EEF_POSE --matrix {_text(pose)} {GRASP_TOLERANCE_FLAG}")["seconds"]

    def stow_hand(self) -> float:
        return self._request("[MOVEIT]STOW_EEF")["seconds"]

    def arm_joints(self) -> np.ndarray:
        return self._request("[MOVEIT]GET_ARM_JOINT_VALUE")["joints"]

    def set_arm_joints(self, q: np.ndarray) -> float:
        return self._request(f"[MOVEIT]SET_ARM_JOINT_VALUE --pose {_text(q)}")["seconds"]

    def set_lift(self, height: float) -> float:
        return self._request(f"[MOVEIT]SET_ARMBASE_JOINT_VALUE --pose {_text([height])}")["seconds"]

    def eef_pose(self) -> np.ndarray:
        return self._request("[MOVEIT]GET_EEF_POSE")["matrix"]

    def set_eef_pose(self, pose: np.ndarray) -> float:
        return self._request(f"[MOVEIT]SET_EEF_POSE --matrix {_text(pose)}")["seconds"]

    def grasp_refusals(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> list[str]:
        self._connection.send_grasps(grasps.array if isinstance(grasps, GraspSet) else GraspSet(grasps).array)
        return self._request(f"[MOVEIT]CHECK_GRASPS --frame {frame}")["refusals"]

    def declare_arrival(self) -> bool:
        return self._request("REQUEST_TO_CHECK_NAV_RESULT")["ok"]

    def submit_grasps(self, grasps: GraspSet | np.ndarray, frame: str = "world") -> float:
        self._connection.send_grasps(grasps.array if isinstance(grasps, GraspSet) else GraspSet(grasps).array)
        return self._request(f"REQUEST_TO_CHECK_GSP_RESULT --frame {frame}")["score"]

    def request_place(self) -> bool:
        return self._request("REQUEST_TO_PLACE")["ok"]

    @property
    def privileged(self) -> PrivilegedView:
        raise PermissionError("an agent over the socket is not privileged: ground truth is for the oracle only")


def drive(agent: Agent, host: str = "127.0.0.1", port: int = 8080, timeout: float = 120.0) -> None:
    """Run `agent` for one episode against the server at host:port (one connection)."""
    with Connection(host, port, timeout) as connection:
        client = RemoteClient(connection)
        agent.reset(client.task)
        try:
            agent.run(client)
        except EpisodeOver:
            pass
