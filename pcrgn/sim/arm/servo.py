"""Executing arm trajectories by the physics: the joint servos track a timed trajectory.

Where the arm touches what it handles (a grasp's approach, closing and lift, a placement's
lowering), its motion is not put kinematically: MuJoCo steps with each joint's position servo
commanded to the trajectory's position at that step (`Trajectory.sample`), so the servos' lag,
contact and friction decide whether an object stays in the hand, as they do for the free hand.
The deepest contact of the arm's side with anything but the handled object is measured at every
step.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pcrgn.sim.arm.motion import SceneArm
from pcrgn.sim.arm.timing import Trajectory, time_path
from pcrgn.sim.manipulation import close_fingers
from pcrgn.sim.scene import Scene


class ServoTracker:
    """Steps a scene's physics with the arm's servos following trajectories, keeping the deepest
    contact of the arm's side seen (`max_penetration_m`).

    Contacts with `handled_body` (a grasp's target, a placed object) do not count: the fingers
    close on it."""

    def __init__(self, scene: Scene, arm: SceneArm, handled_body: int) -> None:
        self.scene, self.arm = scene, arm
        model = scene.model
        self.arm_geoms = np.zeros(model.ngeom, dtype=bool)
        self.arm_geoms[arm.solver()[0].arm_geoms] = True
        self.handled_geoms = model.geom_bodyid == handled_body
        self.max_penetration_m = 0.0

    def move(self, start: np.ndarray, goal: np.ndarray) -> float:
        """Track the straight joint-space segment start -> goal, timed at the arm's limits; seconds."""
        return self.follow(np.array([start, goal]))

    def follow(self, path: np.ndarray) -> float:
        """Track the joint-space polyline `path` (waypoints in rows), timed at the arm's limits; seconds."""
        return self.track(time_path(np.asarray(path, dtype=float), self.arm.config))

    def track(self, trajectory: Trajectory) -> float:
        """Command the servos along `trajectory` at every physics step until its end; seconds."""
        model, data = self.scene.model, self.scene.data
        steps = max(1, int(np.ceil(trajectory.duration / model.opt.timestep)))
        for target in trajectory.sample(np.arange(1, steps + 1) * model.opt.timestep)[0]:
            data.ctrl[self.arm.actuator_index] = target
            mujoco.mj_step(model, data)
            self._measure()
        return steps * model.opt.timestep

    def close(self) -> float:
        """Close the fingers at the free hand's bounded speed (`close_fingers`), the arm held; seconds."""
        return close_fingers(self.scene, self.arm.finger_actuators, on_step=self._measure)

    def hold(self, seconds: float) -> float:
        """Step `seconds` with every command held (an object settling in the hand or on a table)."""
        model = self.scene.model
        steps = int(np.ceil(seconds / model.opt.timestep))
        for _ in range(steps):
            mujoco.mj_step(model, self.scene.data)
            self._measure()
        return steps * model.opt.timestep

    def joints(self) -> np.ndarray:
        """The arm's actual joint vector now (after physics it lags its command slightly), in the limits."""
        config = self.arm.config
        return np.clip(self.scene.data.qpos[self.arm.qpos_index], config.lower, config.upper)

    def _measure(self) -> None:
        """Keep the deepest current contact between an arm geom and anything but the handled body."""
        data = self.scene.data
        if data.ncon == 0:
            return
        contacts = data.contact[: data.ncon]
        g1, g2 = contacts.geom1, contacts.geom2
        counted = (self.arm_geoms[g1] | self.arm_geoms[g2]) & ~(self.handled_geoms[g1] | self.handled_geoms[g2])
        if counted.any():
            self.max_penetration_m = max(self.max_penetration_m, float(-contacts.dist[counted].min()))
