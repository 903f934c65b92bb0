"""Socket-driven against in-process scores, episode for episode (sim clock).

    python -m pcrgn.mrgnc.parity --split test --agents baseline,pcrgn --out benchmarks/studies/mrgnc_parity.json

Each agent runs every episode twice: in process (`run_episode`) and as a client of `pcrgn
serve` over loopback (`client.drive`). The records must match in every field but the run's
timings and the agent's segmenter name (which the server cannot see).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

from pcrgn.agents import make_agent
from pcrgn.mrgnc.client import drive
from pcrgn.mrgnc.server import AGENT_NAME, DEFAULT_TIMEOUT, listen, serve
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.splits import split_seeds
from pcrgn.sim.world import World

UNCOMPARED = ("compute_s", "wall_s", "segmenter")


def loopback(
    clients: Callable[[int], None],
    pairs: list[tuple[int, int]],
    world: World,
    track: str = "easy",
    timeout: float = DEFAULT_TIMEOUT,
    out: Path | None = None,
) -> list[dict]:
    """Serve `pairs` (sim clock) in this thread, which renders, while `clients(port)` runs in
    another; the served records in episode order. An exception in `clients` is raised here."""
    errors: list[Exception] = []

    def run() -> None:
        try:
            clients(port)
        except Exception as error:
            errors.append(error)

    with listen("127.0.0.1", 0) as listener, tempfile.TemporaryDirectory() as folder:
        port = listener.getsockname()[1]
        thread = threading.Thread(target=run)
        thread.start()
        config = EvalConfig(AGENT_NAME, track, clock="sim")
        result = serve(listener, config, pairs, out or Path(folder) / "served.json", timeout, world)
        thread.join()
    if errors:
        raise errors[0]
    order = {pair: index for index, pair in enumerate(pairs)}
    return sorted(result["episodes"], key=lambda e: order[(e["scene_seed"], e["episode_seed"])])


def differences(local: dict, served: dict) -> list[str]:
    """The fields in which two records of one episode differ (timings and segmenter aside)."""
    return sorted(k for k in local.keys() | served.keys() if k not in UNCOMPARED and local.get(k) != served.get(k))


def compare(agent: str, pairs: list[tuple[int, int]], world: World, track: str = "easy") -> dict:
    """Run `agent` on `pairs` both ways; per episode its totals and the fields that differ."""
    started = time.perf_counter()
    local = [run_episode(EvalConfig(agent, track, clock="sim"), *pair, world) for pair in pairs]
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="test")
    parser.add_argument("--agents", default="baseline,pcrgn")
    parser.add_argument("--track", default="easy")
    parser.add_argument("--out", type=Path, default=Path("out/mrgnc_parity.json"))
    args = parser.parse_args()
    pairs = [(seed, 0) for seed in split_seeds(args.split)]
    world = World()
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
