"""`pcrgn grasp show`: a picture of one piece, its cloud coloured by quality-graspness and labelled grasps."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.dataset import layout
from pcrgn.grasp.dataset.transfer import LabelledModel, placed_grasps
from pcrgn.grasp.labels import cache
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.labels.sharing import Assignment
from pcrgn.viz.grasps import draw_grippers, draw_points, in_cube, oblique_and_top, view_cube


def piece_grasps(root: Path, piece: layout.Piece, count: int, rng: np.random.Generator):
    """A sample of the piece's labelled grasps (scoring above 0, free of the scene) at the label
    points its cloud observes, spread over the score range; (GraspSet, scores)."""
    meta = piece.meta
    labels = cache.load(Path(root) / meta["label_file"])
    collision, _ = layout.load_collision(Path(root) / meta["collision_file"])
    settings = LabelSettings.from_json(labels.meta["settings"])
    model = LabelledModel(labels, labels.points, GraspGrid(settings))
    seen = np.zeros(len(labels.points), dtype=bool)
    seen[piece["label_index"][piece["label_index"] >= 0]] = True
    good = (labels.score > 0) & ~collision & seen[:, None, None, None]
    at = np.argwhere(good)
    if len(at) == 0:
        return None, np.zeros(0)
    order = np.argsort(labels.score[tuple(at.T)], kind="stable")
    pick = order[np.unique(np.linspace(0, len(order) - 1, min(count, len(order))).round().astype(int))]
    i, v, a, d = at[pick].T
    pose = piece["object_pose"]
    assignment = Assignment(meta["category"], meta["seed"], meta["prototype"], tuple(piece["scale"]))
    grasps = placed_grasps(model, assignment, pose[:3, :3], pose[:3, 3], i, v, a, d)
    return grasps, labels.score[i, v, a, d]


def save_piece_view(root: Path, directory: Path, out: Path, count: int = 30, seed: int = 0) -> Path:
    """Two views (oblique, from above): the target cloud coloured by its quality-graspness (grey:
    no label), the scene around it, and `count` labelled grasps coloured by score (red 50, blue 0)."""
    piece = layout.load_piece(directory)
    points, quality = piece["points"], piece["quality_graspness_scene"]
    grasps, scores = piece_grasps(root, piece, count, np.random.default_rng(seed))
    grasps = GraspSet([]) if grasps is None else grasps
    centre, half = view_cube(points, grasps)
    near = in_cube(piece["scene_points"], centre, half)
    fig = plt.figure(figsize=(12, 5.4), dpi=120, layout="constrained")
    colours = plt.get_cmap("coolwarm")(np.clip(scores / 50.0, 0, 1))
    labelled = np.isfinite(quality)
    step = max(1, len(points) // 5000)
    for ax in oblique_and_top(fig, centre, half):
        draw_points(ax, near[:: max(1, len(near) // 3000)], s=0.3, c="#bbbbbb", alpha=0.35)
        draw_points(ax, points[~labelled][::step], s=1, c="#888888")
        quality_style = {"c": quality[labelled][::step], "cmap": "viridis", "vmin": 0, "vmax": 1}
        shown = draw_points(ax, points[labelled][::step], s=2, **quality_style)
        draw_grippers(ax, grasps, colours)
    fig.colorbar(shown, ax=fig.axes, shrink=0.6, label="quality-graspness (eq. 3, with scene collisions)")
    meta = piece.meta
    fig.suptitle(
        f"scene {meta['scene_seed']} object {meta['object_index']} ({meta['category']}) piece {meta['piece']}: "
        f"{len(points)} points, {np.mean(labelled):.0%} labelled; {len(grasps)} labelled "
        "grasps (red: score 50, blue: 0)",
        fontsize=10,
    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
