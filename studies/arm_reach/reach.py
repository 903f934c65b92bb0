"""Which table tops can MOMA's arm reach from where the robot stands, with the mount chosen here?

For each target distance in front of the base and each table height, a table stands in front of the
robot (its near edge `EDGE_BACK` m short of the target, never closer than `MIN_EDGE` to the base
centre) and the hand is asked to take two poses over it: pointing straight down with the
fingertips `DOWN_CLEARANCE` above the top, and pointing forward, level, `SIDE_HEIGHT` above it. A
pose counts as reached when bounded least squares on the numpy forward kinematics, from the rest
configuration and seeded random restarts, finds a joint vector within the limits that puts the hand
there (1 mm, 1e-3 of rotation) with no contact in the standalone MuJoCo world (table included).
This is a reachability map of the kinematics and mount, not a test of the product's IK.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from pcrgn.sim.arm.kinematics import ArmConfig, hand_pose
from pcrgn.sim.arm.model import arm_world

DISTANCES = (0.4, 0.5, 0.6, 0.7, 0.8)
HEIGHTS = (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
EDGE_BACK = 0.1
"""The target lies this far in from the table's near edge (m)."""
MIN_EDGE = 0.36
"""The table's near edge is never closer than this to the base centre (m): the base's radius (0.3)
plus the shoulder's overhang past it."""
DOWN_CLEARANCE = 0.03
SIDE_HEIGHT = 0.06
DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""Hand rotation pointing straight down (approach -z, closing +y)."""
FORWARD = np.eye(3)
"""Hand rotation pointing forward, level (approach +x, closing +y)."""


def solve(world, target: np.ndarray, restarts: int, rng: np.random.Generator) -> np.ndarray | None:
    """A collision-free joint vector within the limits putting the hand at `target` (4x4), or None."""
    config = world.config

    def residual(q: np.ndarray) -> np.ndarray:
        pose = hand_pose(q, config)
        return np.concatenate([pose[:3, 3] - target[:3, 3], 0.3 * (pose[:3, :3] - target[:3, :3]).ravel()])

    starts = [np.asarray(config.rest)] + list(rng.uniform(config.lower, config.upper, size=(restarts, 7)))
    for start in starts:
        q = least_squares(residual, start, bounds=(config.lower, config.upper)).x
        pose = hand_pose(q, config)
        if np.linalg.norm(pose[:3, 3] - target[:3, 3]) > 1e-3 or np.abs(pose[:3, :3] - target[:3, :3]).max() > 1e-3:
            continue
        world.set_q(q)
        if world.data.ncon == 0:
            return q
    return None


def reach_map(distances, heights, restarts: int, seed: int, config: ArmConfig = ArmConfig()) -> dict:
    """For every (distance, height): whether the down and forward poses were reached, and the lift used."""
    rng = np.random.default_rng(seed)
    cells = []
    for height in heights:
        for distance in distances:
            edge = max(MIN_EDGE, distance - EDGE_BACK)
            table = ((edge + 0.3, 0.0, height / 2), (0.3, 0.4, height / 2))
            world = arm_world(config, boxes=(table,))
            cell = {"distance_m": distance, "table_height_m": height, "table_edge_m": edge}
            for name, rotation, rise in (("down", DOWN, DOWN_CLEARANCE), ("forward", FORWARD, SIDE_HEIGHT)):
                target = np.eye(4)
                target[:3, :3] = rotation
                target[:3, 3] = (distance, 0.0, height + rise)
                q = solve(world, target, restarts, rng)
                cell[name] = None if q is None else {"lift_m": round(float(q[0]), 3), "q": np.round(q, 4).tolist()}
            cells.append(cell)
    reached = {name: sum(cell[name] is not None for cell in cells) for name in ("down", "forward")}
    return {
        "mount_m": list(config.mount),
        "lift_travel_m": float(config.upper[0]),
        "cells": cells,
        "reached": reached,
        "total": len(cells),
    }


def _lift(solution: dict | None) -> str:
    return "-" if solution is None else f"lift {solution['lift_m']:.2f}"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distances", default=",".join(map(str, DISTANCES)), help="metres in front of the base")
    parser.add_argument("--heights", default=",".join(map(str, HEIGHTS)), help="table heights (m)")
    parser.add_argument("--restarts", type=int, default=24, help="random restarts after the rest configuration")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    distances, heights = ([float(v) for v in text.split(",")] for text in (args.distances, args.heights))
    result = reach_map(distances, heights, args.restarts, args.seed)
    for cell in result["cells"]:
        marks = " ".join(f"{n}={_lift(cell[n])}" for n in ("down", "forward"))
        print(f"x {cell['distance_m']:.2f} m, table {cell['table_height_m']:.2f} m: {marks}")
    print(f"reached: down {result['reached']['down']}/{result['total']}, forward {result['reached']['forward']}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
