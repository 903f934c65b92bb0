"""`pcrgn serve` and its clients in one process, over loopback: how the tests, the socket parity
study and the fuzz test drive the server, and how a served record is compared with an in-process one."""

from __future__ import annotations

import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

from pcrgn.mrgnc.server import AGENT_NAME, DEFAULT_TIMEOUT, listen, serve
from pcrgn.runner.run import EvalConfig
from pcrgn.sim.world import World

UNCOMPARED = ("compute_s", "wall_s", "arm_ik_s", "arm_planning_s", "segmenter")
"""Record fields a served episode may differ in: the run's wall timings (the arm's IK and planning
among them), and the agent's segmenter name, which the server cannot see."""


def loopback(
    clients: Callable[[int], None],
    pairs: list[tuple[int, int]],
    world: World,
    track: str = "easy",
    timeout: float = DEFAULT_TIMEOUT,
    out: Path | None = None,
) -> list[dict]:
    """Serve `pairs` (sim clock, the robot of `world`) in this thread, which renders, while
    `clients(port)` runs in another; the served records in episode order. An exception in `clients`
    is raised here."""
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
        config = EvalConfig(AGENT_NAME, track, clock="sim", robot=world.config.robot_kind)
        result = serve(listener, config, pairs, out or Path(folder) / "served.json", timeout, world)
        thread.join()
    if errors:
        raise errors[0]
    order = {pair: index for index, pair in enumerate(pairs)}
    return sorted(result["episodes"], key=lambda e: order[(e["scene_seed"], e["episode_seed"])])


def differences(local: dict, served: dict) -> list[str]:
    """The fields in which two records of one episode differ (`UNCOMPARED` aside)."""
    return sorted(k for k in local.keys() | served.keys() if k not in UNCOMPARED and local.get(k) != served.get(k))
