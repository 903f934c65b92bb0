"""`pcrgn eval`: many episodes, in parallel on Ray (local by default, a cluster by address).

Each Ray worker keeps its World (one per robot) between tasks, so a house is built once per worker. Results
are saved after each episode; a rerun with the same --out skips what is already done, unless
it starts afresh.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from pcrgn.bench import results
from pcrgn.parallel import in_process, job_progress, run_jobs
from pcrgn.runner.run import EvalConfig, run_episode

if TYPE_CHECKING:
    from pcrgn.sim.world import World

_WORLDS: dict[str, World] = {}
"""This process's Worlds by robot, built lazily and reused across calls."""


def _episode_in_worker(config: EvalConfig, scene_seed: int, episode_seed: int) -> dict:
    """Run an episode on this process's World of the run's robot."""
    if config.robot not in _WORLDS:
        _WORLDS[config.robot] = config.build_world()
    return run_episode(config, scene_seed, episode_seed, _WORLDS[config.robot])


def evaluate(
    config: EvalConfig,
    pairs: list[tuple[int, int]],
    out: Path,
    workers: int = 1,
    address: str | None = None,
    on_episode: Callable[[dict], None] | None = None,
    fresh: bool = False,
    header: dict | None = None,
) -> dict:
    """Run the (scene seed, episode seed) pairs not yet in `out` (with `fresh`, every pair: `out` is
    replaced by an empty run first); returns the final results. `header`: the run's, where the
    caller has made it (`config.header`, which builds the agent for its provenance), else made here."""
    header = header or config.header()
    if fresh:
        results.save(out, header, [])
    episodes = results.load(out, header)
    pending = results.pending(episodes, pairs)
    if not pending:
        return results.results_of(header, episodes)
    # On Ray, episodes of one scene go together so that a worker reuses its built house.
    order = pending if in_process(workers, address) else sorted(pending)
    stream = run_jobs(_episode_in_worker, [(config, s, e) for s, e in order], workers, address)
    with job_progress(f"{config.agent} {config.track}", "mean {task.fields[mean]:.1f}") as progress:
        bar = progress.add_task("episodes", total=len(pending), mean=results.aggregate(episodes)["mean"])
        for episode in stream:
            episodes.append(episode)
            results.save(out, header, episodes)
            if on_episode:
                on_episode(episode)
            progress.update(bar, advance=1, mean=results.aggregate(episodes)["mean"])
    results.save(out, header, episodes)
    return results.results_of(header, episodes)
