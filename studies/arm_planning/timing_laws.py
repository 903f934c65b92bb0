"""The timing laws measured on the planner's paths: the product's (ruckig, one dimension per
segment) and the alternatives it was chosen over (ruckig on all seven joints with phase
synchronisation; toppra 0.6.10 through zero-velocity waypoints and through a cubic spline).

Each law maps (K, 7) waypoints to a `Timed`: its duration and a sampler of positions, velocities
and accelerations. `measure_timing` samples each every physics step and reports the duration,
the compute time, the worst velocity and acceleration against the limits, the largest distance
from the piecewise-linear path that was collision-checked, and how many paths then collide.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import ruckig
import toppra
import toppra.algorithm
import toppra.constraint

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.timing import time_path

STEP = 0.002
"""Sampling step (s): the physics step."""
TOPPRA_GRID = 200
"""toppra's least number of grid points along a path."""
logging.getLogger("toppra").setLevel(logging.ERROR)


@dataclass(frozen=True)
class Timed:
    """A timed path: its duration and (positions, velocities, accelerations) at given times."""

    duration: float
    sample: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def product(waypoints: np.ndarray, config: ArmConfig) -> Timed:
    trajectory = time_path(waypoints, config)
    return Timed(trajectory.duration, trajectory.sample)


def ruckig_phase(waypoints: np.ndarray, config: ArmConfig) -> Timed:
    """Each segment rest to rest with ruckig on all seven joints, phase-synchronised."""
    profiles = []
    for start, end in itertools.pairwise(waypoints):
        request = ruckig.InputParameter(7)
        request.current_position, request.target_position = start.tolist(), end.tolist()
        request.max_velocity, request.max_acceleration = config.velocity.tolist(), config.acceleration.tolist()
        request.max_jerk = [math.inf] * 7
        request.synchronization = ruckig.Synchronization.Phase
        profile = ruckig.Trajectory(7)
        ruckig.Ruckig(7).calculate(request, profile)
        profiles.append(profile)
    starts = np.concatenate([[0.0], np.cumsum([p.duration for p in profiles])])

    def sample(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = []
        for t in times:
            k = min(int(np.searchsorted(starts, t, side="right")) - 1, len(profiles) - 1)
            out.append(profiles[k].at_time(t - starts[k]))
        return tuple(np.array([o[i] for o in out]) for i in range(3))

    return Timed(float(starts[-1]), sample)


def _toppra(path: toppra.interpolator.AbstractGeometricPath, config: ArmConfig) -> Timed:
    velocity = toppra.constraint.JointVelocityConstraint(np.stack([-config.velocity, config.velocity], axis=1))
    acceleration = toppra.constraint.JointAccelerationConstraint(
        np.stack([-config.acceleration, config.acceleration], axis=1)
    )
    algorithm = toppra.algorithm.TOPPRA(
        [velocity, acceleration], path, parametrizer="ParametrizeConstAccel", gridpt_min_nb_points=TOPPRA_GRID
    )
    timed = algorithm.compute_trajectory()
    if timed is None:
        raise RuntimeError("toppra found no parameterisation")
    return Timed(float(timed.duration), lambda times: (timed(times), timed(times, 1), timed(times, 2)))


def _arc(waypoints: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])


def toppra_stops(waypoints: np.ndarray, config: ArmConfig) -> Timed:
    """toppra along cubic Hermite pieces with zero velocity at the waypoints (on the segments exactly)."""
    return _toppra(toppra.SimplePath(_arc(waypoints), waypoints, np.zeros_like(waypoints)), config)


def toppra_spline(waypoints: np.ndarray, config: ArmConfig) -> Timed:
    """toppra along a cubic spline through the waypoints, at rest only at the ends."""
    return _toppra(toppra.SplineInterpolator(_arc(waypoints), waypoints, bc_type="clamped"), config)


TIMINGS: dict[str, Callable[[np.ndarray, ArmConfig], Timed]] = {
    "ruckig 1-D per segment (product)": product,
    "ruckig 7 joints, phase sync": ruckig_phase,
    "toppra, stops at waypoints": toppra_stops,
    "toppra, cubic spline": toppra_spline,
}


def deviation(positions: np.ndarray, waypoints: np.ndarray) -> float:
    """The largest joint-space distance (rad, m) from `positions` to the piecewise-linear path."""
    best = np.full(len(positions), np.inf)
    for start, end in itertools.pairwise(waypoints):
        d = end - start
        t = np.clip((positions - start) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(positions - (start + t[:, None] * d), axis=1))
    return float(best.max())


def measure_timing(law: Callable, paths: list[np.ndarray], config: ArmConfig, checker: CollisionChecker) -> dict:
    """One row of the timing table: `law` on every path."""
    durations, compute, velocity, acceleration, deviations, colliding = [], [], [], [], [], 0
    for waypoints in paths:
        began = time.perf_counter()
        timed = law(waypoints, config)
        compute.append(time.perf_counter() - began)
        q, qd, qdd = timed.sample(np.arange(0.0, timed.duration + STEP / 2, STEP))
        durations.append(timed.duration)
        velocity.append(float(np.max(np.abs(qd) / config.velocity)))
        acceleration.append(float(np.max(np.abs(qdd) / config.acceleration)))
        deviations.append(deviation(q, waypoints))
        colliding += any(checker.in_collision(x) for x in q)
    return {
        "paths": len(paths),
        "duration_median": float(np.median(durations)) if paths else None,
        "duration_total": float(np.sum(durations)),
        "compute_ms_median": 1000 * float(np.median(compute)) if paths else None,
        "velocity_ratio_max": max(velocity, default=None),
        "acceleration_ratio_max": max(acceleration, default=None),
        "deviation_max": max(deviations, default=None),
        "colliding": colliding,
    }
