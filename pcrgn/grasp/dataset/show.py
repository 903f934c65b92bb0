"""`pcrgn grasp show`: a picture of one piece, its cloud coloured by quality-graspness and labelled grasps."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pcrgn.grasp.dataset import layout
from pcrgn.grasp.dataset.transfer import LabelledModel, placed_grasps
from pcrgn.grasp.labels import cache
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.labels.sharing import Assignment
from pcrgn.viz.grasps import frame_view, gripper_lines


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
    scene = piece["scene_points"]
    centre = points.mean(axis=0)
    half = float(np.ptp(points, axis=0).max()) / 2 + 0.07
    fig = plt.figure(figsize=(12, 5.4), dpi=120)
    colours = plt.get_cmap("coolwarm")(np.clip(scores / 50.0, 0, 1))
    labelled = np.isfinite(quality)
    for k, (elev, azim) in enumerate(((28, -60), (89, -90))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        near = scene[np.all(np.abs(scene - centre) < half, axis=1)]
        ax.scatter(*near[:: max(1, len(near) // 3000)].T, s=0.3, c="#bbbbbb", alpha=0.35)
        step = max(1, len(points) // 5000)
        grey = points[~labelled][::step]
        ax.scatter(*grey.T, s=1, c="#888888")
        shown = ax.scatter(
            *points[labelled][::step].T, s=2, c=quality[labelled][::step], cmap="viridis", vmin=0, vmax=1
        )
        if grasps is not None:
            for index, line in enumerate(gripper_lines(grasps)):
                ax.plot(*line.T, color=colours[index // 2], lw=1.6)
        frame_view(ax, centre, half, elev, azim)
    fig.colorbar(shown, ax=fig.axes, shrink=0.6, label="quality-graspness (eq. 3, with scene collisions)")
    meta = piece.meta
    fig.suptitle(
        f"scene {meta['scene_seed']} object {meta['object_index']} ({meta['category']}) piece {meta['piece']}: "
        f"{len(points)} points, {np.mean(labelled):.0%} labelled; {0 if grasps is None else len(grasps)} labelled "
        "grasps (red: score 50, blue: 0)",
        fontsize=10,
    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
