"""Training samples for the grasp network from the grasp dataset's pieces (docs/grasp_dataset.md).

One dataset folder holds every split's pieces (collected into the same DIR, so val and test
objects map onto the train prototypes' labels); a `GraspPieces` keeps those of one split's houses.
A sample is one piece's target cloud (the fused hand views, or, for a share of samples, the
head view alone) with its targets, all in the world's axes turned about z (augmentation):
- per point, the graspness of its label point (quality-graspness, eq. 3, with the scene's
  collisions; or GSNet's plain graspness, min-max normalised the same way, for the ablation);
- per seed (FPS among the points with graspness >= SEED_GRASPNESS), a score for each of the
  network's template views: the mean over angles and depths of the label point's scores (or the
  fraction of its valid grasps) at the prototype view the template maps onto under the object's
  pose and scale, normalised by the seed's best view;
- per seed, one view drawn among its best few, the frame of that prototype view turned by the
  pose (so the angle labels keep their meaning), and that view's score (/ 50, 0 where the scene
  collides) and width (scaled back onto the instance) for each angle and depth.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from pcrgn.geometry.transforms import rotation_z
from pcrgn.grasp.dataset import layout
from pcrgn.grasp.labels import cache
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.labels.score import min_max
from pcrgn.grasp.learned.model import SCORE_SCALE, WIDTH_SCALE, GraspNetConfig
from pcrgn.sim.splits import split_seeds

SEED_GRASPNESS = 0.1
"""Seeds are drawn among the points whose graspness target is at least this (GSNet's threshold)."""
TOP_VIEWS = 5
"""The crop head learns on one of each seed's best few label views, drawn per sample."""
LABEL_KINDS = ("quality", "plain")


POOL = 2
"""FPS picks the network's N points from a random subset of POOL x N (bounding its cost)."""


def fps(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of `count` points by farthest-point sampling from the point nearest the centroid
    (`labels.grid.farthest_points`' order, in float32 and in place: about 3 times faster)."""
    p = np.ascontiguousarray(points, dtype=np.float32)
    count = min(count, len(p))
    chosen = np.empty(count, dtype=np.int64)
    q = p - p.mean(axis=0)
    chosen[0] = int(np.argmin(np.einsum("ij,ij->i", q, q)))
    q = p - p[chosen[0]]
    distance = np.einsum("ij,ij->i", q, q)
    for k in range(1, count):
        chosen[k] = i = int(distance.argmax())
        np.subtract(p, p[i], out=q)
        np.minimum(distance, np.einsum("ij,ij->i", q, q), out=distance)
    return chosen


def input_points(points: np.ndarray, count: int, rng: np.random.Generator | None = None) -> np.ndarray:
    """Indices of `count` points of a cloud for the network: FPS (from a random POOL x count subset
    when the cloud is larger), repeated at random when the cloud is smaller."""
    rng = rng or np.random.default_rng(0)
    pool = np.arange(len(points))
    if len(pool) > POOL * count:
        pool = rng.choice(pool, POOL * count, replace=False)
    chosen = pool[fps(points[pool], count)]
    if len(chosen) < count:
        chosen = np.concatenate([chosen, rng.choice(chosen, count - len(chosen))])
    return chosen


SCENE_VOXEL = 0.005
"""m: in "scene" input the target and the scene are thinned to one point per voxel of this size,
the scene points' voxel in the data set, so that both have one density (an episode's scene
arrives at the camera's density: a quarter of a million points per hand view)."""


def _one_per_voxel(points: np.ndarray) -> np.ndarray:
    """Sorted indices of the first point in each SCENE_VOXEL cell."""
    _, first = np.unique(np.floor(points / SCENE_VOXEL).astype(np.int64), axis=0, return_index=True)
    return np.sort(first)


def network_input(
    target: np.ndarray, scene: np.ndarray, config: GraspNetConfig, rng: np.random.Generator
) -> np.ndarray:
    """Indices into [target; scene] of the network's N input points: FPS of the target's points
    (`input` "target", the paper's), or a uniform random sample of the target and scene points
    together at one density (`input` "scene", GSNet's sampling of the whole scene)."""
    if config.input == "target" or len(scene) == 0:
        return input_points(target, config.points, rng)
    pool = np.concatenate([_one_per_voxel(target), len(target) + _one_per_voxel(scene)])
    return rng.choice(pool, config.points, replace=len(pool) < config.points)


def prototype_views(grid: GraspGrid, rotation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(V,) the prototype grid view nearest each template view (world) for an instance at `rotation`,
    mapped by the instance -> prototype `scale`."""
    local = (grid.views @ rotation) * scale  # world view directions in the prototype's frame
    local /= np.linalg.norm(local, axis=1, keepdims=True)
    return np.argmax(local @ grid.views.T, axis=1)


@dataclass(frozen=True)
class ObjectGrid:
    """A prototype's grid scores and widths (float16: the dataset keeps many in memory)."""

    score: np.ndarray
    width: np.ndarray
    valid: np.ndarray
    """bool: collision-free with the object and force-closure at GSNet's mu (plain graspness)."""


@dataclass(frozen=True)
class PieceCloud:
    """A piece's network input and the labels to judge grasps on it by."""

    points: np.ndarray
    """(N, 3) float32 input points, centred, in the cloud's axes (the world's, turned about z)."""
    label_index: np.ndarray
    """(N,) their label points (-1: none)."""
    rotation: np.ndarray
    """(3, 3) the instance's rotation in the cloud's axes."""
    scale: np.ndarray
    """(3,) instance -> prototype scale."""
    labels: ObjectGrid
    collision: np.ndarray
    """(P, V, A, D) bool: the grid grasp collides with the scene."""
    graspness: np.ndarray
    """(P,) per label point graspness target (min-max normalised)."""


class GraspPieces:
    """The pieces of one split (or of given scene seeds) in a grasp dataset folder."""

    def __init__(
        self,
        root: Path,
        split: str | None = None,
        seeds: list[int] | None = None,
        label: str = "quality",
        cached_objects: int = 64,
    ):
        if label not in LABEL_KINDS:
            raise ValueError(f"unknown label kind {label!r}; known: {', '.join(LABEL_KINDS)}")
        self.root, self.label = Path(root), label
        wanted = set(split_seeds(split) if split else seeds or [])
        self.pieces = [p for p in layout.list_pieces(self.root) if int(p.parent.name.split("_")[1]) in wanted]
        if not self.pieces:
            raise ValueError(f"no finished pieces of {split or seeds} in {self.root}; run `pcrgn grasp collect` first")
        first = cache.stored_meta(self.root / layout.piece_meta(self.pieces[0])["label_file"])
        if first is None:
            raise ValueError(f"{self.pieces[0]}'s label file is missing or unreadable in {self.root}")
        self.settings = LabelSettings.from_json(first["settings"])
        self.grid = GraspGrid(self.settings)
        self._objects: OrderedDict[str, ObjectGrid] = OrderedDict()
        self._cached_objects = cached_objects

    def __len__(self) -> int:
        return len(self.pieces)

    def network_grid(self) -> dict:
        """The grid fields of a GraspNetConfig matching these labels."""
        return {"views": self.settings.views, "angles": self.settings.angles, "depths": tuple(self.settings.depths)}

    def object_grid(self, label_file: str) -> ObjectGrid:
        if label_file not in self._objects:
            labels = cache.load(self.root / label_file)
            valid = ~labels.collision & (np.nan_to_num(labels.s_fc, nan=2.0) <= self.settings.fc_threshold)
            self._objects[label_file] = ObjectGrid(
                labels.score.astype(np.float16), labels.width.astype(np.float16), valid
            )
            if len(self._objects) > self._cached_objects:
                self._objects.popitem(last=False)
        self._objects.move_to_end(label_file)
        return self._objects[label_file]

    def cloud(
        self, index: int, config: GraspNetConfig, rng: np.random.Generator, head: bool, augment: bool
    ) -> PieceCloud:
        """Piece `index`'s network input (hand views fused, or the head view) and its labels."""
        piece = layout.load_piece(self.pieces[index])
        meta = piece.meta
        collision, _ = layout.load_collision(self.root / meta["collision_file"])
        turn = rotation_z(rng.uniform(0, 2 * np.pi)) if augment else np.eye(3)
        head = head and len(piece["head_points"]) >= 20
        target = piece["head_points"] if head else piece["points"]
        scene = piece["head_scene_points"] if head else piece["scene_points"]
        index = piece["head_label_index"] if head else piece["label_index"]
        per_label = piece["label_quality_graspness_scene" if self.label == "quality" else "label_graspness_scene"]
        chosen = network_input(target, scene, config, rng)
        points = np.concatenate([target, scene])[chosen]
        label_index = np.where(chosen < len(target), index[np.minimum(chosen, len(target) - 1)], -1)
        return PieceCloud(
            points=((points - points.mean(axis=0)) @ turn.T).astype(np.float32),
            label_index=label_index.astype(np.int32),
            rotation=turn @ piece["object_pose"][:3, :3],
            scale=piece["scale"],
            labels=self.object_grid(meta["label_file"]),
            collision=collision,
            graspness=min_max(per_label),
        )

    def sample(
        self, index: int, config: GraspNetConfig, rng: np.random.Generator, head_share: float = 0.0
    ) -> dict[str, np.ndarray]:
        """Training sample `index`, turned at random about z (see the module docstring), as numpy arrays."""
        cloud = self.cloud(index, config, rng, head=rng.random() < head_share, augment=True)
        index, labels, scale = cloud.label_index, cloud.labels, cloud.scale
        graspness = np.where(index >= 0, cloud.graspness[np.maximum(index, 0)], 0.0)
        candidates = np.flatnonzero((index >= 0) & (graspness >= SEED_GRASPNESS))
        if len(candidates) == 0:
            candidates = np.flatnonzero(index >= 0) if (index >= 0).any() else np.arange(len(index))
        seeds = candidates[fps(cloud.points[candidates], config.seeds)]
        if len(seeds) < config.seeds:
            seeds = np.concatenate([seeds, rng.choice(seeds, config.seeds - len(seeds))])
        labelled = index[seeds] >= 0
        points_of = np.maximum(index[seeds], 0)
        free = ~cloud.collision[points_of]  # (M, V, A, D) clear of the scene
        scores = labels.score[points_of].astype(np.float32) * free / SCORE_SCALE
        per_view = scores if self.label == "quality" else (labels.valid[points_of] & free).astype(np.float32)
        mapping = prototype_views(self.grid, cloud.rotation, scale)  # template view -> prototype view
        view_target = per_view.mean(axis=(2, 3))[:, mapping] * labelled[:, None]
        view_target /= np.maximum(view_target.max(axis=1, keepdims=True), 1e-6)

        top = np.argsort(-view_target, axis=1, kind="stable")[:, :TOP_VIEWS]
        template = top[np.arange(len(seeds)), rng.integers(0, TOP_VIEWS, len(seeds))]
        proto_view = mapping[template]
        frames = np.einsum("ij,mjk->mik", cloud.rotation, self.grid.frames[proto_view])
        rows = np.arange(len(seeds))
        crop_score = scores[rows, proto_view] * labelled[:, None, None]
        closing = self.grid.rotations[proto_view][:, :, :, 1]  # (M, A, 3) prototype closing axes
        stretch = np.linalg.norm(closing / scale, axis=-1)[:, :, None]  # prototype -> instance length
        crop_width = labels.width[points_of, proto_view].astype(np.float32) * stretch / WIDTH_SCALE
        return {
            "points": cloud.points,
            "graspness": graspness.astype(np.float32),
            "seeds": seeds.astype(np.int64),
            "view_target": view_target.astype(np.float32),
            "frames": frames.astype(np.float32),
            "crop_score": crop_score.astype(np.float32),
            "crop_width": crop_width.astype(np.float32),
        }


def collate(samples: list[dict[str, np.ndarray]]) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(np.stack([s[k] for s in samples])) for k in samples[0]}
