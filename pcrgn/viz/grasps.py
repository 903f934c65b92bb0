"""A picture of a target's cloud with distinct grasps drawn as gripper outlines, coloured by score.

A detector's best grasps are often near-copies of one pose, which draw as one outline; the
picture keeps only grasps that differ by position or orientation (non-maximum suppression),
and colours them on the rules' score scale (0-50) shown in a labelled colour bar.
"""

from __future__ import annotations

from pathlib import Path
from typing import BinaryIO

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize

from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.gripper import FINGER_LENGTH

SCORE_MAP = "coolwarm"
MAX_SCORE = 50.0
"""A grasp's score on the rules' scale (docs/rules.md): 0 to 50."""
FLIP = np.diag([1.0, -1.0, -1.0])
"""A half turn about the approach axis: the parallel gripper is the same grasp after it."""


def distinct_grasps(
    grasps: GraspSet, scores: np.ndarray, count: int = 5, distance: float = 0.03, angle: float = 30.0
) -> np.ndarray:
    """Indices of up to `count` grasps, best score first, each at least `distance` m or `angle`
    degrees (the gripper's half-turn symmetry aside) from every better grasp kept."""
    cos_limit = np.cos(np.radians(angle))
    kept: list[int] = []
    for index in np.argsort(-np.asarray(scores), kind="stable"):
        rotation, position = grasps.rotations[index], grasps.translations[index]
        for other in kept:
            near = np.linalg.norm(grasps.translations[other] - position) < distance
            relative = grasps.rotations[other].T @ rotation
            cosine = max((np.trace(relative) - 1) / 2, (np.trace(relative @ FLIP) - 1) / 2)
            if near and cosine > cos_limit:
                break
        else:
            kept.append(int(index))
            if len(kept) == count:
                break
    return np.array(kept, dtype=int)


def gripper_lines(grasps: GraspSet) -> list[np.ndarray]:
    """Per grasp, the polyline of a U-shaped gripper: finger, base, finger, and the wrist."""
    lines = []
    for R, t, w, d in zip(grasps.rotations, grasps.translations, grasps.widths, grasps.depths):
        back = d - FINGER_LENGTH
        local = np.array([[d, w / 2, 0], [back, w / 2, 0], [back, -w / 2, 0], [d, -w / 2, 0]])
        wrist = np.array([[back, 0, 0], [back - 0.06, 0, 0]])
        lines.append(local @ R.T + t)
        lines.append(wrist @ R.T + t)
    return lines


def save_grasp_view(
    path: Path | BinaryIO,
    target: np.ndarray,
    grasps: GraspSet,
    scores: np.ndarray | None = None,
    scene: np.ndarray | None = None,
    title: str = "target cloud and grasps",
    count: int = 5,
    dpi: int = 120,
) -> Path | BinaryIO:
    """Two views (oblique and top) of the target cloud, its surroundings and up to `count`
    distinct grasps (all drawn in the top colour when there are no scores)."""
    scores = np.full(len(grasps), MAX_SCORE) if scores is None else np.asarray(scores, dtype=float)
    keep = distinct_grasps(grasps, scores, count)
    grasps, scores = grasps[keep], scores[keep]
    fig = plt.figure(figsize=(12, 5), dpi=dpi)
    centre = target.mean(axis=0)
    half = float(np.ptp(target, axis=0).max()) / 2 + 0.06
    scale = ScalarMappable(Normalize(0.0, MAX_SCORE), SCORE_MAP)
    colours = scale.to_rgba(scores)
    axes = []
    for k, (elev, azim) in enumerate(((25, -60), (89, -90))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        axes.append(ax)
        if scene is not None and len(scene):
            near = scene[np.all(np.abs(scene - centre) < half, axis=1)]
            near = near[:: max(1, len(near) // 3000)]
            ax.scatter(*near.T, s=0.3, c="#bbbbbb", alpha=0.3)
        shown = target[:: max(1, len(target) // 4000)]
        ax.scatter(*shown.T, s=1, c="#5a8f5a", alpha=0.6)
        for index, line in enumerate(gripper_lines(grasps)):
            ax.plot(*line.T, color=colours[index // 2], lw=2)
        frame_view(ax, centre, half, elev, azim)
    fig.suptitle(f"{title} ({len(grasps)} distinct by pose)")
    fig.tight_layout(rect=(0, 0, 0.93, 1))
    bar = fig.colorbar(scale, ax=axes, fraction=0.025, pad=0.04)
    bar.set_label("predicted grasp score (the rules' 0-50 scale)", fontsize=8)
    bar.ax.tick_params(labelsize=7)
    fig.savefig(path)
    plt.close(fig)
    return path


def save_detector_grid(
    path: Path,
    pieces: list[tuple[str, np.ndarray, np.ndarray]],
    results: dict[str, list[tuple[GraspSet, np.ndarray]]],
    count: int = 5,
    dpi: int = 110,
) -> Path:
    """The paper's Figure 4 as a grid: a row per piece (title, target, scene), a column per detector,
    each panel the target among its surroundings (10 cm beyond it on each side) with the detector's
    `count` best distinct grasps coloured by predicted score (red high, blue low);
    `results[name][row]` is (grasps, scores)."""
    names = list(results)
    fig = plt.figure(figsize=(3.6 * len(names) + 0.8, 3.4 * len(pieces)), dpi=dpi)
    scale = ScalarMappable(Normalize(0.0, MAX_SCORE), SCORE_MAP)
    axes = []
    for row, (title, target, scene) in enumerate(pieces):
        centre = target.mean(axis=0)
        half = float(np.ptp(target, axis=0).max()) / 2 + 0.1  # wide enough to show what stands beside it
        near = scene[np.all(np.abs(scene - centre) < half, axis=1)] if len(scene) else scene
        near = near[:: max(1, len(near) // 2000)]
        shown = target[:: max(1, len(target) // 2500)]
        for column, name in enumerate(names):
            grasps, scores = results[name][row]
            keep = distinct_grasps(grasps, scores, count) if len(grasps) else np.zeros(0, dtype=int)
            ax = fig.add_subplot(len(pieces), len(names), row * len(names) + column + 1, projection="3d")
            axes.append(ax)
            if len(near):
                ax.scatter(*near.T, s=1.0, c="#8a8a8a", alpha=0.5)
            ax.scatter(*shown.T, s=0.8, c="#5a8f5a", alpha=0.6)
            colours = scale.to_rgba(np.asarray(scores)[keep])
            for index, line in enumerate(gripper_lines(grasps[keep])):
                ax.plot(*line.T, color=colours[index // 2], lw=1.8)
            frame_view(ax, centre, half, 30, -60)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # many small panels: the cube's size is in the caption
                axis.set_ticklabels([])
                axis.label.set_visible(False)
            ax.set_title(f"{name}\n{title}" if row == 0 else title, fontsize=7)
    bar = fig.colorbar(scale, ax=axes, fraction=0.015, pad=0.02)
    bar.set_label("predicted grasp score (0-50)", fontsize=8)
    fig.savefig(path)
    plt.close(fig)
    return path


def frame_view(ax, centre: np.ndarray, half: float, elev: float, azim: float) -> None:
    """A 3-D axis on the cube of half-side `half` around `centre`, seen from (elev, azim), in metres."""
    ax.set_box_aspect((1, 1, 1))
    for axis, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        axis(c - half, c + half)
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.tick_params(labelsize=7)
    if elev > 80:  # from the top, the height axis collapses into one unreadable stack of labels
        ax.set_zticks([])
        ax.set_title("from above", fontsize=9)
    else:
        ax.set_zlabel("z (m)")
