"""How fast does the arm's planner find collision-free motions, and which timing law should time them?

In the standalone arm world with a table in front of the base and a tall shelf-like box to its
left, the study plans (`plan_motion`, default settings unless a variant says otherwise):
- random pairs: start and goal drawn uniformly within the joint limits (seeded), both collision-free;
- episode motions: for seeded top-down grasps on the table, rest -> pre-grasp (10 cm above),
  pre-grasp -> grasp, grasp -> lift (15 cm up), lift -> rest, each goal solved by IK from the
  previous one.
For each motion: planning time, whether it was planned or straight, success within the budget,
path length before and after simplification, trajectory duration, the deepest penetration of the
trajectory sampled every physics step, and of its execution by the arm's position servos in
MuJoCo (with their tracking error). Then, on the same planned paths, the timing laws
(`TIMINGS`) and the simplifier choices (`PlannerSettings.simplify`) side by side.
`python -m studies.arm_planning.arm_planning --pairs 100 --grasps 12 --out studies/arm_planning/arm_planning.json`
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import mujoco
import numpy as np

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.ik import solve_ik
from pcrgn.sim.arm.model import ArmWorld, arm_world
from pcrgn.sim.arm.planning import SIMPLIFY, MotionRefused, PlannerSettings, max_penetration_along, plan_motion
from pcrgn.sim.robot import GRASP_MOTION
from studies.arm_planning.timing_laws import TIMINGS, measure_timing

TABLE_TOP = 0.75
TABLE = ((0.9, 0.0, TABLE_TOP - 0.02), (0.3, 0.5, 0.02))
LEG_HEIGHT = TABLE_TOP - 0.04
BOXES = (
    TABLE,
    *(
        ((0.9 + sx * 0.27, sy * 0.47, LEG_HEIGHT / 2), (0.025, 0.025, LEG_HEIGHT / 2))
        for sx in (-1, 1)
        for sy in (-1, 1)
    ),
    ((0.35, 0.62, 0.8), (0.2, 0.15, 0.8)),
)
"""(centre, half-size) m: a table (top 0.75 m high, 0.6 x 1 m, near edge 0.6 m ahead, four legs)
and a 1.6 m tall shelf-like box at the left front of the base. Nearer, the hand at rest (0.55 m
ahead, 0.50 m high) would lie under the table's top."""
GRASP_REGION = ((0.7, 0.95), (-0.3, 0.3))
"""Where grasp points are drawn on the table (x, y ranges, m); each 3 cm above its top."""
PHYSICS_STEP = 0.002


def random_pairs(checker: CollisionChecker, world: ArmWorld, n: int, rng: np.random.Generator) -> list[tuple]:
    """`n` ("random", start, goal) motions between collision-free configurations drawn within the limits."""
    config = world.config

    def draw() -> np.ndarray:
        while True:
            q = rng.uniform(config.lower, config.upper)
            if not checker.in_collision(q):
                return q

    return [("random", draw(), draw()) for _ in range(n)]


def grasp_pose(rng: np.random.Generator) -> np.ndarray:
    """A top-down grasp's hand pose on the table: approach straight down, closing axis at a random yaw."""
    (x0, x1), (y0, y1) = GRASP_REGION
    yaw = rng.uniform(-np.pi / 2, np.pi / 2)
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([np.cos(yaw), np.sin(yaw), 0.0])
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([approach, closing, np.cross(approach, closing)])
    pose[:3, 3] = [rng.uniform(x0, x1), rng.uniform(y0, y1), TABLE_TOP + 0.03]
    return pose


def episode_motions(world: ArmWorld, n: int, rng: np.random.Generator) -> tuple[list[tuple], list[str]]:
    """The motions of `n` grasps (rest -> pre-grasp -> grasp -> lift -> rest), and the IK failures."""
    motions, failures = [], []
    offsets = dict(GRASP_MOTION)
    for _ in range(n):
        hand = grasp_pose(rng)
        q, chain = world.config.rest, []
        for name in ("pre-grasp", "grasp", "lift"):
            along, rise = offsets[name]
            target = hand.copy()
            target[:3, 3] += along * hand[:3, 0] + np.array([0.0, 0.0, rise])
            result = solve_ik(world, target, q)
            if not result.ok:
                failures.append(f"{name}: {result.reason}")
                break
            chain.append((f"to {name}", q, result.q))
            q = result.q
        else:
            motions += chain + [("to rest", q, world.config.rest)]
    return motions, failures


def execute(world: ArmWorld, checker: CollisionChecker, trajectory) -> tuple[float, float]:
    """Run `trajectory` on the arm's position servos (one target per physics step, then 0.3 s to
    settle): (deepest penetration of the executed states (m), largest tracking error (rad or m))."""
    times = np.arange(0.0, trajectory.duration + 0.3, PHYSICS_STEP)
    targets = trajectory.sample(times)[0]
    world.set_q(targets[0])
    deepest, error = 0.0, 0.0
    for target in targets:
        world.data.ctrl[world.actuator_index] = target
        mujoco.mj_step(world.model, world.data)
        q = world.q()
        deepest = max(deepest, checker.max_penetration(q))
        error = max(error, float(np.max(np.abs(q - target))))
    world.set_q(world.config.rest)
    return deepest, error


def plan_all(
    world: ArmWorld, checker: CollisionChecker, motions: list[tuple], settings: PlannerSettings, physics: bool
) -> list[dict]:
    """Plan every motion (seed = its index) and measure it; a refusal is recorded with its reason."""
    records = []
    for index, (kind, start, goal) in enumerate(motions):
        began = time.perf_counter()
        record: dict = {"kind": kind, "index": index}
        try:
            plan = plan_motion(checker, world.config, start, goal, _with_seed(settings, index))
        except MotionRefused as refusal:
            records.append(record | {"ok": False, "reason": refusal.reason, "seconds": time.perf_counter() - began})
            continue
        record |= {
            "ok": True,
            "seconds": plan.seconds,
            "planned": plan.planned,
            "planned_length": plan.planned_length,
            "length": plan.length,
            "waypoints": plan.waypoints.tolist(),
            "duration": plan.duration,
            "sampled_penetration_m": max_penetration_along(checker, plan.trajectory, PHYSICS_STEP),
        }
        if physics:
            record["executed_penetration_m"], record["tracking_error"] = execute(world, checker, plan.trajectory)
        records.append(record)
    return records


def _with_seed(settings: PlannerSettings, seed: int) -> PlannerSettings:
    return dataclasses.replace(settings, seed=seed)


def summarise(records: list[dict]) -> dict:
    """The table's figures over `records`: counts, time median and p95, lengths, durations, penetrations."""
    ok = [r for r in records if r["ok"]]
    planned = [r for r in ok if r["planned"]]
    seconds = [r["seconds"] for r in records]
    summary = {
        "motions": len(records),
        "solved": len(ok),
        "planned": len(planned),
        "refused": sorted({r["reason"] for r in records if not r["ok"]}),
        "seconds_median": float(np.median(seconds)) if seconds else None,
        "seconds_p95": float(np.percentile(seconds, 95)) if seconds else None,
        "seconds_max": float(np.max(seconds)) if seconds else None,
        "planned_length_median": float(np.median([r["planned_length"] for r in planned])) if planned else None,
        "length_median": float(np.median([r["length"] for r in planned])) if planned else None,
        "duration_median": float(np.median([r["duration"] for r in ok])) if ok else None,
        "sampled_penetration_max_m": max((r["sampled_penetration_m"] for r in ok), default=0.0),
    }
    if ok and "executed_penetration_m" in ok[0]:
        summary["executed_penetration_max_m"] = max(r["executed_penetration_m"] for r in ok)
        summary["tracking_error_max"] = max(r["tracking_error"] for r in ok)
    return summary


def arm_planning(pairs: int, grasps: int, seed: int, budget: float, variants: int, physics: bool = True) -> dict:
    """The whole study: default planning on every motion, then timing laws and simplifier variants."""
    world = arm_world(boxes=BOXES)
    checker = CollisionChecker(world.model, world.data, world.qpos_index)
    rng = np.random.default_rng(seed)
    motions = random_pairs(checker, world, pairs, rng)
    episode, ik_failures = episode_motions(world, grasps, rng)
    motions += episode
    settings = PlannerSettings(budget=budget)
    records = plan_all(world, checker, motions, settings, physics)
    kinds = dict.fromkeys(m[0] for m in motions)
    by_kind = {kind: summarise([r for r in records if r["kind"] == kind]) for kind in kinds}
    paths = [np.array(r["waypoints"]) for r in records if r["ok"] and r["planned"]]
    timing = {name: measure_timing(law, paths, world.config, checker) for name, law in TIMINGS.items()}
    subset = [m for m in motions if m[0] == "random"][:variants]
    simplifiers = {
        how: summarise(plan_all(world, checker, subset, PlannerSettings(budget=budget, simplify=how), False))
        for how in SIMPLIFY
    }
    return {
        "config": {
            "pairs": pairs,
            "grasps": grasps,
            "seed": seed,
            "budget": budget,
            "variants": variants,
            "boxes": BOXES,
            "machine": platform.processor() or platform.machine(),
        },
        "ik_failures": ik_failures,
        "overall": summarise(records),
        "by_kind": by_kind,
        "timing": timing,
        "simplifiers": simplifiers,
        "records": [{k: v for k, v in r.items() if k != "waypoints"} for r in records],
    }


def markdown(results: dict) -> str:
    """The README's tables."""

    def f(value: float | None, digits: int = 3) -> str:
        return "-" if value is None else f"{value:.{digits}f}"

    lines = [
        "| motions | n | solved | planned | time median (s) | p95 (s) | max (s) | length raw -> simplified (rad) "
        "| duration median (s) | max penetration sampled / executed (mm) |",
        "|---" * 10 + "|",
    ]
    for name, s in {"all": results["overall"], **results["by_kind"]}.items():
        executed = s.get("executed_penetration_max_m")
        lines.append(
            f"| {name} | {s['motions']} | {s['solved']} | {s['planned']} | {f(s['seconds_median'])} | "
            f"{f(s['seconds_p95'])} | {f(s['seconds_max'])} | {f(s['planned_length_median'], 2)} -> "
            f"{f(s['length_median'], 2)} | {f(s['duration_median'], 2)} | "
            f"{1000 * s['sampled_penetration_max_m']:.1f} / {'-' if executed is None else f'{1000 * executed:.1f}'} |"
        )
    lines += [
        "",
        "| timing law | duration median (s) | total (s) | compute median (ms) | max v/limit | max a/limit "
        "| max deviation (rad) | paths colliding |",
        "|---" * 8 + "|",
    ]
    for name, t in results["timing"].items():
        lines.append(
            f"| {name} | {f(t['duration_median'], 2)} | {f(t['duration_total'], 1)} | {f(t['compute_ms_median'], 2)} | "
            f"{f(t['velocity_ratio_max'])} | {f(t['acceleration_ratio_max'])} | {f(t['deviation_max'], 4)} | "
            f"{t['colliding']} of {t['paths']} |"
        )
    lines += [
        "",
        "| simplify | solved | time median (s) | p95 (s) | length median (rad) | duration median (s) |",
        "|---" * 6 + "|",
    ]
    for how, s in results["simplifiers"].items():
        lines.append(
            f"| {how} | {s['solved']} of {s['motions']} | {f(s['seconds_median'])} | {f(s['seconds_p95'])} | "
            f"{f(s['length_median'], 2)} | {f(s['duration_median'], 2)} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=100, help="random start/goal pairs")
    parser.add_argument("--grasps", type=int, default=12, help="grasps on the table, four motions each")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--budget", type=float, default=PlannerSettings().budget, help="planning budget per motion (s)")
    parser.add_argument("--variants", type=int, default=30, help="random pairs replanned with each simplifier")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    results = arm_planning(args.pairs, args.grasps, args.seed, args.budget, args.variants)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=1))
    print(markdown(results))


if __name__ == "__main__":
    main()
