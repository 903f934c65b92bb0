"""The perception module (paper, Section 4.1): masks -> clouds -> clustering -> object map."""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.frame import Frame
from pcrgn.geometry.pointcloud import voxel_downsample
from pcrgn.perception.clouds import masked_cloud
from pcrgn.perception.clustering import dominant_cluster
from pcrgn.perception.object_map import ObjectMap, ObservedObject
from pcrgn.perception.segmenter import Detection, Segmenter
from pcrgn.sim.assets.furniture import FURNITURE_CATEGORIES

SKIPPED_CATEGORIES = frozenset({"wall"})
"""Detections of these categories never enter the map."""


def pixel_spacing(frame: Frame, mask: np.ndarray, max_depth: float) -> float | None:
    """The pixel footprint (m) at the mask's median valid depth, or None without valid depth."""
    depth = frame.depth[mask & np.isfinite(frame.depth) & (frame.depth < max_depth)]
    return float(np.median(depth)) / frame.intrinsics.fx if len(depth) else None


UNCLUSTERED_CATEGORIES = frozenset(FURNITURE_CATEGORIES)
"""Furniture is fused whole: clustering splits large, grazing-angle surfaces into fragments,
and the edge bleed it removes matters for the small objects that are grasped."""


class Perception:
    """Segment each frame, back-project each instance, keep its dominant cluster, fuse it."""

    def __init__(
        self,
        segmenter: Segmenter,
        cluster: bool = True,
        max_depth: float = 4.0,
        min_points: int = 30,
        object_map: ObjectMap | None = None,
    ):
        """`max_depth`: ignore depth beyond this (m). `min_points`: drop instances with fewer
        points (after clustering) than this. `object_map`: the map to fill (a default one)."""
        self.segmenter, self.cluster = segmenter, cluster
        self.max_depth, self.min_points = max_depth, min_points
        self.map = object_map or ObjectMap()

    def observe(self, frame: Frame, time: float, detections: list[Detection] | None = None) -> list[ObservedObject]:
        """Fuse every instance detected in `frame` into the map; the objects updated, by key.

        `detections` are the segmenter's output for this frame when the caller already has it.
        """
        updated: dict[int, ObservedObject] = {}
        for detection in self.segmenter.detect(frame) if detections is None else detections:
            if detection.category in SKIPPED_CATEGORIES:
                continue
            points = masked_cloud(frame, detection.mask, self.max_depth)
            if len(points) < self.min_points:
                continue
            if self.cluster and detection.category not in UNCLUSTERED_CATEGORIES:
                # thinned to the map's voxel first, so big furniture clusters fast
                points = voxel_downsample(points, self.map.voxel)
                points = points[dominant_cluster(points, spacing=pixel_spacing(frame, detection.mask, self.max_depth))]
            obj = self.map.add(detection.category, points, time)
            updated[obj.key] = obj
        alive = {obj.key for obj in self.map.objects()}  # a later detection may merge an earlier one away
        return [updated[key] for key in sorted(updated) if key in alive]
