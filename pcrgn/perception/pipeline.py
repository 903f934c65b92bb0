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


ROBOT_BODY_RADIUS = 0.36
"""How far (m) MOMA's own body reaches from the head camera's vertical axis (the base's centre
line): its folded arm 0.35 m, the base 0.3 m (studies/arm_views)."""
ROBOT_BODY_SHARE = 0.5
"""A head-frame detection whose cloud lies more than this share inside the robot's body is the
robot itself (the learned segmenter can take the folded arm for furniture or a drill) and never
enters the map."""


def robot_body_share(frame: Frame, points: np.ndarray, radius: float = ROBOT_BODY_RADIUS) -> float:
    """The share of a head frame's `points` inside the robot's body: within `radius` of the camera's
    vertical axis and below the camera (0 for other cameras, whose pose does not give the base's
    axis)."""
    if frame.camera != "head" or not len(points):
        return 0.0
    camera = frame.pose[:3, 3]
    inside = (np.hypot(points[:, 0] - camera[0], points[:, 1] - camera[1]) < radius) & (points[:, 2] < camera[2])
    return float(inside.mean())


class Perception:
    """Segment each frame, back-project each instance, keep its dominant cluster, fuse it; with
    `robot_radius`, the robot's own body never enters the map (`robot_body_share`)."""

    def __init__(
        self,
        segmenter: Segmenter,
        cluster: bool = True,
        max_depth: float = 4.0,
        min_points: int = 30,
        object_map: ObjectMap | None = None,
        robot_radius: float | None = None,
    ):
        """`max_depth`: ignore depth beyond this (m). `min_points`: drop instances with fewer
        points (after clustering) than this. `object_map`: the map to fill (a default one).
        `robot_radius`: drop head-frame detections mostly within this distance (m) of the base's
        axis, the robot's own body (MOMA: ROBOT_BODY_RADIUS; None, the free hand: none dropped)."""
        self.segmenter, self.cluster, self.robot_radius = segmenter, cluster, robot_radius
        self.max_depth, self.min_points = max_depth, min_points
        self.map = object_map or ObjectMap()

    def _robot_body(self, frame: Frame, points: np.ndarray) -> bool:
        """Whether `points` (one detection's) are mostly the robot's own body (`robot_radius`)."""
        return self.robot_radius is not None and robot_body_share(frame, points, self.robot_radius) > ROBOT_BODY_SHARE

    def observe(self, frame: Frame, time: float, detections: list[Detection] | None = None) -> list[ObservedObject]:
        """Fuse every instance detected in `frame` into the map; the objects updated, by key.

        `detections` are the segmenter's output for this frame when the caller already has it.
        """
        updated: dict[int, ObservedObject] = {}
        for detection in self.segmenter.detect(frame) if detections is None else detections:
            if detection.category in SKIPPED_CATEGORIES:
                continue
            points = masked_cloud(frame, detection.mask, self.max_depth)
            if len(points) < self.min_points or self._robot_body(frame, points):
                continue
            if self.cluster and detection.category not in UNCLUSTERED_CATEGORIES:
                # thinned to the map's voxel first, so big furniture clusters fast
                points = voxel_downsample(points, self.map.voxel)
                points = points[dominant_cluster(points, spacing=pixel_spacing(frame, detection.mask, self.max_depth))]
            obj = self.map.add(detection.category, points, time)
            updated[obj.key] = obj
        alive = {obj.key for obj in self.map.objects()}  # a later detection may merge an earlier one away
        return [updated[key] for key in sorted(updated) if key in alive]
