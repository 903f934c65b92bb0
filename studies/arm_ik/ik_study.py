"""Which IK solver, mink's QP or the damped least squares, solves the arm's reachable poses best?

The issue's test (29, goal "IK"): sample joint configurations uniformly within the limits (seeded),
keep those collision-free in the standalone arm world, take the hand's forward kinematics, then
solve from the rest configuration. Two sets: the bare arm world, and a table-sized box in front
of the base with only the poses whose hand is above its top. Each solver runs every pose at the
grasp tolerance (2 mm, 0.02 rad); the figures are the success rate, the median and 95th
percentile time, the mean iterations and the position and orientation errors of the solutions.
`python -m studies.arm_ik.ik_study --poses 500 --out studies/arm_ik/ik_study.json`
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections import Counter
from pathlib import Path

import numpy as np

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.ik import GRASP_TOLERANCE, METHODS, ArmIK, IKSettings
from pcrgn.sim.arm.kinematics import ArmConfig, hand_pose
from pcrgn.sim.arm.model import ArmWorld, arm_world

TABLE = ((0.95, 0.0, 0.36), (0.3, 0.6, 0.36))
"""A 0.6 x 1.2 m table 0.72 m high, as a solid box (centre, half-size; m). Its near edge is 0.65 m
ahead of the base centre, just past the hand at rest (0.55 m ahead, 0.5 m high), so that every
solve starts collision-free."""
SETS = {"free": (), "table": (TABLE,)}
"""Pose set -> the static boxes of its arm world."""


def above_table(pose: np.ndarray) -> bool:
    """Whether the hand origin lies over the table's top (inside its footprint, above its surface)."""
    (cx, cy, cz), (hx, hy, hz) = TABLE
    x, y, z = pose[:3, 3]
    return abs(x - cx) <= hx and abs(y - cy) <= hy and z > cz + hz


def sample_poses(name: str, n: int, seed: int, config: ArmConfig) -> tuple[ArmWorld, list[np.ndarray]]:
    """The arm world of set `name` and `n` hand poses (base frame) of random collision-free
    configurations within the limits (over the table for the table set)."""
    world = arm_world(config, boxes=SETS[name])
    checker = CollisionChecker(world.model, world.data, world.qpos_index)
    rng = np.random.default_rng(seed)
    poses: list[np.ndarray] = []
    while len(poses) < n:
        q = rng.uniform(config.lower, config.upper)
        pose = hand_pose(q, config)
        if (name != "table" or above_table(pose)) and not checker.in_collision(q):
            poses.append(pose)
    return world, poses


def measure(world: ArmWorld, poses: list[np.ndarray], settings: IKSettings) -> dict[str, object]:
    """Solve every pose from rest with `settings`; the figures of the table. Times are wall clock (what
    a caller waits) and this thread's CPU time (what the solve costs on a loaded machine)."""
    config = world.config
    ik = ArmIK(world, settings)
    ik.solve(poses[0], config.rest)  # warm-up: first calls pay for imports and allocations
    results, cpu = [], []
    for pose in poses:
        start = time.thread_time()
        results.append(ik.solve(pose, config.rest))
        cpu.append(time.thread_time() - start)
    solved = [(r, pose) for r, pose in zip(results, poses) if r.ok]
    for result, pose in solved:  # each solution is what it claims: within the limits, collision-free, at the pose
        reached = hand_pose(result.q, config)
        assert config.within_limits(result.q) and not ik.checker.in_collision(result.q)
        assert np.linalg.norm(reached[:3, 3] - pose[:3, 3]) <= GRASP_TOLERANCE[0] + 1e-9
    wall, cpu_ms = np.array([r.seconds for r in results]) * 1e3, np.array(cpu) * 1e3
    failures = Counter(r.reason for r in results if not r.ok)
    position = np.array([r.position_error for r, _ in solved]) * 1e3
    orientation = np.array([r.orientation_error for r, _ in solved]) * 1e3
    return {
        "poses": len(poses),
        "success_rate": len(solved) / len(poses),
        "median_ms": float(np.median(wall)),
        "p95_ms": float(np.percentile(wall, 95)),
        "median_cpu_ms": float(np.median(cpu_ms)),
        "p95_cpu_ms": float(np.percentile(cpu_ms, 95)),
        "mean_iterations": float(np.mean([r.iterations for r in results])),
        "first_try_share": float(np.mean([r.ok and r.restarts == 0 for r in results])),
        "mean_position_error_mm": float(position.mean()) if solved else None,
        "max_position_error_mm": float(position.max()) if solved else None,
        "mean_orientation_error_mrad": float(orientation.mean()) if solved else None,
        "max_orientation_error_mrad": float(orientation.max()) if solved else None,
        "failures": dict(failures),
    }


def markdown(results: dict[str, dict[str, dict[str, object]]]) -> str:
    """The README's table of `run`'s results."""
    lines = [
        "| set | solver | poses | success | first try | median ms (CPU) | p95 ms (CPU) | mean iterations "
        "| position error mm (mean / max) | orientation error mrad (mean / max) | failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, by_method in results.items():
        for method, f in by_method.items():
            failures = ", ".join(f"{k} {v}" for k, v in f["failures"].items()) or "-"
            errors = "- | -"
            if f["mean_position_error_mm"] is not None:
                errors = (
                    f"{f['mean_position_error_mm']:.3f} / {f['max_position_error_mm']:.3f} "
                    f"| {f['mean_orientation_error_mrad']:.2f} / {f['max_orientation_error_mrad']:.2f}"
                )
            lines.append(
                f"| {name} | {method} | {f['poses']} | {100 * f['success_rate']:.1f}% "
                f"| {100 * f['first_try_share']:.0f}% | {f['median_ms']:.2f} ({f['median_cpu_ms']:.2f}) "
                f"| {f['p95_ms']:.1f} ({f['p95_cpu_ms']:.1f}) "
                f"| {f['mean_iterations']:.1f} | {errors} | {failures} |"
            )
    return "\n".join(lines)


def run(
    n: int, seed: int, methods: tuple[str, ...], sets: tuple[str, ...], overrides: dict[str, float] | None = None
) -> dict[str, dict[str, dict[str, object]]]:
    """set -> solver -> figures, over `n` sampled poses per set; `overrides` change IKSettings' defaults."""
    config = ArmConfig()
    results: dict[str, dict[str, dict[str, object]]] = {}
    for name in sets:
        world, poses = sample_poses(name, n, seed, config)
        results[name] = {
            method: measure(world, poses, IKSettings(method=method, **(overrides or {}))) for method in methods
        }
    return results


def parse_override(text: str) -> tuple[str, float]:
    """'stall_steps=0' -> ('stall_steps', 0): a numeric IKSettings field and its value, of the field's type."""
    name, _, value = text.partition("=")
    field = IKSettings.__dataclass_fields__.get(name)
    if field is None or field.type not in ("int", "float"):
        raise argparse.ArgumentTypeError(f"--setting takes NAME=NUMBER for a numeric IKSettings field, got {text!r}")
    return name, (int if field.type == "int" else float)(value)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=500, help="sampled poses per set")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, of {METHODS}")
    parser.add_argument("--sets", default=",".join(SETS), help=f"comma-separated, of {tuple(SETS)}")
    parser.add_argument(
        "--setting", type=parse_override, action="append", default=[], help="NAME=NUMBER: an IKSettings field"
    )
    parser.add_argument("--out", type=Path, required=True, help="the JSON results")
    args = parser.parse_args(argv)
    methods, sets, overrides = tuple(args.methods.split(",")), tuple(args.sets.split(",")), dict(args.setting)
    results = run(args.poses, args.seed, methods, sets, overrides)
    record = {
        "command": {"poses": args.poses, "seed": args.seed, "methods": methods, "sets": sets, "settings": overrides},
        "machine": f"{platform.processor() or platform.machine()}, {platform.python_version()}",
        "results": results,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    print(markdown(results))


if __name__ == "__main__":
    main()
