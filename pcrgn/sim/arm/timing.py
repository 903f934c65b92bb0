"""Time parameterisation of a joint path at the arm's velocity and acceleration limits.

The planner's path is a chain of straight joint-space segments, each checked for collisions, so
the timed trajectory must not leave them. Each segment is timed rest to rest with ruckig (the
community version, which has no intermediate waypoints): a one-dimensional time-optimal profile
of the distance travelled along the segment, whose velocity and acceleration bounds are the
tightest of the joints' limits divided by their share of the direction. Every joint then moves
in proportion, stays within its own limits and on the segment exactly. `studies/arm_planning`
measured this against ruckig's seven-joint phase synchronisation (which may leave the segment)
and toppra (slower to compute; through a spline it cuts corners, and with stops at the
waypoints it overshoots the acceleration limits).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import ruckig

from pcrgn.sim.arm.kinematics import ArmConfig

SAME_STATE = 1e-9
"""Waypoints closer than this (joint-space distance) are one waypoint: a segment needs a length."""


@dataclass(frozen=True)
class Trajectory:
    """A timed joint path: rest at every waypoint, straight in joint space between them."""

    waypoints: np.ndarray
    """(K, 7) joint vectors, the first the start and the last the goal."""
    profiles: tuple[ruckig.Trajectory, ...]
    """Per segment, ruckig's profile of the distance travelled along it."""
    starts: np.ndarray
    """(K,) the time each segment starts, then the end time (s)."""

    @property
    def duration(self) -> float:
        """Seconds from the start to the goal."""
        return float(self.starts[-1])

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions, velocities, accelerations), each (N, 7), at `times` (s), clipped to [0, duration]."""
        times = np.clip(np.atleast_1d(np.asarray(times, dtype=float)), 0.0, self.duration)
        shape = (len(times), self.waypoints.shape[1])
        q, qd, qdd = np.tile(self.waypoints[-1], (len(times), 1)), np.zeros(shape), np.zeros(shape)
        if not self.profiles:
            return q, qd, qdd
        segments = np.clip(np.searchsorted(self.starts, times, side="right") - 1, 0, len(self.profiles) - 1)
        for k, (time, segment) in enumerate(zip(times, segments)):
            start, end = self.waypoints[segment], self.waypoints[segment + 1]
            direction = (end - start) / np.linalg.norm(end - start)
            (s,), (sd,), (sdd,) = self.profiles[segment].at_time(time - self.starts[segment])
            q[k], qd[k], qdd[k] = start + s * direction, sd * direction, sdd * direction
        return q, qd, qdd

    def times(self, step: float) -> np.ndarray:
        """Sample times `step` apart from 0, ending exactly at the duration."""
        if not step > 0:
            raise ValueError(f"step must be positive, got {step}")
        count = max(1, math.ceil(self.duration / step))
        return np.linspace(0.0, self.duration, count + 1)


def time_path(waypoints: np.ndarray, config: ArmConfig) -> Trajectory:
    """Time the straight segments between `waypoints` ((K, 7), K >= 1) rest to rest at `config`'s
    velocity and acceleration limits; repeated waypoints are merged."""
    waypoints = np.asarray(waypoints, dtype=float)
    if waypoints.ndim != 2 or waypoints.shape[1] != 7 or len(waypoints) == 0:
        raise ValueError(f"waypoints must be (K, 7) with K >= 1, got shape {waypoints.shape}")
    kept = [waypoints[0]]
    for point in waypoints[1:]:
        if np.linalg.norm(point - kept[-1]) > SAME_STATE:
            kept.append(point)
    kept_array = np.array(kept)
    profiles = tuple(_segment_profile(a, b, config) for a, b in itertools.pairwise(kept_array))
    starts = np.concatenate([[0.0], np.cumsum([p.duration for p in profiles])])
    return Trajectory(kept_array, profiles, starts)


def _segment_profile(start: np.ndarray, end: np.ndarray, config: ArmConfig) -> ruckig.Trajectory:
    """Ruckig's time-optimal rest-to-rest profile of the distance along the segment start -> end."""
    length = float(np.linalg.norm(end - start))
    share = np.abs(end - start) / length
    moving = share > 0
    request = ruckig.InputParameter(1)
    request.current_position, request.target_position = [0.0], [length]
    request.max_velocity = [float(np.min(config.velocity[moving] / share[moving]))]
    request.max_acceleration = [float(np.min(config.acceleration[moving] / share[moving]))]
    request.max_jerk = [math.inf]
    profile = ruckig.Trajectory(1)
    result = ruckig.Ruckig(1).calculate(request, profile)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise RuntimeError(f"ruckig could not time a segment of length {length:.4f}: {result}")
    return profile
