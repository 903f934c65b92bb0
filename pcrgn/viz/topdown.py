"""A labelled top-down map of a house: cost map, rooms, furniture, objects, robot and path.

An episode's map also marks where the robot started and ended, rings the target, outlines the
goal room's tables, crosses out where the base stood when an arm motion was refused (MOMA's arm),
and says in its title how the episode ended and why. A legend outside the
house keys every mark; labels that would overlap are moved or left out (`viz.labels`). A
`MapStyle` sizes the figure and its text for where the map is looked at.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle

from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house.spec import HouseSpec
from pcrgn.viz.labels import place_label

FURNITURE_COLOURS = {
    "table": "#b07a45",
    "bar_counter": "#7d7d85",
    "cabinet": "#c9a86b",
    "shelf": "#8f6b4a",
    "bed": "#8fa3c7",
    "sofa": "#5b6d9c",
    "armchair": "#9c5b5b",
    "chair": "#a88a6a",
    "potted_plant": "#4f8f4f",
    "floor_lamp": "#d8c36a",
    "flowers": "#d86aa3",
    "painting": "#444444",
}
PATH_COLOUR, START_COLOUR, END_COLOUR = "#1f9e40", "#ffffff", "#1f9e40"
TARGET_COLOUR, GOAL_COLOUR, OBJECT_COLOUR = "#ff00ff", "#0070ff", "#e03030"
REFUSAL_COLOUR = "#ff1010"
REFUSAL_STYLE = {"marker": "X", "ms": 13, "mfc": REFUSAL_COLOUR, "mec": "black", "mew": 1.0, "ls": ""}
"""A refused arm motion's mark: a large red cross edged in black, unlike the small round objects."""


@dataclass(frozen=True)
class MapStyle:
    """A map's figure (inches, dots per inch), its font sizes (points) and where its legend goes."""

    size: tuple[float, float] = (11, 8)
    dpi: int = 150
    room: float = 11
    furniture: float = 5
    objects: float = 4.5
    legend: float = 8
    title: float = 10
    legend_below: bool = False
    """Below the house in rows (it then takes no width from the house), else right of it."""


PAGE_STYLE = MapStyle(size=(8, 7.6), dpi=125, room=11, furniture=8, objects=8, legend=9, title=10, legend_below=True)
"""The replay page's map, shown about 800 pixels wide: the house smaller against its text than in
a PNG map looked at full size, so that a label is 11 pixels high or more there."""


def draw_house(ax: plt.Axes, house: HouseSpec, costmap: CostMap | None = None) -> None:
    """Draw the house's shapes onto `ax` in world metres (x right, y up); `label_house` names them."""
    if costmap is not None:
        height, width = costmap.inflated.shape
        x0, y0 = costmap.origin
        extent = (x0, x0 + width * costmap.resolution, y0, y0 + height * costmap.resolution)
        shade = np.where(costmap.occupied, 0.25, np.where(costmap.inflated, 0.8, 1.0))
        ax.imshow(shade, origin="lower", extent=extent, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    for room in house.rooms:
        x0, y0, x1, y1 = room.bounds
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=0.6, ls="--", ec="#888888"))
    for wall in house.walls:
        (cx, cy), (sx, sy) = wall.center, wall.size
        ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, color="#222222"))
    for piece in house.furniture:
        x0, y0, x1, y1 = piece.footprint
        colour = FURNITURE_COLOURS.get(piece.category, "#999999")
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc=colour, ec="black", lw=0.5, alpha=0.85))
    for obj in house.objects:
        x, y, _ = obj.position
        ax.add_patch(Circle((x, y), 0.06, fc=OBJECT_COLOUR, ec="white", lw=0.5, zorder=5))
    xmin, ymin, xmax, ymax = house.bounds
    ax.set_xlim(xmin - 0.3, xmax + 0.3)
    ax.set_ylim(ymin - 0.3, ymax + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def label_house(ax: plt.Axes, house: HouseSpec, style: MapStyle = MapStyle()) -> None:
    """Name the rooms, the objects and the free-standing furniture, most important first, moving
    or leaving out a label that would overlap another. Call after the layout is final."""
    renderer = ax.figure.canvas.get_renderer()
    for room in house.rooms:
        room_style = {"fontsize": style.room, "color": "#3060a0", "alpha": 0.55, "weight": "bold"}
        probe = ax.text(0, 0, room.name.replace("_", " "), **room_style)
        corners = ax.transData.inverted().transform(probe.get_window_extent(renderer).get_points())
        probe.remove()
        x, y = _free_spot(house, room.bounds, *np.abs(np.diff(corners, axis=0))[0])
        place_label(ax, x, y, room.name.replace("_", " "), **room_style)
    for obj in house.objects:
        x, y, _ = obj.position
        place_label(ax, x, y + 0.14, obj.category.replace("_", " "), fontsize=style.objects, color="#a01010", zorder=6)
    for piece in house.furniture:
        if not piece.model.on_wall and piece.category != "chair":
            x0, y0, x1, y1 = piece.footprint
            place_label(ax, (x0 + x1) / 2, (y0 + y1) / 2, piece.category.replace("_", " "), fontsize=style.furniture)


def _free_spot(house: HouseSpec, bounds: tuple, width: float, height: float, step: float = 0.1) -> tuple[float, float]:
    """The point nearest the centre of the rectangle `bounds` where a `width` x `height` box stays
    inside it and clear of furniture and objects (the centre itself when there is none)."""
    x0, y0, x1, y1 = bounds
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    xs, ys = np.meshgrid(
        np.arange(x0 + width / 2, x1 - width / 2, step), np.arange(y0 + height / 2, y1 - height / 2, step)
    )
    spots = np.stack([xs.ravel(), ys.ravel()], axis=1)
    half = np.array([width / 2 + 0.05, height / 2 + 0.05])
    free = np.ones(len(spots), dtype=bool)
    obstacles = [piece.footprint for piece in house.furniture]
    obstacles += [
        (o.position[0] - 0.1, o.position[1] - 0.1, o.position[0] + 0.1, o.position[1] + 0.1) for o in house.objects
    ]
    for a0, b0, a1, b1 in obstacles:
        free &= ~(
            (spots[:, 0] + half[0] > a0)
            & (spots[:, 0] - half[0] < a1)
            & (spots[:, 1] + half[1] > b0)
            & (spots[:, 1] - half[1] < b1)
        )
    if not free.any():
        return float(centre[0]), float(centre[1])
    best = spots[free][np.argmin(np.linalg.norm(spots[free] - centre, axis=1))]
    return float(best[0]), float(best[1])


def draw_robot(ax: plt.Axes, x: float, y: float, yaw: float, radius: float = 0.3, colour: str = PATH_COLOUR) -> None:
    """The robot's base as a disc, its heading as an arrow."""
    ax.add_patch(Circle((x, y), radius, fc=colour, ec="black", alpha=0.8, zorder=7))
    ax.arrow(x, y, 0.45 * np.cos(yaw), 0.45 * np.sin(yaw), width=0.04, color="black", zorder=8)


START_STYLE = {"marker": "o", "ms": 8, "mfc": START_COLOUR, "mec": "black", "ls": ""}
END_STYLE = {"marker": "s", "ms": 8, "mfc": END_COLOUR, "mec": "black", "ls": ""}


def goal_tables(house: HouseSpec, goal_room: str) -> list[tuple[float, float, float, float]]:
    """Footprints (x0, y0, x1, y1) of the tables an episode may place on."""
    return [p.footprint for p in house.furniture if p.category == "table" and p.room == goal_room]


def mark_task(ax: plt.Axes, house: HouseSpec, episode: dict) -> None:
    """Ring the episode's target and outline its goal room's tables."""
    x, y, _ = house.objects[episode["target"]["index"]].position
    ax.add_patch(Circle((x, y), 0.2, fill=False, ec=TARGET_COLOUR, lw=2.0, zorder=9))
    for x0, y0, x1, y1 in goal_tables(house, episode["goal_room"]):
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec=GOAL_COLOUR, lw=2.5, zorder=9))


def draw_path(ax: plt.Axes, trajectory: np.ndarray) -> None:
    """The path driven, a start and an end marker."""
    ax.plot(trajectory[:, 0], trajectory[:, 1], "-", color=PATH_COLOUR, lw=1.5, zorder=6)
    ax.plot(*trajectory[0], zorder=10, **START_STYLE)
    ax.plot(*trajectory[-1], zorder=10, **END_STYLE)


def draw_refusals(ax: plt.Axes, refusals: list[dict]) -> None:
    """A cross where the base stood at each refused arm motion (a record's `arm_refusals`)."""
    if refusals:
        ax.plot([r["x"] for r in refusals], [r["y"] for r in refusals], zorder=11, **REFUSAL_STYLE)


def refusal_keys(refusals: list[dict]) -> list:
    """The legend key of the refusals' cross, only where there is one."""
    return [Line2D([], [], label="arm motion refused", **REFUSAL_STYLE)] if refusals else []


def episode_keys(target: str = "target", goal: str = "goal-room tables") -> list:
    """Legend keys of the task marks and the path."""
    return [
        Line2D([], [], marker="o", ls="", ms=11, mfc="none", mec=TARGET_COLOUR, mew=2, label=target),
        Patch(fill=False, ec=GOAL_COLOUR, lw=2.5, label=goal),
        Line2D([], [], color=PATH_COLOUR, lw=1.5, label="path driven"),
        Line2D([], [], label="start", **START_STYLE),
        Line2D([], [], label="end", **END_STYLE),
    ]


def house_keys() -> list:
    """Legend keys of what every map shows."""
    return [
        Line2D([], [], marker="o", ls="", ms=5, mfc=OBJECT_COLOUR, mec="white", label="object"),
        Patch(fc="0.25", label="obstacle (cost map)"),
        Patch(fc="0.8", label="too close for the base"),
    ]


def outcome(episode: dict) -> str:
    """`total 91.7 (FINISHED)` or `total 38.8 (FAILED: the grasps scored 0)`."""
    reason = f": {episode['failure']}" if episode.get("failure") else ""
    return f"total {episode['total']:.1f} ({episode['state']}{reason})"


def episode_figure(
    house: HouseSpec, costmap: CostMap | None, episode: dict, heading: str, trajectory: bool = True
) -> tuple[plt.Figure, plt.Axes]:
    """The map of one episode (a result record): task marks, the path unless `trajectory` is
    False (the replay page draws it itself), the refused arm motions, a legend, labels, and a
    title of `heading` and the outcome with its reason. The layout is final: world-to-pixel
    transforms hold after it."""
    fig, ax = new_map(house, costmap)
    mark_task(ax, house, episode)
    if trajectory and len(episode["trajectory"]) > 1:
        draw_path(ax, np.array(episode["trajectory"]))
    refusals = episode.get("arm_refusals") or []  # absent in results files before MOMA's arm
    draw_refusals(ax, refusals)
    target, goal = episode["target"]["category"].replace("_", " "), episode["goal_room"].replace("_", " ")
    title = "\n".join(textwrap.wrap(f"{heading}: {outcome(episode)}", 100))
    keys = episode_keys(f"target: {target}", f"goal: {goal} table") + refusal_keys(refusals) + house_keys()
    finish_map(fig, ax, house, keys, title)
    return fig, ax


def new_map(house: HouseSpec, costmap: CostMap | None, style: MapStyle = MapStyle()) -> tuple[plt.Figure, plt.Axes]:
    """A figure with the house drawn, room left for the legend; `finish_map` completes it."""
    fig, ax = plt.subplots(figsize=style.size, dpi=style.dpi, layout="constrained")
    draw_house(ax, house, costmap)
    return fig, ax


def to_pixels(fig: plt.Figure, ax: plt.Axes, points: np.ndarray) -> np.ndarray:
    """(N, 2) world points as (column, row) pixels of the figure saved at its own dpi."""
    display = ax.transData.transform(np.asarray(points, dtype=float).reshape(-1, 2))
    return np.stack([display[:, 0], fig.bbox.height - display[:, 1]], axis=1)


def finish_map(
    fig: plt.Figure, ax: plt.Axes, house: HouseSpec, keys: list, title: str, style: MapStyle = MapStyle()
) -> None:
    """The legend and the title, then the layout frozen and the labels placed."""
    if style.legend_below:
        fig.legend(handles=keys, loc="outside lower center", ncols=4, fontsize=style.legend, frameon=False)
    else:
        fig.legend(handles=keys, loc="outside right upper", fontsize=style.legend, frameon=False)
    ax.set_title(title, fontsize=style.title)
    fig.draw_without_rendering()  # runs the constrained layout (measuring, not painting) ...
    fig.set_layout_engine("none")  # ... and keeps it, so labels are measured where they will be
    label_house(ax, house, style)


def save_episode_map(path: Path, house: HouseSpec, costmap: CostMap | None, episode: dict, heading: str) -> Path:
    """Write `episode_figure` as a PNG."""
    fig, _ = episode_figure(house, costmap, episode, heading)
    fig.savefig(path)
    plt.close(fig)
    return path


def save_map(
    path: Path,
    house: HouseSpec,
    costmap: CostMap | None = None,
    robot: tuple[float, float, float] | None = None,
    title: str | None = None,
) -> Path:
    """Write the top-down map of a house (and the robot, where given) to `path`."""
    fig, ax = new_map(house, costmap)
    keys = house_keys()
    if robot is not None:
        draw_robot(ax, *robot)
        style = {"marker": "o", "ls": "", "ms": 9, "mfc": PATH_COLOUR, "mec": "black"}
        robot_key = Line2D([], [], label="robot (arrow: heading)", **style)
        keys.insert(0, robot_key)
    finish_map(fig, ax, house, keys, title or f"house {house.seed}")
    fig.savefig(path)
    plt.close(fig)
    return path
