"""Tests for the procedural convex-part object models (pcrgn.sim.assets)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from pcrgn.sim.assets.objects import (
    CATEGORIES,
    ObjectModel,
    center_of_mass,
    grasp_width,
    make_object,
    part_masses,
)
from pcrgn.sim.assets.shapes import mesh_area, signed_distances

SEEDS = (0, 1, 7)
CASES = [(c, s) for c in CATEGORIES for s in SEEDS]
REAL_MASS = {  # kg, real-world ranges (YCB-like)
    "crackers_box": (0.36, 0.46),
    "sugar_box": (0.45, 0.57),
    "can": (0.31, 0.39),
    "mustard_bottle": (0.54, 0.67),
    "spam_tin": (0.33, 0.41),
    "banana": (0.05, 0.08),
    "bowl": (0.13, 0.17),
    "mug": (0.1, 0.14),
    "drill": (0.8, 1.0),
    "scissors": (0.07, 0.1),
    "strawberry": (0.012, 0.03),
    "apple": (0.07, 0.2),
    "lemon": (0.03, 0.1),
    "peach": (0.03, 0.15),
    "pear": (0.05, 0.18),
    "orange": (0.05, 0.2),
    "plum": (0.02, 0.04),
    "screwdriver": (0.08, 0.12),
    "ball": (0.05, 0.07),
    "toy": (0.08, 0.12),
}
_MODELS: dict[tuple[str, int], ObjectModel] = {}


def model(category: str, seed: int) -> ObjectModel:
    """Build once per test session (models are immutable)."""
    if (category, seed) not in _MODELS:
        _MODELS[(category, seed)] = make_object(category, seed)
    return _MODELS[(category, seed)]


def outside_all(m: ObjectModel, pts: np.ndarray) -> np.ndarray:
    return np.all([signed_distances(pts, p) > 0 for p in m.parts], axis=0)


def inside_any(m: ObjectModel, pts: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Strictly inside some part (by more than tol)."""
    return np.any([signed_distances(pts, p) < -tol for p in m.parts], axis=0)


def test_categories_and_unknown() -> None:
    assert len(CATEGORIES) == 20 and CATEGORIES[0] == "crackers_box" and CATEGORIES[-1] == "toy"
    with pytest.raises(ValueError, match="crackers_box"):
        make_object("teapot", 0)


@pytest.mark.parametrize("category", CATEGORIES)
def test_determinism(category: str) -> None:
    a, b = make_object(category, 3), make_object(category, 3)
    assert a.part_names == b.part_names and a.mass == b.mass
    for pa, pb in zip(a.parts, b.parts, strict=True):
        np.testing.assert_array_equal(pa.vertices, pb.vertices)
        np.testing.assert_array_equal(pa.faces, pb.faces)
        assert pa.rgba == pb.rgba
    np.testing.assert_array_equal(a.surface_points(0.003)[0], b.surface_points(0.003)[0])
    assert not np.allclose(a.extents, make_object(category, 4).extents)


@pytest.mark.parametrize("category,seed", CASES)
def test_parts_are_closed_outward_hulls(category: str, seed: int) -> None:
    m = model(category, seed)
    assert 1 <= len(m.parts) <= 40 and len(m.part_names) == len(m.parts)
    for p in m.parts:
        assert p.vertices.dtype == np.float64 and p.faces.dtype == np.int64
        assert len(p.vertices) <= 200
        mesh = trimesh.Trimesh(p.vertices, p.faces, process=False)
        assert mesh.is_watertight and mesh.volume > 0
        assert np.isclose(mesh.volume, ConvexHull(p.vertices).volume, rtol=1e-9)
        assert len(p.rgba) == 4 and p.rgba[3] == 1.0 and all(0 <= c <= 1 for c in p.rgba)


@pytest.mark.parametrize("category,seed", CASES)
def test_frame_size_grasp_mass(category: str, seed: int) -> None:
    m = model(category, seed)
    verts = np.vstack([p.vertices for p in m.parts])
    np.testing.assert_allclose(0.5 * (verts.min(0) + verts.max(0)), 0.0, atol=1e-9)
    assert abs(m.bottom_z + m.extents[2] / 2) < 1e-9
    assert np.all(m.extents < 0.25) and np.all(m.extents > 0.005)
    assert grasp_width(m) <= 0.09
    lo, hi = REAL_MASS[category]
    assert lo <= m.mass <= hi
    np.testing.assert_allclose(part_masses(m).sum(), m.mass)
    assert np.all(part_masses(m) > 0)


@pytest.mark.parametrize("category,seed", CASES)
def test_statically_stable(category: str, seed: int) -> None:
    m = model(category, seed)
    verts = np.vstack([p.vertices for p in m.parts])
    foot = verts[verts[:, 2] <= m.bottom_z + 0.002, :2]
    hull = ConvexHull(foot)
    margin = -(hull.equations[:, :2] @ center_of_mass(m)[:2] + hull.equations[:, 2]).max()
    assert margin > 0.003, f"centre of mass only {margin * 1e3:.1f} mm inside support"


@pytest.mark.parametrize("category,seed", CASES)
def test_surface_points(category: str, seed: int) -> None:
    spacing = 0.002
    m = model(category, seed)
    pts, nrm = m.surface_points(spacing)
    area = sum(mesh_area(p) for p in m.parts)
    assert 0.5 * area / spacing**2 <= len(pts) <= 1.02 * area / spacing**2
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-9)
    assert m.surface_points(spacing)[0] is pts  # cached
    assert not pts.flags.writeable
    sub = np.random.default_rng(0).choice(len(pts), size=min(400, len(pts)), replace=False)
    p, n = pts[sub], nrm[sub]
    # a 10 um step fails only within ~10 um of a crease, but for most points of a kept
    # interior (shared) face
    assert outside_all(m, p + 1e-5 * n).mean() >= 0.995
    assert inside_any(m, p - 1e-5 * n).mean() >= 0.995
    # millimetre steps: fail only near concave creases / acute edges (mug handle root,
    # scissor blades crossing, thin rim tops), so a small fraction is allowed
    assert outside_all(m, p + 0.002 * n).mean() >= 0.97
    assert inside_any(m, p - 0.0005 * n).mean() >= 0.98


def test_default_density() -> None:
    m = make_object("crackers_box", 11)  # the largest surface, ~0.11 m^2
    pts, nrm = m.surface_points()
    area = mesh_area(m.parts[0])
    assert abs(len(pts) - area / 1e-6) < 0.01 * area / 1e-6
    assert pts.shape == nrm.shape == (len(pts), 3)


@pytest.mark.parametrize("category", ["bowl", "mug", "scissors"])
def test_union_drops_interior_faces(category: str) -> None:
    """Shared or overlapping faces between parts are not sampled: no point lies inside
    another part by more than the sampler's 1 um coplanarity tolerance."""
    m = model(category, 0)
    pts, _ = m.surface_points(0.002)
    assert not inside_any(m, pts, tol=2e-6).any()
    area = sum(mesh_area(p) for p in m.parts)
    assert len(pts) < 0.95 * area / 0.002**2  # the shared faces really were dropped


@pytest.mark.parametrize("category", ["bowl", "mug"])
@pytest.mark.parametrize("seed", SEEDS)
def test_concave_cavity(category: str, seed: int) -> None:
    m = model(category, seed)
    floor = m.parts[m.part_names.index("bottom")].vertices[:, 2].max()
    probes = np.array([[0.0, 0.0, floor + 0.002], [0.0, 0.0, 0.5 * (floor + m.extents[2] / 2)]])
    assert outside_all(m, probes).all()
    if category == "mug":  # the hole between handle and wall
        handle = np.vstack([p.vertices for p, n in zip(m.parts, m.part_names) if n.startswith("handle")])
        wall_x = max(p.vertices[:, 0].max() for p, n in zip(m.parts, m.part_names) if n.startswith("wall"))
        hole = [[0.5 * (wall_x + handle[:, 0].max() - 0.008), 0.0, handle[:, 2].mean()]]
        assert outside_all(m, np.array(hole)).all()
