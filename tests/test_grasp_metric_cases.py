"""Hand-worked cases of the MRGNC grasp metric (docs/rules.md, "Scores" -> "Grasp"), term by term.

Each expected value is derived from docs/rules.md's formulas in the test's docstring or comments; the
models are synthetic (1 mm point grids with exact outward normals) so that every count is exact.
Frame conventions (docs/rules.md, "Geometry conventions"): R = [approach a | closing b | height c],
local coordinates of a point p are (p - t) @ R = (x along a, y along b, z along c).
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pcrgn.bench.episode import FAILED, START_GSP, START_NAV_GOAL, Episode, EpisodeLog
from pcrgn.bench.rules import Rules
from pcrgn.geometry.grasp_quality import (
    FRICTION_COEFFICIENTS,
    ObjectModelPoints,
    collision_free,
    force_closure_coefficient,
    grasp_scores,
    mean_grasp_score,
    normal_aligned_count,
)
from pcrgn.geometry.grasps import GraspSet

X, Y, Z = np.eye(3)
MM = 0.001
# A fixed, generic rigid motion: every frame-dependent case is also checked after applying it.
Q = Rotation.from_euler("xyz", [0.3, -0.5, 1.1]).as_matrix()
Q_T = np.array([0.2, -0.1, 0.5])


# ----- models and grasps ------------------------------------------------------------------------
def cells(n: int, spacing: float = MM) -> np.ndarray:
    """n cell centres of a `spacing` grid centred on 0: +-spacing/2, +-3 spacing/2, ..."""
    return (np.arange(n) + 0.5) * spacing - n * spacing / 2


def box_surface(size: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Origin-centred box: 1 mm cell centres on each face (a x b face -> round(a/1mm)*round(b/1mm) points)."""
    half = np.asarray(size, dtype=float) / 2
    points, normals = [], []
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        gu, gv = (g.ravel() for g in np.meshgrid(cells(round(2 * half[u] / MM)), cells(round(2 * half[v] / MM))))
        for sign in (1.0, -1.0):
            p = np.zeros((len(gu), 3))
            p[:, u], p[:, v], p[:, axis] = gu, gv, sign * half[axis]
            n = np.zeros_like(p)
            n[:, axis] = sign
            points.append(p)
            normals.append(n)
    return np.vstack(points), np.vstack(normals)


def patch(centre, normal, nu: int = 30, nv: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """A flat nu x nv patch of 1 mm cells centred on `centre`, all normals = `normal` (unit)."""
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    helper = X if abs(normal[0]) < 0.9 else Y
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    gu, gv = (g.ravel() for g in np.meshgrid(cells(nu), cells(nv), indexing="ij"))
    points = np.asarray(centre, dtype=float) + gu[:, None] * u + gv[:, None] * v
    return points, np.tile(normal, (len(points), 1))


def cylinder_side(radius: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """The side of a cylinder on the z axis, ~1 mm apart (188 x 100 points for r = 0.03, h = 0.1),
    outward radial normals (no caps: the cases using it close across the middle, z = 0)."""
    n_theta = round(2 * np.pi * radius / MM)
    theta = (np.arange(n_theta) + 0.5) * 2 * np.pi / n_theta
    tt, zz = (g.ravel() for g in np.meshgrid(theta, cells(round(height / MM)), indexing="ij"))
    normals = np.stack([np.cos(tt), np.sin(tt), np.zeros_like(tt)], axis=1)
    return normals * [radius, radius, 0.0] + zz[:, None] * Z, normals


def model_of(*parts: tuple[np.ndarray, np.ndarray]) -> ObjectModelPoints:
    return ObjectModelPoints(np.vstack([p for p, _ in parts]), np.vstack([n for _, n in parts]))


def moved(model: ObjectModelPoints) -> ObjectModelPoints:
    """The model after the rigid motion (Q, Q_T)."""
    return ObjectModelPoints(model.points @ Q.T + Q_T, model.normals @ Q.T)


def frame(approach, closing) -> np.ndarray:
    """R with columns approach, closing, approach x closing (the height axis)."""
    approach, closing = np.asarray(approach, float), np.asarray(closing, float)
    return np.column_stack([approach, closing, np.cross(approach, closing)])


def grasp(rotation: np.ndarray, t, width: float, depth: float, height: float = 0.02, motion: bool = False) -> GraspSet:
    """One grasp; with `motion`, expressed after the rigid motion (Q, Q_T) like `moved`."""
    rotation, t = np.asarray(rotation, float), np.asarray(t, float)
    if motion:
        rotation, t = Q @ rotation, Q @ t + Q_T
    return GraspSet.from_poses(rotation[None], t[None], width, depth, heights=height)


def stack(*sets: GraspSet) -> GraspSet:
    return GraspSet(np.vstack([s.array for s in sets]))


def next_mu(alpha: float) -> float:
    """the rules' S_fc for a contact angle alpha (rad): smallest mu with alpha <= arctan(mu), else 2."""
    return next((mu for mu in FRICTION_COEFFICIENTS if alpha <= np.arctan(mu)), 2.0)


# ----- C: the collision test -----------------------------------------------------------------------
# The grasp: identity frame, t = 0, depth d = 0.02, finger length L = 0.06, finger width fw = 0.01,
# approach_dist 0.02. Parts (docs/rules.md): fingers x in (d - L, d) = (-0.04, 0.02), y in +-(w/2, w/2 + fw);
# base plate x in (-0.05, -0.04], |y| < w/2 + fw; approach region x in (-0.07, -0.05], same span;
# all with |z| < h/2. Volume in voxels = h * (2 L fw + (w + 2 fw) * fw + (w + 2 fw) * 0.02) / 0.01^3
#   = h * (0.0012 + 0.03 (w + 0.02)) / 1e-6:
#   w = 0.04, h = 0.10 -> 300 voxels: collision iff hits / 300 > 0.01 iff hits > 3;
#   w = 0.08, h = 0.10 -> 420 voxels: hits > 4.2, so 4 free, 5 collide;
#   w = 0.04, h = 0.05 -> 150 voxels: hits > 1.5, so 1 free, 2 collide.
# Each hit is one occupied 1 cm voxel after downsampling: a 10 x 10 grid of 1 mm points around a
# voxel centre (100 points, which raw would collide at once). An anchor point at (-1, -1, -1) fixes
# Open3D's voxel grid (origin = min - 0.005 = -1.005): voxels are centred on multiples of 0.01 m,
# and each 10 x 10 block (offsets +-0.5 .. +-4.5 mm) fills exactly one voxel, its mean at the centre.
ANCHOR = (np.array([[-1.0, -1.0, -1.0]]), np.array([[0.0, 0.0, 1.0]]))
OFFSETS = cells(10)  # -0.0045 .. 0.0045
XZ_CENTRES = [(-0.03, -0.02), (-0.02, -0.01), (-0.01, 0.0), (0.0, 0.01), (0.01, 0.02)]  # finger: (x, z)
YZ_CENTRES = [(-0.02, -0.02), (-0.01, -0.01), (0.0, 0.0), (0.01, 0.01), (0.02, 0.02)]  # base/approach: (y, z)
D = 0.02


def voxel_blocks(axis: int, value: float, centres, u_offsets: np.ndarray = OFFSETS) -> tuple[np.ndarray, np.ndarray]:
    """For each (u, v) centre, a 1 mm grid block in the plane p[axis] = value (u, v the other axes)."""
    u, v = [k for k in range(3) if k != axis]
    blocks = []
    for cu, cv in centres:
        gu, gv = (g.ravel() for g in np.meshgrid(cu + u_offsets, cv + OFFSETS, indexing="ij"))
        p = np.full((len(gu), 3), value)
        p[:, u], p[:, v] = gu, gv
        blocks.append(p)
    points = np.vstack(blocks)
    normal = np.zeros(3)
    normal[axis] = 1.0
    return points, np.tile(normal, (len(points), 1))


def part_blocks(part: str, width: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """k one-voxel blocks whose voxel means lie inside `part` of the grasp above."""
    if part == "left finger":  # plane y = -(w/2 + 6 mm), inside (-(w/2 + fw), -w/2)
        return voxel_blocks(1, -(width / 2 + 0.006), XZ_CENTRES[:k])
    if part == "right finger":
        return voxel_blocks(1, width / 2 + 0.006, XZ_CENTRES[:k])
    if part == "base plate":  # plane x = -0.046, inside (-0.05, -0.04]
        return voxel_blocks(0, -0.046, YZ_CENTRES[:k])
    if part == "approach region":  # plane x = -0.062, inside (-0.07, -0.05]
        return voxel_blocks(0, -0.062, YZ_CENTRES[:k])
    raise ValueError(part)


COLLISION_CASES = [
    (w, h, part, k, k <= limit)
    for w, h, ks, limit in [(0.04, 0.10, (2, 3, 4), 3), (0.08, 0.10, (4, 5), 4), (0.04, 0.05, (1, 2), 1)]
    for part in ("left finger", "right finger", "base plate", "approach region")
    for k in ks
]


@pytest.mark.parametrize("width, height, part, k, free", COLLISION_CASES)
def test_collision_threshold_per_part_after_downsampling(width: float, height: float, part: str, k: int, free: bool):
    """k occupied voxels in one gripper part: free iff k / volume_in_voxels <= 0.01 (see the table above).

    w = 0.04, h = 0.1: 3 voxels give exactly 3 / 300 = 0.01, which does not *exceed* collision_thresh
    (graspnetAPI also adds 1e-6 to the volume), so they are free; 4 collide.
    """
    blocks = part_blocks(part, width, k)
    model = model_of(ANCHOR, blocks)
    assert len(model.collision_points(0.01)) == k + 1  # 100 points per voxel -> 1 each (+ the anchor)
    assert len(blocks[0]) == 100 * k
    g = grasp(np.eye(3), [0, 0, 0], width, D, height)
    assert collision_free(g, model).tolist() == [free]
    # the same in a moved frame: the voxel grid is axis-aligned, so move the downsampled points themselves
    down = ObjectModelPoints(model.collision_points(0.01), np.tile(Z, (k + 1, 1)))
    assert len(moved(down).collision_points(0.01)) == k + 1  # still one point per voxel after the motion
    assert collision_free(grasp(np.eye(3), [0, 0, 0], width, D, height, motion=True), moved(down)).tolist() == [free]


@pytest.mark.parametrize(
    "counts, free",
    [
        ({"left finger": 1, "base plate": 1, "approach region": 1}, True),  # 3 / 300 = 0.01: not above
        ({"left finger": 2, "base plate": 1, "approach region": 1}, False),  # 4 / 300
        ({"left finger": 1, "right finger": 1, "base plate": 2}, False),  # 4 / 300
    ],
)
def test_collision_hits_add_up_over_all_parts(counts: dict[str, int], free: bool):
    """The hits of the fingers, base plate and approach region are summed before the threshold (w 0.04, h 0.1)."""
    # base plate and approach region use the same (y, z) centres but different x planes: distinct voxels
    model = model_of(ANCHOR, *(part_blocks(part, 0.04, k) for part, k in counts.items()))
    assert len(model.collision_points(0.01)) == 1 + sum(counts.values())
    assert collision_free(grasp(np.eye(3), [0, 0, 0], 0.04, D, 0.10), model).tolist() == [free]


@pytest.mark.parametrize("inside, free", [(True, False), (False, True)])
def test_collision_tests_the_voxel_means(inside: bool, free: bool):
    """4 voxels straddling the fingertip plane x = d = 0.02 (voxel [0.015, 0.025) in x), 7 of its 10
    columns each: columns 0.0155..0.0215 have mean x 0.0185 < d (in the finger: 4 > 3 collide);
    columns 0.0185..0.0245 have mean 0.0215 >= d (out: free), although 2 of their 7 columns
    (80 raw points, 80 / 300 >> 0.01) lie inside the finger: C is decided on the downsampled points."""
    offsets = OFFSETS[:7] if inside else OFFSETS[3:]
    centres = [(0.02, z) for z in (-0.03, -0.01, 0.01, 0.03)]
    blocks = voxel_blocks(1, -0.026, centres, u_offsets=offsets)
    raw_in_finger = np.sum(blocks[0][:, 0] < D)
    assert raw_in_finger == (5 if inside else 2) * 10 * 4
    model = model_of(ANCHOR, blocks)
    means = model.collision_points(0.01)[1:]
    assert len(means) == 4 and np.allclose(means[:, 0], 0.0185 if inside else 0.0215)
    assert collision_free(grasp(np.eye(3), [0, 0, 0], 0.04, D, 0.10), model).tolist() == [free]


# ----- S_n: normal-aligned points in the closing volume --------------------------------------------
# A flat 50 x 20 patch in the plane z = 0 (x in +-0.025, y in +-0.01), normals +z. Grasp top-down:
# a = -z, b = +x, c = a x b = (0, -1, 0); t = (0, 0, 0.0005) (half a millimetre above the patch, so that
# no point sits on the volume's x = 0 face, where rounding in a moved frame decides), depth 0.01, width
# 0.06. Local x = 0.0005 - z = 0.0005 (inside [0, d]); local y = world x (all 50 columns within
# w/2 = 0.03); local z = -world y, so the height h keeps the rows with |y| <= h/2. The closing line
# (local x = d = 0.01) is 9.5 mm from every point: no contact, S_fc = 2. The fingers (|local y| > 0.03)
# and the base (local x <= -0.05) miss the patch: C = 1.
# Score = 14 * min(S_n / 500, 1) + 20 * (2 - 2) = 14 * min(S_n / 500, 1).
TOP_DOWN_X = frame(-Z, X)
T_ABOVE = (0.0, 0.0, 0.0005)


def flat_patch(tilt_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The 50 x 20 patch above, normals tilted by tilt_deg from +z toward +x."""
    gx, gy = (g.ravel() for g in np.meshgrid(cells(50), cells(20), indexing="ij"))
    points = np.stack([gx, gy, np.zeros_like(gx)], axis=1)
    t = np.deg2rad(tilt_deg)
    return points, np.tile([np.sin(t), 0.0, np.cos(t)], (len(points), 1))


@pytest.mark.parametrize(
    "height, rows, expected_score",
    [
        (0.006, 6, 14 * 300 / 500),  # |y| <= 0.003: rows +-0.5, +-1.5, +-2.5 mm -> 6 x 50 = 300 -> 8.4
        (0.008, 8, 14 * 400 / 500),  # 400 -> 11.2
        (0.010, 10, 14.0),  # 500: exactly the cap
        (0.012, 12, 14.0),  # 600: capped
        (0.030, 20, 14.0),  # 1000 (the whole patch): capped
    ],
)
def test_normal_count_and_its_cap(height: float, rows: int, expected_score: float):
    """S_n = 50 columns x `rows` rows; the score's S_n term is 14 * min(S_n / 500, 1)."""
    model = model_of(flat_patch())
    for motion in (False, True):
        s = grasp_scores(grasp(TOP_DOWN_X, T_ABOVE, 0.06, 0.01, height, motion), moved(model) if motion else model)
        assert s.s_n.tolist() == [50 * rows]
        assert s.s_fc.tolist() == [2.0] and s.collision_free.tolist() == [True]
        assert s.score[0] == pytest.approx(expected_score)


@pytest.mark.parametrize(
    "tilt_deg, counted",
    [
        (0, True),
        (29, True),  # unsigned angle 29 < 30
        (30, False),  # exactly 30: not < 30
        (31, False),
        (90, False),
        (149, False),  # the normal LINE makes 31 deg with the approach axis
        (150, False),  # 30
        (151, True),  # 29: unsigned, so normals along +approach count too
        (180, True),
    ],
)
def test_normal_count_thirty_degree_cut(tilt_deg: float, counted: bool):
    """All 1000 patch points are in the volume (h = 0.03); they count iff angle(normal line, a) < 30 deg."""
    model = model_of(flat_patch(tilt_deg))
    for motion in (False, True):
        g = grasp(TOP_DOWN_X, T_ABOVE, 0.06, 0.01, 0.03, motion)
        assert normal_aligned_count(g, moved(model) if motion else model).tolist() == [1000 if counted else 0]


# Single points, normal -a (facing the gripper), grasp identity frame, t = 0, w = 0.04, h = 0.02,
# d = 0.03: the closing volume is 0 <= x <= 0.03, |y| <= 0.02, |z| <= 0.01 (docs/rules.md: +-width/2 along
# the closing axis, grasp point to depth along the approach, +-height/2 along the height axis).
@pytest.mark.parametrize(
    "point, inside",
    [
        ((0.0005, 0.0, 0.0), True),
        ((-0.0005, 0.0, 0.0), False),  # behind the grasp point
        ((0.0295, 0.0, 0.0), True),
        ((0.0305, 0.0, 0.0), False),  # past depth
        ((0.015, 0.0195, 0.0), True),
        ((0.015, -0.0195, 0.0), True),
        ((0.015, 0.0205, 0.0), False),  # beyond w/2 along the closing axis
        ((0.015, -0.0205, 0.0), False),
        ((0.015, 0.0, 0.0095), True),
        ((0.015, 0.0, -0.0095), True),
        ((0.015, 0.0, 0.0105), False),  # beyond h/2 along the height axis
        ((0.015, 0.0, -0.0105), False),
        ((0.015, 0.015, 0.0), True),  # the closing axis takes w/2 = 0.02 ...
        ((0.015, 0.0, 0.015), False),  # ... the height axis only h/2 = 0.01
    ],
)
def test_normal_count_closing_volume_bounds(point: tuple[float, float, float], inside: bool):
    """One model point (plus a far one), normal -x: S_n = 1 iff it is inside the closing volume."""
    model = ObjectModelPoints([point, (5.0, 5.0, 5.0)], [-X, Z])
    for motion in (False, True):
        g = grasp(np.eye(3), [0, 0, 0], 0.04, 0.03, 0.02, motion)
        assert normal_aligned_count(g, moved(model) if motion else model).tolist() == [int(inside)]


# ----- S_fc: force closure ----------------------------------------------------------------------
# Two flat patches crossing the closing line (the y axis; grasp identity, t = 0, d = 0, w = 0.08) at
# y = +-0.02, normals tilted by theta from +-y: both contacts lie on the line, the line between them
# is the closing axis, so each contact's angle is theta and S_fc = the smallest mu with
# theta <= arctan(mu) (2 if none).
def tilted_pair(theta1: float, theta2: float, toward: np.ndarray = Z) -> ObjectModelPoints:
    """Patches at y = +-0.02, normals (+-cos theta) y + sin theta `toward` (theta in rad)."""
    n1 = np.cos(theta1) * Y + np.sin(theta1) * toward
    n2 = -np.cos(theta2) * Y + np.sin(theta2) * toward
    return model_of(patch([0, 0.02, 0], n1), patch([0, -0.02, 0], n2))


BOUNDARY_CASES = [(mu, 0.0, mu) for mu in FRICTION_COEFFICIENTS] + [
    (mu, 1e-6, ([*FRICTION_COEFFICIENTS[1:], 2.0])[i]) for i, mu in enumerate(FRICTION_COEFFICIENTS)
]


@pytest.mark.parametrize("mu, excess, expected", BOUNDARY_CASES)
def test_force_closure_at_each_friction_boundary(mu: float, excess: float, expected: float):
    """theta = arctan(mu) exactly: 'at most arctan(mu)' holds, S_fc = mu; theta = arctan(mu) + 1e-6 rad:
    mu fails, S_fc = the next coefficient (1.8 -> 2: no force closure)."""
    theta = float(np.arctan(mu)) + excess
    assert next_mu(theta) == expected
    for toward in (Z, X):  # tilted about the approach axis, or toward it
        model = tilted_pair(theta, theta, toward)
        assert force_closure_coefficient(grasp(np.eye(3), [0, 0, 0], 0.08, 0.0), model).tolist() == [expected]
        moved_g = grasp(np.eye(3), [0, 0, 0], 0.08, 0.0, motion=True)
        assert force_closure_coefficient(moved_g, moved(model)).tolist() == [expected]


@pytest.mark.parametrize("mu", FRICTION_COEFFICIENTS)
def test_force_closure_takes_the_worse_contact(mu: float):
    """One contact at arctan(mu) exactly, the other at 0 deg (either side): S_fc = mu."""
    theta = float(np.arctan(mu))
    for pair in ((theta, 0.0), (0.0, theta)):
        assert force_closure_coefficient(grasp(np.eye(3), [0, 0, 0], 0.08, 0.0), tilted_pair(*pair)).tolist() == [mu]


def test_force_closure_uses_the_first_surface_met():
    """Two layers on the +y side: a 50 deg patch at y = 0.03 in front of a 0 deg one at y = 0.02, and a
    0 deg patch at y = -0.02. With w = 0.08 jaw 1 (from y = 0.04) meets the 50 deg layer first:
    arctan(1.0) = 45 < 50 <= arctan(1.2) = 50.19 deg -> 1.2. With w = 0.05 jaw 1 starts at y = 0.025,
    past that layer, and meets the 0 deg one -> 0.2."""
    t = np.deg2rad(50)
    model = model_of(
        patch([0, 0.03, 0], np.cos(t) * Y + np.sin(t) * Z, 10, 10),
        patch([0, 0.02, 0], Y),
        patch([0, -0.02, 0], -Y),
    )
    assert force_closure_coefficient(grasp(np.eye(3), [0, 0, 0], 0.08, 0.0), model).tolist() == [1.2]
    assert force_closure_coefficient(grasp(np.eye(3), [0, 0, 0], 0.05, 0.0), model).tolist() == [0.2]


def test_no_contact_found_gives_two():
    """No contact -> not force-closure -> S_fc = 2, whatever the friction:
    - the object (faces y = 0.05, 0.07) lies beyond the jaws' span |y| <= w/2 = 0.04;
    - the closing line (x = d) passes 5 mm above the patches' edge x = 0.015 (beyond the 1.5 mm line radius);
    - the closing line sits at t + depth * a: with t at x = -0.03 and d = 0.03 it crosses the patches
      (0.2), with t at x = -0.03 and d = 0 it does not."""
    beside = model_of(patch([0, 0.07, 0], Y), patch([0, 0.05, 0], -Y))
    assert force_closure_coefficient(grasp(np.eye(3), [0, 0, 0], 0.08, 0.0), beside).tolist() == [2.0]
    pair = tilted_pair(0.0, 0.0)
    assert force_closure_coefficient(grasp(np.eye(3), [0.02, 0, 0], 0.08, 0.0), pair).tolist() == [2.0]
    assert force_closure_coefficient(grasp(np.eye(3), [-0.03, 0, 0], 0.08, 0.03), pair).tolist() == [0.2]
    assert force_closure_coefficient(grasp(np.eye(3), [-0.03, 0, 0], 0.08, 0.0), pair).tolist() == [2.0]
    s = grasp_scores(grasp(np.eye(3), [0, 0, 0], 0.08, 0.0), beside)
    # S_n = 0 (normals perpendicular to a) and S_fc = 2: the score is 0 whatever C
    assert s.s_fc.tolist() == [2.0] and s.s_n.tolist() == [0] and s.score.tolist() == [0.0]


# A cylinder of radius r = 0.03 on the z axis; grasp a = x, b = y, c = z, t = (e, 0, 0), d = 0, w = 0.08:
# the closing line is the chord y at x = e, z = 0. The jaws first meet the surface at (e, +-sqrt(r^2 - e^2)),
# where the outward normal (e, +-sqrt(r^2 - e^2)) / r makes angle phi = arcsin(e / r) with the chord (the
# line to the other contact). So S_fc = the smallest mu with phi <= arctan(mu). The angles are chosen
# >= 3 deg from every arctan(mu) (11.31, 21.80, 30.96, 38.66, 45, 50.19, 57.99, 60.95 deg).
# Until the tangent-plane contacts (issue 7), phi = 65 deg was an expected failure: the contact sat at
# the extreme model point within the 2 mm line radius, up to 2 mm inside the true crossing of a grazing
# chord, and the angle came out ~59 deg (1.8). Each point now stands for its tangent plane, which the
# chord crosses where the surface does, so the grazing angles come out as derived.
@pytest.mark.parametrize(
    "phi_deg, expected",
    [
        (0, 0.2),
        (5, 0.2),
        (15, 0.4),
        (26, 0.6),
        (34, 0.8),
        (42, 1.0),
        (54, 1.6),
        (64, 2.0),
        (65, 2.0),
        (75, 2.0),
    ],
)
def test_force_closure_on_a_cylinder_chord(phi_deg: float, expected: float):
    """S_fc of a chord at angle phi = arcsin(e / r) on a cylinder (derivation above)."""
    r = 0.03
    phi = np.deg2rad(phi_deg)
    assert next_mu(phi) == expected
    model = model_of(cylinder_side(r, 0.1))
    assert force_closure_coefficient(grasp(np.eye(3), [r * np.sin(phi), 0, 0], 0.08, 0.0), model).tolist() == [expected]


# ----- S_fc: each jaw travels from its own end to the centre --------------------------------------
# docs/rules.md (since issue 7): jaw 1 closes from s = +w/2 down to the centre s = 0 and touches the first
# surface it meets, i.e. the largest s in [0, w/2] of the points on the closing line; jaw 2 closes from
# -w/2 up to the centre, the smallest s in [-w/2, 0]. A jaw that meets nothing before the centre gives no
# contact: S_fc = 2. A surface exactly at s = 0 ends both travels, so the jaw on its open side meets it;
# two contacts at one and the same s (a single sheet at the centre) are not a grasp (no line between
# them). Before the fix, jaw 1 took the largest s anywhere in [-w/2, w/2] and jaw 2 the smallest, so an
# object wholly on one side was "grasped" between its own two faces.
#
# All cases: grasp identity frame (a = x, b = y, c = z), d = 0, so the closing line is the y axis and
# s = world y - t_y. The box models are `box_surface`'s 1 mm cell centres: on a face crossed by the line,
# the points within the 1.5 mm line radius of it are the 4 cells at (+-0.5, +-0.5) mm (0.71 mm; the next,
# (1.5, 0.5), are 1.58 mm out), all with the face's normal +-y, so their tangent plane is the face and the
# line crosses it at the face's own y. Other faces of a 2 cm box are >= 10 mm from the line. A contact
# normal within 1.5 mm of a face crossing is therefore exactly +-y = +-b: angle 0 -> 0.2 whenever both
# jaws have a contact.
SMALL_BOX = (0.02, 0.02, 0.02)  # faces at y = y0 +- 0.01


def box_at(y0: float, size: tuple[float, float, float] = SMALL_BOX) -> ObjectModelPoints:
    points, normals = box_surface(size)
    return ObjectModelPoints(points + y0 * Y, normals)


@pytest.mark.parametrize(
    "y0, expected",
    [
        # box faces at y0 -+ 0.01; w = 0.08 -> jaw 1 in s in [0, 0.04], jaw 2 in [-0.04, 0].
        # "was": the old rule's value (jaw 1 the largest s on the line, jaw 2 the smallest, anywhere)
        (0.011, 2.0),  # faces +0.001, +0.021: both in jaw 1's half; jaw 2 meets nothing -> 2 (was 0.2)
        (0.020, 2.0),  # faces +0.010, +0.030: the same (was 0.2)
        (0.029, 2.0),  # faces +0.019, +0.039: the same, the far face 1 mm inside jaw 1's start (was 0.2)
        (-0.015, 2.0),  # faces -0.025, -0.005: both in jaw 2's half; jaw 1 meets nothing -> 2 (was 0.2)
        (-0.025, 2.0),  # faces -0.035, -0.015: the same (was 0.2)
        (0.035, 2.0),  # faces +0.025, +0.045 (past w/2): one face on the line -> 2 (was 2: one s only)
        (0.010, 0.2),  # faces 0.000, +0.020: the near face exactly at the centre, met by jaw 2 -> 0.2
        (-0.010, 0.2),  # faces -0.020, 0.000: met by jaw 1 at the centre -> 0.2
        (0.005, 0.2),  # straddling: faces -0.005 (jaw 2) and +0.015 (jaw 1), normals -+b -> 0.2
        (0.0, 0.2),  # straddling, centred: faces -+0.010 -> 0.2
        (-0.008, 0.2),  # straddling: faces -0.018 and +0.002 -> 0.2
    ],
)
def test_force_closure_box_beside_or_across_the_centre(y0: float, expected: float):
    """A 2 cm box at y = y0 on the closing line (w = 0.08): force closure iff a face lies in each jaw's
    half (derivations in the table), in a moved frame too, and whether the box or the grasp is moved."""
    model = box_at(y0)
    assert force_closure_coefficient(grasp(np.eye(3), [0, 0, 0], 0.08, 0.0), model).tolist() == [expected]
    moved_g = grasp(np.eye(3), [0, 0, 0], 0.08, 0.0, motion=True)
    assert force_closure_coefficient(moved_g, moved(model)).tolist() == [expected]
    # only the offset between box and centre matters: the box at the origin, the grasp's centre at y = -y0
    shifted = grasp(np.eye(3), [0, -y0, 0], 0.08, 0.0)
    assert force_closure_coefficient(shifted, box_at(0.0)).tolist() == [expected]


@pytest.mark.parametrize(
    "plate, expected",
    [
        # a plate 2 mm thick (box 0.03 x 0.002 x 0.03), faces at y = y0 -+ 0.001; its 30 x 2 cell
        # edge faces lie at |x| = 0.015, 15 mm from the line
        ("centred", 0.2),  # faces -0.001 (jaw 2), +0.001 (jaw 1). Normal at +0.001: the face's 4 cells
        # within 1.5 mm, +y; the far face's nearest cells are sqrt(2^2 + 0.71^2) = 2.12 mm away -> +b; -> 0.2
        ("face at centre, above", 0.2),  # y0 = +0.001: faces 0.000 (jaw 2, at the centre) and +0.002 -> 0.2
        ("face at centre, below", 0.2),  # y0 = -0.001: faces -0.002 and 0.000 (jaw 1, at the centre) -> 0.2
        ("one side", 2.0),  # y0 = +0.005: faces +0.004, +0.006, both in jaw 1's half -> 2 (was 0.2)
        ("single sheet", 2.0),  # one 30 x 30 layer at y = 0, normal +y: both jaws stop at s = 0 on the
        # same points, one contact, no line between contacts -> 2 (was 2 too: "one s for both jaws")
    ],
)
def test_force_closure_thin_plate_at_the_centre(plate: str, expected: float):
    """A thin plate at the centre is graspable: s = 0 belongs to both jaws' travel, and each jaw meets the
    face on its own side. A sheet of zero thickness there gives one contact point, which is no grasp."""
    y0 = {"centred": 0.0, "face at centre, above": 0.001, "face at centre, below": -0.001, "one side": 0.005}
    if plate == "single sheet":
        model = model_of(patch([0, 0, 0], Y))
    else:
        model = box_at(y0[plate], (0.03, 0.002, 0.03))
    for motion in (False, True):
        g = grasp(np.eye(3), [0, 0, 0], 0.08, 0.0, motion=motion)
        assert force_closure_coefficient(g, moved(model) if motion else model).tolist() == [expected]


# The cylinder of the chord cases (r = 0.03 on the z axis), chord at x = e = r sin(phi), with the grasp's
# centre moved along the chord to y = o, w = 0.10 (jaws from s = +-0.05). The chord crosses the surface at
# y = +-h, h = r cos(phi), i.e. at s = h - o and s = -h - o, with the normals of the centred chord (angle phi
# to the chord, so the centred S_fc). phi = 42 deg: h = 0.03 * 0.7431 = 0.02229 (e = 0.02007), S_fc 1.0.
@pytest.mark.parametrize(
    "offset, expected",
    [
        (0.0, 1.0),  # s = +-0.02229: one crossing per half -> 1.0 (38.66 < 42 <= 45)
        (0.02, 1.0),  # s = +0.00229 (jaw 1), -0.04229 (jaw 2) -> 1.0
        (-0.02, 1.0),  # s = +0.04229, -0.00229 -> 1.0
        (0.025, 2.0),  # s = -0.00271, -0.04729: both in jaw 2's half, jaw 1 meets nothing -> 2 (was 1.0)
        (-0.025, 2.0),  # s = +0.04729, +0.00271: both in jaw 1's half -> 2 (was 1.0)
    ],
)
def test_force_closure_on_an_off_centre_cylinder(offset: float, expected: float):
    """A chord of the cylinder at 42 deg, the grasp's centre slid along it: the same contacts score the
    same while the centre lies between them, and 2 once both lie on one side of it."""
    r, phi = 0.03, np.deg2rad(42)
    model = model_of(cylinder_side(r, 0.1))
    assert next_mu(phi) == 1.0
    g = grasp(np.eye(3), [r * np.sin(phi), offset, 0], 0.10, 0.0)
    assert force_closure_coefficient(g, model).tolist() == [expected]


def test_force_closure_an_oblique_face_near_the_centre_is_one_contact():
    """A flat face through (0, 0.001, 0), normal tilted 50 deg from +y toward +x (the approach axis), crosses
    the closing line (the y axis, w = 0.08) at s = +0.001. Its 1 mm grid cells within the 1.5 mm line radius
    lie at s = 0.001 - x tan 50 deg for |x| <= 0.97 mm: s from -0.15 to +2.15 mm, on both sides of the
    centre. Each stands for its tangent plane, the face itself, which the line crosses at s = +0.001 only:
    that is jaw 1's contact, and jaw 2 meets nothing -> 2. (Taking each point's own s, as before issue 7,
    gave jaw 2 a contact on the same face at -0.15 mm: 50 deg at both -> 1.2.) With a second face at
    y = -0.02, normal -y, jaw 2 meets that at 0 deg: the worse contact is 50 deg <= arctan(1.2) = 50.19 -> 1.2."""
    t = np.deg2rad(50)
    face = patch([0, 0.001, 0], np.cos(t) * Y + np.sin(t) * X)
    on_line = face[0][face[0][:, 0] ** 2 + face[0][:, 2] ** 2 <= 0.0015**2]
    assert on_line[:, 1].min() < 0 < on_line[:, 1].max()  # the face's points on the line straddle the centre
    for model, expected in ((model_of(face), 2.0), (model_of(face, patch([0, -0.02, 0], -Y)), 1.2)):
        for motion in (False, True):
            g = grasp(np.eye(3), [0, 0, 0], 0.08, 0.0, motion=motion)
            assert force_closure_coefficient(g, moved(model) if motion else model).tolist() == [expected]


# ----- the score formula and the mean ---------------------------------------------------------------
BOX = (0.10, 0.06, 0.08)  # top face z = 0.04
TOP = (0.0, 0.0, 0.04)
TOP_DOWN_Y = frame(-Z, Y)  # a = -z, b = y, c = (-z) x y = +x


@pytest.fixture(scope="module")
def box() -> ObjectModelPoints:
    return model_of(box_surface(BOX))


@pytest.mark.parametrize(
    "depth, expected",
    [
        (0.0025, 0.2),
        (0.003, 0.2),
        (0.004, 0.2),
        (0.01, 0.2),
    ],
)
def test_force_closure_just_below_a_box_edge(box: ObjectModelPoints, depth: float, expected: float):
    """Top-down on BOX (side faces y = +-0.03, top edge z = 0.04), w = 0.08: the closing line runs at
    z = 0.04 - depth. For depth >= 2.5 mm it meets only the flat side faces, 2.5 mm or more below the
    edge, whose normals are exactly +-y, along the line: both contact angles are 0 -> S_fc = 0.2."""
    assert force_closure_coefficient(grasp(TOP_DOWN_Y, TOP, 0.08, depth), box).tolist() == [expected]


def test_score_with_partial_normal_count():
    """Box 0.10 x 0.03 x 0.08, top-down at the top centre, w = 0.05, h = 0.01, d = 0.02.
    S_n: top-face points with |x| <= 0.005 (10 columns) and |y| <= 0.025 (all 30 rows) = 300; the side
    faces' normals are perpendicular to a. S_fc: contacts on y = +-0.015, normals along b -> 0.2.
    C: fingers at 0.025 < |y| < 0.035 clear the box, the base sits above z = 0.08 -> 1.
    Score = 14 * 300 / 500 + 20 * (2 - 0.2) = 8.4 + 36 = 44.4."""
    model = model_of(box_surface((0.10, 0.03, 0.08)))
    s = grasp_scores(grasp(TOP_DOWN_Y, TOP, 0.05, 0.02, 0.01), model)
    assert (s.collision_free.tolist(), s.s_n.tolist(), s.s_fc.tolist()) == ([True], [300], [0.2])
    assert s.score[0] == pytest.approx(44.4)


def test_score_with_mid_friction():
    """Grasp identity frame, t = 0, w = 0.08, h = 0.02, d = 0.01; model = the 40 deg tilted pair (S_fc: 38.66 <
    40 <= 45 -> 1.0, normals perpendicular to a so no S_n) + a 20 x 10 patch in the plane x = 0 with normal
    -x (|y| <= 0.01, |z| <= 0.005: all 200 in the volume, 1 cm from the closing line x = 0.01).
    C = 1 (everything within |y| < 0.03, x > -0.05). Score = 14 * 200 / 500 + 20 * (2 - 1.0) = 25.6."""
    t = np.deg2rad(40)
    model = model_of(
        patch([0, 0.02, 0], np.cos(t) * Y + np.sin(t) * Z),
        patch([0, -0.02, 0], -np.cos(t) * Y + np.sin(t) * Z),
        patch([0, 0, 0], -X, 20, 10),
    )
    s = grasp_scores(grasp(np.eye(3), [0, 0, 0], 0.08, 0.01, 0.02), model)
    assert (s.collision_free.tolist(), s.s_n.tolist(), s.s_fc.tolist()) == ([True], [200], [1.0])
    assert s.score[0] == pytest.approx(25.6)


def test_collision_zeroes_an_otherwise_perfect_grasp(box: ObjectModelPoints):
    """The 50-point top-down grasp on BOX (S_n 1200, S_fc 0.2), plus a 1 cm x 1 cm patch of 100 points at
    y = -0.045, x in +-0.0045, z in 0.0455..0.0545: inside the left finger (local y in (-0.05, -0.04),
    local x = 0.04 - z in (-0.04, 0.02), |local z| = |x| < 0.01). The volume is 0.02 * (0.0012 + 0.1 *
    0.03) / 1e-6 = 84 voxels, so one voxel (1 / 84 > 0.01) collides. The patch's normals (+y) and
    place leave S_n and S_fc unchanged: score = 0 * (14 + 36) = 0."""
    blob = voxel_blocks(1, -0.045, [(0.0, 0.05)])
    model = model_of(box_surface(BOX), blob)
    s = grasp_scores(grasp(TOP_DOWN_Y, TOP, 0.08, 0.02), model)
    assert (s.s_n.tolist(), s.s_fc.tolist(), s.collision_free.tolist()) == ([1200], [0.2], [False])
    assert s.score.tolist() == [0.0]
    assert grasp_scores(grasp(TOP_DOWN_Y, TOP, 0.08, 0.02), box).score[0] == pytest.approx(50.0)


def box_grasps() -> tuple[GraspSet, GraspSet, GraspSet]:
    """On BOX: `good` scores 50 (S_n 1200, S_fc 0.2); `thin` (h = 0.004: rows |x| <= 0.0015 -> 4 x 60 = 240)
    scores 14 * 240 / 500 + 36 = 42.72; `free` (in free space) scores 0."""
    good = grasp(TOP_DOWN_Y, TOP, 0.08, 0.02)
    thin = grasp(TOP_DOWN_Y, TOP, 0.08, 0.02, 0.004)
    free = grasp(TOP_DOWN_Y, [1.0, 1.0, 1.0], 0.08, 0.02)
    return good, thin, free


def test_mean_over_the_submitted_grasps(box: ObjectModelPoints):
    """The grasp score is the MEAN over the grasps submitted: (50 + 42.72 + 0) / 3 = 30.9067; a weak
    extra grasp lowers it: (50 + 42.72) / 2 = 46.36 -> (50 + 42.72 + 0 + 0) / 4 = 23.18."""
    good, thin, free = box_grasps()
    s = grasp_scores(thin, box)
    assert (s.s_n.tolist(), s.s_fc.tolist(), s.collision_free.tolist()) == ([240], [0.2], [True])
    assert s.score[0] == pytest.approx(42.72)
    assert mean_grasp_score(stack(good, thin, free), box)[0] == pytest.approx((50 + 42.72) / 3)
    assert mean_grasp_score(stack(good, thin), box)[0] == pytest.approx(46.36)
    assert mean_grasp_score(stack(good, thin, free, free), box)[0] == pytest.approx(23.18)


def test_only_the_first_ten_count(box: ObjectModelPoints):
    """Ten zero grasps then a perfect one: the 11th is dropped, mean 0 (not 50 / 11). Nine perfect, one
    thin, then two zeros: (9 * 50 + 42.72) / 10 = 49.272 (not / 12)."""
    good, thin, free = box_grasps()
    mean, terms = mean_grasp_score(stack(*[free] * 10, good), box)
    assert mean == 0.0 and len(terms) == 10
    mean, terms = mean_grasp_score(stack(*[good] * 9, thin, free, free), box)
    assert mean == pytest.approx(49.272) and len(terms) == 10


def test_a_malformed_grasp_beyond_the_tenth_is_ignored(box: ObjectModelPoints):
    """docs/rules.md: 'more: the first 10 are kept'. An 11th grasp (width 0) is not scored, so it cannot matter."""
    good, _, _ = box_grasps()
    bad = grasp(TOP_DOWN_Y, TOP, 0.0, 0.02)
    assert mean_grasp_score(stack(*[good] * 10, bad), box)[0] == pytest.approx(50.0)


def stub_episode(model_points: tuple[np.ndarray, np.ndarray]) -> Episode:
    """An Episode in START_GSP without a world: just what submit_grasps reads (target at the origin)."""
    episode = Episode.__new__(Episode)
    episode.world = SimpleNamespace(
        clock=SimpleNamespace(now=0.0),
        scene=SimpleNamespace(object_pose=lambda index: (np.zeros(3), np.eye(3))),
        config=SimpleNamespace(robot_kind="free-hand"),
    )
    episode.rules, episode.clock, episode.target_index = Rules(), "sim", 0
    episode.log = EpisodeLog(state=START_GSP, stage=START_GSP)
    episode._target_model = model_points
    episode._last_return = time.perf_counter()
    return episode


def test_episode_keeps_the_first_ten_before_scoring():
    """pcrgn/bench/episode.py submit_grasps slices to rules.max_grasps (10) before scoring:
    ten zeros + a perfect 11th -> 0 (the episode fails: 'scored 0'); ten perfect + a malformed 11th
    (width 0, never scored) -> 50."""
    points = box_surface(BOX)
    good, _, free = box_grasps()
    episode = stub_episode(points)
    assert episode.submit_grasps(stack(*[free] * 10, good)) == 0.0
    assert episode.log.state == FAILED and "scored 0" in episode.log.failure and len(episode.log.grasp_terms) == 10
    episode = stub_episode(points)
    assert episode.submit_grasps(stack(*[good] * 10, grasp(TOP_DOWN_Y, TOP, 0.0, 0.02))) == pytest.approx(50.0)
    assert episode.log.state == START_NAV_GOAL and len(episode.log.grasp_terms) == 10
