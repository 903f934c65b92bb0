"""Results files: written as each episode finishes, resumable, with an aggregate.

A results file is JSON: the run's configuration (agent, track, rules, clock, segmentation),
the episodes (each with its seeds and every score term), and `aggregate` over the totals
(`mean`, `std`, `ci95`, `n`) and the mean of each term. It is rewritten atomically after
every episode, so an interrupted run loses nothing and resumes where it stopped.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

TERMS = ("search", "grasp", "place", "spl", "t_search", "compute_s")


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
    """The episodes already in `path` for this configuration ([] when the file is new)."""
    if not path.exists():
        return []
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not a valid results file ({error}); move it away or pick another --out") from None
    stored = {key: data.get(key) for key in header}
    if stored != header:
        raise ValueError(f"{path} holds a different run ({stored}) than this one ({header}); pick another --out")
    return list(data.get("episodes", []))


def save(path: Path, header: dict, episodes: list[dict]) -> None:
    """Write the results atomically (a temporary file renamed over the old one)."""
    ordered = sorted(episodes, key=lambda e: (e["scene_seed"], e["episode_seed"]))
    data = {**header, "episodes": ordered, "aggregate": aggregate(ordered)}
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(json.dumps(data, indent=1))
    os.replace(temporary, path)
