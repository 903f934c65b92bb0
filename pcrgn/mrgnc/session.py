"""One connection's requests, answered through the episode's `Client`, as an in-process agent's are.

Each served command makes the same `Client` calls an in-process agent's method would, so the
referee, the clocks and the record are the episode's own. Bad input never raises: a malformed
or refused command, a motion the robot refuses or a hostile pickle gets an error reply and
changes nothing; the episode goes on.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pcrgn.bench.episode import FAILED, FINISHED
from pcrgn.bench.protocol import Client, EpisodeOver
from pcrgn.mrgnc import payloads
from pcrgn.mrgnc.commands import (
    DISCONNECT,
    GRASP_TOLERANCE_FLAG,
    PICKLE_FLAG,
    REFUSED,
    BadCommand,
    Command,
    parse,
)
from pcrgn.mrgnc.safe_pickle import RefusedPickle, loads
from pcrgn.sim.arm.kinematics import ARM_JOINTS
from pcrgn.sim.robot import CAMERAS

GRASP_COUNT = re.compile(rf"(\d{{1,6}})( {PICKLE_FLAG})?")
"""The challenge's grasp upload starts with the number of grasp pickles that follow."""
MAX_GRASP_MESSAGES = 64
DATA_COMMANDS = frozenset(
    {
        "REQUEST_SENSOR_INFO",
        "REQUEST_MAP",
        "REQUEST_EPISODE_INFO",
        "REQUEST_STATUS",
        "REQUEST_PLAN_PATH",
        "GET_ROBOT_POSE",
        "GET_PANTILT_JOINT_VALUE",
        "GET_ARM_JOINT_VALUE",
        "GET_EEF_POSE",
        "CHECK_GRASPS",
    }
)
"""Served commands the challenge answered with a pickle (errors too)."""
PICKLED_REPLIES = DATA_COMMANDS | {
    "GET_GRIPPER_JOINT_VALUE",
    "LOOKUP_TRANSFORM",
    "TRANSFORM_POSE",
    "REQUEST_LASER",
    "REQUEST_FRONT_DEPTH",
    "REQUEST_CAMERA_INFO",
    "REQUEST_SEGMAP_HEAD",
    "REQUEST_SEGMAP_HAND",
}
"""Every command the challenge answered with a pickle: their refusals and errors are pickled too."""


HANDLERS = {
    ("", "REQUEST_FOR_INST"): "_instruction",
    ("", "REQUEST_FOR_INST_RANDOM"): "_instruction",
    ("", "REQUEST_EPISODE_INFO"): "_episode_info",
    ("", "REQUEST_STATUS"): "_status",
    ("", "REQUEST_SENSOR_INFO"): "_sensors",
    ("", "REQUEST_MAP"): "_map",
    ("", "REQUEST_PLAN_PATH"): "_plan_path",
    ("", "REQUEST_TO_CHECK_NAV_RESULT"): "_check_navigation",
    ("", "REQUEST_TO_CHECK_GSP_RESULT"): "_check_grasps",
    ("", "REQUEST_TO_PLACE"): "_place",
    ("[CONTROL]", "MOVE_TO_TARGET_POSE"): "_move_base",
    ("[MOVEIT]", "GET_ROBOT_POSE"): "_robot_pose",
    ("[MOVEIT]", "GET_PANTILT_JOINT_VALUE"): "_head",
    ("[MOVEIT]", "SET_PANTILT_JOINT_VALUE"): "_look",
    ("[MOVEIT]", "SET_EEF_POSE"): "_move_hand",
    ("[MOVEIT]", "GET_EEF_POSE"): "_hand_pose",
    ("[MOVEIT]", "STOW_EEF"): "_stow_hand",
    ("[MOVEIT]", "GET_ARM_JOINT_VALUE"): "_arm_joints",
    ("[MOVEIT]", "SET_ARM_JOINT_VALUE"): "_set_arm_joints",
    ("[MOVEIT]", "SET_ARMBASE_JOINT_VALUE"): "_set_lift",
    ("[MOVEIT]", "CHECK_GRASPS"): "_grasp_refusals",
}
"""The commands served: (prefix, name) -> the Session method that answers it."""


@dataclass(frozen=True)
class Reply:
    """One answer: its tag (NAV_SUCCESS, TASK_FAILED, ERROR, ...), a message and its data."""

    tag: str
    message: str = ""
    data: dict = field(default_factory=dict)
    plain: object = None
    """What a request without --pickle gets: a str is sent as raw text, anything else pickled;
    None sends the text `[peer][TAG] message`."""
    as_pickle: bool = False
    """Whether the request asked for a pickled dict (--pickle)."""

    def as_dict(self) -> dict:
        return {"tag": self.tag, "message": self.message, **self.data}


class Session:
    """The server side of one episode's connection."""

    def __init__(self, client: Client, track: str, clock: str):
        self.client, self.track, self.clock = client, track, clock
        self.grasps: list[np.ndarray] = []
        self.expected = 0
        """Grasp pickles still announced by the last count message."""
        self.pickled_acks = False
        self.closing = False
        """Set by the disconnect message."""
        self._handlers: dict[tuple[str, str], Callable[[Command], Reply]] = {
            key: getattr(self, method) for key, method in HANDLERS.items()
        }

    @property
    def over(self) -> bool:
        """The episode has ended (finished, failed or killed): nothing more will be served."""
        return self.client.state in (FINISHED, FAILED)

    # ----- dispatch ---------------------------------------------------------------------------
    def handle(self, payload: bytes) -> Reply | None:
        """The reply to one message (None: the message gets no reply, as in the challenge)."""
        try:
            text = payload.decode("utf-8")
        except UnicodeDecodeError:
            return self._grasp_pickle(payload)
        if text.strip() == DISCONNECT:
            self.closing = True
            return None
        count = GRASP_COUNT.fullmatch(text)
        if count:
            return self._start_grasps(int(count.group(1)), bool(count.group(2)))
        try:
            command = parse(text)
        except BadCommand as error:
            return Reply("BAD_COMMAND", str(error), {"error": "BadCommand"}, as_pickle=text.endswith(PICKLE_FLAG))
        return self._dispatch(command)

    def _dispatch(self, command: Command) -> Reply:
        data_reply = command.name in DATA_COMMANDS
        handler = self._handlers.get((command.prefix, command.name))
        if command.name in REFUSED:
            return _error(command, "REFUSED", f"{command.name}: {REFUSED[command.name]}", "Refused")
        if handler is None:
            return _error(command, "UNKNOWN_COMMAND", f"{command.prefix}{command.name} is not a command", "Unknown")
        try:
            reply = handler(command)
        except EpisodeOver as error:
            return _error(command, "TASK_FAILED", str(error), "EpisodeOver")
        except (ValueError, PermissionError) as error:  # refused motions, bad values: the world is unchanged
            return _error(command, "ERROR", f"{type(error).__name__}: {error}", type(error).__name__)
        plain = reply.plain if reply.plain is not None or not data_reply else reply.as_dict()
        return Reply(reply.tag, reply.message, reply.data, plain, command.pickle_reply)

    # ----- grasp upload -----------------------------------------------------------------------
    def _start_grasps(self, count: int, pickled: bool) -> Reply | None:
        if count > MAX_GRASP_MESSAGES:
            return Reply("ERROR", f"at most {MAX_GRASP_MESSAGES} grasp messages", {"error": "ValueError"})
        self.grasps, self.expected, self.pickled_acks = [], count, pickled
        return None

    def _grasp_pickle(self, payload: bytes) -> Reply:
        as_pickle = self.pickled_acks
        if self.expected <= 0:
            message = "a pickle arrived without a grasp count before it (send the number of grasps first)"
            return Reply("ERROR", message, {"error": "ValueError"}, as_pickle=as_pickle)
        try:
            rows = payloads.grasp_rows(loads(payload))
        except RefusedPickle as error:
            return Reply("REFUSED_PICKLE", str(error), {"error": "RefusedPickle"}, as_pickle=as_pickle)
        except ValueError as error:
            return Reply("ERROR", str(error), {"error": "ValueError"}, as_pickle=as_pickle)
        self.grasps.append(rows)
        self.expected -= 1
        return Reply("Grasp", "Server received grasp data.", {"rows": len(rows)}, as_pickle=as_pickle)

    # ----- the task and the scored requests ---------------------------------------------------
    def _instruction(self, command: Command) -> Reply:
        instruction = self.client.task.instruction
        return Reply("INST", instruction, {"instruction": instruction}, plain=instruction)

    def _episode_info(self, command: Command) -> Reply:
        return Reply("EPISODE_INFO", data=payloads.episode_info(self.client, self.track, self.clock))

    def _status(self, command: Command) -> Reply:
        client = self.client
        data = {"time": client.time(), "time_left": client.time_left(), "state": client.state}
        return Reply("STATUS", data=data | {"failure": client.failure})

    def _outcome(self, ok: bool, success: str, message: str, **data: object) -> Reply:
        failure = self.client.failure
        fields = {"ok": ok, "state": self.client.state, "failure": failure, "time": self.client.time(), **data}
        return Reply(success, message, fields) if ok else Reply("TASK_FAILED", failure or "failed", fields)

    def _check_navigation(self, command: Command) -> Reply:
        ok = self.client.declare_arrival()
        message = f"Successfully navigated to the target object. Time of object search is {self.client.time():.2f} s"
        return self._outcome(ok, "NAV_SUCCESS", message)

    def _check_grasps(self, command: Command) -> Reply:
        rows = np.concatenate(self.grasps) if self.grasps else np.zeros((0, 17))
        self.grasps, self.expected = [], 0
        score = float(self.client.submit_grasps(rows, command.words.get("--frame", "world")))
        category = self.client.task.target_category
        message = f"Successfully grasped the {category}, grasp result {score!r}"
        return self._outcome(score > 0, "GSP_SUCCESS", message, score=score)

    def _grasp_refusals(self, command: Command) -> Reply:
        """PCRGN's extension: which uploaded grasps the robot can take from here (MoveIt's IK and
        planning-scene check); the upload is consumed, as by REQUEST_TO_CHECK_GSP_RESULT."""
        rows = np.concatenate(self.grasps) if self.grasps else np.zeros((0, 17))
        self.grasps, self.expected = [], 0
        refusals = self.client.grasp_refusals(rows, command.words.get("--frame", "world"))
        return Reply("GRASP_CHECK", data={"refusals": refusals})

    def _place(self, command: Command) -> Reply:
        ok = self.client.request_place()
        return self._outcome(ok, "TASK_FINISHED", f"Placed in the {self.client.task.goal_room}")

    # ----- sensing ----------------------------------------------------------------------------
    def _sensors(self, command: Command) -> Reply:
        if "--laser" in command.flags:
            raise ValueError("this robot has no laser scanner")
        everything = not (command.flags - {PICKLE_FLAG}) and not command.words
        kinds = (
            set(payloads.SENSOR_KINDS)
            if everything
            else {k for k in payloads.SENSOR_KINDS if f"--{k}" in command.flags}
        )
        if everything and not self.client.segmentation_allowed:
            kinds.discard("seg")
        cameras = [c for c in CAMERAS if everything or f"--{c}" in command.flags]
        if not cameras:
            raise ValueError("REQUEST_SENSOR_INFO needs a camera: --head and/or --hand")
        entries = {}
        for camera in cameras:
            entries |= payloads.frame_entries(self.client.sensors(camera, "seg" in kinds), kinds)
        return Reply("SENSOR_INFO", data=entries)

    def _map(self, command: Command) -> Reply:
        if "--local" in command.flags:
            raise ValueError("there is no local cost map: the global one (--global) covers the house")
        entries = payloads.map_entries(self.client.cost_map())
        if "--map" in command.flags and "--global" not in command.flags:
            entries.pop("global_map")
        elif "--global" in command.flags and "--map" not in command.flags:
            entries.pop("map")
        return Reply("MAP", data=entries)

    def _plan_path(self, command: Command) -> Reply:
        return Reply("PATH", data={"path": self.client.plan_path(command.numbers("--goal", 2))})

    def _robot_pose(self, command: Command) -> Reply:
        x, y, yaw = self.client.base_pose()
        pose = np.array([x, y, 0.0, *payloads.quat_from_yaw(yaw)])
        return Reply("ROBOT_POSE", data={"pose": pose, "base": (x, y, yaw)}, plain=pose)

    def _head(self, command: Command) -> Reply:
        pan, tilt = self.client.head()
        return Reply("PANTILT", data={"head": (pan, tilt)}, plain=np.array([pan, tilt]))

    # ----- motion -----------------------------------------------------------------------------
    def _move_base(self, command: Command) -> Reply:
        x, y, _ = command.numbers("--trans", 3)
        has_yaw = "--yaw" in command.words or "--yaw" in command.lists
        yaw = command.number("--yaw") if has_yaw else payloads.yaw_from_quat(command.numbers("--rot", 4))
        move = self.client.move_to(x, y, yaw)
        message = "Finish move mobile to target pose"
        return Reply("CONTROL", message, payloads.move_fields(move), plain=f"[CONTROL] {message}")

    def _look(self, command: Command) -> Reply:
        seconds = self.client.look(*command.numbers("--pose", 2))
        return _success(command, seconds)

    def _move_hand(self, command: Command) -> Reply:
        if "--matrix" in command.lists:
            pose = payloads.pose_from16(command.numbers("--matrix", 16))
        else:
            pose = payloads.pose_from7(command.numbers("--pose", 7))
        move = self.client.move_hand if GRASP_TOLERANCE_FLAG in command.flags else self.client.set_eef_pose
        return _success(command, move(pose))

    def _stow_hand(self, command: Command) -> Reply:
        return _success(command, self.client.stow_hand())

    def _hand_pose(self, command: Command) -> Reply:
        matrix = self.client.eef_pose()
        pose = payloads.pose7_from_matrix(matrix)
        return Reply("EEF_POSE", data={"pose": pose, "matrix": matrix}, plain=pose)

    def _arm_joints(self, command: Command) -> Reply:
        joints = self.client.arm_joints()
        return Reply("ARM_JOINTS", data={"joints": joints}, plain=joints)

    def _set_arm_joints(self, command: Command) -> Reply:
        values = command.lists.get("--pose", ())
        if len(values) == len(ARM_JOINTS) - 1:  # the challenge's six arm joints: the lift stays where it is
            values = (self.client.arm_joints()[0], *values)
        else:
            values = command.numbers("--pose", len(ARM_JOINTS))
        return _success(command, self.client.set_arm_joints(np.array(values)))

    def _set_lift(self, command: Command) -> Reply:
        return _success(command, self.client.set_lift(command.number("--pose")))


def _success(command: Command, seconds: float) -> Reply:
    """The challenge's `[SET_..._VALUE] SUCCESS` reply of an arm or head motion."""
    return Reply(command.name, "SUCCESS", {"seconds": seconds}, plain=f"[{command.name}] SUCCESS")


def _error(command: Command, tag: str, message: str, kind: str) -> Reply:
    """An error reply: pickled for the commands the challenge answered with a pickle; for its
    [MOVEIT] motions, text ending in FAILURE as the challenge's clients test for."""
    fields = {"error": kind}
    if command.name in PICKLED_REPLIES:
        plain = {"tag": tag, "message": message, **fields}
    elif command.prefix == "[MOVEIT]":
        plain = f"[{command.name}] ({message}) FAILURE"
    else:
        plain = None
    return Reply(tag, message, fields, plain, command.pickle_reply)
