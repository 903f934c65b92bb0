"""`pcrgn report`: results files side by side, score distributions, time-to-find curves, a
top-down picture of every episode's trajectory, and the replay page (index.html)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pcrgn.bench import results
from pcrgn.bench.rules import SEGMENTATION_BY_TRACK, TRACKS
from pcrgn.runner.replay import RunReplays, data_uri, run_replays, scene, scene_map
from pcrgn.sim.world import World
from pcrgn.viz import replay as replay_page
from pcrgn.viz.topdown import save_episode_map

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


AGENT_COLOURS = {"oracle": "0.35", "baseline": "tab:orange", "pcrgn": "tab:blue"}
"""Fixed colours, so that an agent looks the same in every panel; other agents cycle."""
SEARCHING_TRACKS = ("easy", "normal", "search")
"""Tracks whose score counts the search (the grasp track's arrival time is not scored)."""
LINE_STYLES = ("-", "--", ":", "-.")


def variant(data: dict) -> str:
    """What sets a run apart within its track: the agent and every non-default setting."""
    masks_by_default = SEGMENTATION_BY_TRACK[data["track"]]
    notes = [
        note
        for note, differs in (
            (data["rules"], data["rules"] != "mrgnc"),
            (data["clock"], data["clock"] != "sim"),
            (
                "GT masks" if data.get("segmentation") else "no masks",
                bool(data.get("segmentation")) != masks_by_default,
            ),
        )
        if differs
    ]
    return data["agent"] + (f" ({', '.join(notes)})" if notes else "")


def _colour(agent: str, others: dict[str, str]) -> str:
    if agent in AGENT_COLOURS:
        return AGENT_COLOURS[agent]
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"][3:]
    return others.setdefault(agent, cycle[len(others) % len(cycle)])


def _by_track(files: list[dict], tracks: tuple[str, ...]) -> list[tuple[str, list[dict]]]:
    """(track, its runs in the summary table's order) for each of `tracks` present, in that order."""
    groups = [(t, [d for d in files if d["track"] == t]) for t in tracks]
    return [(t, runs) for t, runs in groups if runs]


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


def _markdown(header: list[str] | tuple[str, ...], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def markdown_table(files: list[dict]) -> str:
    """The summary table, a row per results file, in Markdown."""
    return _markdown(COLUMNS, summary_rows(files))


def category_sections(files: list[dict]) -> list[dict]:
    """Per track, the mean episode total by target category (episodes in brackets), a column per
    run: where each agent wins and loses. Each section is a title, a header and rows."""
    sections = []
    for track, in_table_order in _by_track(files, TRACKS):
        runs = sorted(in_table_order, key=variant)
        totals: dict[str, list[list[float]]] = {}
        for k, data in enumerate(runs):
            for episode in data["episodes"]:
                cells = totals.setdefault(episode["target"]["category"], [[] for _ in runs])
                cells[k].append(episode["total"])
        rows = [
            [category.replace("_", " ")] + [f"{np.mean(v):.1f} ({len(v)})" if v else "-" for v in totals[category]]
            for category in sorted(totals)
        ]
        header = ["target"] + [variant(d) for d in runs]
        sections.append({"title": f"{track} track, by target category", "header": header, "rows": rows})
    return sections


def category_tables(files: list[dict]) -> str:
    """`category_sections` in Markdown."""
    return "\n\n".join(f"### {s['title']}\n\n" + _markdown(s["header"], s["rows"]) for s in category_sections(files))


def run_folder(data: dict) -> str:
    """A folder name unique to a run's agent, track, rules, clock and masks."""
    masks = "gt_masks" if data.get("segmentation") else "no_masks"
    return f"{data['agent']}_{data['track']}_{data['rules']}_{data['clock']}_{masks}"


BOX_SLOT = 1.1
"""Inches of figure width per box of the score plot, at the least..."""
LABEL_CHAR = 0.06
"""...and per character of its longest label line (7-point type), so labels never run together."""


def box_label(name: str) -> str:
    """A run's name on short lines for under its box: a plug-in's `module:Class` breaks after the
    colon, and the settings that set the run apart go on a line of their own."""
    return name.replace(":", ":\n").replace(" (", "\n(")


def score_figure(files: list[dict]) -> tuple[plt.Figure, list[str]]:
    """Per track, each run's episode totals, the runs in the summary table's order: a box with the
    mean (triangle) and every episode. Returns the figure and the tracks drawn, a panel each."""
    groups = _by_track(files, TRACKS)
    labels = [[box_label(variant(d)) for d in runs] for _, runs in groups]
    longest = max(len(line) for names in labels for name in names for line in name.splitlines())
    slot = max(BOX_SLOT, LABEL_CHAR * longest)
    widths = [max(len(runs), 2) for _, runs in groups]
    fig, axes = plt.subplots(
        1, len(groups), figsize=(slot * sum(widths) + 1.5, 4.2), dpi=120, squeeze=False, width_ratios=widths
    )
    others: dict[str, str] = {}
    jitter = np.random.default_rng(0)
    for ax, (track, runs), names in zip(axes[0], groups, labels):
        totals = [[e["total"] for e in d["episodes"]] for d in runs]
        ax.boxplot(totals, showmeans=True, widths=0.55, showfliers=False, medianprops={"color": "black"})
        for i, (data, values) in enumerate(zip(runs, totals), start=1):
            xs = i + jitter.uniform(-0.12, 0.12, len(values))
            ax.scatter(xs, values, s=10, alpha=0.7, color=_colour(data["agent"], others), zorder=3)
        ax.set_xticks(range(1, len(runs) + 1), names, fontsize=7)
        ax.set_ylim(-3, 103)
        ax.set_title(f"{track} track")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("episode total")
    fig.tight_layout()
    return fig, [track for track, _ in groups]


def plot_scores(files: list[dict], path: Path) -> list[str]:
    """Write `score_figure` as a PNG; returns the tracks drawn."""
    fig, tracks = score_figure(files)
    fig.savefig(path)
    plt.close(fig)
    return tracks


def plot_time_to_find(files: list[dict], path: Path, budget: float = 600.0) -> list[str]:
    """Per searching track, the fraction of episodes whose target was found (arrival accepted)
    by each time; the line style tells the runs of one agent apart. Returns the tracks drawn."""
    groups = _by_track(files, SEARCHING_TRACKS)
    if not groups:
        groups = [("no searching track", [])]
    fig, axes = plt.subplots(1, len(groups), figsize=(4.6 * len(groups), 3.8), dpi=120, squeeze=False, sharey=True)
    grid = np.linspace(0, budget, 1201)
    latest = 0.0
    others: dict[str, str] = {}
    for ax, (track, runs) in zip(axes[0], groups):
        runs_of_agent: dict[str, int] = {}
        for data in runs:
            times = np.array([e["t_search"] for e in data["episodes"] if e["t_search"] is not None])
            n = max(len(data["episodes"]), 1)
            k = runs_of_agent[data["agent"]] = runs_of_agent.get(data["agent"], -1) + 1
            ax.step(
                grid,
                [(times <= t).sum() / n for t in grid],
                where="post",
                linestyle=LINE_STYLES[k % len(LINE_STYLES)],
                color=_colour(data["agent"], others),
                label=variant(data),
            )
            latest = max([latest, *times.tolist()])
        ax.set_title(f"{track} track")
        ax.set_xlabel("time since the task start (s)")
        ax.grid(alpha=0.3)
        if runs:
            ax.legend(fontsize=7, loc="lower right")
    for ax in axes[0]:
        ax.set_xlim(0, min(budget, 1.2 * latest + 5.0))
    axes[0][0].set_ylabel("fraction of episodes found")
    axes[0][0].set_ylim(0, 1.02)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return [track for track, runs in groups if runs]


def plot_trajectories(data: dict, folder: Path) -> list[Path]:
    """One top-down map per episode: the path driven, the task and the outcome."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for episode in data["episodes"]:
        spec, costmap = scene(episode["scene_seed"])
        path = folder / f"scene{episode['scene_seed']}_episode{episode['episode_seed']}.png"
        paths.append(save_episode_map(path, spec, costmap, episode, f"{data['agent']}: {episode['instruction']}"))
    return paths


def write_page(files: list[dict], replayed: list[RunReplays], out: Path) -> Path:
    """`out/index.html`: the self-contained replay page (tables, plots, a replay per episode of
    each file, from `runner.replay.run_replays`); the plots must be in `out` already."""
    runs = [{"name": f"{variant(d)}, {d['track']} track", "episodes": r.episodes} for d, r in zip(files, replayed)]
    plots = [("scores", "scores.png"), ("time to find", "time_to_find.png")]
    scenes = sorted({e["scene_seed"] for d in files for e in d["episodes"]})
    page = {
        "title": "PCRGN evaluation report",
        "columns": list(COLUMNS),
        "rows": summary_rows(files),
        "plots": [{"title": title, "src": data_uri((out / name).read_bytes(), "png")} for title, name in plots],
        "categories": category_sections(files),
        "maps": {f"scene{seed}": scene_map(seed) for seed in scenes},
        "runs": runs,
    }
    return replay_page.write_page(out / "index.html", page)


@dataclass(frozen=True)
class Report:
    """What `write_report` wrote, and what a reader should be told about it."""

    readme: Path
    notes: list[str]
    """A line for each run whose replay shows no camera frames because its agent cannot be rebuilt here."""


def write_report(
    result_files: list[Path], out: Path, trajectories: bool = True, replays: int = 1, world: World | None = None
) -> Report:
    """Write README.md (the tables), the plots, the trajectory maps and the replay page
    (index.html) into `out`. The first `replays` episodes of each run are re-simulated (on `world`,
    a default one if None) for their camera frames and grasps, before anything is written."""
    files = [results.read(path) for path in result_files]  # every file is checked before anything is drawn
    replayed = [run_replays(data, replays, world) for data in files]
    out.mkdir(parents=True, exist_ok=True)
    plot_scores(files, out / "scores.png")
    plot_time_to_find(files, out / "time_to_find.png")
    if trajectories:
        for data in files:
            plot_trajectories(data, out / "trajectories" / run_folder(data))
    write_page(files, replayed, out)
    readme = out / "README.md"
    readme.write_text(
        "# Evaluation report\n\n"
        + markdown_table(files)
        + "\n\n± is the half-width of the 95% confidence interval of the mean. "
        + "Replays of every episode: [index.html](index.html).\n\n"
        + "![scores](scores.png)\n\n![time to find](time_to_find.png)\n\n"
        + category_tables(files)
        + "\n"
    )
    notes = [
        f"run {path}: {run.not_rebuilt}; its replay shows the map and path without camera frames"
        for path, run in zip(result_files, replayed)
        if run.not_rebuilt
    ]
    return Report(readme, notes)
