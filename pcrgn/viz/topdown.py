"""A labelled top-down map of a house: cost map, rooms, furniture, objects, robot and path."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Rectangle

from pcrgn.sim.costmap import CostMap
from pcrgn.sim.house.spec import HouseSpec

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


def draw_house(ax: plt.Axes, house: HouseSpec, costmap: CostMap | None = None, label_objects: bool = True) -> None:
    """Draw the house onto `ax` in world metres (x right, y up)."""
    if costmap is not None:
        height, width = costmap.inflated.shape
        x0, y0 = costmap.origin
        extent = (x0, x0 + width * costmap.resolution, y0, y0 + height * costmap.resolution)
        shade = np.where(costmap.occupied, 0.25, np.where(costmap.inflated, 0.8, 1.0))
        ax.imshow(shade, origin="lower", extent=extent, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    for room in house.rooms:
        x0, y0, x1, y1 = room.bounds
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=0.6, ls="--", ec="#888888"))
        ax.text(
            (x0 + x1) / 2,
            (y0 + y1) / 2,
            room.name.replace("_", " "),
            ha="center",
            va="center",
            fontsize=11,
            color="#3060a0",
            alpha=0.55,
            weight="bold",
        )
    for wall in house.walls:
        (cx, cy), (sx, sy) = wall.center, wall.size
        ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, color="#222222"))
    for piece in house.furniture:
        x0, y0, x1, y1 = piece.footprint
        colour = FURNITURE_COLOURS.get(piece.category, "#999999")
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc=colour, ec="black", lw=0.5, alpha=0.85))
        if not piece.model.on_wall and piece.category != "chair":
            ax.text(
                (x0 + x1) / 2, (y0 + y1) / 2, piece.category.replace("_", " "), ha="center", va="center", fontsize=5
            )
    for obj in house.objects:
        x, y, _ = obj.position
        ax.add_patch(Circle((x, y), 0.06, fc="#e03030", ec="white", lw=0.5, zorder=5))
        if label_objects:
            ax.text(x + 0.07, y + 0.05, obj.category.replace("_", " "), fontsize=4.5, color="#a01010", zorder=6)
    xmin, ymin, xmax, ymax = house.bounds
    ax.set_xlim(xmin - 0.3, xmax + 0.3)
    ax.set_ylim(ymin - 0.3, ymax + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_robot(ax: plt.Axes, x: float, y: float, yaw: float, radius: float = 0.3, colour: str = "#1f9e40") -> None:
    ax.add_patch(Circle((x, y), radius, fc=colour, ec="black", alpha=0.8, zorder=7))
    ax.arrow(x, y, 0.45 * np.cos(yaw), 0.45 * np.sin(yaw), width=0.04, color="black", zorder=8)


def save_map(
    path: Path,
    house: HouseSpec,
    costmap: CostMap | None = None,
    robot: tuple[float, float, float] | None = None,
    trajectory: np.ndarray | None = None,
    title: str | None = None,
) -> Path:
    """Write the top-down map PNG to `path`."""
    fig, ax = plt.subplots(figsize=(9, 8), dpi=150)
    draw_house(ax, house, costmap)
    if trajectory is not None and len(trajectory) > 1:
        ax.plot(trajectory[:, 0], trajectory[:, 1], "-", color="#1f9e40", lw=1.5, zorder=6)
    if robot is not None:
        draw_robot(ax, *robot)
    ax.set_title(title or f"house {house.seed}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
