"""Socket-driven against in-process scores, episode for episode (sim clock).

    python -m studies.mrgnc_socket.parity --split test --agents baseline,pcrgn --out out/mrgnc_parity.json

Each agent runs every episode twice: in process (`run_episode`) and as a client of `pcrgn
serve` over loopback (`client.drive`). The records must match in every field but the run's
timings and the agent's segmenter name (which the server cannot see).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from pcrgn.agents import make_agent
from pcrgn.geometry.camera import Intrinsics
from pcrgn.mrgnc.client import drive
from pcrgn.mrgnc.loopback import differences, loopback
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.splits import split_seeds
from pcrgn.sim.world import World, WorldConfig


def compare(agent: str, pairs: list[tuple[int, int]], world: World, track: str = "easy") -> dict:
    """Run `agent` on `pairs` both ways; per episode its totals and the fields that differ."""
    started = time.perf_counter()
    local = [
        run_episode(EvalConfig(agent, track, clock="sim", robot=world.config.robot_kind), *pair, world)
        for pair in pairs
    ]
    local_seconds = time.perf_counter() - started
    started = time.perf_counter()
    served = loopback(lambda port: [drive(make_agent(agent), port=port) for _ in pairs], pairs, world, track)
    rows = [
        {"scene_seed": a["scene_seed"], "episode_seed": a["episode_seed"], "in_process": a["total"]}
        | {"socket": b["total"], "differs": differences(a, b)}
        for a, b in zip(local, served)
    ]
    return {
        "agent": agent,
        "track": track,
        "episodes": len(rows),
        "identical": sum(not row["differs"] for row in rows),
        "mean_in_process": sum(r["in_process"] for r in rows) / len(rows),
        "mean_socket": sum(r["socket"] for r in rows) / len(rows),
        "seconds_in_process": round(local_seconds, 1),
        "seconds_socket": round(time.perf_counter() - started, 1),
        "rows": rows,
    }


def _cameras(size: str) -> WorldConfig:
    """A world config whose head and hand cameras are both `size` (WIDTHxHEIGHT)."""
    camera = Intrinsics.default(*(int(n) for n in size.split("x")))
    return WorldConfig(head_camera=camera, hand_camera=camera)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="test")
    parser.add_argument("--scenes", default=None, help="comma-separated scene seeds (default: every scene of --split)")
    parser.add_argument("--agents", default="baseline,pcrgn")
    parser.add_argument("--track", default="easy")
    parser.add_argument("--camera", default=None, help="WIDTHxHEIGHT of both cameras (default: the benchmark's)")
    parser.add_argument("--out", type=Path, default=Path("out/mrgnc_parity.json"))
    args = parser.parse_args(argv)
    scenes = split_seeds(args.split) if args.scenes is None else [int(s) for s in args.scenes.split(",")]
    pairs = [(seed, 0) for seed in scenes]
    world = World() if args.camera is None else World(_cameras(args.camera))
    report = [compare(agent.strip(), pairs, world, args.track) for agent in args.agents.split(",")]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"split": args.split, "clock": "sim", "agents": report}, indent=1))
    for entry in report:
        print(
            f"{entry['agent']} on {entry['track']}: {entry['identical']}/{entry['episodes']} episodes identical; "
            f"mean {entry['mean_in_process']:.2f} in process, {entry['mean_socket']:.2f} over the socket"
        )


if __name__ == "__main__":
    main()
