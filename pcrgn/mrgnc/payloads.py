"""What the replies carry, and back: frames, maps, moves, the episode, poses and grasps as plain data.

Both ends use these, so a value that crosses the socket comes back bit for bit (floats travel
as float64, never as text), which is what makes socket-driven scores equal in-process ones.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pcrgn.bench.protocol import Client
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import Task
from pcrgn.geometry.camera import Intrinsics, backproject
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GRASP_ROW, GraspSet
from pcrgn.geometry.transforms import is_rotation, make_pose, matrix_from_quat, quat_from_matrix
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.replies import Move
from pcrgn.sim.robot import GRIPPER_MAX_WIDTH, RobotConfig

SENSOR_KINDS = ("rgb", "depth", "seg", "pc")
POSE_GRASP_DEPTH = 0.02
"""Depth (m) given to a grasp sent as a bare 4x4 pose; its width is the gripper's full opening."""
MAX_GRASP_ROWS = 1000


# ----- poses ----------------------------------------------------------------------------------
def quat_from_yaw(yaw: float) -> list[float]:
    """(qx, qy, qz, qw) of a turn about z, the challenge's --rot order."""
    return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]


def yaw_from_quat(quat: tuple[float, ...]) -> float:
    """The heading of an (qx, qy, qz, qw) rotation."""
    x, y, z, w = quat
    if math.hypot(x, y, z, w) < 1e-9:
        raise ValueError("--rot is not a rotation (zero quaternion)")
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def pose_from7(values: tuple[float, ...]) -> np.ndarray:
    """The 4x4 pose of [x, y, z, qx, qy, qz, qw] (the quaternion is normalised)."""
    x, y, z, qx, qy, qz, qw = values
    quat = np.array([qw, qx, qy, qz])
    norm = float(np.linalg.norm(quat))
    if norm < 1e-9:
        raise ValueError("--pose holds a zero quaternion")
    return make_pose(matrix_from_quat(quat / norm), np.array([x, y, z]))


def pose7_from_matrix(pose: np.ndarray) -> np.ndarray:
    """[x, y, z, qx, qy, qz, qw] of a 4x4 pose: `pose_from7`'s inverse, the challenge's pose order."""
    qw, qx, qy, qz = quat_from_matrix(pose[:3, :3])
    return np.array([*pose[:3, 3], qx, qy, qz, qw])


def pose_from16(values: tuple[float, ...]) -> np.ndarray:
    """The 4x4 pose of 16 row-major numbers; ValueError unless it is a rigid transform."""
    pose = np.array(values, dtype=np.float64).reshape(4, 4)
    if not is_rotation(pose[:3, :3]) or not np.allclose(pose[3], [0, 0, 0, 1]):
        raise ValueError("--matrix is not a rigid transform (rotation, translation, last row 0 0 0 1)")
    return pose


# ----- frames and maps ------------------------------------------------------------------------
def frame_entries(frame: Frame, kinds: set[str]) -> dict:
    """A frame as the challenge's sensor reply keys (`rgb_head`, ...), plus `camera_<cam>` with the
    intrinsics, the camera-to-map pose (OpenCV convention) and the capture time."""
    cam, t = frame.camera, frame.time
    entries = {f"camera_{cam}": {"intrinsics": dataclasses.asdict(frame.intrinsics), "pose": frame.pose, "time": t}}
    if "rgb" in kinds:
        entries[f"rgb_{cam}"] = {"data": frame.rgb, "time": t}
    if "depth" in kinds:
        entries[f"depth_{cam}"] = {"data": frame.depth, "time": t}
    if "seg" in kinds and frame.segmentation is not None:
        entries[f"seg_{cam}"] = {"data": frame.segmentation, "instances": frame.instances, "time": t}
    if "pc" in kinds:
        points = backproject(frame.depth, frame.intrinsics, np.isfinite(frame.depth))
        entries[f"pc_full_{cam}"] = {"data": points.astype(np.float32), "time": t}
    return entries


def frame_from_entries(entries: dict, camera: str) -> Frame:
    """The Frame a sensor reply with rgb and depth (and seg, when asked) of `camera` describes."""
    info, seg = entries[f"camera_{camera}"], entries.get(f"seg_{camera}", {})
    return Frame(
        camera,
        entries[f"rgb_{camera}"]["data"],
        entries[f"depth_{camera}"]["data"],
        Intrinsics(**info["intrinsics"]),
        info["pose"],
        info["time"],
        seg.get("data"),
        seg.get("instances"),
    )


def map_entries(costmap: CostMap) -> dict:
    """`map` (obstacles) and `global_map` (inflated by the robot radius) as occupancy grids:
    int8, 100 occupied and 0 free, rows along y from `origin` (m), `resolution` m a cell."""
    info = {"resolution": costmap.resolution, "origin": costmap.origin}
    return {
        "map": {"data": np.where(costmap.occupied, 100, 0).astype(np.int8), **info},
        "global_map": {
            "data": np.where(costmap.inflated, 100, 0).astype(np.int8),
            **info,
            "robot_radius": costmap.robot_radius,
        },
    }


def costmap_from_entries(entries: dict) -> CostMap:
    grid, inflated = entries["map"], entries["global_map"]
    return CostMap(
        grid["data"] == 100,
        inflated["data"] == 100,
        grid["resolution"],
        tuple(grid["origin"]),
        inflated["robot_radius"],
    )


def move_fields(move: Move) -> dict:
    return {"path": move.path, "length": move.length, "seconds": move.seconds}


def move_from_fields(fields: dict) -> Move:
    return Move(fields["path"], fields["length"], fields["seconds"])


# ----- the episode ----------------------------------------------------------------------------
def episode_info(client: Client, track: str, clock: str) -> dict:
    """What an agent knows before it starts: the task, the rules, its robot, the rooms."""
    return {
        "instruction": client.task.instruction,
        "task": dataclasses.asdict(client.task),
        "track": track,
        "clock": clock,
        "rules": dataclasses.asdict(client.rules),
        "robot": dataclasses.asdict(client.robot),
        "robot_kind": client.robot_kind,
        "rooms": client.rooms(),
        "segmentation": client.segmentation_allowed,
    }


def task_from_info(info: dict) -> Task:
    return Task(**info["task"])


def rules_from_info(info: dict) -> Rules:
    return Rules(**info["rules"])


def robot_from_info(info: dict) -> RobotConfig:
    return RobotConfig(**info["robot"])


# ----- grasps ---------------------------------------------------------------------------------
def grasp_rows(value: object) -> np.ndarray:
    """(N, 17) GraspNet rows from what a client sent: a (17,) row or (N, 17) rows, or a (4, 4)
    grasp-frame pose or (N, 4, 4) poses (x approach, y closing), which get the gripper's full
    opening and POSE_GRASP_DEPTH. ValueError (one line) for anything else."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("a grasp must be an array of numbers") from None
    if array.ndim in (2, 3) and array.shape[-2:] == (4, 4):
        poses = array.reshape(-1, 4, 4)
        if not all(is_rotation(p[:3, :3], atol=1e-4) and np.allclose(p[3], [0, 0, 0, 1]) for p in poses):
            raise ValueError("a 4x4 grasp must be a rigid transform")
        rows = GraspSet.from_poses(poses[:, :3, :3], poses[:, :3, 3], GRIPPER_MAX_WIDTH, POSE_GRASP_DEPTH).array
    elif array.ndim in (1, 2) and array.shape[-1] == GRASP_ROW:
        rows = array.reshape(-1, GRASP_ROW)
    else:
        raise ValueError(
            f"a grasp must be a (17,) row, (N, 17) rows, a (4, 4) pose or (N, 4, 4) poses; got {array.shape}"
        )
    if not np.all(np.isfinite(rows)) or len(rows) > MAX_GRASP_ROWS:
        raise ValueError(f"grasps must be finite and at most {MAX_GRASP_ROWS}")
    return rows
