"""What does MOMA's arm cost the World: scene build and reset time against the free hand, and
IK and planning time per `move_hand` over table tops, with the share of motions refused?

For each house, each robot builds its scene (`World.load`, timed) and resets episodes (timed,
the median of `--resets`). Then, with the arm, the robot drives to stand `STAND_OFF` m in front
of each side of each table it can reach (up to `--tables` standing poses a house) and asks for
the hand over the table at every (distance, rise) of `--poses`: pointing forward and 45 degrees
down, at that distance in front of the base and that height above the top; after each attempt
the arm stows. Every attempt is recorded with its outcome (reached or the refusal's reason),
its IK and planning wall times and its trajectory's duration.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from pcrgn.geometry.camera import Intrinsics
from pcrgn.sim.planner import UnreachableGoal
from pcrgn.sim.robot import ReachError, base_pose
from pcrgn.sim.world import World, WorldConfig

STAND_OFF = 0.45
"""Metres from the table's edge to the base centre where the robot stands (its radius 0.3 plus 0.15)."""
DOWN_45 = np.array([[np.sqrt(0.5), 0.0, np.sqrt(0.5)], [0.0, 1.0, 0.0], [-np.sqrt(0.5), 0.0, np.sqrt(0.5)]])
"""The hand's rotation in the base frame: approach forward and 45 degrees down."""
SIDES = ((0.0, -1.0), (0.0, 1.0), (-1.0, 0.0), (1.0, 0.0))
"""The table sides the robot may stand at: outward directions in the world."""
CAMERA = Intrinsics.default(64, 48)


def table_stands(world: World, limit: int):
    """Yield (table height, edge distance) after driving to each reachable table side, `limit` at most."""
    count = 0
    for surface in world.house.support_surfaces():
        if world.house.furniture[surface.furniture_index].category != "table":
            continue
        x0, y0, x1, y1 = surface.rect
        for sx, sy in SIDES:
            if count == limit:
                return
            edge = np.array([(x0 + x1) / 2 + sx * (x1 - x0) / 2, (y0 + y1) / 2 + sy * (y1 - y0) / 2])
            x, y = edge + STAND_OFF * np.array([sx, sy])
            try:
                world.move_to(float(x), float(y), float(np.arctan2(-sy, -sx)))
            except (UnreachableGoal, ReachError):
                continue
            count += 1
            yield surface.height


def motion_record(world: World, what: str, move) -> dict:
    """Run `move()` (one arm motion of the World) and record its outcome and times."""
    began, motions = time.perf_counter(), len(world.arm_motions)
    try:
        move()
    except ReachError as refusal:
        return {"motion": what, "outcome": getattr(refusal, "reason", "refused"), "wall_s": time.perf_counter() - began}
    motion = world.arm_motions[motions]
    return {
        "motion": what,
        "outcome": "reached",
        "wall_s": time.perf_counter() - began,
        "ik_s": motion.ik_seconds,
        "planning_s": motion.planning_seconds,
        "duration_s": motion.duration,
        "planned": motion.planned,
        "max_penetration_m": motion.max_penetration_m,
    }


def attempt(world: World, table_height: float, distance: float, rise: float) -> list[dict]:
    """One move_hand over the table, then the stow back to rest when the arm moved: their records."""
    local = np.eye(4)
    local[:3, :3], local[:3, 3] = DOWN_45, (STAND_OFF + distance, 0.0, table_height + rise)
    where = {"table_height_m": round(table_height, 3), "distance_m": distance, "rise_m": rise}
    records = [
        dict(motion_record(world, "move_hand", lambda: world.move_hand(base_pose(*world.base) @ local)), **where)
    ]
    if not np.array_equal(world.arm_joints(), world.scene.arm.rest):
        records.append(dict(motion_record(world, "stow_hand", world.stow_hand), **where))
    return records


def timings(kind: str, houses: list[int], resets: int) -> dict:
    """Median build and reset seconds of `kind`'s world over `houses`."""
    builds, reset_times = [], []
    for house in houses:
        world = World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind=kind))
        began = time.perf_counter()
        world.load(house)
        builds.append(time.perf_counter() - began)
        for episode in range(resets):
            began = time.perf_counter()
            world.reset(house, episode)
            reset_times.append(time.perf_counter() - began)
    return {
        "build_s_median": float(np.median(builds)),
        "build_s_max": max(builds),
        "reset_s_median": float(np.median(reset_times)),
    }


def summary(records: list[dict]) -> dict:
    """Refusal rate by reason, and the medians and 95th percentiles of the reached motions' times."""
    reached = [r for r in records if r["outcome"] == "reached"]
    reasons: dict[str, int] = {}
    for record in records:
        reasons[record["outcome"]] = reasons.get(record["outcome"], 0) + 1
    result = {"attempts": len(records), "outcomes": reasons, "refusal_rate": 1 - len(reached) / max(len(records), 1)}
    for key in ("ik_s", "planning_s", "duration_s", "wall_s"):
        values = [r[key] for r in reached]
        if values:
            result[key] = {
                "median": float(np.median(values)),
                "p95": float(np.percentile(values, 95)),
                "max": max(values),
            }
    result["max_penetration_m"] = max([r["max_penetration_m"] for r in reached], default=0.0)
    result["planned_share"] = sum(r["planned"] for r in reached) / max(len(reached), 1)
    return result


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--houses", default="0,1,2,3,4", help="comma-separated scene seeds")
    parser.add_argument("--resets", type=int, default=3, help="episodes reset per house for the reset time")
    parser.add_argument("--tables", type=int, default=2, help="table sides the robot stands at per house")
    parser.add_argument("--distances", default="0.1,0.2,0.3", help="hand distances past the table edge (m)")
    parser.add_argument("--rises", default="0.1,0.2", help="hand heights above the table top (m)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    houses = [int(h) for h in args.houses.split(",")]
    distances = [float(d) for d in args.distances.split(",")]
    rises = [float(r) for r in args.rises.split(",")]
    result = {
        "machine": platform.processor() or platform.machine(),
        "houses": houses,
        "timings": {kind: timings(kind, houses, args.resets) for kind in ("free-hand", "moma")},
    }
    world = World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind="moma"))
    records = []
    for house in houses:
        world.reset(house, 0)
        for height in table_stands(world, args.tables):
            for distance in distances:
                records += [dict(r, house=house) for rise in rises for r in attempt(world, height, distance, rise)]
    for what in ("move_hand", "stow_hand"):
        result[what] = summary([r for r in records if r["motion"] == what])
    result["all_motions"] = summary(records)
    result["records"] = records
    print(json.dumps({k: v for k, v in result.items() if k != "records"}, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    return result


if __name__ == "__main__":
    main()
