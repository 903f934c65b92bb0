"""Convex primitive builders and union-of-convex-parts geometry.

Every part is the convex hull of a point set, because MuJoCo collides a mesh
as its convex hull: building concave objects from convex pieces keeps the
rendered, collided and grasp-scored shapes identical.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import ConvexHull

RGBA = tuple[float, float, float, float]
_PARALLEL = 0.9999  # |cos| above which two face normals count as parallel


@dataclass(frozen=True, eq=False)
class ConvexPart:
    """One convex piece: hull vertices, outward CCW triangles and a colour."""

    vertices: np.ndarray  # (V, 3) float64, object frame, metres
    faces: np.ndarray  # (F, 3) int64, outward (CCW seen from outside)
    rgba: RGBA

    @cached_property
    def half_spaces(self) -> np.ndarray:
        """(H, 4) unit outward planes [n, d]; a point x is inside iff n.x + d <= 0."""
        return np.unique(np.round(ConvexHull(self.vertices).equations, 12), axis=0)


def hull_part(points: np.ndarray | Sequence, rgba: RGBA) -> ConvexPart:
    """Convex hull of ``points`` as a part, keeping only hull vertices, faces wound outward."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    hull = ConvexHull(pts)
    keep = np.sort(hull.vertices)
    remap = np.full(len(pts), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    verts = pts[keep].copy()
    faces = remap[hull.simplices].astype(np.int64)
    tri = verts[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum("ij,ij->i", cross, hull.equations[:, :3]) < 0
    faces[flip] = faces[flip][:, ::-1]
    verts.flags.writeable = False
    faces.flags.writeable = False
    return ConvexPart(verts, faces, tuple(float(c) for c in rgba))


def transformed(
    part: ConvexPart, rotation: np.ndarray | None = None, translation: Sequence[float] = (0.0, 0.0, 0.0)
) -> ConvexPart:
    """Rigidly move a part (a proper rotation keeps the face winding outward)."""
    verts = part.vertices if rotation is None else part.vertices @ np.asarray(rotation).T
    verts = verts + np.asarray(translation, dtype=np.float64)
    verts.flags.writeable = False
    return ConvexPart(verts, part.faces, part.rgba)


def rot_y(angle: float) -> np.ndarray:
    """Rotation matrix about y."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation matrix about z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


# ----------------------------------------------------------------------------- primitives


def ring(rx: float, ry: float, z: float, n: int, phase: float = 0.0) -> np.ndarray:
    """(n, 3) points of an axis-aligned ellipse at height z (one point if degenerate)."""
    if rx <= 0.0 and ry <= 0.0:
        return np.array([[0.0, 0.0, z]])
    a = phase + 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([rx * np.cos(a), ry * np.sin(a), np.full(n, z)])


def box(size: Sequence[float], rgba: RGBA, center: Sequence[float] = (0, 0, 0), yaw: float = 0.0) -> ConvexPart:
    """Axis-aligned (then yawed about z) box of full ``size`` centred at ``center``."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    pts = corners * (np.asarray(size, float) / 2.0) @ rot_z(yaw).T + np.asarray(center, float)
    return hull_part(pts, rgba)


def prism(polygon_xy: np.ndarray | Sequence, z0: float, z1: float, rgba: RGBA) -> ConvexPart:
    """Hull of a planar xy point set extruded from z0 to z1."""
    poly = np.asarray(polygon_xy, dtype=np.float64).reshape(-1, 2)
    lo = np.column_stack([poly, np.full(len(poly), z0)])
    hi = np.column_stack([poly, np.full(len(poly), z1)])
    return hull_part(np.vstack([lo, hi]), rgba)


def rounded_rect(width: float, depth: float, radius: float, n_corner: int = 4) -> np.ndarray:
    """(4 * n_corner, 2) convex outline of a rectangle with rounded corners."""
    hx, hy = width / 2.0 - radius, depth / 2.0 - radius
    pts = []
    for k, (cx, cy) in enumerate([(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]):
        a = np.linspace(k * np.pi / 2, (k + 1) * np.pi / 2, n_corner)
        pts.append(np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a)]))
    return np.vstack(pts)


def lathe(
    profile: Sequence[tuple[float, float]],
    rgba: RGBA,
    segments: int = 24,
    scale_xy: tuple[float, float] = (1.0, 1.0),
    phase: float = 0.0,
) -> list[ConvexPart]:
    """Solid of revolution of a (radius, z) profile about the z axis, z strictly increasing.

    The profile is split into maximal runs where the radius is a concave function of z;
    each run's revolved solid is convex, so a necked profile (pear, bottle) becomes a
    stack of convex bands sharing their boundary rings.
    """
    prof = np.asarray(profile, dtype=np.float64)
    if np.any(np.diff(prof[:, 1]) <= 0):
        raise ValueError("lathe profile z must be strictly increasing")
    slopes = np.diff(prof[:, 0]) / np.diff(prof[:, 1])
    runs, start = [], 0
    for i in range(1, len(slopes)):
        if slopes[i] > slopes[i - 1] + 1e-9:
            runs.append((start, i))
            start = i
    runs.append((start, len(prof) - 1))
    sx, sy = scale_xy
    parts = []
    for a, b in runs:
        rings = [ring(r * sx, r * sy, z, segments, phase) for r, z in prof[a : b + 1]]
        parts.append(hull_part(np.vstack(rings), rgba))
    return parts


def section(
    center: Sequence[float], u: Sequence[float], v: Sequence[float], a: float, b: float, n: int, phase: float = 0.0
) -> np.ndarray:
    """(n, 3) points of an ellipse with semi-axes a along u and b along v around center."""
    ang = phase + 2.0 * np.pi * np.arange(n) / n
    return np.asarray(center, float) + np.outer(a * np.cos(ang), u) + np.outer(b * np.sin(ang), v)


def rect_section(center: Sequence[float], u: Sequence[float], v: Sequence[float], a: float, b: float) -> np.ndarray:
    """(4, 3) corners of a rectangle with half-sizes a along u and b along v."""
    return section(center, u, v, a * np.sqrt(2.0), b * np.sqrt(2.0), 4, np.pi / 4)


def loft(sections: Sequence[np.ndarray], rgbas: Sequence[RGBA]) -> list[ConvexPart]:
    """Chain of convex hulls between consecutive cross-sections (arcs, handles)."""
    return [hull_part(np.vstack([s0, s1]), c) for s0, s1, c in zip(sections[:-1], sections[1:], rgbas)]


def annular_wedges(
    r_in: Sequence[float], r_out: Sequence[float], zs: Sequence[float], sectors: int, rgba: RGBA, phase: float = 0.0
) -> list[list[ConvexPart]]:
    """Thick wall of revolution split into convex wedges, one list per height band.

    Band k spans zs[k]..zs[k+1] with inner/outer radii r_in[k], r_out[k] at its levels;
    sector s spans angles phase + [s, s+1] * 2pi/sectors.  The outer arc gets a midpoint
    so the outside is a 2*sectors-gon; adjacent wedges share their planar faces exactly.
    """
    step = 2.0 * np.pi / sectors
    bands = []
    for k in range(len(zs) - 1):
        band = []
        for s in range(sectors):
            a0 = phase + s * step
            pts = []
            for lvl in (k, k + 1):
                for ang in (a0, a0 + step):
                    pts.append([r_in[lvl] * np.cos(ang), r_in[lvl] * np.sin(ang), zs[lvl]])
                for ang in (a0, a0 + step / 2, a0 + step):
                    pts.append([r_out[lvl] * np.cos(ang), r_out[lvl] * np.sin(ang), zs[lvl]])
            band.append(hull_part(pts, rgba))
        bands.append(band)
    return bands


# ----------------------------------------------------------------------------- measures


def _signed_tetra(part: ConvexPart) -> tuple[np.ndarray, np.ndarray]:
    """Signed volumes and centroids of the tetrahedra (origin, face) of a closed mesh."""
    tri = part.vertices[part.faces]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0
    return vol, tri.sum(axis=1) / 4.0


def mesh_volume(part: ConvexPart) -> float:
    """Enclosed volume (m^3) by the divergence theorem; positive for outward winding."""
    return float(_signed_tetra(part)[0].sum())


def mesh_centroid(part: ConvexPart) -> np.ndarray:
    """Centre of volume (3,) of a part."""
    vol, cen = _signed_tetra(part)
    return (vol[:, None] * cen).sum(axis=0) / vol.sum()


def mesh_area(part: ConvexPart) -> float:
    """Surface area (m^2) of a part."""
    tri = part.vertices[part.faces]
    return float(0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())


def signed_distances(points: np.ndarray, part: ConvexPart) -> np.ndarray:
    """(N,) max plane distance: < 0 strictly inside, > 0 outside (exact sign, approx. value)."""
    hs = part.half_spaces
    return (points @ hs[:, :3].T + hs[:, 3]).max(axis=1)


# ----------------------------------------------------------------------------- surface sampling


def _sample_part(part: ConvexPart, spacing: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform points on one part's hull with their face normals."""
    tri = part.vertices[part.faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    cross = np.cross(e1, e2)
    dbl = np.linalg.norm(cross, axis=1)
    n = round(0.5 * dbl.sum() / spacing**2)
    f = rng.choice(len(dbl), size=n, p=dbl / dbl.sum())
    u, v = rng.random((2, n))
    over = u + v > 1.0
    u[over], v[over] = 1.0 - u[over], 1.0 - v[over]
    pts = tri[f, 0] + u[:, None] * e1[f] + v[:, None] * e2[f]
    return pts, cross[f] / dbl[f, None]


def sample_union_surface(
    parts: Sequence[ConvexPart], spacing: float, rng: np.random.Generator, tol: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) and outward unit normals (N, 3) on the surface of a union of parts.

    Each part is sampled at one point per spacing^2; a point is dropped when it lies inside
    another part, on a face shared with an opposite-facing face (interior of the union), or
    on a coplanar same-facing face of a lower-index part (so overlaps are sampled once).
    """
    samples = [_sample_part(p, spacing, rng) for p in parts]
    lo = np.array([p.vertices.min(axis=0) for p in parts]) - tol
    hi = np.array([p.vertices.max(axis=0) for p in parts]) + tol
    out_p, out_n = [], []
    for i, (pts, nrm) in enumerate(samples):
        keep = np.ones(len(pts), dtype=bool)
        for j, other in enumerate(parts):
            if j == i or np.any(lo[j] > hi[i]) or np.any(hi[j] < lo[i]):
                continue
            idx = np.flatnonzero(keep & np.all((pts >= lo[j]) & (pts <= hi[j]), axis=1))
            if idx.size == 0:
                continue
            hs = other.half_spaces
            dist = pts[idx] @ hs[:, :3].T + hs[:, 3]
            dmax = dist.max(axis=1)
            drop = dmax < -tol
            near = np.flatnonzero((~drop) & (dmax <= tol))
            if near.size:
                active = dist[near] > -tol
                cos = nrm[idx[near]] @ hs[:, :3].T
                opposite = np.any(active & (cos < -_PARALLEL), axis=1)
                same = np.any(active & (cos > _PARALLEL), axis=1)
                drop[near] = opposite | (same & (j < i))
            keep[idx[drop]] = False
        out_p.append(pts[keep])
        out_n.append(nrm[keep])
    return np.vstack(out_p), np.vstack(out_n)
