"""From the grasp network's outputs to ranked 6-DoF grasps (GraspNet rows), and back to the labels.

At inference the seeds are FPS among the points whose predicted graspness is at least
SEED_GRASPNESS (all points when too few pass), each seed takes its best-scored template view, the
crop head is read in that view's frame, and every (angle, depth) becomes a grasp at the seed with
the predicted score (x 50) and width (x 0.1 m, clipped to 1-10 cm). `label_scores` looks a
decoded grasp up in the labels, so validation measures what the grasps would score.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.learned.data import SEED_GRASPNESS, PieceCloud, fps
from pcrgn.grasp.learned.model import SCORE_SCALE, WIDTH_SCALE, GraspNetwork

MIN_WIDTH, MAX_WIDTH = 0.01, 0.1
"""m: predicted widths are clipped to the labels' least (the 1 cm margin) and the gripper's opening."""


@dataclass(frozen=True)
class Decoded:
    """Grasps of one cloud, best first, with where each came from."""

    grasps: GraspSet
    scores: np.ndarray
    """(K,) predicted scores, 0..50."""
    seed: np.ndarray
    """(K,) the input point each grasp is at."""
    view: np.ndarray
    angle: np.ndarray
    depth: np.ndarray
    """(K,) template view, angle and depth indices."""


def network_grid(network: GraspNetwork) -> GraspGrid:
    """The template grid the network predicts over."""
    c = network.config
    return GraspGrid(LabelSettings(views=c.views, angles=c.angles, depths=c.depths))


def pick_seeds(points: np.ndarray, graspness: np.ndarray, count: int) -> np.ndarray:
    """FPS among the graspable points (predicted graspness >= SEED_GRASPNESS; the best `count` when fewer pass)."""
    candidates = np.flatnonzero(graspness >= SEED_GRASPNESS)
    if len(candidates) < count:
        candidates = np.argsort(-graspness, kind="stable")[:count]
    return candidates[fps(points[candidates], count)]


@torch.no_grad()
def decode(network: GraspNetwork, points: np.ndarray, grid: GraspGrid | None = None, per_seed: int = 4) -> Decoded:
    """The network's grasps for one centred cloud (N, 3): the `per_seed` best (angle, depth) per seed."""
    grid = grid or network_grid(network)
    cloud = torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32)).unsqueeze(0)
    features, graspness = network(cloud)
    seeds = pick_seeds(points, graspness[0].numpy(), network.config.seeds)
    seed_tensor = torch.from_numpy(seeds).unsqueeze(0)
    view = network.views(features, seed_tensor)[0].argmax(dim=1).numpy()
    frames = torch.from_numpy(grid.frames[view].astype(np.float32)).unsqueeze(0)
    scores, widths = (t[0].numpy() for t in network.grasps(cloud, features, seed_tensor, frames))
    flat = scores.reshape(len(seeds), -1)
    top = np.argsort(-flat, axis=1, kind="stable")[:, :per_seed]
    row = np.repeat(np.arange(len(seeds)), top.shape[1])
    angle, depth = np.unravel_index(top.ravel(), scores.shape[1:])
    predicted = np.clip(scores[row, angle, depth], 0.0, 1.0) * SCORE_SCALE
    order = np.argsort(-predicted, kind="stable")
    row, angle, depth, predicted = row[order], angle[order], depth[order], predicted[order]
    grasps = GraspSet.from_poses(
        grid.rotations[view[row], angle],
        points[seeds[row]],
        np.clip(widths[row, angle, depth] * WIDTH_SCALE, MIN_WIDTH, MAX_WIDTH),
        grid.depths[depth],
        heights=grid.settings.height,
    )
    return Decoded(grasps, predicted, seeds[row], view[row], angle, depth)


def label_scores(decoded: Decoded, cloud: PieceCloud, grid: GraspGrid) -> np.ndarray:
    """(K,) what each decoded grasp on `cloud` scores by its labels (0..50; 0 without a label): the
    grid grasp at its seed's label point nearest in approach and closing axis, in the prototype's frame."""
    local = np.einsum("ji,kjl->kil", cloud.rotation, decoded.grasps.rotations)  # instance frame
    approach = local[:, :, 0] * cloud.scale
    approach /= np.linalg.norm(approach, axis=1, keepdims=True)
    view = np.argmax(approach @ -grid.views.T, axis=1)  # the grid's approach is -view
    closing = local[:, :, 1] * cloud.scale
    closing /= np.linalg.norm(closing, axis=1, keepdims=True)
    angle = np.argmax(np.abs(np.einsum("kj,kaj->ka", closing, grid.rotations[view][:, :, :, 1])), axis=1)
    depth = np.argmin(np.abs(decoded.grasps.depths[:, None] - grid.depths[None]), axis=1)
    point = cloud.label_index[decoded.seed]
    p = np.maximum(point, 0)
    values = cloud.labels.score[p, view, angle, depth].astype(np.float32) * ~cloud.collision[p, view, angle, depth]
    return np.where(point >= 0, values, 0.0)
