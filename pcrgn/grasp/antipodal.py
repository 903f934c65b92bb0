"""Antipodal grasp candidates from a point cloud with outward normals.

For a seed point p with normal n, the jaws close along n: a ray into the object along -n finds
the opposite surface point q whose normal faces the other way. The grasp's closing line runs
through the pair's midpoint; the approach turns about the closing axis in `angles` steps
(GSNet's 12 in-plane angles), and the grasp point sits `depth` before the line along the
approach (GSNet's depths). graspnetAPI scores the contacts on the line through
t + depth * approach, so that is where the pair's midpoint goes. A second variant of each
grasp slides it back along its approach until the grasp point meets the surface, which is
where the normal-aligned points that S_n counts are, and then re-centres its closing line
between the surfaces that line now crosses: each jaw only travels to the centre (the metric's
S_fc), so a line whose surfaces lie on one side of its centre is no grasp.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.pointcloud import voxel_downsample

GSNET_ANGLES = 12
GSNET_DEPTHS = (0.01, 0.02, 0.03, 0.04)
MAX_WIDTH = 0.10
WIDTH_MARGIN = 0.02
"""Opening beyond the pair's distance, so the fingers start clear of the object (m)."""


def _perpendicular_basis(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to each unit row of `axes` and to each other."""
    helper = np.where(np.abs(axes[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    u = np.cross(axes, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(axes, u)


def antipodal_pairs(
    points: np.ndarray,
    normals: np.ndarray,
    seeds: np.ndarray,
    tree: cKDTree | None = None,
    line_radius: float = 0.003,
    max_width: float = MAX_WIDTH - WIDTH_MARGIN,
) -> tuple[np.ndarray, np.ndarray]:
    """For each seed index, the index of its antipodal partner (or -1), and the pair distance."""
    tree = tree or cKDTree(points)
    partners = np.full(len(seeds), -1)
    distances = np.zeros(len(seeds))
    for k, seed in enumerate(seeds):
        p, n = points[seed], normals[seed]
        centre = p - n * (max_width / 2)
        near = np.asarray(tree.query_ball_point(centre, max_width / 2 + line_radius))
        if len(near) == 0:
            continue
        offset = points[near] - p
        along = -(offset @ n)
        across = np.linalg.norm(offset + np.outer(along, n), axis=1)
        facing = normals[near] @ n < -0.5
        ok = facing & (across < line_radius) & (along > 0.004) & (along <= max_width)
        if ok.any():
            best = np.argmin(np.where(ok, along, np.inf))
            partners[k], distances[k] = near[best], along[best]
    return partners, distances


def antipodal_grasps(
    points: np.ndarray,
    normals: np.ndarray,
    n_seeds: int,
    rng: np.random.Generator,
    angles: int = GSNET_ANGLES,
    depths: tuple[float, ...] = GSNET_DEPTHS,
    snap_to_surface: bool = True,
    voxel: float = 0.003,
) -> GraspSet:
    """Candidate grasps over `n_seeds` random seed points: angles x depths (x2 with snapping).

    The cloud is first thinned to one point per `voxel` (dense models have ~1 point per mm^2,
    far more than pairing needs).
    """
    points, normals = voxel_downsample(np.asarray(points, float), voxel, np.asarray(normals, float))
    oriented = np.linalg.norm(normals, axis=1) > 0.5
    points, normals = points[oriented], normals[oriented]
    tree = cKDTree(points)
    seeds = rng.choice(len(points), size=min(n_seeds, len(points)), replace=False)
    partners, distances = antipodal_pairs(points, normals, seeds, tree)
    keep = partners >= 0
    if not keep.any():
        return GraspSet(np.zeros((0, 17)))
    p, q = points[seeds[keep]], points[partners[keep]]
    closing = (p - q) / np.linalg.norm(p - q, axis=1, keepdims=True)
    middle = (p + q) / 2
    widths = np.minimum(distances[keep] + WIDTH_MARGIN, MAX_WIDTH)
    u, v = _perpendicular_basis(closing)
    theta = np.arange(angles) * np.pi / angles
    approach = np.cos(theta)[None, :, None] * u[:, None, :] + np.sin(theta)[None, :, None] * v[:, None, :]
    approach = np.concatenate([approach, -approach], axis=1)  # both ways along each in-plane direction
    _n_pairs, n_dirs = approach.shape[:2]
    b = np.broadcast_to(closing[:, None, :], approach.shape)
    rotations = np.stack([approach, b, np.cross(approach, b)], axis=-1).reshape(-1, 3, 3)
    centres = np.repeat(middle, n_dirs, axis=0)
    pair_widths = np.repeat(widths, n_dirs)
    grasps = []
    for depth in depths:
        translations = centres - depth * rotations[:, :, 0]
        grasps.append(GraspSet.from_poses(rotations, translations, pair_widths, depth))
        if snap_to_surface:
            snapped = _snap(tree, points, rotations, translations, pair_widths)
            snapped, snapped_widths = _recentre(tree, points, rotations, snapped, pair_widths, depth)
            grasps.append(GraspSet.from_poses(rotations, snapped, snapped_widths, depth))
    return GraspSet(np.concatenate([g.array for g in grasps]))


def _recentre(
    tree: cKDTree,
    points: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths: np.ndarray,
    depth: float,
    line_radius: float = 0.003,
) -> tuple[np.ndarray, np.ndarray]:
    """Centre each grasp's closing line between the outermost surface points within `line_radius` of
    it in its span, widening it (up to MAX_WIDTH) to keep WIDTH_MARGIN beyond them.

    After a snap the line no longer runs through the pair it was built on: on a tilted wall it
    crosses the wall beside its centre, with both surfaces on one side, where no jaw pair can
    close on them (each jaw stops at the centre).
    """
    result, out_widths = translations.copy(), widths.copy()
    for i, (rotation, t, w) in enumerate(zip(rotations, translations, widths)):
        centre = t + depth * rotation[:, 0]
        near = tree.query_ball_point(centre, w / 2 + line_radius)
        if not near:
            continue
        local = (points[near] - centre) @ rotation
        on = (local[:, 0] ** 2 + local[:, 2] ** 2 <= line_radius**2) & (np.abs(local[:, 1]) <= w / 2)
        if not on.any():
            continue
        hi, lo = local[on, 1].max(), local[on, 1].min()
        result[i] = t + 0.5 * (hi + lo) * rotation[:, 1]
        out_widths[i] = min(max(w, hi - lo + WIDTH_MARGIN), MAX_WIDTH)
    return result, out_widths


def _snap(
    tree: cKDTree,
    points: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths: np.ndarray,
    height: float = 0.02,
    reach: float = 0.08,
) -> np.ndarray:
    """Slide each grasp point back along its approach to just before the first surface point
    inside the gripper's closing slab (within `reach`), if any."""
    result = translations.copy()
    for i, (rotation, t, w) in enumerate(zip(rotations, translations, widths)):
        near = tree.query_ball_point(t, reach)
        if not near:
            continue
        local = (points[near] - t) @ rotation
        slab = (
            (np.abs(local[:, 1]) <= w / 2)
            & (np.abs(local[:, 2]) <= height / 2)
            & (local[:, 0] > -reach)
            & (local[:, 0] < reach)
        )
        if slab.any():
            result[i] = t + (local[slab, 0].min() - 0.001) * rotation[:, 0]
    return result
