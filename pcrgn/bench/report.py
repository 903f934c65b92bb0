"""`pcrgn report`: results files side by side, score distributions, time-to-find curves and a
top-down picture of every episode's trajectory."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pcrgn.sim.house import house
from pcrgn.sim.maps import house_costmap
from pcrgn.viz.topdown import save_map

COLUMNS = (
    "agent",
    "track",
    "rules",
    "clock",
    "GT masks",
    "n",
    "total",
    "search",
    "grasp",
    "place",
    "SPL",
    "T_search",
    "compute",
)


def label(data: dict) -> str:
    masks = " / GT masks" if data.get("segmentation") else ""
    return f"{data['agent']} / {data['track']} / {data['rules']} / {data['clock']}{masks}"


def summary_rows(files: list[dict]) -> list[list[str]]:
    """One row per results file, in COLUMNS order."""
    rows = []
    for data in files:
        a = data["aggregate"]

        def fmt(key: str, digits: int = 1, a: dict = a) -> str:
            value = a.get(key)
            return "-" if value is None else f"{value:.{digits}f}"

        rows.append(
            [
                data["agent"],
                data["track"],
                data["rules"],
                data["clock"],
                "yes" if data.get("segmentation") else "no",
                str(a["n"]),
                f"{a['mean']:.1f} ± {a['ci95']:.1f}",
                fmt("mean_search"),
                fmt("mean_grasp"),
                fmt("mean_place"),
                fmt("mean_spl", 2),
                fmt("mean_t_search"),
                fmt("mean_compute_s", 2),
            ]
        )
    return rows


def markdown_table(files: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(files)]
    return "\n".join(lines)


def plot_scores(files: list[dict], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(2 + 1.6 * len(files), 4), dpi=120)
    ax.boxplot([[e["total"] for e in d["episodes"]] for d in files], showmeans=True)
    ax.set_xticks(range(1, len(files) + 1), [label(d).replace(" / ", "\n") for d in files], fontsize=7)
    ax.set_ylabel("episode total")
    ax.set_title("score distribution")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_time_to_find(files: list[dict], path: Path, budget: float = 600.0) -> None:
    """Fraction of episodes whose target was found (arrival accepted) by each time."""
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    grid = np.linspace(0, budget, 1201)
    latest = 0.0
    for data in files:
        times = np.array([e["t_search"] for e in data["episodes"] if e["t_search"] is not None])
        n = max(len(data["episodes"]), 1)
        ax.plot(grid, [(times <= t).sum() / n for t in grid], label=label(data))
        latest = max([latest, *times.tolist()])
    ax.set_xlabel("time since the task start (s)")
    ax.set_ylabel("fraction of episodes found")
    ax.set_ylim(0, 1.02)
    ax.set_xlim(0, min(budget, 1.2 * latest + 5.0))
    ax.legend(fontsize=7)
    ax.set_title("time to find the target")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_trajectories(data: dict, folder: Path) -> list[Path]:
    """One top-down map per episode, with the path driven."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for episode in data["episodes"]:
        spec = house(episode["scene_seed"])
        trajectory = np.array(episode["trajectory"])
        outcome = episode["state"] + (f": {episode['failure']}" if episode["failure"] else "")
        title = f"{data['agent']}: {episode['instruction']}\ntotal {episode['total']:.1f} ({outcome})"
        path = folder / f"scene{episode['scene_seed']}_episode{episode['episode_seed']}.png"
        costmap = house_costmap(spec.bounds, spec.walls, spec.furniture)
        paths.append(save_map(path, spec, costmap, trajectory=trajectory, title=title))
    return paths


def write_report(result_files: list[Path], out: Path, trajectories: bool = True) -> Path:
    """Write README.md (the table), the plots and the trajectory maps into `out`."""
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for path in result_files:
        try:
            files.append(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as error:
            raise ValueError(f"cannot read results file {path}: {error}") from None
    plot_scores(files, out / "scores.png")
    plot_time_to_find(files, out / "time_to_find.png")
    if trajectories:
        for data in files:
            plot_trajectories(data, out / "trajectories" / f"{data['agent']}_{data['track']}_{data['rules']}")
    report = out / "README.md"
    report.write_text(
        "# Evaluation report\n\n"
        + markdown_table(files)
        + "\n\n![scores](scores.png)\n\n![time to find](time_to_find.png)\n"
    )
    return report
