"""Grasp detectors behind one interface: an observed target cloud (and its surroundings) in,
ranked 6-DoF grasps out.

`AntipodalDetector` is the first version of the paper's grasp module: antipodal candidates
over GSNet's grid on the target's fused multi-view cloud, scored with the benchmark's own
quality function on that observed cloud, with the candidates that would collide with the
observed scene (the support surface included) and the bottom-up ones dropped. The learned
GSNet-style detector slots in behind the same interface.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from pcrgn.geometry.grasp_quality import GripperModel, ObjectModelPoints, collision_free, grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.gripper import clear_of_plane
from pcrgn.geometry.pointcloud import voxel_downsample
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.grasp.labels.score import _NearCollisionPoints
from pcrgn.grasp.normals import estimate_normals

MODEL_SPACING = 0.001
"""Observed clouds are resampled to the scoring models' density (~1 point per mm^2), so that
S_n counted on them means what it means on the true model."""


@dataclass(frozen=True)
class GraspRequest:
    """What a detector sees: the target's world cloud, the other points around it, the support."""

    target: np.ndarray
    """(N, 3) fused, denoised target cloud (world)."""
    scene: np.ndarray
    """(M, 3) observed points that are not the target (world), for collision checks."""
    support_height: float | None = None
    """Height of the surface the target stands on, if known."""
    normals: np.ndarray | None = None
    """(N, 3) outward normals of `target`, when the caller could orient them per view;
    otherwise they are estimated on the fused cloud."""
    viewpoint: np.ndarray | None = None
    """(4, 4) camera-to-world pose (OpenCV axes) of a camera that saw the target, for detectors
    trained on clouds in a camera's frame (Contact-GraspNet); None: not known."""


def observed_surface(request: GraspRequest) -> ObjectModelPoints:
    """The target's observed cloud as a scoring model: resampled to the models' density, with
    the request's per-view normals or normals estimated on the fused cloud."""
    if request.normals is None:
        points = voxel_downsample(request.target, MODEL_SPACING)
        return ObjectModelPoints(points, estimate_normals(points))
    points, normals = voxel_downsample(request.target, MODEL_SPACING, request.normals)
    oriented = np.linalg.norm(normals, axis=1) > 0.5
    return ObjectModelPoints(points[oriented], normals[oriented])


def feasible(grasps: GraspSet, request: GraspRequest, max_up: float = 0.2, support_margin: float = 0.0) -> np.ndarray:
    """Indices of the grasps that pass the paper's filters (4.3.2): not bottom-up (approach z
    component at most `max_up`), clear of the support plane by `support_margin`, and clear of the
    observed scene (the multi-view fused points that are not the target) by the collision detector."""
    keep = np.flatnonzero(grasps.rotations[:, 2, 0] <= max_up)
    if request.support_height is not None and len(keep):
        keep = keep[clear_of_plane(grasps[keep], request.support_height, support_margin)]
    if len(request.scene) and len(keep):
        gripper = GripperModel()
        near = scene_within_reach(grasps[keep], request.scene, gripper)
        if len(near):
            keep = keep[collision_free(grasps[keep], _NearCollisionPoints(near, gripper.voxel_size), gripper)]
    return keep


def scene_within_reach(grasps: GraspSet, scene: np.ndarray, gripper: GripperModel) -> np.ndarray:
    """The scene's collision points (voxelised once, as `collision_free` voxelises a model) that can
    lie in some grasp's gripper: within the farthest reach of the gripper's boxes (fingers, palm,
    approach) of the grasps' translations' bounding box. The dropped points are farther from every
    grasp than its gripper reaches, so `collision_free` answers the same at a fraction of the cost."""
    points = voxel_downsample(scene, gripper.voxel_size)
    back = gripper.finger_length + gripper.finger_width + max(gripper.approach_dist, gripper.finger_width)
    along = np.maximum(np.abs(grasps.depths), np.abs(back - grasps.depths))
    reach = np.hypot(np.hypot(along, grasps.widths / 2 + gripper.finger_width), grasps.heights / 2).max() + 1e-6
    low, high = grasps.translations.min(axis=0) - reach, grasps.translations.max(axis=0) + reach
    return points[np.all((points >= low) & (points <= high), axis=1)]


class GraspDetector(ABC):
    """Ranks grasps for one target."""

    @abstractmethod
    def detect(self, request: GraspRequest, rng: np.random.Generator) -> tuple[GraspSet, np.ndarray]:
        """Candidate grasps, best first, and their predicted scores (0..50)."""


class AntipodalDetector(GraspDetector):
    """Antipodal sampling + the shared quality function on the observed cloud + collision filters."""

    def __init__(self, seeds: int = 48, max_up: float = 0.2, support_margin: float = 0.0):
        self.seeds = seeds
        self.max_up = max_up
        """Drop grasps whose approach points up more than this (z component): bottom-up ones."""
        self.support_margin = support_margin
        """How far above the support the gripper must stay (m). Zero: a flat object (scissors,
        8 mm) can only be taken with the fingertips at the table, and the support height is
        itself estimated from the target's lowest observed points, a little above the table."""

    def detect(self, request: GraspRequest, rng: np.random.Generator) -> tuple[GraspSet, np.ndarray]:
        if len(request.target) < 20:
            return GraspSet(np.zeros((0, 17))), np.zeros(0)
        surface = observed_surface(request)
        points, normals = surface.points, surface.normals
        candidates = antipodal_grasps(points, normals, self.seeds, rng)
        candidates = candidates[feasible(candidates, request, self.max_up, self.support_margin)]
        if len(candidates) == 0:
            return candidates, np.zeros(0)
        scores = grasp_scores(candidates, surface).score
        order = np.argsort(-scores, kind="stable")
        return candidates[order], scores[order]


class CombinedDetector(GraspDetector):
    """The candidates of several detectors whose scores share one scale (the metric on the
    observed cloud: the analytic detector, a re-ranked learned one), merged best first."""

    def __init__(self, parts: list[GraspDetector]):
        self.parts = parts

    def detect(self, request: GraspRequest, rng: np.random.Generator) -> tuple[GraspSet, np.ndarray]:
        found = [part.detect(request, rng) for part in self.parts]
        grasps = GraspSet(np.concatenate([g.array for g, _ in found]))
        scores = np.concatenate([s for _, s in found])
        order = np.argsort(-scores, kind="stable")
        return grasps[order], scores[order]


SUBMITTED = 3
"""The most grasps `choose_submission` submits."""


def choose_submission(grasps: GraspSet, scores: np.ndarray, most: int = SUBMITTED, within: float = 2.0) -> GraspSet:
    """The grasps to submit: the score is the mean over what is submitted, so only those whose
    predicted score is within `within` of the best (at most `most`) go in."""
    if len(grasps) == 0:
        return grasps
    count = int(min(most, np.sum(scores >= scores[0] - within)))
    return grasps[: max(count, 1)]
