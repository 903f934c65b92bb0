"""Collision culling first: the grid grasps that certainly collide with the model, found cheaply.

A grasp's score is C * (...), so a grasp with C = 0 scores 0 whatever S_fc and S_n are, and the
costly terms need only be computed for the others. C is graspnetAPI's model-free detector on the
model voxelled at 1 cm (`ObjectModelPoints.collision_points`): the points inside the fingers,
the base plate and the approach region, over their volume in voxels, against a threshold. With
the benchmark's gripper (height 0.02 m, opening at most 0.10 m) that volume is at most 96
voxels, so a single point inside any part is a collision (1 / 96 > 0.01); `check_gripper`
refuses other grippers rather than cull wrongly.

The cull is conservative: it drops a grasp only where one of those 1 cm points lies strictly
inside a part, by more than `EPS` (1 micron) everywhere, so rounding cannot decide. For the
jaws' slab it needs the grasp's width, which is only known once measured on the denser width
points; the base and approach region only grow with the width, so the cull first uses a lower
bound of it (the slab measured on the collision points alone), then measures the width of the
grasps left and culls again at that width. What survives is scored by the benchmark's own
functions, C included (`score.py`), so a loose cull costs time, never a wrong label.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.grasp.labels.grid import GraspGrid

EPS = 1e-6
"""m: how far inside a gripper part a point must be to cull (far above rounding, far below 1 mm)."""
_CHUNK = 2048
_ELEMENTS = 1 << 21  # points x grasps per batch of the width and re-cull passes


def check_gripper(grid: GraspGrid) -> None:
    """ValueError unless one collision point inside the gripper is always a collision."""
    s, g = grid.settings, grid.settings.gripper
    approach = max(g.approach_dist, g.finger_width)
    h, w = s.height, g.max_width
    volume = 2 * h * g.finger_length * g.finger_width + h * (w + 2 * g.finger_width) * (g.finger_width + approach)
    if not 1.0 / (volume / g.voxel_size**3 + 1e-6) > g.collision_thresh:
        raise ValueError("the collision cull assumes one point inside the gripper collides; this gripper needs more")


@dataclass(frozen=True)
class Candidates:
    """The grid grasps at one label point that the cull could not rule out, and their widths."""

    view: np.ndarray
    angle: np.ndarray
    depth: np.ndarray
    width: np.ndarray
    lower_width: np.ndarray
    """(V, A, D) a lower bound of every grid grasp's width (what the culled ones keep as their width)."""
    slab_y: np.ndarray
    """(V, A, D) the largest |y| of the collision points in each grasp's jaws' slab, -1 where none."""


@dataclass(frozen=True, eq=False)
class CullPoints:
    """The model's 1 cm collision points and its width points, each with a KD-tree."""

    collision: np.ndarray
    width: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "collision_tree", cKDTree(self.collision))
        object.__setattr__(self, "width_tree", cKDTree(self.width))


def _reach(grid: GraspGrid) -> tuple[float, float]:
    """Radii (whole gripper, jaws' slab) around the grasp point that hold every point that matters."""
    s, g = grid.settings, grid.settings.gripper
    back = g.finger_length + g.finger_width + max(g.approach_dist, g.finger_width)
    side, up = g.max_width / 2 + g.finger_width, s.height / 2
    depths = grid.depths
    whole = max(np.hypot(np.hypot(max(d, back - d), side), up) for d in depths)
    slab = max(np.hypot(np.hypot(max(d + s.line_radius, g.finger_length - d), side), up) for d in depths)
    return float(whole) + 1e-4, float(slab) + 1e-4


def _local(grid: GraspGrid, offsets: np.ndarray, views: np.ndarray | slice = slice(None)):
    """x (K, V') along each view's approach, and (y0, z0) in its plane at angle 0."""
    frames = grid.frames[views]
    return offsets @ frames[:, :, 0].T, offsets @ frames[:, :, 1].T, offsets @ frames[:, :, 2].T


def candidates_at(grid: GraspGrid, point: np.ndarray, cull: CullPoints) -> Candidates:
    """The grasps of the grid at `point` that are not certainly in collision, with their widths."""
    s, g = grid.settings, grid.settings.gripper
    L, fw, cap, h, r = g.finger_length, g.finger_width, g.max_width, s.height, s.line_radius
    back = L + fw + max(g.approach_dist, fw)
    whole, slab_radius = _reach(grid)
    V, A, D = s.shape
    c, sn = np.cos(grid.angles), np.sin(grid.angles)

    near = cull.collision[cull.collision_tree.query_ball_point(point, whole)]
    x, y0, z0 = _local(grid, near - point)
    c32, s32 = c.astype(np.float32), sn.astype(np.float32)
    x32, a32, b32 = (v.astype(np.float32)[..., None] for v in (x, y0, z0))
    y = np.abs(a32 * c32 + b32 * s32)  # (K, V, A) |y| and |z| at each angle
    z = np.abs(b32 * c32 - a32 * s32)
    x32 = x32[..., 0]
    in_slab_h, strictly_h = z <= h / 2 + EPS, z < h / 2 - EPS
    reachable = y < cap / 2 + fw
    blocked = np.zeros((V, A, D), dtype=bool)
    lower = np.zeros((V, A, D))
    slab_y = np.full((V, A, D), -1.0)
    for j, d in enumerate(grid.depths):
        slab = ((x32 >= d - L - EPS) & (x32 <= d + r + EPS))[..., None] & in_slab_h & reachable
        ys = np.where(slab, y, -1.0).max(axis=0, initial=-1.0)
        slab_y[:, :, j] = ys
        fingers = ((x32 > d - L + EPS) & (x32 < d - EPS))[..., None] & strictly_h
        finger_hit = (fingers & (y > cap / 2 + EPS) & (y < cap / 2 + fw - EPS)).any(axis=0)
        lower[:, :, j] = np.minimum(2 * np.maximum(ys, 0.0) + s.width_margin, cap)
        base = ((x32 > d - back + EPS) & (x32 < d - L - EPS))[..., None] & strictly_h
        base_hit = (base & (y < lower[None, :, :, j] / 2 + fw - EPS)).any(axis=0)
        blocked[:, :, j] = finger_hit | base_hit
    view, angle, depth = np.nonzero(~blocked)
    width = _widths(grid, point, cull, slab_radius, view, angle, depth, slab_y[view, angle, depth])
    # Cull again at the measured width (the base and approach region widen with it).
    keep = np.ones(len(view), dtype=bool)
    for k in range(0, len(view), _CHUNK):
        sl = slice(k, k + _CHUNK)
        v, a, dd = view[sl], angle[sl], grid.depths[depth[sl]]
        xs = x[:, v]
        ys = np.abs(y0[:, v] * c[a] + z0[:, v] * sn[a])
        zs = np.abs(-y0[:, v] * sn[a] + z0[:, v] * c[a])
        base = (xs > dd - back + EPS) & (xs < dd - L - EPS) & (zs < h / 2 - EPS) & (ys < width[sl] / 2 + fw - EPS)
        keep[sl] = ~base.any(axis=0)
    return Candidates(view[keep], angle[keep], depth[keep], width[keep], lower, slab_y)


def grid_widths(
    grid: GraspGrid, point: np.ndarray, cull: CullPoints, view: np.ndarray, angle: np.ndarray, depth: np.ndarray, slab_y
) -> np.ndarray:
    """The widths of any grid grasps at `point` (`slab_y`: `Candidates.slab_y` at them)."""
    return _widths(grid, point, cull, _reach(grid)[1], view, angle, depth, slab_y)


def _widths(
    grid: GraspGrid,
    point: np.ndarray,
    cull: CullPoints,
    radius: float,
    view: np.ndarray,
    angle: np.ndarray,
    depth: np.ndarray,
    collision_y: np.ndarray,
) -> np.ndarray:
    """Each grasp's width: twice the largest |y| in its jaws' slab over the width points and the
    collision points (`collision_y`, -1 where none), plus the margin, capped; the cap where empty.

    Grouped by (view, angle): the band |z| <= height / 2 is found once for the four depths."""
    s, g = grid.settings, grid.settings.gripper
    L, fw, cap, h, r = g.finger_length, g.finger_width, g.max_width, s.height, s.line_radius
    c, sn = np.cos(grid.angles), np.sin(grid.angles)
    near = cull.width[cull.width_tree.query_ball_point(point, radius)]
    extent = np.asarray(collision_y, dtype=float).copy()
    if len(near) and len(view):
        x, y0, z0 = (a.astype(np.float32) for a in _local(grid, near - point))
        pair, inverse = np.unique(view * s.angles + angle, return_inverse=True)
        pv, pa = pair // s.angles, pair % s.angles
        per_pair = np.full((len(pair), len(grid.depths)), -1.0)
        step = max(1, _ELEMENTS // len(near))
        for k in range(0, len(pair), step):
            sl = slice(k, k + step)
            v, a = pv[sl], pa[sl]
            cf, sf = c[a].astype(np.float32), sn[a].astype(np.float32)
            y0v, z0v, xv = y0[:, v], z0[:, v], x[:, v]
            ys = np.abs(y0v * cf + z0v * sf)
            ys[(np.abs(z0v * cf - y0v * sf) > h / 2 + EPS) | (ys >= cap / 2 + fw)] = -1.0
            for j, d in enumerate(grid.depths):
                inside = (xv >= d - L - EPS) & (xv <= d + r + EPS)
                per_pair[sl, j] = np.where(inside, ys, -1.0).max(axis=0, initial=-1.0)
        extent = np.maximum(extent, per_pair[inverse.ravel(), depth])
    return np.where(extent >= 0, np.minimum(2 * extent + s.width_margin, cap), cap)
