"""How many grasps does the free hand's reach envelope accept that MOMA's arm refuses?

For each house, the robot stands where the oracle stands with the arm in reach (the nearest cell
within 1.4 m of the target, 3-D, and 0.8 m, 2-D), facing it. The oracle's antipodal candidates on
the target's true model (positive metric score, no bottom-up approach; `--grasps` of them, evenly
spread over the ranking) are checked both ways from that stand: the envelope
(`robot.check_grasp_reach`) and the arm (`World.grasp_refusals`: IK at the pre-grasp and the
grasp, a free straight approach). The same stand in both worlds, so the share is the rule's
change alone.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import numpy as np

from pcrgn.bench.tasks import make_task
from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.geometry.transforms import transform_points
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.sim.navigation import closest_pose, facing, near_point
from pcrgn.sim.splits import split_seeds
from pcrgn.sim.world import World, WorldConfig

CAMERA = Intrinsics.default(64, 48)


def scene_counts(worlds: dict[str, World], seed: int, grasps: int) -> dict:
    """The envelope's and the arm's verdicts on `grasps` candidates of house `seed`'s episode 0."""
    free, moma = worlds["free-hand"], worlds["moma"]
    task, target = make_task(free.load(seed), 0)
    moma.load(seed)
    for world in (free, moma):
        world.reset(seed, 0)
    position, rotation = free.scene.object_pose(target)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, position
    costmap = free.cost_map()
    accept = near_point(costmap, position, 1.4) & near_point(costmap, np.array([*position[:2], 0.0]), 0.8)
    goal = closest_pose(costmap, free.base[:2], accept)
    if goal is None:
        return {"scene_seed": seed, "stand": None}
    stand = (goal[0], goal[1], facing(goal, position))
    points, normals = free.scene.object_models[target].surface_points()
    points, normals = transform_points(pose, points), normals @ rotation.T
    candidates = antipodal_grasps(points, normals, 48, np.random.default_rng([0, seed, 0]))
    candidates = candidates[candidates.rotations[:, 2, 0] < 0.5]
    scores = grasp_scores(candidates, ObjectModelPoints(points, normals)).score
    ranked = np.argsort(-scores, kind="stable")
    ranked = ranked[scores[ranked] > 0]
    chosen = ranked[np.unique(np.linspace(0, len(ranked) - 1, min(grasps, len(ranked))).round().astype(int))]
    poses = candidates[chosen].hand_poses()
    envelope = [not r for r in free.grasp_refusals_from(stand, poses)]
    started = time.perf_counter()
    arm = moma.grasp_refusals_from(stand, poses)
    seconds = time.perf_counter() - started
    taken = [not r for r in arm]
    return {
        "scene_seed": seed,
        "category": task.target_category,
        "stand": [float(v) for v in stand],
        "checked": len(chosen),
        "envelope_accepts": int(sum(envelope)),
        "arm_takes": int(sum(taken)),
        "envelope_accepts_arm_refuses": int(sum(e and not a for e, a in zip(envelope, taken))),
        "arm_takes_envelope_refuses": int(sum(a and not e for e, a in zip(envelope, taken))),
        "arm_reasons": dict(Counter(r.split(":")[0] + ":" + r.split(":")[1] for r in arm if r)),
        "arm_seconds_per_grasp": seconds / max(len(chosen), 1),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="val")
    parser.add_argument("--seeds", help="comma-separated scene seeds (instead of --split)")
    parser.add_argument("--grasps", type=int, default=100, help="candidates checked per house")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")] if args.seeds else split_seeds(args.split)
    worlds = {
        kind: World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind=kind))
        for kind in ("free-hand", "moma")
    }
    scenes = [scene_counts(worlds, seed, args.grasps) for seed in seeds]
    counted = [s for s in scenes if s["stand"] is not None]
    accepted = sum(s["envelope_accepts"] for s in counted)
    refused = sum(s["envelope_accepts_arm_refuses"] for s in counted)
    summary = {
        "scenes": len(counted),
        "checked": sum(s["checked"] for s in counted),
        "envelope_accepts": accepted,
        "arm_takes": sum(s["arm_takes"] for s in counted),
        "envelope_accepts_arm_refuses": refused,
        "share_of_accepted_the_arm_refuses": refused / accepted if accepted else None,
        "arm_takes_envelope_refuses": sum(s["arm_takes_envelope_refuses"] for s in counted),
        "scenes_where_the_arm_takes_none": sum(s["arm_takes"] == 0 for s in counted),
    }
    result = {"settings": {"seeds": seeds, "grasps": args.grasps}, "summary": summary, "scenes": scenes}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(json.dumps(summary, indent=1))
    return result


if __name__ == "__main__":
    main()
