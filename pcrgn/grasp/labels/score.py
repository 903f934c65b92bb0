"""Every grid grasp of an object scored by the benchmark's metric, and the per-point graspness.

`label_object(model, grid)` scores the V x A x D grasps at each label point with the functions
the benchmark scores submissions with (`pcrgn.geometry.grasp_quality`: `collision_free`,
`force_closure_coefficient`, `normal_aligned_count`, on the same dense model), combined as
eq. (1): score = C * (14 * min(S_n / 500, 1) + 20 * (2 - S_fc)), 0..50. Collision culling first
(`cull.py`): the grasps certainly in collision score 0 without being scored; the others get C
from `collision_free` itself (given only the collision points within the gripper's reach of the
label point, which are all it can count), S_fc on the whole model and S_n on the model points
whose normal can pass its 30 degree test for that view (all it can count). Before the labels
are returned, a sample of scored and of culled grasps is scored again by `grasp_scores`, the
benchmark's entry point, and any difference is an error: labels and scores cannot drift apart.

Per label point (paper eq. 2) the quality-graspness is the mean score over its V x A x D grasps;
eq. (3) min-max normalises it over the object's label points. GSNet's graspness is the fraction
of the point's grasps that are collision-free and force-closure at mu <= `fc_threshold`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pcrgn.geometry.grasp_quality import (
    NORMAL_COS,
    ObjectModelPoints,
    collision_free,
    force_closure_coefficient,
    grasp_scores,
    normal_aligned_count,
)
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.pointcloud import voxel_downsample
from pcrgn.grasp.labels.cull import CullPoints, _reach, candidates_at, check_gripper, grid_widths
from pcrgn.grasp.labels.grid import GraspGrid

CHECK_SCORED, CHECK_CULLED = 48, 24
"""Grasps per object scored again by `grasp_scores` (scored ones, culled ones)."""


class LabelDriftError(RuntimeError):
    """The labels disagree with the benchmark's `grasp_scores` on a re-scored grasp."""


@dataclass(frozen=True, eq=False)
class ObjectLabels:
    """The grasp labels of one object model, in its own frame. Grid arrays are (P, V, A, D)."""

    points: np.ndarray
    """(P, 3) label points (points of the dense model)."""
    normals: np.ndarray
    """(P, 3) their outward normals."""
    score: np.ndarray
    """float32 eq. (1) score of each grid grasp, 0..50 (0 where culled)."""
    width: np.ndarray
    """float32 width (m); a lower bound of it where the grasp was culled as colliding."""
    collision: np.ndarray
    """bool: C = 0, the gripper collides with the object (the benchmark's collision test)."""
    s_fc: np.ndarray
    """float32 S_fc (2: not force-closure); NaN where not evaluated (collision: the score is 0)."""
    s_n: np.ndarray
    """int16 S_n (0 where not evaluated)."""
    meta: dict = field(default_factory=dict)
    """Identity, settings, metric version, counts and timings."""

    @property
    def quality_graspness_raw(self) -> np.ndarray:
        """(P,) eq. (2): the mean score over each point's V x A x D grasps (0..50)."""
        return self.score.reshape(len(self.points), -1).mean(axis=1)

    @property
    def quality_graspness(self) -> np.ndarray:
        """(P,) eq. (3): eq. (2) min-max normalised over this object's label points (0 if constant)."""
        return min_max(self.quality_graspness_raw)

    def graspness(self, fc_threshold: float, scene_collision: np.ndarray | None = None) -> np.ndarray:
        """(P,) GSNet's graspness: the fraction of each point's grasps that are collision-free (with
        the object, and with the scene where `scene_collision` is given) and force-closure at
        mu <= `fc_threshold`."""
        valid = ~self.collision & (np.nan_to_num(self.s_fc, nan=2.0) <= fc_threshold)
        if scene_collision is not None:
            valid &= ~scene_collision
        return valid.reshape(len(self.points), -1).mean(axis=1)


def min_max(values: np.ndarray) -> np.ndarray:
    """Eq. (3): (q - min q) / (max q - min q), all zeros where the values are constant."""
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return values.copy()
    span = values.max() - values.min()
    return (values - values.min()) / span if span > 0 else np.zeros_like(values)


def combine(collision_free_: np.ndarray, s_fc: np.ndarray, s_n: np.ndarray) -> np.ndarray:
    """Eq. (1) from its terms, as `grasp_scores` combines them (checked against it on every object)."""
    return collision_free_ * (14.0 * np.minimum(s_n / 500, 1.0) + 20.0 * (2.0 - s_fc))


class _NearCollisionPoints:
    """The collision points near one label point, in the one role `collision_free` reads a model in."""

    def __init__(self, points: np.ndarray, voxel_size: float):
        self.points, self.voxel_size = points, voxel_size

    def collision_points(self, voxel_size: float) -> np.ndarray:
        if voxel_size != self.voxel_size:
            raise ValueError(f"collision points were cropped at voxel {self.voxel_size}, asked for {voxel_size}")
        return self.points


def _aligned_counts(grasps: GraspSet, views: np.ndarray, grid: GraspGrid, model: ObjectModelPoints) -> np.ndarray:
    """S_n by `normal_aligned_count`, each view's grasps against the model points whose normal is
    within 30 deg (less a hair) of that view's approach line: the only points S_n can count there."""
    out = np.zeros(len(grasps), dtype=np.int64)
    order = np.argsort(views, kind="stable")
    bounds = np.flatnonzero(np.diff(views[order])) + 1
    for group in np.split(order, bounds) if len(order) else []:
        approach = grid.frames[views[group[0]]][:, 0]
        aligned = np.abs(model.normals @ approach) > NORMAL_COS - 1e-6
        if aligned.any():
            sub = ObjectModelPoints(model.points[aligned], model.normals[aligned])
            out[group] = normal_aligned_count(grasps[group], sub)
    return out


def label_object(
    model: ObjectModelPoints,
    grid: GraspGrid | None = None,
    meta: dict | None = None,
    point_index: np.ndarray | None = None,
) -> ObjectLabels:
    """Score every grid grasp at the model's label points (see the module docstring); `point_index`
    picks the label points (indices into the model) instead of `GraspGrid.label_points`."""
    grid = grid or GraspGrid()
    check_gripper(grid)
    s, gripper = grid.settings, grid.settings.gripper
    start = time.process_time()
    index = grid.label_points(model.points) if point_index is None else np.asarray(point_index, dtype=np.int64)
    points, normals = model.points[index], model.normals[index]
    collision_points = model.collision_points(gripper.voxel_size)
    cull = CullPoints(collision_points, voxel_downsample(model.points, s.width_voxel))
    whole, _ = _reach(grid)
    shape = (len(points), *s.shape)
    width = np.zeros(shape, dtype=np.float32)
    collision = np.ones(shape, dtype=bool)
    kept, candidates = [], []
    timings = {"cull": 0.0, "collision": 0.0}
    for i, point in enumerate(points):
        t = time.process_time()
        cand = candidates_at(grid, point, cull)
        candidates.append(cand)
        width[i] = cand.lower_width
        grasps = grid.grasps(np.broadcast_to(point, (len(cand.view), 3)), cand.view, cand.angle, cand.depth, cand.width)
        timings["cull"] += time.process_time() - t
        t = time.process_time()
        near = collision_points[cull.collision_tree.query_ball_point(point, whole)]
        free = collision_free(grasps, _NearCollisionPoints(near, gripper.voxel_size), gripper)
        timings["collision"] += time.process_time() - t
        width[i, cand.view, cand.angle, cand.depth] = cand.width
        sel = np.flatnonzero(free)
        collision[i, cand.view[sel], cand.angle[sel], cand.depth[sel]] = False
        kept.append((np.full(len(sel), i), cand.view[sel], cand.angle[sel], cand.depth[sel], cand.width[sel]))
    owner, view, angle, depth, free_width = (np.concatenate(parts) for parts in zip(*kept))
    grasps = grid.grasps(points[owner], view, angle, depth, free_width)
    t = time.process_time()
    s_fc_free = force_closure_coefficient(grasps, model, gripper, s.line_radius) if len(grasps) else np.zeros(0)
    timings["s_fc"] = time.process_time() - t
    t = time.process_time()
    s_n_free = _aligned_counts(grasps, view, grid, model)
    timings["s_n"] = time.process_time() - t
    score = np.zeros(shape, dtype=np.float32)
    s_fc = np.full(shape, np.nan, dtype=np.float32)
    s_n = np.zeros(shape, dtype=np.int16)
    at = (owner, view, angle, depth)
    score[at] = combine(np.ones(len(grasps)), s_fc_free, s_n_free)
    s_fc[at], s_n[at] = s_fc_free, s_n_free
    labels = ObjectLabels(points, normals, score, width, collision, s_fc, s_n, dict(meta or {}))
    t = time.process_time()
    checked = _check(labels, grid, model, cull, candidates, np.random.default_rng(len(model.points)))
    timings["check"] = time.process_time() - t
    labels.meta.update(
        {
            "label_points": len(points),
            "grid_grasps": int(np.prod(shape)),
            "scored_grasps": len(grasps),
            "checked_grasps": checked,
            "cpu_seconds": time.process_time() - start,
            "timings": timings,
        }
    )
    return labels


def _check(labels: ObjectLabels, grid: GraspGrid, model: ObjectModelPoints, cull: CullPoints, candidates, rng) -> int:
    """Score a sample of grid grasps again with `grasp_scores`; LabelDriftError on any difference."""
    free = np.argwhere(~labels.collision)
    picks = [free[rng.choice(len(free), min(CHECK_SCORED, len(free)), replace=False)]] if len(free) else []
    culled = np.argwhere(labels.collision)
    if len(culled):
        picks.append(culled[rng.choice(len(culled), min(CHECK_CULLED, len(culled)), replace=False)])
    if not picks:
        return 0
    pick = np.concatenate(picks)
    i, v, a, d = pick.T
    width = labels.width[i, v, a, d].astype(float)
    for k in np.flatnonzero(labels.collision[i, v, a, d]):  # culled: their true width, not the bound
        cand = candidates[i[k]]
        width[k] = grid_widths(
            grid,
            labels.points[i[k]],
            cull,
            v[k : k + 1],
            a[k : k + 1],
            d[k : k + 1],
            cand.slab_y[v[k], a[k], d[k]][None],
        )[0]
    terms = grasp_scores(
        grid.grasps(labels.points[i], v, a, d, width), model, grid.settings.gripper, grid.settings.line_radius
    )
    ours = labels.score[i, v, a, d]
    bad = (terms.score.astype(np.float32) != ours) | (terms.collision_free == labels.collision[i, v, a, d])
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise LabelDriftError(
            f"label of grasp (point {i[k]}, view {v[k]}, angle {a[k]}, depth {d[k]}) is score {ours[k]}, "
            f"collision {bool(labels.collision[i[k], v[k], a[k], d[k]])}; grasp_scores gives "
            f"{terms.score[k]}, C={bool(terms.collision_free[k])}: the metric or the cull changed, fix the labeller"
        )
    return len(pick)
