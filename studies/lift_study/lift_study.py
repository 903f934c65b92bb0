"""How well does the analytic MRGNC grasp score predict a physical lift?

For target objects in train-split houses, antipodal candidates are sampled on the true model,
scored with the grasp metric (which ignores the support surface and physics), and grasps spread
over score bands (and over clear / not clear of the support plane) are executed in MuJoCo, each
from a freshly reset scene. So is the best-scoring grasp per object under a few physically
aware filters, and the one the physical rules' agents execute (`physical.physical_order` on the
true model: the "physical pick"). Each scene studies objects of categories not yet studied
first, so a few dozen scenes cover every category.
`python -m studies.lift_study.lift_study --scenes 0,1,2,3 --out out/lift_study.json`
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.grasp_quality import (
    ObjectModelPoints,
    grasp_scores,
)
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.gripper import clear_of_plane, gripper_points
from pcrgn.geometry.transforms import make_pose, transform_points
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.grasp.physical import DEEP, INSET_MU, inset_force_closure, physical_order
from pcrgn.sim.navigation import closest_pose, facing, near_point
from pcrgn.sim.robot import FINGER_LENGTH, ReachError, base_pose, grasps_within_reach
from pcrgn.sim.world import World, WorldConfig

BANDS = tuple((lo, lo + 10) for lo in range(0, 50, 10))
HIGH_SCORE = 30.0
"""Failures at or above this score are broken down by cause."""
HEAVY_KG = 0.3
STAND_OFF = (0.6, 0.8)
"""The base stops this far (2-D, m) from the object."""
TIP_TOL = 0.003
"""`tip_widest`: how much wider (m) the object may be behind the tip line than on it."""
GROUPS = {
    "box": ("crackers_box", "sugar_box", "spam_tin"),
    "bottle/can": ("can", "mustard_bottle"),
    "bowl/mug": ("bowl", "mug"),
    "round": ("strawberry", "apple", "lemon", "peach", "pear", "orange", "plum", "ball"),
    "elongated": ("banana", "scissors", "screwdriver"),
    "tool": ("drill", "toy"),
}
PHYSICAL_PICK = "physical pick"
"""The role of the grasp `physical.physical_order` puts first."""
N_SEEDS = 24
"""Antipodal sampling's seed points per object."""
HAND_CORNERS = 24
"""gripper_points' fingers and base plate (the physical hand's colliding parts; the wrist is not)."""
FILTERS = (
    "none",
    "clear",
    "depth>=0.03",
    "tip_widest",
    "fc_inside",
    "clear+depth>=0.03",
    "clear+tip_widest",
    "clear+fc_inside",
)


def band_of(score: float) -> str:
    """The score band label, e.g. '30-40' ([30, 40); the last band includes 50)."""
    lo, hi = BANDS[min(max(int(score // 10), 0), len(BANDS) - 1)]
    return f"{lo}-{hi}"


def group_of(category: str) -> str:
    return next(g for g, members in GROUPS.items() if category in members)


def tip_widest(grasps: GraspSet, k: int, points: np.ndarray, tree: cKDTree) -> bool:
    """The object is no wider anywhere between the fingers than on the tip line, where the
    metric puts the jaw contacts (hand origin t + depth * approach)."""
    pose = grasps.hand_poses()[k]
    near = tree.query_ball_point(pose[:3, 3], FINGER_LENGTH + 0.06)
    local = (points[near] - pose[:3, 3]) @ pose[:3, :3]
    slab = (np.abs(local[:, 2]) <= grasps.heights[k] / 2) & (np.abs(local[:, 1]) <= grasps.widths[k] / 2 + 0.01)
    inside = slab & (local[:, 0] >= -FINGER_LENGTH) & (local[:, 0] <= 0.0)
    tip = slab & (np.abs(local[:, 0]) <= 0.003)
    if not tip.any():
        return False
    y, y_tip = local[inside, 1], local[tip, 1]
    return bool(y.max() <= y_tip.max() + TIP_TOL and y.min() >= y_tip.min() - TIP_TOL)


def _picks(scores: np.ndarray, clear: np.ndarray, n: int, rng: np.random.Generator) -> list[int]:
    """Up to `n` candidates, round-robin over the (band, clear-of-plane) strata, random within each."""
    strata = {}
    for k in rng.permutation(len(scores)):
        strata.setdefault((band_of(scores[k]), bool(clear[k])), []).append(int(k))
    queues = [strata[key] for key in sorted(strata)]
    picked: list[int] = []
    while len(picked) < n and any(queues):
        for queue in queues:
            if queue and len(picked) < n:
                picked.append(queue.pop(0))
    return picked


def _choose(categories: list[str], n: int, studied: set[str], rng: np.random.Generator) -> list[int]:
    """`n` object indices in random order: one of each category not in `studied` first."""
    order = [int(i) for i in rng.permutation(len(categories))]
    fresh: dict[str, int] = {}
    for i in order:
        if categories[i] not in studied:
            fresh.setdefault(categories[i], i)
    first = list(fresh.values())
    return (first + [i for i in order if i not in first])[:n]


def _stand(world: World, target: np.ndarray, scene_seed: int) -> tuple[float, float, float] | None:
    """Reset the scene and drive to a pose STAND_OFF from the target, facing it."""
    world.reset(scene_seed, 0)
    costmap, ground = world.cost_map(), np.array([*target[:2], 0.0])
    ring = near_point(costmap, ground, STAND_OFF[1]) & ~near_point(costmap, ground, STAND_OFF[0])
    goal = closest_pose(costmap, world.base[:2], ring) or closest_pose(
        costmap, world.base[:2], near_point(costmap, ground, STAND_OFF[1])
    )
    if goal is None:
        return None
    yaw = facing(goal, target)
    world.move_to(goal[0], goal[1], yaw)
    return goal[0], goal[1], yaw


def _study_object(
    world: World,
    scene_seed: int,
    index: int,
    grasps_per_object: int,
    n_seeds: int,
    filters: tuple[str, ...],
    rng: np.random.Generator,
) -> list[dict]:
    """Sample, score, pick and execute grasps on object `index`; one record per attempt."""
    world.reset(scene_seed, 0)
    position, rotation = world.scene.object_pose(index)
    stand = _stand(world, position, scene_seed)
    if stand is None:
        return []
    model = world.scene.object_models[index]
    points, normals = model.surface_points()
    points, normals = transform_points(make_pose(rotation, position), points), normals @ rotation.T
    tree = cKDTree(points)
    candidates = antipodal_grasps(points, normals, n_seeds, rng)
    candidates = candidates[candidates.rotations[:, 2, 0] < 0.5]  # no bottom-up approaches
    if len(candidates) == 0:
        return []
    surface = ObjectModelPoints(points, normals)
    terms = grasp_scores(candidates, surface)
    support = float(points[:, 2].min())
    clear = clear_of_plane(candidates, support)
    s_fc_inside = inset_force_closure(candidates, surface)  # physical.INSET behind the fingertips
    reach = grasps_within_reach(candidates.hand_poses(), base_pose(*stand), world.config.robot)
    roles = {k: ["band"] for k in _picks(terms.score, clear, grasps_per_object, rng)}
    order = np.argsort(-terms.score, kind="stable")
    tip = functools.cache(lambda k: tip_widest(candidates, k, points, tree))
    tests = {
        "clear": lambda k: clear[k],
        "depth>=0.03": lambda k: candidates.depths[k] >= DEEP - 1e-9,
        "tip_widest": tip,
        "fc_inside": lambda k: s_fc_inside[k] <= INSET_MU,
    }
    for name in filters:
        parts = [] if name == "none" else name.split("+")
        passing = (int(k) for k in order if terms.score[k] > 0 and reach[k] and all(tests[p](k) for p in parts))
        best = next(passing, None)
        if best is not None:
            roles.setdefault(best, []).append(f"best:{name}")
    pick = int(physical_order(candidates, terms.score, surface, support, reach)[0])
    if terms.score[pick] > 0 and reach[pick]:
        roles.setdefault(pick, []).append(PHYSICAL_PICK)
    records = []
    for k in sorted(roles):
        _stand(world, position, scene_seed)
        grasp = candidates[k]
        record = {
            "scene": scene_seed,
            "object": index,
            "category": model.category,
            "group": group_of(model.category),
            "mass": round(model.mass, 4),
            "roles": roles[k],
            "score": float(terms.score[k]),
            "s_fc": float(terms.s_fc[k]),
            "s_n": float(terms.s_n[k]),
            "collision_free": bool(terms.collision_free[k]),
            "depth": round(float(grasp.depths[0]), 4),
            "width": float(grasp.widths[0]),
            "approach_from_vertical_deg": float(np.degrees(np.arccos(np.clip(-grasp.rotations[0, 2, 0], -1, 1)))),
            "clear_of_plane": bool(clear[k]),
            "hand_clear_of_plane": bool(gripper_points(grasp)[0, :HAND_CORNERS, 2].min() > support + 0.002),
            "tip_widest": tip(k),
            "s_fc_inside": float(s_fc_inside[k]),
            "reachable": bool(reach[k]),
        }
        start = time.perf_counter()
        try:
            outcome = world.execute_grasp(grasp)
            right = outcome.lifted and outcome.object_index == index
            record.update(
                reach_refused=False,
                lifted=outcome.lifted,
                right_object=right,
                rise=float(outcome.rise),
                reason=outcome.reason,
            )
        except ReachError as error:
            record.update(reach_refused=True, lifted=False, right_object=False, rise=0.0, reason=str(error))
        record["seconds"] = time.perf_counter() - start
        records.append(record)
    return records


def failure_cause(r: dict) -> str:
    """Why a grasp did not lift its object: the first of these that holds (from its geometry)."""
    if r["lifted"]:
        return "wrong object"
    if not r["hand_clear_of_plane"]:
        return "support plane (fingers/palm)"
    if not r["tip_widest"]:
        return "wider behind tip line"
    if r["s_fc_inside"] > INSET_MU:
        return "fingertip-only contact"
    return f"dropped, {'heavy' if r['mass'] >= HEAVY_KG else 'light'} object"


def _rate(records: list[dict]) -> dict:
    done = [r for r in records if not r["reach_refused"]]
    lifted = sum(r["right_object"] for r in done)
    return {
        "n": len(done),
        "lifted": lifted,
        "rate": lifted / len(done) if done else None,
        "refused": len(records) - len(done),
    }


def _by(records: list[dict], key) -> dict:
    groups: dict = {}
    for r in records:
        groups.setdefault(key(r), []).append(r)
    return {str(k): _rate(v) for k, v in sorted(groups.items())}


def _split(r: dict, flag: bool, yes: str, no: str) -> str:
    return f"{band_of(r['score'])} / {yes if flag else no}"


def aggregate(records: list[dict], filters: tuple[str, ...] = FILTERS) -> dict:
    """Success rates (lifted the right object; reach-refused attempts counted apart)."""
    failed = [r for r in records if not r["reach_refused"] and not r["right_object"] and r["score"] >= HIGH_SCORE]
    best = {name: [r for r in records if f"best:{name}" in r["roles"]] for name in filters}
    best = {
        name: {**_rate(rs), "mean_score": float(np.mean([r["score"] for r in rs])) if rs else None}
        for name, rs in best.items()
    }
    picks = [r for r in records if PHYSICAL_PICK in r["roles"]]
    return {
        "overall": _rate(records),
        "by_band": _by(records, lambda r: band_of(r["score"])),
        "by_band_clear": _by(records, lambda r: _split(r, r["clear_of_plane"], "clear", "hits plane")),
        "by_band_hand_clear": _by(
            records, lambda r: _split(r, r["hand_clear_of_plane"], "hand clear", "hand hits plane")
        ),
        "by_group": _by(records, lambda r: r["group"]),
        "by_depth": _by(records, lambda r: r["depth"]),
        "by_band_tip_widest": _by(records, lambda r: _split(r, r["tip_widest"], "tip widest", "wider behind")),
        "by_band_fc_inside": _by(records, lambda r: _split(r, r["s_fc_inside"] <= INSET_MU, "fc inside", "tip only")),
        "best_per_filter": best,
        "physical_pick": {"all": _rate(picks), "by_category": _by(picks, lambda r: r["category"])},
        "high_score_failures": {"n": len(failed), "causes": dict(sorted(Counter(map(failure_cause, failed)).items()))},
    }


def lift_study(
    scene_seeds: list[int],
    grasps_per_object: int = 10,
    objects_per_scene: int = 3,
    seed: int = 0,
    n_seeds: int = N_SEEDS,
    filters: tuple[str, ...] = FILTERS,
    world: World | None = None,
    verbose: bool = False,
) -> dict:
    """Execute grasps across score bands on `objects_per_scene` random objects per scene, and the
    best-scoring reachable grasp per object under each of `filters`."""
    camera = Intrinsics.default(320, 240)
    world = world or World(WorldConfig(head_camera=camera, hand_camera=camera))
    records, skipped, studied = [], [], set()
    for scene_seed in scene_seeds:
        world.reset(scene_seed, 0)
        rng = np.random.default_rng([seed, scene_seed])
        chosen = _choose([o.category for o in world.house.objects], objects_per_scene, studied, rng)
        for index in sorted(chosen):
            attempts = _study_object(
                world,
                scene_seed,
                index,
                grasps_per_object,
                n_seeds,
                filters,
                np.random.default_rng([seed, scene_seed, index]),
            )
            records += attempts
            studied |= {r["category"] for r in attempts}
            if not attempts:  # no stand-off pose on the floor, or no candidate grasp
                skipped.append([scene_seed, index])
            if verbose:
                print(f"scene {scene_seed} object {index}: {len(records)} attempts", file=sys.stderr, flush=True)
    config = {
        "scenes": list(scene_seeds),
        "grasps_per_object": grasps_per_object,
        "objects_per_scene": objects_per_scene,
        "seed": seed,
        "n_seeds": n_seeds,
        "filters": list(filters),
    }
    return {"config": config, "skipped_objects": skipped, "records": records, "aggregate": aggregate(records, filters)}


def _table(title: str, rows: dict) -> str:
    lines = [f"### {title}", "| | n | lifted | rate | refused |", "|---|---|---|---|---|"]
    for key, v in rows.items():
        rate = "-" if v["rate"] is None else f"{v['rate']:.2f}"
        extra = f" (mean score {v['mean_score']:.1f})" if v.get("mean_score") is not None else ""
        lines.append(f"| {key}{extra} | {v['n']} | {v['lifted']} | {rate} | {v['refused']} |")
    return "\n".join(lines)


def markdown(result: dict) -> str:
    a = result["aggregate"]
    parts = [
        _table("Overall", {"all": a["overall"]}),
        _table("By score band", a["by_band"]),
        _table("By band x clear of support plane", a["by_band_clear"]),
        _table("By band x fingers/palm clear of support plane", a["by_band_hand_clear"]),
        _table("By band x tip_widest", a["by_band_tip_widest"]),
        _table("By band x fc_inside", a["by_band_fc_inside"]),
        _table("By category group", a["by_group"]),
        _table("By grasp depth (m)", a["by_depth"]),
        _table("Best-scoring reachable grasp per object, by filter", a["best_per_filter"]),
        _table("The physical pick (physical.physical_order), by category", a["physical_pick"]["by_category"]),
    ]
    causes = a["high_score_failures"]
    parts.append(
        f"### Failures with score >= {HIGH_SCORE:g} (n = {causes['n']})\n"
        + "\n".join(f"- {c}: {k}" for c, k in causes["causes"].items())
    )
    return "\n\n".join(parts)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default="0,1,2,3", help="comma-separated scene seeds (train split: 0..63)")
    parser.add_argument("--grasps-per-object", type=int, default=10)
    parser.add_argument("--objects-per-scene", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-seeds", type=int, default=N_SEEDS, help="antipodal sampling's seed points per object")
    parser.add_argument("--filters", default=",".join(FILTERS), help=f"comma-separated, of {', '.join(FILTERS)}")
    parser.add_argument("--out", type=Path, default=Path("out/lift_study.json"))
    args = parser.parse_args(argv)
    filters = tuple(args.filters.split(","))
    if not set(filters) <= set(FILTERS):
        parser.error(f"unknown filters {sorted(set(filters) - set(FILTERS))}")
    result = lift_study(
        [int(s) for s in args.scenes.split(",")],
        args.grasps_per_object,
        args.objects_per_scene,
        args.seed,
        args.n_seeds,
        filters,
        verbose=True,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(markdown(result))


if __name__ == "__main__":
    main()
