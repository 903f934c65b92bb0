"""With MOMA's arm on the test split: are the free hand's scores unchanged, what does the arm cost
in wall time, and how deep and how slow are its motions?

Reads the files `scripts/bench_moma.sh` wrote:
- each free-hand rerun (`--rerun`) against the committed file of the same name (`--committed`),
  episode by episode, every field compared but the wall timings and the fields the committed file
  predates, where the rerun holds the free hand's empty value (None, 0, []);
- each `<agent>_easy_moma.json` against the free-hand rerun made beside it, for the ratio of mean
  episode wall time;
- every `*_moma.json`: the deepest penetration of any episode, and the IK and planning wall
  seconds per episode.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pcrgn.mrgnc.loopback import UNCOMPARED

EMPTY = (None, 0, 0.0, [])
"""The values a free-hand record holds in the fields added with the arm."""


def _episodes(path: Path) -> dict[tuple[int, int], dict]:
    return {(e["scene_seed"], e["episode_seed"]): e for e in json.loads(path.read_text())["episodes"]}


def unchanged(committed: Path, rerun: Path) -> dict:
    """Per episode of `rerun`, the fields in which it differs from `committed`'s record."""
    old, new = _episodes(committed), _episodes(rerun)
    rows = []
    for key, record in sorted(new.items()):
        before = old.get(key)
        if before is None:
            rows.append({"episode": list(key), "differs": ["<missing from the committed file>"]})
            continue
        differs = sorted(
            field
            for field in before.keys() | record.keys()
            if field not in UNCOMPARED
            and not (field not in before and record.get(field) in EMPTY)
            and before.get(field) != record.get(field)
        )
        rows.append({"episode": list(key), "differs": differs})
    return {
        "file": rerun.name,
        "episodes": len(rows),
        "identical": sum(not r["differs"] for r in rows),
        "rows": [r for r in rows if r["differs"]],
    }


def wall_ratio(moma: Path, free: Path) -> dict:
    """Mean episode wall seconds with the arm and with the free hand, run side by side."""
    arm, hand = [np.mean([e["wall_s"] for e in _episodes(p).values()]) for p in (moma, free)]
    return {
        "moma": moma.name,
        "free_hand": free.name,
        "wall_s_moma": arm,
        "wall_s_free_hand": hand,
        "ratio": arm / hand,
    }


def arm_costs(paths: list[Path]) -> dict:
    """Deepest penetration over every episode, and IK and planning seconds per episode."""
    episodes = [e for p in paths for e in _episodes(p).values()]
    deepest = max(episodes, key=lambda e: e["max_penetration_m"] or 0.0)
    ik = np.array([e["arm_ik_s"] for e in episodes], dtype=float)
    plan = np.array([e["arm_planning_s"] for e in episodes], dtype=float)
    return {
        "files": [p.name for p in paths],
        "episodes": len(episodes),
        "max_penetration_m": deepest["max_penetration_m"],
        "deepest_episode": [deepest["scene_seed"], deepest["episode_seed"]],
        "ik_s_per_episode": {"median": float(np.median(ik)), "max": float(ik.max())},
        "planning_s_per_episode": {"median": float(np.median(plan)), "max": float(plan.max())},
        "motions": sum(len(e["arm_motions"]) for e in episodes),
        "refused_motions": sum(len(e["arm_refusals"]) for e in episodes),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--committed", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--rerun", type=Path, required=True, help="the folder of free-hand reruns")
    parser.add_argument("--moma", type=Path, default=Path("benchmarks/results"), help="the folder of *_moma.json")
    parser.add_argument("--paired", type=Path, help="the free-hand runs made beside the MOMA ones (default: --rerun)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    reruns = sorted(args.rerun.glob("*.json"))
    moma_files = sorted(args.moma.glob("*_moma.json"))
    paired = args.paired or args.rerun
    ratios = [
        wall_ratio(args.moma / f"{agent}_easy_moma.json", paired / f"{agent}_easy.json")
        for agent in ("pcrgn", "oracle")
        if (args.moma / f"{agent}_easy_moma.json").exists() and (paired / f"{agent}_easy.json").exists()
    ]
    result = {
        "free_hand_unchanged": [unchanged(args.committed / p.name, p) for p in reruns],
        "wall_ratio": ratios,
        "arm": arm_costs(moma_files) if moma_files else None,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    for entry in result["free_hand_unchanged"]:
        print(f"{entry['file']}: {entry['identical']}/{entry['episodes']} episodes identical to the committed file")
    for entry in ratios:
        print(f"{entry['moma']}: wall {entry['ratio']:.2f}x the free hand's")
    if result["arm"]:
        arm = result["arm"]
        print(f"deepest penetration {1000 * arm['max_penetration_m']:.2f} mm over {arm['episodes']} episodes")
    return result


if __name__ == "__main__":
    main()
