"""GraspNet's grasp grid on an object model: label points, approach views, in-plane angles, depths, widths.

At each label point p (a point of the dense model) the grid holds V x A x D grasps: V approach
views evenly on the sphere (graspnetAPI's `generate_views`, a Fibonacci lattice), A in-plane
angles k * pi / A and D depths. The grasp of (p, v, a, d) has its grasp point at p, its approach
along -view[v] (the gripper comes from the view point towards p), its rotation graspnetAPI's
`batch_viewpoint_params_to_matrix(-view, angle)` (closing axis the view frame's y axis turned by
the angle about the approach) and depth d. Its width is where the jaws meet the model: twice the
largest |y| of the model inside the jaws' slab (the fingers' footprint in approach and height,
x in [d - finger_length, d + line_radius], |z| <= height / 2, out to the outer face of a finger at
full opening), plus `width_margin`, capped at the gripper's opening; the full opening where the
slab holds no model point. The slab is measured on the model voxel-downsampled at `width_voxel`
and on the collision detector's own 1 cm points, so that the fingers start clear of both.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.geometry.grasp_quality import LINE_RADIUS, GripperModel
from pcrgn.geometry.grasps import DEFAULT_HEIGHT, GraspSet
from pcrgn.geometry.pointcloud import voxel_downsample

GSNET_VIEWS = 300
GSNET_ANGLES = 12
GSNET_DEPTHS = (0.01, 0.02, 0.03, 0.04)


@dataclass(frozen=True)
class LabelSettings:
    """Everything that decides an object's labels besides its model and the metric's code."""

    views: int = GSNET_VIEWS
    """Approach views on the sphere (V)."""
    angles: int = GSNET_ANGLES
    """In-plane angles k * pi / angles (A)."""
    depths: tuple[float, ...] = GSNET_DEPTHS
    """Grasp depths (m) (D)."""
    point_spacing: float = 0.01
    """Target spacing of the label points (m): about area / spacing^2 points, FPS on the model."""
    min_points: int = 32
    """Fewest label points per object."""
    max_points: int = 160
    """Most label points per object (the budget knob: the label time grows linearly with it)."""
    width_margin: float = 0.01
    """Opening added to the jaws' contact span (m), half on each side."""
    width_voxel: float = 0.003
    """Voxel of the model copy the width is measured on (m)."""
    height: float = DEFAULT_HEIGHT
    """Gripper height of every grasp (m)."""
    model_spacing: float = 0.001
    """Spacing of the dense model the benchmark scores on (`ObjectModel.surface_points`)."""
    fc_threshold: float = 0.8
    """GSNet's graspness counts force-closure grasps with S_fc at most this (its fric_coef_thresh)."""
    gripper: GripperModel = field(default_factory=GripperModel)
    """The benchmark's gripper (grasp_quality.GripperModel)."""
    line_radius: float = LINE_RADIUS
    """The benchmark's contact line radius (grasp_quality.LINE_RADIUS)."""

    def __post_init__(self) -> None:
        if self.views < 1 or self.angles < 1 or not self.depths:
            raise ValueError(
                f"views, angles and depths must be non-empty, got {self.views}, {self.angles}, {self.depths}"
            )
        if any(d <= 0 or d > 0.1 for d in self.depths):
            raise ValueError(f"depths must be in (0, 0.1] m, got {self.depths}")
        if not 1 <= self.min_points <= self.max_points:
            raise ValueError(f"need 1 <= min_points <= max_points, got {self.min_points}, {self.max_points}")
        for name in ("point_spacing", "width_voxel", "height", "model_spacing"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not 0 < self.width_margin < self.gripper.max_width:
            raise ValueError(f"width_margin must be in (0, {self.gripper.max_width}), got {self.width_margin}")

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> LabelSettings:
        """The settings `to_json` wrote (as stored in a label file's meta)."""
        data = dict(data)
        data["depths"] = tuple(data["depths"])
        data["gripper"] = GripperModel(**data["gripper"])
        return cls(**data)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(V, A, D): the grasps at one label point."""
        return (self.views, self.angles, len(self.depths))


def fibonacci_views(n: int) -> np.ndarray:
    """(n, 3) unit view vectors, graspnetAPI's generate_views (phi = (sqrt(5) - 1) / 2)."""
    i = np.arange(n, dtype=float)
    phi = (np.sqrt(5.0) - 1.0) / 2.0
    z = (2.0 * i + 1.0) / n - 1.0
    r = np.sqrt(1.0 - z**2)
    return np.stack([r * np.cos(2.0 * i * np.pi * phi), r * np.sin(2.0 * i * np.pi * phi), z], axis=1)


def view_frames(views: np.ndarray) -> np.ndarray:
    """(V, 3, 3) graspnetAPI's frame of each view at angle 0: columns approach (-view), y, z."""
    ax = -views / np.linalg.norm(views, axis=1, keepdims=True)
    ay = np.stack([-ax[:, 1], ax[:, 0], np.zeros(len(ax))], axis=1)
    flat = np.linalg.norm(ay, axis=1) < 1e-12
    ay[flat] = [0.0, 1.0, 0.0]
    ay /= np.linalg.norm(ay, axis=1, keepdims=True)
    return np.stack([ax, ay, np.cross(ax, ay)], axis=-1)


def grid_rotations(views: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(V, A, 3, 3): R2 (view frame) @ R1 (turn by the angle about the approach), as graspnetAPI."""
    c, s = np.cos(angles), np.sin(angles)
    r1 = np.zeros((len(angles), 3, 3))
    r1[:, 0, 0] = 1.0
    r1[:, 1, 1], r1[:, 1, 2], r1[:, 2, 1], r1[:, 2, 2] = c, -s, s, c
    return np.einsum("vij,ajk->vaik", view_frames(views), r1)


def farthest_points(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of `count` points by farthest-point sampling, from the point nearest the centroid."""
    count = min(count, len(points))
    chosen = np.empty(count, dtype=np.int64)
    chosen[0] = int(np.argmin(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    distance = np.linalg.norm(points - points[chosen[0]], axis=1)
    for k in range(1, count):
        chosen[k] = int(np.argmax(distance))
        distance = np.minimum(distance, np.linalg.norm(points - points[chosen[k]], axis=1))
    return chosen


@dataclass(frozen=True, eq=False)
class GraspGrid:
    """The grid's views, angles and rotations for one `LabelSettings`."""

    settings: LabelSettings = field(default_factory=LabelSettings)

    @cached_property
    def views(self) -> np.ndarray:
        return fibonacci_views(self.settings.views)

    @cached_property
    def angles(self) -> np.ndarray:
        return np.arange(self.settings.angles) * np.pi / self.settings.angles

    @cached_property
    def depths(self) -> np.ndarray:
        return np.asarray(self.settings.depths, dtype=float)

    @cached_property
    def frames(self) -> np.ndarray:
        """(V, 3, 3) view frames at angle 0."""
        return view_frames(self.views)

    @cached_property
    def rotations(self) -> np.ndarray:
        """(V, A, 3, 3) grasp rotations."""
        return grid_rotations(self.views, self.angles)

    def label_points(self, points: np.ndarray) -> np.ndarray:
        """Indices into the dense model `points` of its label points: FPS over the model voxelled at
        half the spacing, each snapped to its nearest dense point (so labels sit on the surface)."""
        s = self.settings
        area = len(points) * s.model_spacing**2
        count = int(np.clip(np.ceil(area / s.point_spacing**2), s.min_points, s.max_points))
        coarse = voxel_downsample(points, s.point_spacing / 2)
        picked = coarse[farthest_points(coarse, count)]
        _, index = cKDTree(points).query(picked)
        return np.unique(index)

    def grasps(
        self, points: np.ndarray, view: np.ndarray, angle: np.ndarray, depth: np.ndarray, width: np.ndarray
    ) -> GraspSet:
        """The grid grasps at grasp points `points` (N, 3) with grid indices view/angle/depth (N,)."""
        return GraspSet.from_poses(
            self.rotations[view, angle], points, width, self.depths[depth], heights=self.settings.height
        )
