"""Does the arm lift what the free hand lifts, under the physical rules? The oracle's best feasible
grasp of each episode's target, executed by MOMA's arm and by the free hand.

For each train scene and episode, each robot drives as the oracle does under the physical rules
(the nearest pose within the search radius and within `PHYSICAL_REACH` of the target) and takes
the oracle's grasp: dense antipodal sampling on the true model, ranked by `physical_order` with
the robot's own feasibility (the arm: `World.grasp_feasible`; the free hand: its reach shell).
The grasp is executed (`World.execute_grasp`) and recorded: lifted or the reason, the episode's
deepest arm penetration, the simulated seconds of the grasp and the wall seconds it took.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from pcrgn.agents.oracle import MARGIN, PHYSICAL_REACH
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import make_task
from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import make_pose, transform_points
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.grasp.physical import physical_order
from pcrgn.sim.navigation import closest_pose, facing, near_point
from pcrgn.sim.robot import ReachError, base_pose, grasps_within_reach
from pcrgn.sim.world import World, WorldConfig

CAMERA = Intrinsics.default(64, 48)
ROBOTS = ("moma", "free-hand")
SEEDS = 48
"""Antipodal sampling seeds, as the oracle's default."""
MAX_CHECKS = 300
"""The arm's feasibility is checked on at most this many grasps, best first; then the best is taken."""


def stand_by(world: World, index: int) -> bool:
    """Drive as the oracle does under the physical rules to stand near object `index`; False if no pose."""
    costmap, target = world.cost_map(), world.object_position(index)
    accept = near_point(costmap, target, Rules("physical").search_radius - MARGIN)
    near_floor = near_point(costmap, np.array([*target[:2], 0.0]), PHYSICAL_REACH)
    goal = closest_pose(costmap, world.base[:2], accept & near_floor)
    goal = goal or closest_pose(costmap, world.base[:2], accept)
    if goal is None:
        return False
    world.move_to(goal[0], goal[1], facing(goal, target))
    return True


def oracle_grasp(world: World, index: int, seed: int = 0) -> GraspSet | None:
    """The oracle's grasp of object `index` from where the robot stands: the first of `physical_order`
    with this world's robot's feasibility; None when no candidate scores."""
    position, rotation = world.scene.object_pose(index)
    pose = make_pose(rotation, position)
    points, normals = world.scene.object_models[index].surface_points()
    world_points, world_normals = transform_points(pose, points), normals @ pose[:3, :3].T
    rng = np.random.default_rng([seed, world.house.seed, index])
    candidates = antipodal_grasps(world_points, world_normals, SEEDS, rng)
    candidates = candidates[candidates.rotations[:, 2, 0] < 0.5]  # no bottom-up approaches, as the oracle
    model = ObjectModelPoints(world_points, world_normals)
    scores = grasp_scores(candidates, model).score
    if len(candidates) == 0 or scores.max() <= 0:
        return None
    support = float(world_points[:, 2].min())
    if world.config.robot_kind != "moma":
        reachable = grasps_within_reach(candidates.hand_poses(), base_pose(*world.base), world.config.robot)
        return candidates[physical_order(candidates, scores, model, support, reachable)[:1]]
    # Feasibility only adds a tier, so the best feasible grasp is the first feasible one in the
    # order that takes every grasp as feasible; checked lazily (IK costs milliseconds a grasp).
    order = physical_order(candidates, scores, model, support, np.ones(len(candidates), dtype=bool))
    hand_poses = candidates.hand_poses()
    for k in order[:MAX_CHECKS]:
        if world.grasp_feasible(hand_poses[k], index)[0]:
            return candidates[[k]]
    return candidates[order[:1]]


def lift_record(world: World, scene_seed: int, episode_seed: int) -> dict:
    """One episode's target grasped by this world's robot, as the oracle would."""
    world.reset(scene_seed, episode_seed)
    _, index = make_task(world.house, episode_seed)
    record = {"scene": scene_seed, "episode": episode_seed, "object": index}
    if not stand_by(world, index):
        return {**record, "lifted": False, "reason": "no standing pose"}
    grasp = oracle_grasp(world, index)
    if grasp is None:
        return {**record, "lifted": False, "reason": "no scored candidate"}
    began, clock = time.perf_counter(), world.clock.now
    try:
        outcome = world.execute_grasp(grasp)
    except ReachError as refusal:
        return {**record, "lifted": False, "reason": f"refused: {refusal}"}
    return {
        **record,
        "lifted": bool(outcome.lifted and outcome.object_index == index),
        "reason": outcome.reason,
        "max_penetration_m": float(world.max_penetration_m),
        "grasp_sim_seconds": float(world.clock.now - clock),
        "grasp_wall_seconds": time.perf_counter() - began,
    }


def summary(records: list[dict]) -> dict:
    """Lifts out of N, the deepest penetration and the median seconds per grasp."""
    executed = [r for r in records if "grasp_wall_seconds" in r]

    def median(key: str) -> float | None:
        return float(np.median([r[key] for r in executed])) if executed else None

    return {
        "lifted": sum(r["lifted"] for r in records),
        "episodes": len(records),
        "max_penetration_m": max((r["max_penetration_m"] for r in executed), default=0.0),
        "median_grasp_sim_seconds": median("grasp_sim_seconds"),
        "median_grasp_wall_seconds": median("grasp_wall_seconds"),
    }


def run(scenes: list[int], episodes: int, robots: tuple[str, ...] = ROBOTS) -> dict:
    """Every scene's episodes with each of `robots`: the summaries and the records."""
    results = {}
    for robot in robots:
        world = World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind=robot))
        records = [lift_record(world, s, e) for s in scenes for e in range(episodes)]
        results[robot] = {"summary": summary(records), "records": records}
    return {
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "machine": f"{platform.machine()} {platform.processor() or platform.system()}",
        "scenes": scenes,
        "episodes": episodes,
        "robots": results,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, nargs="+", default=list(range(10)), help="train scene seeds")
    parser.add_argument("--episodes", type=int, default=1, help="episodes per scene")
    parser.add_argument("--robots", nargs="+", choices=ROBOTS, default=list(ROBOTS))
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("arm_lift.json"))
    args = parser.parse_args(argv)
    report = run(args.scenes, args.episodes, tuple(args.robots))
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    for robot, result in report["robots"].items():
        print(robot, result["summary"])
    return report


if __name__ == "__main__":
    main()
