"""The object map: every object seen so far, its cloud fused over views.

Association is geometric only (category, centroid distance and cloud overlap), never by the
simulator's instance id, so a learned segmenter without ids feeds the map the same way. The
overlap test is what keeps big furniture whole: the partial views of a 1.5 m table seen from
its two ends have centroids far apart but share part of the top.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.geometry.pointcloud import voxel_downsample


@dataclass
class ObservedObject:
    """One object of the map."""

    key: int
    """Stable track id within the map (the lowest key survives a merge)."""
    category: str
    points: np.ndarray
    """(N, 3) world points fused over views, voxel-downsampled and capped."""
    last_seen: float
    """Episode time of the last view (s)."""
    views: int
    """How many observations were fused into it."""
    _tree: cKDTree | None = field(default=None, repr=False, compare=False)

    @property
    def centroid(self) -> np.ndarray:
        """The mean of the fused points."""
        return self.points.mean(axis=0)

    @property
    def tree(self) -> cKDTree:
        """A KD-tree of `points`, built on first use after each update."""
        if self._tree is None:
            self._tree = cKDTree(self.points)
        return self._tree


class ObjectMap:
    """Fused objects across frames, associated by category and geometry."""

    def __init__(
        self,
        voxel: float = 0.005,
        merge_distance: float = 0.15,
        overlap_radius: float = 0.025,
        min_overlap: float = 0.2,
        max_points: int = 20_000,
        seed: int = 0,
    ):
        """`merge_distance`: centroids this close (m) are one object. `overlap_radius`,
        `min_overlap`: or when this fraction of either cloud lies within the radius of the
        other. `max_points`: fused clouds are randomly thinned to this size (seeded)."""
        if voxel <= 0 or merge_distance < 0 or overlap_radius <= 0 or not 0 < min_overlap <= 1 or max_points < 1:
            raise ValueError(
                "ObjectMap needs voxel > 0, merge_distance >= 0, overlap_radius > 0, "
                f"0 < min_overlap <= 1, max_points >= 1; got {voxel}, {merge_distance}, "
                f"{overlap_radius}, {min_overlap}, {max_points}"
            )
        self.voxel, self.merge_distance = voxel, merge_distance
        self.overlap_radius, self.min_overlap, self.max_points = overlap_radius, min_overlap, max_points
        self._rng = np.random.default_rng(seed)
        self._objects: dict[int, ObservedObject] = {}
        self._next_key = 0

    def add(self, category: str, points: np.ndarray, time: float) -> ObservedObject:
        """Fuse one observation into the object it matches (merging every object it bridges),
        or start a new one; returns the updated object."""
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise ValueError(f"points must be a non-empty (N, 3) array, got shape {points.shape}")
        points = voxel_downsample(points, self.voxel)
        matches = [obj for obj in self.objects(category) if self._matches(obj, points)]
        if not matches:
            obj = ObservedObject(self._next_key, category, self._cap(points), float(time), 1)
            self._objects[obj.key] = obj
            self._next_key += 1
            return obj
        target, others = matches[0], matches[1:]
        fused = np.concatenate([target.points, points, *(o.points for o in others)])
        target.points = self._cap(voxel_downsample(fused, self.voxel))
        target._tree = None
        target.views += 1 + sum(o.views for o in others)
        target.last_seen = max(float(time), target.last_seen)
        for other in others:
            del self._objects[other.key]
        return target

    def objects(self, category: str | None = None) -> list[ObservedObject]:
        """The map's objects (of `category`, where given), by key."""
        return [o for _, o in sorted(self._objects.items()) if category is None or o.category == category]

    def nearest(self, category: str, point: np.ndarray, within: float | None = None) -> ObservedObject | None:
        """The object of `category` whose centroid is nearest `point` (2-D for an (x, y) point,
        else 3-D), or None when there is none (within `within` m, where given)."""
        point = np.asarray(point, dtype=float).ravel()
        if len(point) not in (2, 3):
            raise ValueError(f"point must be (x, y) or (x, y, z), got {point.tolist()}")
        best, best_distance = None, np.inf
        for obj in self.objects(category):
            distance = float(np.linalg.norm(obj.centroid[: len(point)] - point))
            if distance < best_distance:
                best, best_distance = obj, distance
        return best if within is None or best_distance <= within else None

    def __len__(self) -> int:
        return len(self._objects)

    def _matches(self, obj: ObservedObject, points: np.ndarray) -> bool:
        """Centroids within merge_distance, or clouds overlapping by min_overlap of either."""
        if np.linalg.norm(obj.centroid - points.mean(axis=0)) <= self.merge_distance:
            return True
        r = self.overlap_radius
        if np.any(points.min(axis=0) > obj.points.max(axis=0) + r) or np.any(
            points.max(axis=0) < obj.points.min(axis=0) - r
        ):
            return False
        near_new = np.isfinite(obj.tree.query(points, distance_upper_bound=r)[0]).mean()
        if near_new >= self.min_overlap:
            return True
        near_old = np.isfinite(cKDTree(points).query(obj.points, distance_upper_bound=r)[0]).mean()
        return bool(near_old >= self.min_overlap)

    def _cap(self, points: np.ndarray) -> np.ndarray:
        if len(points) <= self.max_points:
            return points
        return points[np.sort(self._rng.choice(len(points), self.max_points, replace=False))]
