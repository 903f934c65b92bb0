"""Results files: written as each episode finishes, resumable, with an aggregate.

A results file is JSON: the run's configuration (agent, robot, track, rules, clock, segmentation,
the agent's modules and options), what the agent reports of its weights (`agent_provenance`), the
rules version, the session's `provenance`, the episodes (each with its seeds and every score
term), and `aggregate` over the totals (`mean`, `std`, `ci95`, `n`) and the mean of each term.
It is rewritten atomically after every episode, so an interrupted run loses nothing and resumes
where it stopped.

A rerun resumes a file only when everything above the episodes matches but the `provenance`:
the date, the machine and the commit describe the session that last wrote the file, and the
library versions (MuJoCo, torch, Ray, Python) are recorded to be compared, not enforced, so a
run can be finished on another machine. What changes the scores is checked: the rules version,
the agent's options and its weights. Files from before these fields were recorded (they hold
`weights` at the top level, or nothing of the kind) still load, validate and report, but are
not resumed. A file without `robot` was run with the free hand and resumes as such (`OLDER_FILES`).

`results.schema.json` (next to this module) is the JSON Schema of the file: every field with
its unit and meaning. `validate` checks a file against it before it is resumed or reported.
"""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path

import jsonschema

TERMS = ("search", "grasp", "place", "spl", "t_search", "compute_s")
UNCHECKED = ("provenance",)
"""Header keys that describe the session rather than the run: a resume does not compare them."""
OLDER_FILES = {"robot": "free-hand"}
"""Header keys that files from before them lack, read as the value those runs had (every run before
`robot` was recorded used the free hand), so that they still resume."""
SCHEMA_PATH = Path(__file__).with_name("results.schema.json")


@functools.cache
def _validator() -> jsonschema.protocols.Validator:
    schema = json.loads(SCHEMA_PATH.read_text())
    return jsonschema.validators.validator_for(schema)(schema)


def validate(data: object, source: Path | str) -> dict:
    """`data` if it is a results file by the schema; else ValueError naming `source` and the first
    problem (its place in the file and what is wrong), in one line."""
    error = jsonschema.exceptions.best_match(_validator().iter_errors(data))
    if error is not None:
        where = "/".join(str(part) for part in error.absolute_path) or "the top level"
        raise ValueError(f"{source} is not a PCRGN results file (at {where}: {error.message})")
    return data


def read(path: Path) -> dict:
    """Read and validate a results file; ValueError (one line) when it is missing or not one."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"cannot read results file {path}: {getattr(error, 'strerror', None) or error}") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not JSON ({error})") from None
    return validate(data, path)


def stage_times(episode: dict) -> list[tuple[float, str]]:
    """(episode time in s, state) at which each state reached began: the start, the accepted arrival
    and grasp, and the end (FINISHED or FAILED). Older files without `t_grasp` skip that state."""
    times = [(0.0, "START_NAV")]
    if episode.get("t_search") is not None:
        times.append((episode["t_search"], "START_GSP"))
    if episode.get("t_grasp") is not None:
        times.append((episode["t_grasp"], "START_NAV_GOAL"))
    if episode["state"] in ("FINISHED", "FAILED"):
        times.append((episode["t_end"], episode["state"]))
    return times


def stage_at(times: list[tuple[float, str]], t: float) -> str:
    """The state at episode time `t`, from `stage_times`."""
    return [stage for start, stage in times if start <= t][-1]


def aggregate(episodes: list[dict]) -> dict:
    """Mean, sample std, 95% confidence half-width and count of the totals, and term means."""
    totals = [e["total"] for e in episodes]
    n = len(totals)
    mean = sum(totals) / n if n else 0.0
    std = math.sqrt(sum((t - mean) ** 2 for t in totals) / (n - 1)) if n > 1 else 0.0
    result = {"mean": mean, "std": std, "ci95": 1.96 * std / math.sqrt(n) if n > 1 else 0.0, "n": n}
    for term in TERMS:
        values = [e[term] for e in episodes if e.get(term) is not None]
        result[f"mean_{term}"] = sum(values) / len(values) if values else None
    result["finished"] = sum(e["state"] == "FINISHED" for e in episodes)
    result["errors"] = sum(e.get("error") is not None for e in episodes)
    return result


def load(path: Path, header: dict) -> list[dict]:
    """The episodes already in `path` for this configuration ([] when the file is new); ValueError
    (one line) naming what differs when it holds another run (`UNCHECKED` keys aside)."""
    if not path.exists():
        return []
    try:
        data = read(path)
    except ValueError as error:
        raise ValueError(f"{error}; move it away or pick another --out") from None
    checked = {key: value for key, value in header.items() if key not in UNCHECKED}
    stored = {key: data.get(key, OLDER_FILES.get(key)) for key in checked}
    if stored != checked:
        differs = ", ".join(f"{k} {stored[k]!r} (this run: {v!r})" for k, v in checked.items() if stored[k] != v)
        raise ValueError(f"{path} holds a different run ({differs}); pick another --out to keep it")
    return list(data["episodes"])


def pending(episodes: list[dict], pairs: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The (scene seed, episode seed) pairs, each once and in their order, that `episodes` lack."""
    done = {(e["scene_seed"], e["episode_seed"]) for e in episodes}
    return [pair for pair in dict.fromkeys(pairs) if pair not in done]


def results_of(header: dict, episodes: list[dict]) -> dict:
    """The results object: the run's configuration, its episodes and their aggregate."""
    return {**header, "episodes": episodes, "aggregate": aggregate(episodes)}


def save(path: Path, header: dict, episodes: list[dict]) -> None:
    """Write the results atomically (a temporary file renamed over the old one)."""
    data = results_of(header, sorted(episodes, key=lambda e: (e["scene_seed"], e["episode_seed"])))
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(json.dumps(data, indent=1))
    os.replace(temporary, path)
