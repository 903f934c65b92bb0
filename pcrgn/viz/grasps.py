"""Pictures of a target's cloud with distinct grasps drawn as grippers, coloured by score.

A gripper is drawn as GraspNet draws it (graspnetAPI's `plot_gripper_pro_max`): two fingers, the
base plate behind them and a tail along the approach, each a box, in the rules' dimensions
(docs/rules.md, "The gripper"). A detector's best grasps are often near-copies of one pose, which
draw as one gripper; a picture keeps only grasps that differ by position or orientation
(non-maximum suppression) and colours them on the rules' score scale (0-50), shown in a labelled
colour bar. Each view is framed on a cube that holds both the cloud and every gripper drawn.
"""

from __future__ import annotations

from pathlib import Path
from typing import BinaryIO

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.collections import PolyCollection
from matplotlib.colors import Normalize
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from pcrgn.geometry.grasp_quality import GripperModel
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.gripper import box_corners

SCORE_MAP = "coolwarm"
MAX_SCORE = 50.0
"""A grasp's score on the rules' scale (docs/rules.md): 0 to 50."""
FLIP = np.diag([1.0, -1.0, -1.0])
"""A half turn about the approach axis: the parallel gripper is the same grasp after it."""
GRIPPER = GripperModel()
"""The rules' gripper: its fingers' length and width (the width is also the base plate's depth)."""
TAIL_LENGTH = 0.04
"""The tail behind the base plate, along the approach, as long as GraspNet draws it (m)."""
BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))
"""The six faces of a box, each as four of its `box_corners` in order round the face."""
GRIPPER_ALPHA = 0.7
"""Grippers are a little translucent, so the grippers behind them show through."""
GRIPPER_LAYER, TARGET_LAYER = 2, 3
"""Drawing order: the target over the grippers, so the grasped thing always shows, and both over
the scene."""
MARGIN = 0.01
"""Room between the outermost point or gripper and the edge of a view (m)."""
CONTEXT = 0.1
"""How far beyond the target a detector grid's panel shows its surroundings (m)."""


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


def gripper_boxes(grasps: GraspSet) -> np.ndarray:
    """(N, 4, 8, 3) world corners of each grasp's boxes: its two fingers, the base plate behind
    them (as deep as a finger is wide, spanning both) and the tail behind that, on the approach."""
    if len(grasps) == 0:
        return np.zeros((0, 4, 8, 3))
    length, finger = GRIPPER.finger_length, GRIPPER.finger_width
    local = []
    for width, height, depth in zip(grasps.widths, grasps.heights, grasps.depths):
        back, half, h = depth - length, width / 2, height / 2
        local.append(
            [
                box_corners(back, depth, half, half + finger, -h, h),
                box_corners(back, depth, -half - finger, -half, -h, h),
                box_corners(back - finger, back, -half - finger, half + finger, -h, h),
                box_corners(back - finger - TAIL_LENGTH, back - finger, -finger / 2, finger / 2, -h, h),
            ]
        )
    world = np.einsum("nij,nbkj->nbki", grasps.rotations, np.array(local))
    return world + grasps.translations[:, None, None, :]


def draw_grippers(ax: plt.Axes, grasps: GraspSet, colours: np.ndarray) -> None:
    """Each grasp's gripper as boxes in its colour (`colours`, RGBA per grasp): in 3-D on a 3-D
    axes, seen from above on a 2-D one (x right, y up; a higher face drawn over a lower one)."""
    if len(grasps) == 0:
        return
    faces = gripper_boxes(grasps)[:, :, BOX_FACES].reshape(-1, 4, 3)
    face_colours = np.repeat(np.asarray(colours), len(faces) // len(grasps), axis=0)
    face_colours[:, 3] = GRIPPER_ALPHA
    style = {"edgecolors": "black", "linewidths": 0.3, "zorder": GRIPPER_LAYER}
    if ax.name == "3d":
        ax.add_collection3d(Poly3DCollection(faces, facecolors=face_colours, **style))
        return
    order = np.argsort(faces[:, :, 2].mean(axis=1), kind="stable")
    ax.add_collection(PolyCollection(faces[order, :, :2], facecolors=face_colours[order], **style))


def draw_points(ax: plt.Axes, points: np.ndarray, **style):
    """Scatter (N, 3) points: in 3-D on a 3-D axes, their x and y on a 2-D one (seen from above)."""
    return ax.scatter(*(points.T if ax.name == "3d" else points[:, :2].T), **style)


def view_cube(points: np.ndarray, grasps: GraspSet, margin: float = MARGIN) -> tuple[np.ndarray, float]:
    """(centre, half side) of the smallest cube that holds `points` and every grasp's gripper
    with `margin` to spare."""
    held = np.concatenate([np.asarray(points, dtype=float).reshape(-1, 3), gripper_boxes(grasps).reshape(-1, 3)])
    low, high = held.min(axis=0), held.max(axis=0)
    return (low + high) / 2, float((high - low).max()) / 2 + margin


def in_cube(points: np.ndarray, centre: np.ndarray, half: float) -> np.ndarray:
    """The points inside the cube of half side `half` around `centre`."""
    return points[np.all(np.abs(points - centre) < half, axis=1)] if len(points) else points


def oblique_and_top(fig: plt.Figure, centre: np.ndarray, half: float) -> tuple[plt.Axes, plt.Axes]:
    """A grasp picture's two panels framed on one cube: an oblique 3-D view, and the view from
    above as a flat map (x right, y up), where labels sit as on any 2-D plot."""
    oblique = fig.add_subplot(1, 2, 1, projection="3d")
    frame_view(oblique, centre, half, 25, -60)
    top = fig.add_subplot(1, 2, 2)
    top.set_xlim(centre[0] - half, centre[0] + half)
    top.set_ylim(centre[1] - half, centre[1] + half)
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.tick_params(labelsize=7)
    top.set_title("from above", fontsize=9)
    return oblique, top


def grasp_figure(
    target: np.ndarray,
    grasps: GraspSet,
    scores: np.ndarray | None = None,
    scene: np.ndarray | None = None,
    title: str = "target cloud and grasps",
    count: int = 5,
    dpi: int = 120,
) -> plt.Figure:
    """Two views (oblique and from above) of the target cloud, its surroundings and up to `count`
    distinct grasps (all drawn in the top colour when there are no scores)."""
    scores = np.full(len(grasps), MAX_SCORE) if scores is None else np.asarray(scores, dtype=float)
    keep = distinct_grasps(grasps, scores, count)
    grasps, scores = grasps[keep], scores[keep]
    scale = ScalarMappable(Normalize(0.0, MAX_SCORE), SCORE_MAP)
    fig = plt.figure(figsize=(12, 5), dpi=dpi, layout="constrained")
    centre, half = view_cube(target, grasps)
    near = in_cube(np.zeros((0, 3)) if scene is None else scene, centre, half)
    axes = oblique_and_top(fig, centre, half)
    for ax in axes:
        if len(near):
            draw_points(ax, near[:: max(1, len(near) // 3000)], s=0.3, c="#bbbbbb", alpha=0.3)
        draw_points(ax, target[:: max(1, len(target) // 4000)], s=1, c="#5a8f5a", alpha=0.6, zorder=TARGET_LAYER)
        draw_grippers(ax, grasps, scale.to_rgba(scores))
    fig.suptitle(f"{title} ({len(grasps)} distinct by pose)")
    bar = fig.colorbar(scale, ax=axes, fraction=0.025, pad=0.04)
    bar.set_label("predicted grasp score (the rules' 0-50 scale)", fontsize=8)
    bar.ax.tick_params(labelsize=7)
    return fig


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
    """Write `grasp_figure` as a PNG to `path`."""
    fig = grasp_figure(target, grasps, scores, scene, title, count, dpi)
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
    each panel the target among its surroundings (`CONTEXT` beyond it on each side, and as far as
    the row's grippers reach) with the detector's `count` best distinct grasps coloured by
    predicted score (red high, blue low); `results[name][row]` is (grasps, scores)."""
    names = list(results)
    fig = plt.figure(figsize=(3.6 * len(names) + 0.8, 3.4 * len(pieces)), dpi=dpi)
    scale = ScalarMappable(Normalize(0.0, MAX_SCORE), SCORE_MAP)
    axes = []
    for row, (title, target, scene) in enumerate(pieces):
        drawn = {}
        for name in names:
            grasps, scores = results[name][row]
            keep = distinct_grasps(grasps, scores, count) if len(grasps) else np.zeros(0, dtype=int)
            drawn[name] = (grasps[keep], np.asarray(scores)[keep])
        surroundings = np.stack([target.min(axis=0) - CONTEXT, target.max(axis=0) + CONTEXT])
        every_grasp = GraspSet(np.concatenate([grasps.array for grasps, _ in drawn.values()]))
        centre, half = view_cube(surroundings, every_grasp)
        near = in_cube(scene, centre, half)
        near = near[:: max(1, len(near) // 2000)]
        shown = target[:: max(1, len(target) // 2500)]
        for column, name in enumerate(names):
            ax = fig.add_subplot(len(pieces), len(names), row * len(names) + column + 1, projection="3d")
            axes.append(ax)
            if len(near):
                draw_points(ax, near, s=1.0, c="#8a8a8a", alpha=0.5)
            draw_points(ax, shown, s=0.8, c="#5a8f5a", alpha=0.6, zorder=TARGET_LAYER)
            grasps, scores = drawn[name]
            draw_grippers(ax, grasps, scale.to_rgba(scores))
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


def frame_view(ax: plt.Axes, centre: np.ndarray, half: float, elev: float, azim: float) -> None:
    """A 3-D axes on the cube of half side `half` around `centre`, seen from (elev, azim), in metres;
    its artists drawn in their `zorder`, not by depth."""
    ax.set_box_aspect((1, 1, 1))
    ax.computed_zorder = False
    for axis, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        axis(c - half, c + half)
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.tick_params(labelsize=7)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # more ticks crowd their labels into one another
        axis.set_major_locator(MaxNLocator(4))
