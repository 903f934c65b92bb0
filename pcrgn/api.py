"""The Python API: `pcrgn.evaluate(agent, ...)` scores an agent as `pcrgn eval` does.

It returns the results object `pcrgn eval` writes (the run's configuration, every episode's
record and the aggregate), after checking its input up front as the command line does.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from pcrgn.agents import make_agent
from pcrgn.agents.base import Agent
from pcrgn.agents.plugins import spec_of
from pcrgn.bench import results
from pcrgn.parallel import in_process
from pcrgn.runner.evaluate import evaluate as evaluate_pairs
from pcrgn.runner.run import EvalConfig
from pcrgn.sim.house.generate import validate_seed
from pcrgn.sim.splits import split_seeds


def agent_name(agent: str | type[Agent], workers: int = 1, address: str | None = None) -> str:
    """The name a run records for `agent`: a registered name or spec as given, a class as its
    `module:Class` spec (which Ray workers import; a class of `__main__` cannot be, so it runs in
    this process only)."""
    if isinstance(agent, str):
        return agent
    spec = spec_of(agent)
    if spec.startswith("__main__:") and not in_process(workers, address):
        raise ValueError(f"{spec}: Ray workers cannot import a class of __main__; put it in a module")
    return spec


def scene_seeds(seeds: Sequence[int] | None, split: str | None) -> list[int]:
    """The scene seeds of exactly one of `seeds` or `split`."""
    if (seeds is None) == (split is None):
        raise ValueError("give exactly one of seeds or split")
    return split_seeds(split) if split is not None else [validate_seed(seed, "scene seed") for seed in seeds]


def evaluate(
    agent: str | type[Agent],
    track: str = "easy",
    seeds: Sequence[int] | None = None,
    split: str | None = None,
    episodes: int = 1,
    clock: str = "realtime",
    rules: str = "mrgnc",
    segmentation: bool | None = None,
    workers: int = 1,
    address: str | None = None,
    out: Path | str | None = None,
) -> dict:
    """Run `agent` (a registered name, a `module:Class` spec, an entry-point name or an `Agent`
    subclass) on episode seeds 0..episodes-1 of each scene and return the results.

    With `out`, results are saved after every episode and a rerun resumes there, as with
    `pcrgn eval --out`; without it they are kept in a temporary file. Bad input raises
    ValueError before any episode runs.
    """
    if episodes < 1 or workers < 1:
        raise ValueError(f"episodes and workers must be at least 1, got {episodes} and {workers}")
    pairs = [(scene, episode) for scene in scene_seeds(seeds, split) for episode in range(episodes)]
    config = EvalConfig(agent_name(agent, workers, address), track, rules, clock, segmentation)
    make_agent(config.agent)  # an agent that cannot be built fails here, before any episode
    if out is not None:
        results.load(Path(out), config.header())  # another run's file fails before any episode
        return evaluate_pairs(config, pairs, Path(out), workers, address)
    with tempfile.TemporaryDirectory(prefix="pcrgn-evaluate-") as folder:
        return evaluate_pairs(config, pairs, Path(folder) / "results.json", workers, address)
