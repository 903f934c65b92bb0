"""The MRGNC grasp metric (docs/rules.md, "Scores" -> "Grasp"), shared by the benchmark and the grasp labels.

Each grasp scores `C * (14 * min(S_n / 500, 1) + 20 * (2 - S_fc))`:
- `C`: graspnetAPI's ModelFreeCollisionDetector on the model points voxel-downsampled at 0.01 m;
- `S_fc`: the smallest friction coefficient at which dexnet's antipodal test (use_abs_value=True)
  holds for the two contacts the jaws make closing along the closing axis through t + depth * a;
- `S_n`: the model points in the closing volume whose normal is within 30 deg of the approach line.

Contacts are found on the dense model points, not on a mesh or an SDF. Each point within
`line_radius` of the closing line stands for its tangent plane (its position and normal), and
the line meets the surface where it crosses that plane, if the crossing lies within
`line_radius` of the point. Each jaw travels only from its own end to the centre of the line
(dexnet's close_fingers) and touches the first crossing it meets: jaw 1 the largest coordinate
s in [0, w/2], jaw 2 the smallest in [-w/2, 0]. A jaw that meets none before the centre gives no
contact, and the grasp is not force-closure; a crossing at the centre belongs to both travels.
The contact lies on the line at that coordinate (as dexnet's line search puts it), and its
normal is the renormalised mean of the model normals within `line_radius` of it. The default
0.0015 m suits models about 1 mm apart (docs/rules.md); use ~1.5x the spacing otherwise. It was
chosen against an exact reference on a box (`studies/fc_agreement/`): the tangent-plane
crossing, not the points' own coordinates (which smear an oblique face over r / sin(angle) along
the line), and 1.5 mm rather than 2 mm (fewer contacts caught past an edge).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.pointcloud import voxel_downsample

FRICTION_COEFFICIENTS = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.6, 1.8)
NO_FORCE_CLOSURE = 2.0
LINE_RADIUS = 0.0015  # m: how close to the closing line (and to its contact) a model point must be to count
NORMAL_COS = float(np.cos(np.deg2rad(30.0)))  # S_n: |n . a| must exceed this (+ _COS_TOL)
_COS_TOL = 1e-12  # an angle of exactly 30 deg (common on faceted models) is out, whatever the rounding
S_N_CAP = 500
MAX_GRASPS = 10
_ANGLE_TOL = 1e-9  # rad: float slack so an angle exactly at arctan(mu) passes, as intended
_CENTRE_TOL = 1e-9  # m: a surface this close to the centre is at it, for both jaws, whatever the rounding
_CELL_SN = 0.01  # m: cube size of the KD-tree cover of S_n's closing volume
_CHUNK_GRASPS = 512  # grasps per batch (bounds the memory of the grasp-point pairs)
_CHUNK_PAIRS = 4_000_000  # grasp-point pairs per batch of the dense collision test


@dataclass(frozen=True)
class GripperModel:
    """graspnetAPI's gripper as MRGNC scored it (m)."""

    finger_length: float = 0.06
    finger_width: float = 0.01
    approach_dist: float = 0.02
    voxel_size: float = 0.01
    collision_thresh: float = 0.01
    max_width: float = 0.10  # the physical opening; wider grasps are still scored as given


class ObjectModelPoints:
    """The scored object's dense surface model (points, outward unit normals) in the grasps' frame.

    Copies its inputs (read-only) and caches a KD-tree and the voxel-downsampled copies used by C.
    """

    def __init__(self, points: np.ndarray, normals: np.ndarray):
        points = np.array(points, dtype=float)
        normals = np.array(normals, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise ValueError(f"model points must be a non-empty (M, 3) array, got shape {points.shape}")
        if normals.shape != points.shape:
            raise ValueError(f"model normals shape {normals.shape} does not match points {points.shape}")
        if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
            raise ValueError("model points or normals have non-finite entries")
        norms = np.linalg.norm(normals, axis=1, keepdims=True)
        if np.any(norms < 1e-12):
            raise ValueError("model normals must be non-zero")
        normals /= norms
        points.setflags(write=False)
        normals.setflags(write=False)
        self.points, self.normals = points, normals
        self._downsampled: dict[float, np.ndarray] = {}

    @classmethod
    def posed(
        cls, points: np.ndarray, normals: np.ndarray, rotation: np.ndarray, position: np.ndarray
    ) -> ObjectModelPoints:
        """The model of an object given in its own frame, placed in the world by its pose."""
        return cls(points @ rotation.T + position, normals @ rotation.T)

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.points)

    @cached_property
    def columns(self) -> np.ndarray:
        """(3, M) contiguous coordinates (per-axis gathers are much faster than row gathers)."""
        return np.ascontiguousarray(self.points.T)

    @cached_property
    def normal_columns(self) -> np.ndarray:
        """(3, M) contiguous normal components."""
        return np.ascontiguousarray(self.normals.T)

    def collision_points(self, voxel_size: float) -> np.ndarray:
        """The points voxel-downsampled at `voxel_size` (cached), as the collision test sees them."""
        key = float(voxel_size)
        if key not in self._downsampled:
            down = voxel_downsample(self.points, key)
            down.setflags(write=False)
            self._downsampled[key] = down
        return self._downsampled[key]


@dataclass(frozen=True)
class GraspScores:
    """Per-grasp metric terms, (N,) each; score = C * (14 * min(S_n / 500, 1) + 20 * (2 - S_fc))."""

    collision_free: np.ndarray
    s_fc: np.ndarray
    s_n: np.ndarray
    score: np.ndarray

    def __len__(self) -> int:
        return len(self.score)


def _checked(grasps: GraspSet | np.ndarray) -> GraspSet:
    """The grasps as a GraspSet; ValueError on malformed input (the GraspSet also rejects NaN/inf)."""
    if not isinstance(grasps, GraspSet):
        array = np.asarray(grasps, dtype=float)
        if array.ndim != 2 or array.shape[1] != 17:
            raise ValueError(f"grasps must be a GraspSet or an (N, 17) array, got shape {array.shape}")
        grasps = GraspSet(array)
    if np.any(grasps.widths <= 0) or np.any(grasps.heights <= 0):
        raise ValueError("grasp widths and heights must be positive")
    rot = grasps.rotations
    bad = ~np.all(np.abs(rot @ rot.transpose(0, 2, 1) - np.eye(3)) < 1e-4, axis=(1, 2))
    bad |= np.linalg.det(rot) <= 0
    if np.any(bad):
        raise ValueError(f"grasps {np.flatnonzero(bad).tolist()}: R is not a rotation matrix")
    return grasps


def _box_pairs(
    model: ObjectModelPoints,
    rot: np.ndarray,
    origin: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    cell: float,
    aligned_to: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(grasp index, point index, local coordinates) of each model point in each grasp's box.

    Grasp i's box is lo[i] <= (p - origin[i]) @ rot[i] <= hi[i] (closed). It is covered by cubes of
    side `cell`; one dual-tree ball query per cube finds candidates, and a pair is kept only at the
    cube that owns the point, so no pair repeats. Pairs just outside the box may remain: callers
    apply their exact masks to the local coordinates. With `aligned_to` (N, 3), only points whose
    normal is within 30 deg of that line (S_n's test) are kept, early, before the costly local
    coordinates.
    """
    n_cells = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64), 1)
    counts = n_cells.prod(axis=1)
    gid = np.repeat(np.arange(len(rot)), counts)
    k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    ny, nz = n_cells[gid, 1], n_cells[gid, 2]
    index = np.stack([k // (ny * nz), (k // nz) % ny, k % nz])  # (3, cells): each cell's cube
    centres = origin[gid] + np.einsum("nij,jn->ni", rot[gid], lo[gid].T + (index + 0.5) * cell)
    radius = 0.5 * np.sqrt(3.0) * cell + 1e-12
    pairs = model.tree.sparse_distance_matrix(cKDTree(centres), radius, output_type="ndarray")
    pj, ci = pairs["i"], pairs["j"]
    g = gid[ci]
    if aligned_to is not None:
        axis, nc = np.ascontiguousarray(aligned_to.T), model.normal_columns
        keep = np.abs(sum(nc[k][pj] * axis[k][g] for k in range(3))) > NORMAL_COS + _COS_TOL
        ci, pj, g = ci[keep], pj[keep], g[keep]
    # Column-wise from here on: 1-D gathers from contiguous arrays are far faster than row gathers.
    rc, oc, lc, top = (np.ascontiguousarray(a.T) for a in (rot.reshape(-1, 9), origin, lo, n_cells - 1))
    offset = [model.columns[j][pj] - oc[j][g] for j in range(3)]
    local = [sum(offset[j] * rc[3 * j + k][g] for j in range(3)) for k in range(3)]
    keep = np.ones(len(g), dtype=bool)
    for k in range(3):
        keep &= np.clip(np.floor((local[k] - lc[k][g]) / cell), 0, top[k][g]) == index[k][ci]
    return g[keep], pj[keep], np.stack([x[keep] for x in local], axis=1)


def _chunks(n: int, size: int = _CHUNK_GRASPS):
    return (slice(i, min(i + size, n)) for i in range(0, n, size))


def collision_free(grasps: GraspSet, model: ObjectModelPoints, gripper: GripperModel = GripperModel()) -> np.ndarray:
    """(N,) bool C: graspnetAPI's ModelFreeCollisionDetector.detect, masks and volume to the letter."""
    grasps = _checked(grasps)
    pts = model.collision_points(gripper.voxel_size)
    L, fw = gripper.finger_length, gripper.finger_width
    approach = max(gripper.approach_dist, fw)  # as graspnetAPI
    out = np.ones(len(grasps), dtype=bool)
    for sl in _chunks(len(grasps), max(1, _CHUNK_PAIRS // len(pts))):
        t, rot = grasps.translations[sl], grasps.rotations[sl]
        h, w, d = (grasps.heights[sl, None], grasps.widths[sl, None], grasps.depths[sl, None])
        p = np.matmul(pts[None, :, :] - t[:, None, :], rot)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        in_height = (z > -h / 2) & (z < h / 2)
        in_span = (y > -(w / 2 + fw)) & (y < w / 2 + fw)
        left = (y > -(w / 2 + fw)) & (y < -w / 2)
        right = (y < w / 2 + fw) & (y > w / 2)
        fingers = (x > d - L) & (x < d) & (left | right)
        bottom = (x <= d - L) & (x > d - L - fw) & in_span
        shifting = (x <= d - L - fw) & (x > d - L - fw - approach) & in_span
        hits = (in_height & (fingers | bottom | shifting)).sum(axis=1)
        volume = (2 * h * L * fw + h * (w + 2 * fw) * fw + h * (w + 2 * fw) * approach).ravel()
        volume = volume / gripper.voxel_size**3
        out[sl] = ~(hits / (volume + 1e-6) > gripper.collision_thresh)
    return out


def _contact_normals(model: ObjectModelPoints, contacts: np.ndarray, radius: float) -> np.ndarray:
    """(K, 3) renormalised mean normal of the model points within `radius` of each contact point."""
    neighbours = model.tree.query_ball_point(contacts, radius)
    lengths = np.fromiter((len(n) for n in neighbours), dtype=np.int64, count=len(contacts))
    flat = np.fromiter((j for n in neighbours for j in n), dtype=np.int64, count=int(lengths.sum()))
    owner = np.repeat(np.arange(len(contacts)), lengths)
    sums = np.stack(
        [np.bincount(owner, weights=model.normals[flat, k], minlength=len(contacts)) for k in range(3)], axis=1
    )
    norms = np.linalg.norm(sums, axis=1, keepdims=True)
    return np.divide(sums, norms, out=np.zeros_like(sums), where=norms > 1e-9)


def _jaw_contacts(
    model: ObjectModelPoints, rot: np.ndarray, t: np.ndarray, w: np.ndarray, d: np.ndarray, line_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """(s1, s2), (n,) each: where jaw 1 and jaw 2 meet the surface on the closing axis, nan where they do not.

    Each model point p within `line_radius` of the closing line (through c = t + d * a along b)
    stands for its tangent plane, which the line crosses at s* = (p - c) . n / (b . n); that crossing
    counts where it lies within `line_radius` of p (so on the sampled surface, not on a plane's
    extension far from it) and within the jaws' span |s*| <= w/2. Jaw 1 travels from s = +w/2 down
    to the centre s = 0 and stops at the first crossing, the largest s* in [0, w/2]; jaw 2 from -w/2
    up to the centre, the smallest s* in [-w/2, 0]. The centre ends both travels and belongs to both
    (within _CENTRE_TOL, so that rounding in a moved frame does not decide): a face lying exactly at
    the centre is met by the jaw on its open side.
    """
    n = len(w)
    r = np.full_like(w, line_radius)
    lo = np.stack([d - r, -w / 2 - r, -r], axis=1)
    hi = np.stack([d + r, w / 2 + r, r], axis=1)
    g, pj, local = _box_pairs(model, rot, t, lo, hi, 2 * line_radius)
    ox, s, oz = local[:, 0] - d[g], local[:, 1], local[:, 2]
    on = ox**2 + oz**2 <= line_radius**2
    g, pj, ox, s, oz = g[on], pj[on], ox[on], s[on], oz[on]
    # the point's normal in the grasp frame (approach, closing, height components)
    nc, rc = model.normal_columns, np.ascontiguousarray(rot.reshape(-1, 9).T)
    normal = [sum(nc[j][pj] * rc[3 * j + k][g] for j in range(3)) for k in range(3)]
    lift = np.divide(ox * normal[0] + oz * normal[2], normal[1], out=np.full_like(s, np.inf), where=normal[1] != 0)
    star = s + lift  # where the line crosses the point's tangent plane; |x* - p|^2 = ox^2 + oz^2 + lift^2
    keep = (ox**2 + oz**2 + lift**2 <= line_radius**2) & (np.abs(star) <= w[g] / 2)
    g, star = g[keep], star[keep]
    s1, s2 = np.full(n, -np.inf), np.full(n, np.inf)
    upper, lower = star >= -_CENTRE_TOL, star <= _CENTRE_TOL
    np.maximum.at(s1, g[upper], star[upper])
    np.minimum.at(s2, g[lower], star[lower])
    return np.where(np.isfinite(s1), s1, np.nan), np.where(np.isfinite(s2), s2, np.nan)


def force_closure_coefficient(
    grasps: GraspSet, model: ObjectModelPoints, gripper: GripperModel = GripperModel(), line_radius: float = LINE_RADIUS
) -> np.ndarray:
    """(N,) S_fc: the smallest mu of FRICTION_COEFFICIENTS at which the grasp is force-closure, else 2.

    The closing line passes through t + depth * a along b. Each jaw travels only from its own end
    to the centre (dexnet's close_fingers): jaw 1 from +w/2 toward -b meets the surface at the
    largest coordinate s in [0, w/2] where the line crosses the tangent plane of a model point
    within `line_radius` of it, jaw 2 from -w/2 at the smallest such s in [-w/2, 0]
    (`_jaw_contacts`). A jaw that meets nothing before the centre gives no contact, so an object
    lying wholly on one side of the centre scores 2. A crossing exactly at the centre belongs to
    both travels: a plate there is met on each face by the jaw on that side. Two contacts at the
    same s (a single point or a single sheet at the centre) are no grasp either: the line between
    them is undefined (dexnet's same-point rule). Otherwise both contacts lie on the line, so the
    line between them is b, and the antipodal test at mu is arccos(|n_i . b|) <= arctan(mu) for
    both contact normals n_i, each the mean model normal within `line_radius` of its contact.
    `gripper` is unused (API symmetry).
    """
    grasps = _checked(grasps)
    if line_radius <= 0:
        raise ValueError(f"line_radius must be positive, got {line_radius}")
    out = np.full(len(grasps), NO_FORCE_CLOSURE)
    mus = np.array(FRICTION_COEFFICIENTS)
    for sl in _chunks(len(grasps)):
        rot, t, w, d = grasps.rotations[sl], grasps.translations[sl], grasps.widths[sl], grasps.depths[sl]
        s1, s2 = _jaw_contacts(model, rot, t, w, d, line_radius)
        gg = np.flatnonzero(s1 - s2 > _CENTRE_TOL)  # both jaws met the surface, at distinct points
        if len(gg) == 0:
            continue
        m = len(gg)
        centre = t[gg] + d[gg, None] * rot[gg, :, 0]
        b = rot[gg, :, 1]
        contacts = np.concatenate([centre + s1[gg, None] * b, centre + s2[gg, None] * b])
        # The crossing's own model point lies within line_radius of its contact; the slack keeps it in.
        normals = _contact_normals(model, contacts, line_radius * (1 + 1e-9))
        cos = np.minimum(np.abs(np.einsum("ni,ni->n", normals[:m], b)), np.abs(np.einsum("ni,ni->n", normals[m:], b)))
        alpha = np.arccos(np.clip(cos, 0.0, 1.0))  # a cancelled (zero) normal gives 90 deg: no mu
        passes = alpha[:, None] <= np.arctan(mus)[None, :] + _ANGLE_TOL
        best = np.where(passes.any(axis=1), mus[np.argmax(passes, axis=1)], NO_FORCE_CLOSURE)
        out[np.arange(len(grasps))[sl][gg]] = best
    return out


def normal_aligned_count(grasps: GraspSet, model: ObjectModelPoints) -> np.ndarray:
    """(N,) int S_n: model points with 0 <= x <= d, |y| <= w/2, |z| <= h/2 in the grasp frame whose
    normal makes an unsigned angle < 30 deg with the approach axis (|n . a| > cos 30 deg + 1e-12)."""
    grasps = _checked(grasps)
    out = np.zeros(len(grasps), dtype=np.int64)
    for sl in _chunks(len(grasps)):
        rot, t = grasps.rotations[sl], grasps.translations[sl]
        w, h, d = grasps.widths[sl], grasps.heights[sl], grasps.depths[sl]
        lo = np.stack([np.minimum(d, 0.0), -w / 2, -h / 2], axis=1)
        hi = np.stack([np.maximum(d, 0.0), w / 2, h / 2], axis=1)
        g, _, p = _box_pairs(model, rot, t, lo, hi, _CELL_SN, aligned_to=rot[:, :, 0])
        inside = (p[:, 0] >= 0) & (p[:, 0] <= d[g]) & (np.abs(p[:, 1]) <= w[g] / 2) & (np.abs(p[:, 2]) <= h[g] / 2)
        out[sl] = np.bincount(g[inside], minlength=len(rot))
    return out


def grasp_scores(
    grasps: GraspSet, model: ObjectModelPoints, gripper: GripperModel = GripperModel(), line_radius: float = LINE_RADIUS
) -> GraspScores:
    """All metric terms of every grasp, and its score (0..50)."""
    grasps = _checked(grasps)
    c = collision_free(grasps, model, gripper)
    s_fc = force_closure_coefficient(grasps, model, gripper, line_radius)
    s_n = normal_aligned_count(grasps, model)
    score = c * (14.0 * np.minimum(s_n / S_N_CAP, 1.0) + 20.0 * (2.0 - s_fc))
    return GraspScores(collision_free=c, s_fc=s_fc, s_n=s_n, score=score)


def mean_grasp_score(
    grasps: GraspSet,
    model: ObjectModelPoints,
    max_grasps: int = MAX_GRASPS,
    gripper: GripperModel = GripperModel(),
    line_radius: float = LINE_RADIUS,
) -> tuple[float, GraspScores]:
    """The episode's grasp score: the MEAN score of the first `max_grasps` submitted (0 if none),
    with the terms of those kept grasps."""
    kept = _checked(grasps[:max_grasps])  # what is past the first `max_grasps` is dropped unread
    scores = grasp_scores(kept, model, gripper, line_radius)
    return (float(scores.score.mean()) if len(kept) else 0.0), scores
