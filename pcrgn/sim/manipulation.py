"""Physical manipulation: executing a grasp with the real fingers, carrying, putting down.

A grasp is executed the way a real arm would: open, go to a pre-grasp pose behind the grasp
along its approach, move in, close the fingers on whatever is there, lift. The object counts
as lifted when it rose with the hand and both fingers touch it.

The fingers close at a bounded speed, as a real parallel gripper's do (a Franka Hand's opening
closes at 0.1 m/s at most). Left to its position servo alone, each finger would slam shut at
about 2 m/s and kick small round objects out before they are held.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from pcrgn.geometry.transforms import make_pose, quat_from_matrix
from pcrgn.sim.robot import GRIPPER_MAX_WIDTH
from pcrgn.sim.scene import Scene

PREGRASP_DISTANCE = 0.10
"""The hand starts this far behind the grasp along its approach (m)."""
APPROACH_SPEED = 0.1
"""Hand speed moving in and lifting (m/s)."""
LIFT_HEIGHT = 0.15
CLOSE_SPEED = 0.1
"""How fast the opening closes (m/s; each finger moves at half of it)."""
SETTLE_SECONDS = 0.3
"""The fingers keep squeezing this long after their commanded opening reached zero."""
HOLD_SECONDS = 0.3
LIFTED_RISE = 0.08
"""An object counts as lifted when it rose this much with the hand (m)."""


@dataclass(frozen=True)
class GraspOutcome:
    """What a physically executed grasp did."""

    lifted: bool
    object_index: int | None
    """The object held after the lift, if any."""
    rise: float
    """How far the held (or nearest touched) object rose (m)."""
    reason: str
    seconds: float
    """Simulated time the physical execution took (approach, close, lift)."""


class Hand:
    """Drives the hand (a free body welded to a mocap target) and the finger actuators."""

    def __init__(self, scene: Scene):
        self.scene = scene
        model = scene.model
        self.mocap = model.body("robot_hand_target").mocapid[0]
        self.body = model.body("robot_hand").id
        joint = model.joint("robot_hand")
        self.qpos, self.dof = model.jnt_qposadr[joint.id], model.jnt_dofadr[joint.id]
        self.actuators = [model.actuator(f"robot_finger_{s}").id for s in ("left", "right")]
        self.finger_qpos = [model.jnt_qposadr[model.joint(f"robot_finger_{s}").id] for s in ("left", "right")]
        self.finger_geoms = {model.geom(f"robot_finger_{s}").id for s in ("left", "right")}

    def pose(self) -> np.ndarray:
        """The hand body's actual pose (after physics it may lag its target slightly)."""
        data = self.scene.data
        return make_pose(data.xmat[self.body].reshape(3, 3).copy(), data.xpos[self.body].copy())

    def set_target(self, pose: np.ndarray) -> None:
        """Command the hand towards `pose`; physics steps bring it there."""
        quat = quat_from_matrix(pose[:3, :3])
        self.scene.data.mocap_pos[self.mocap] = pose[:3, 3]
        self.scene.data.mocap_quat[self.mocap] = quat

    def teleport(self, pose: np.ndarray) -> None:
        """Put the hand at `pose` at once, at rest (a kinematic arm move through free space)."""
        self.set_target(pose)
        data = self.scene.data
        data.qpos[self.qpos : self.qpos + 3] = pose[:3, 3]
        data.qpos[self.qpos + 3 : self.qpos + 7] = quat_from_matrix(pose[:3, :3])
        data.qvel[self.dof : self.dof + 6] = 0.0

    def open_to(self, width: float) -> None:
        """Set the fingers apart at `width` at once (no contact is expected while open)."""
        half = float(np.clip(width, 0.0, GRIPPER_MAX_WIDTH)) / 2
        data = self.scene.data
        for actuator, qpos in zip(self.actuators, self.finger_qpos):
            data.ctrl[actuator] = half
            data.qpos[qpos] = half

    def close(self, speed: float = CLOSE_SPEED, settle: float = SETTLE_SECONDS) -> float:
        """Close the fingers at `speed` while stepping physics (`close_fingers`); returns seconds."""
        return close_fingers(self.scene, self.actuators, speed, settle)

    def touching(self) -> dict[int, set[int]]:
        """Object index -> the finger geoms in contact with it."""
        return finger_touches(self.scene, self.finger_geoms)

    def move_linear(self, target: np.ndarray, speed: float) -> float:
        """Move the hand in a straight line to `target` while stepping physics; returns seconds."""
        start = self.scene.data.mocap_pos[self.mocap].copy()
        distance = float(np.linalg.norm(target[:3, 3] - start))
        steps = max(1, int(np.ceil(distance / speed / self.scene.model.opt.timestep)))
        for k in range(1, steps + 1):
            pose = target.copy()
            pose[:3, 3] = start + (target[:3, 3] - start) * k / steps
            self.set_target(pose)
            mujoco.mj_step(self.scene.model, self.scene.data)
        return steps * self.scene.model.opt.timestep

    def wait(self, seconds: float) -> float:
        return step_physics(self.scene, seconds)


def execute_grasp(hand: Hand, grasp_pose: np.ndarray, width: float) -> GraspOutcome:
    """Approach, close and lift at `grasp_pose` (the hand pose at the grasp, fingertips' frame)."""
    scene = hand.scene
    approach = grasp_pose[:3, 0]
    pregrasp = grasp_pose.copy()
    pregrasp[:3, 3] -= PREGRASP_DISTANCE * approach
    heights = object_heights(scene)

    hand.open_to(min(GRIPPER_MAX_WIDTH, width + 0.02))
    hand.teleport(pregrasp)
    mujoco.mj_forward(scene.model, scene.data)
    seconds = hand.move_linear(grasp_pose, APPROACH_SPEED)
    seconds += hand.close()
    lifted = grasp_pose.copy()
    lifted[2, 3] += LIFT_HEIGHT
    seconds += hand.move_linear(lifted, APPROACH_SPEED)
    seconds += hand.wait(HOLD_SECONDS)
    return lift_outcome(scene, hand.touching(), heights, seconds)


def step_physics(scene: Scene, seconds: float) -> float:
    """Step physics for `seconds` (rounded up to whole steps), every command held; returns the seconds stepped."""
    steps = int(np.ceil(seconds / scene.model.opt.timestep))
    for _ in range(steps):
        mujoco.mj_step(scene.model, scene.data)
    return steps * scene.model.opt.timestep


def object_heights(scene: Scene) -> np.ndarray:
    """(N,) the objects' centre heights now (m): the reference of a grasp's lift test."""
    return np.array([scene.object_pose(i)[0][2] for i in range(len(scene.object_bodies))])


def close_fingers(
    scene: Scene,
    actuators: Sequence[int],
    speed: float = CLOSE_SPEED,
    settle: float = SETTLE_SECONDS,
    on_step: Callable[[], None] | None = None,
) -> float:
    """Close the fingers of `actuators`, their commanded opening shrinking at `speed`, while stepping
    physics; they stop where the object stops them. Whatever else is servoed holds its command (the
    arm's joints). Shared by the free hand and the arm, which measures contacts `on_step`. Returns seconds."""
    data, timestep = scene.data, scene.model.opt.timestep
    start = [float(data.ctrl[actuator]) for actuator in actuators]
    steps = int(np.ceil((max(start) / (speed / 2) + settle) / timestep))
    for k in range(1, steps + 1):
        for actuator, half in zip(actuators, start):
            data.ctrl[actuator] = max(0.0, half - speed / 2 * k * timestep)
        mujoco.mj_step(scene.model, data)
        if on_step is not None:
            on_step()
    return steps * timestep


def finger_touches(scene: Scene, finger_geoms: set[int]) -> dict[int, set[int]]:
    """Object index -> the geoms of `finger_geoms` in contact with it now."""
    data = scene.data
    body_to_object = {int(b): i for i, b in enumerate(scene.object_bodies)}
    touches: dict[int, set[int]] = {}
    for contact in data.contact[: data.ncon]:
        for finger, other in ((contact.geom1, contact.geom2), (contact.geom2, contact.geom1)):
            if finger in finger_geoms:
                obj = body_to_object.get(int(scene.model.geom_bodyid[other]))
                if obj is not None:
                    touches.setdefault(obj, set()).add(int(finger))
    return touches


def lift_outcome(scene: Scene, touches: dict[int, set[int]], heights: np.ndarray, seconds: float) -> GraspOutcome:
    """The lift test after a grasp's lift and hold: an object touched by both fingers that rose more
    than LIFTED_RISE above its height in `heights` (`object_heights` before the grasp) is held."""
    rises = {i: float(scene.object_pose(i)[0][2] - heights[i]) for i in touches}
    held = [i for i, fingers in touches.items() if len(fingers) == 2 and rises[i] > LIFTED_RISE]
    if held:
        best = max(held, key=lambda i: rises[i])
        return GraspOutcome(True, best, rises[best], "lifted", seconds)
    if not touches:
        return GraspOutcome(False, None, 0.0, "the fingers closed on nothing", seconds)
    nearest = max(rises, key=lambda i: rises[i])
    return GraspOutcome(False, None, rises[nearest], "the object slipped or was not held by both fingers", seconds)


def release(hand: Hand) -> None:
    """Open the fingers fully and let the scene step a moment."""
    hand.open_to(GRIPPER_MAX_WIDTH)
    hand.wait(0.1)
