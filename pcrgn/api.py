"""The Python API: `pcrgn.evaluate(agent, ...)` scores an agent as `pcrgn eval` does.

It returns the results object `pcrgn eval` writes (the run's configuration, every episode's
record and the aggregate), in plain JSON types, after checking its input up front as the
command line does.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from pcrgn.agents.base import Agent
from pcrgn.agents.plugins import spec_of
from pcrgn.bench import results
from pcrgn.parallel import in_process
from pcrgn.runner.evaluate import evaluate as evaluate_pairs
from pcrgn.runner.run import EvalConfig
from pcrgn.sim.house.generate import validate_seed
from pcrgn.sim.robot import DEFAULT_ROBOT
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
    """The scene seeds of exactly one of `seeds` or `split`, each once (a repeat would quietly run once)."""
    if (seeds is None) == (split is None):
        raise ValueError("give exactly one of seeds or split")
    if split is not None:
        return split_seeds(split)
    chosen = [validate_seed(seed, "scene seed") for seed in seeds]
    repeated = sorted({seed for seed in chosen if chosen.count(seed) > 1})
    if repeated:
        raise ValueError(f"seeds list {', '.join(map(str, repeated))} more than once; give each seed once")
    return chosen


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
    agent_options: Mapping[str, object] | None = None,
    robot: str = DEFAULT_ROBOT,
) -> dict:
    """Run `agent` (a registered name, a `module:Class` spec, an entry-point name or an `Agent`
    subclass) on episode seeds 0..episodes-1 of each scene and return the results.

    With `out`, results are saved after every episode and a rerun resumes there, as with
    `pcrgn eval --out`; without it they are kept in a temporary file. `agent_options` set fields
    of the agent's config by name, as `pcrgn eval --agent-option` does (PCRGN's:
    `pcrgn.agents.pcrgn_config.PcrgnConfig`), e.g. `{"place_tries": 4, "room_pans": (0.0, 0.8)}`.
    `robot`: "moma" (MOMA's lift and Kinova arm, the default) or "free-hand" (the floating hand).
    Bad input raises ValueError before any episode runs.
    """
    if episodes < 1 or workers < 1:
        raise ValueError(f"episodes and workers must be at least 1, got {episodes} and {workers}")
    pairs = [(scene, episode) for scene in scene_seeds(seeds, split) for episode in range(episodes)]
    name = agent_name(agent, workers, address)
    config = EvalConfig(name, track, rules, clock, segmentation, agent_options=dict(agent_options or {}), robot=robot)
    header = config.header()  # builds the agent: one that cannot be built fails here, before any episode
    if out is not None:
        results.load(Path(out), header)  # another run's file fails here
        return _as_json(evaluate_pairs(config, pairs, Path(out), workers, address, header=header))
    with tempfile.TemporaryDirectory(prefix="pcrgn-evaluate-") as folder:
        return _as_json(evaluate_pairs(config, pairs, Path(folder) / "results.json", workers, address, header=header))


def _as_json(result: dict) -> dict:
    """`result` as its results file holds it: float, int, str, bool, None, list and dict only (the
    scores are numpy floats, which print as `np.float64(48.16...)`)."""
    return json.loads(json.dumps(result))
