"""A picture of a target's cloud with grasps drawn as gripper outlines."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.gripper import FINGER_LENGTH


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
    path: Path,
    target: np.ndarray,
    grasps: GraspSet,
    scores: np.ndarray | None = None,
    scene: np.ndarray | None = None,
    title: str = "target cloud and grasps",
) -> Path:
    """Two views (oblique and top) of the target cloud, its surroundings and the grasps."""
    fig = plt.figure(figsize=(11, 5), dpi=120)
    centre = target.mean(axis=0)
    half = float(np.ptp(target, axis=0).max()) / 2 + 0.06
    colours = plt.get_cmap("coolwarm")(
        np.clip((scores if scores is not None else np.full(len(grasps), 50.0)) / 50, 0, 1)
    )
    for k, (elev, azim) in enumerate(((25, -60), (89, -90))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        if scene is not None and len(scene):
            near = scene[np.all(np.abs(scene - centre) < half, axis=1)]
            near = near[:: max(1, len(near) // 3000)]
            ax.scatter(*near.T, s=0.3, c="#bbbbbb", alpha=0.3)
        shown = target[:: max(1, len(target) // 4000)]
        ax.scatter(*shown.T, s=1, c=shown[:, 2], cmap="viridis")
        for index, line in enumerate(gripper_lines(grasps)):
            ax.plot(*line.T, color=colours[index // 2], lw=2)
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
    fig.suptitle(title + " (red: high predicted score)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
