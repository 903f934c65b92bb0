"""Tests for the MRGNC grasp metric (pcrgn.geometry.grasp_quality), worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.geometry.grasp_quality import (
    FRICTION_COEFFICIENTS,
    LINE_RADIUS,
    GripperModel,
    ObjectModelPoints,
    collision_free,
    force_closure_coefficient,
    grasp_scores,
    mean_grasp_score,
    normal_aligned_count,
)
from pcrgn.geometry.grasps import GraspSet
from pcrgn.sim.assets.objects import make_object

X, Y, Z = np.eye(3)


def box_surface(size, spacing: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """Points at the cell centres of a `spacing` grid on each face of an origin-centred box, with
    exact outward face normals: round(a / spacing) * round(b / spacing) points on an a x b face."""
    half = np.asarray(size, dtype=float) / 2
    points, normals = [], []
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        cu = -half[u] + (np.arange(round(2 * half[u] / spacing)) + 0.5) * spacing
        cv = -half[v] + (np.arange(round(2 * half[v] / spacing)) + 0.5) * spacing
        gu, gv = (g.ravel() for g in np.meshgrid(cu, cv, indexing="ij"))
        for sign in (1.0, -1.0):
            p = np.zeros((len(gu), 3))
            p[:, u], p[:, v], p[:, axis] = gu, gv, sign * half[axis]
            n = np.zeros_like(p)
            n[:, axis] = sign
            points.append(p)
            normals.append(n)
    return np.vstack(points), np.vstack(normals)


def plane_patch(centre, normal, half: float = 0.015, spacing: float = 0.001):
    """A square patch of a plane containing the x axis direction, normal `normal` (no x part)."""
    normal = np.asarray(normal, dtype=float)
    v = np.cross(normal, X)
    c = (np.arange(round(2 * half / spacing)) + 0.5) * spacing - half
    gu, gv = (g.ravel() for g in np.meshgrid(c, c, indexing="ij"))
    points = np.asarray(centre) + gu[:, None] * X + gv[:, None] * v
    return points, np.tile(normal, (len(points), 1))


def frame(approach, closing) -> np.ndarray:
    """R with columns approach, closing, approach x closing (the height axis)."""
    approach, closing = np.asarray(approach, float), np.asarray(closing, float)
    return np.column_stack([approach, closing, np.cross(approach, closing)])


def grasps(rotations, translations, width, depth, height=0.02) -> GraspSet:
    return GraspSet.from_poses(
        np.asarray(rotations, float).reshape(-1, 3, 3),
        np.asarray(translations, float).reshape(-1, 3),
        width,
        depth,
        heights=height,
    )


BOX = (0.10, 0.06, 0.08)  # top face at z = 0.04, 0.06 m thick along y
TOP = (0.0, 0.0, BOX[2] / 2)
TOP_DOWN_Y = frame(-Z, Y)  # approach -z, closing y, height +x


@pytest.fixture(scope="module")
def box():
    return ObjectModelPoints(*box_surface(BOX))


def test_antipodal_top_down_box_scores_50(box):
    g = grasps(TOP_DOWN_Y, TOP, width=0.08, depth=0.02)
    s = grasp_scores(g, box)
    # closing volume: |x| <= 0.01 (height), |y| <= 0.04 (all 60 rows of the 0.06 face), z in [0.02, 0.04]:
    # only the top face's normals are along the approach: 20 x 60 points at 1 mm
    assert s.s_n.tolist() == [1200]
    assert s.s_fc.tolist() == [0.2]  # contacts on the faces y = +-0.03, normals along the closing axis
    assert s.collision_free.tolist() == [True]  # fingers at 0.04 < |y| < 0.05 clear the box
    assert s.score[0] == pytest.approx(14 * 1 + 20 * (2 - 0.2)) == pytest.approx(50.0)


@pytest.mark.parametrize(
    "theta1, theta2, expected",
    [
        (0, 0, 0.2),
        (5, 5, 0.2),
        (15, 15, 0.4),
        (30, 30, 0.6),
        (38, 38, 0.8),
        (40, 40, 1.0),
        (45, 45, 1.0),
        (48, 48, 1.2),
        (55, 55, 1.6),
        (60, 60, 1.8),
        (62, 62, 2.0),
        (5, 40, 1.0),
        (62, 0, 2.0),
    ],
)
def test_force_closure_on_tilted_faces(theta1, theta2, expected):
    # Two faces crossing the closing line (y axis) at y = +-0.02, normals tilted by theta from it:
    # the antipodal angle is theta; S_fc = the smallest mu with arctan(mu) >= max(theta1, theta2).
    t1, t2 = np.deg2rad(theta1), np.deg2rad(theta2)
    p1, n1 = plane_patch([0, 0.02, 0], [0, np.cos(t1), np.sin(t1)])
    p2, n2 = plane_patch([0, -0.02, 0], [0, -np.cos(t2), np.sin(t2)])
    model = ObjectModelPoints(np.vstack([p1, p2]), np.vstack([n1, n2]))
    g = grasps(np.eye(3), [0, 0, 0], width=0.08, depth=0.0)
    assert force_closure_coefficient(g, model).tolist() == [expected]
    assert expected == next(
        (mu for mu in FRICTION_COEFFICIENTS if np.arctan(mu) >= np.deg2rad(max(theta1, theta2)) - 1e-12), 2.0
    )


def test_no_force_closure_without_two_contacts():
    p1, n1 = plane_patch([0, 0.02, 0], Y)
    p2, n2 = plane_patch([0, -0.02, 0], -Y)
    one_face = ObjectModelPoints(p1, n1)
    two_faces = ObjectModelPoints(np.vstack([p1, p2]), np.vstack([n1, n2]))
    single_point = ObjectModelPoints([[0.0, 0.01, 0.0]], [Y])
    assert force_closure_coefficient(grasps(np.eye(3), [0, 0, 0], 0.08, 0.0), one_face).tolist() == [2.0]
    assert force_closure_coefficient(grasps(np.eye(3), [0, 0, 0], 0.08, 0.0), single_point).tolist() == [2.0]
    # jaws start at +-w/2 = +-0.015, inside the faces at +-0.02: nothing between them
    assert force_closure_coefficient(grasps(np.eye(3), [0, 0, 0], 0.03, 0.0), two_faces).tolist() == [2.0]
    assert force_closure_coefficient(grasps(np.eye(3), [0, 0, 0], 0.041, 0.0), two_faces).tolist() == [0.2]
    # the closing line is at t + depth * approach: 0.01 past t along x, still on the patches
    assert force_closure_coefficient(grasps(np.eye(3), [-0.01, 0, 0], 0.08, 0.01), two_faces).tolist() == [0.2]
    # ... and beyond the patch (|x| <= 0.015) + line radius: no contact
    assert force_closure_coefficient(grasps(np.eye(3), [-0.03, 0, 0], 0.08, 0.01), two_faces).tolist() == [2.0]


def test_fingers_through_the_box_collide(box):
    g = grasps(TOP_DOWN_Y, TOP, width=0.04, depth=0.02)  # fingers at 0.02 < |y| < 0.03 cut the top face
    s = grasp_scores(g, box)
    assert s.collision_free.tolist() == [False]
    assert s.score.tolist() == [0.0]
    assert s.s_fc[0] == 2.0  # and the jaws, starting at |y| = 0.02 inside the box, meet no surface


def test_free_space_grasp_scores_zero(box):
    s = grasp_scores(grasps(TOP_DOWN_Y, [1.0, 1.0, 1.0], 0.08, 0.02), box)
    assert (s.collision_free.tolist(), s.s_fc.tolist(), s.s_n.tolist(), s.score.tolist()) == ([True], [2.0], [0], [0.0])


def test_normal_count_needs_normals_along_the_approach(box):
    # approach +x across the top-face region: the volume x in [-0.01, 0.01], |y| <= 0.03, z in [0.03, 0.05]
    # holds top-face (and side-face) points, but their normals are perpendicular to the approach
    t = np.array([-0.01, 0.0, 0.04])
    horizontal = grasps(frame(X, Y), t, width=0.06, depth=0.02)
    local = box.points - t
    inside = (local[:, 0] >= 0) & (local[:, 0] <= 0.02) & (np.abs(local[:, 1]) <= 0.03) & (np.abs(local[:, 2]) <= 0.01)
    assert inside.sum() > 400
    assert normal_aligned_count(horizontal, box).tolist() == [0]
    assert normal_aligned_count(grasps(TOP_DOWN_Y, TOP, 0.08, 0.02), box).tolist() == [1200]
    # half the width (|y| <= 0.015 -> 30 rows) and depth 0 (x = 0 only: the top face itself)
    assert normal_aligned_count(grasps(TOP_DOWN_Y, TOP, 0.03, 0.0), box).tolist() == [600]


FAR = (5.0, 5.0, 5.0)  # keeps each test model non-empty without touching the gripper
L, FW, APPROACH, D = 0.06, 0.01, 0.02, 0.02


@pytest.mark.parametrize(
    "point, free",
    [
        (None, True),
        ((0.0, -0.045, 0.0), False),  # left finger
        ((0.0, 0.045, 0.0), False),  # right finger
        ((0.0, 0.0, 0.0), True),  # between the fingers: the closing volume is not the gripper
        ((0.0, -0.04, 0.0), True),  # y = -w/2: strict
        ((0.0, -(0.04 + FW), 0.0), True),  # y = -(w/2 + fw): strict
        ((0.0, -0.0499, 0.0), False),
        ((D, -0.045, 0.0), True),  # x = depth (fingertip): strict
        ((D - 1e-6, -0.045, 0.0), False),
        ((0.0, -0.045, 0.01), True),  # z = h/2: strict
        ((0.0, -0.045, 0.0099), False),
        ((D - L - 0.005, 0.0, 0.0), False),  # base plate, between the fingers
        ((D - L - FW - 0.01, 0.049, -0.0099), False),  # approach (shifting) region
        ((D - L - FW - APPROACH, 0.0, 0.0), True),  # its back end: strict
        ((D - L - FW - APPROACH + 1e-6, 0.0, 0.0), False),
        ((D - L - 0.005, 0.05, 0.0), True),  # beyond the base's span w/2 + fw
    ],
)
def test_collision_regions_and_strict_bounds(point, free):
    # w = 0.08, h = 0.02: volume = 2*0.02*0.06*0.01 + 0.02*0.10*0.01 + 0.02*0.10*0.02 = 8.4e-5 m^3
    # = 84 voxels of 0.01^3 -> 0.84 points allowed: any single point collides
    points = [FAR] + ([point] if point is not None else [])
    model = ObjectModelPoints(points, np.tile(Z, (len(points), 1)))
    assert collision_free(grasps(np.eye(3), [0, 0, 0], 0.08, D), model).tolist() == [free]


@pytest.mark.parametrize("k, free", [(4, True), (5, False)])
def test_collision_threshold_counts_points(k, free):
    # w = 0.10, h = 0.10: 2*0.1*0.06*0.01 + 0.1*0.12*0.01 + 0.1*0.12*0.02 = 4.8e-4 m^3 = 480 voxels:
    # 4 points -> iou 0.0083 (free), 5 -> 0.0104 > 0.01 (collision); 2 cm apart, so one per voxel
    points = [FAR] + [(0.0, -0.055, z) for z in (-0.04, -0.02, 0.0, 0.02, 0.04)[:k]]
    model = ObjectModelPoints(points, np.tile(Z, (len(points), 1)))
    assert collision_free(grasps(np.eye(3), [0, 0, 0], 0.10, D, height=0.10), model).tolist() == [free]


def test_collision_uses_voxel_downsampled_points():
    # 100 points within one 1 cm voxel in the left finger count once: 1 / 480 < 0.01 (100 / 480 would
    # collide), though 1 / 480 > 0.001
    cluster = np.array([0.0, -0.055, 0.0]) + np.random.default_rng(0).uniform(-0.002, 0.002, (100, 3))
    model = ObjectModelPoints(cluster, np.tile(Z, (100, 1)))
    assert len(model.collision_points(0.01)) == 1
    assert collision_free(grasps(np.eye(3), [0, 0, 0], 0.10, D, height=0.10), model).tolist() == [True]
    assert collision_free(
        grasps(np.eye(3), [0, 0, 0], 0.10, D, height=0.10), model, GripperModel(collision_thresh=0.001)
    ).tolist() == [False]


def test_mean_over_the_first_ten(box):
    good = grasps(TOP_DOWN_Y, TOP, 0.08, 0.02)
    free = grasps(TOP_DOWN_Y, [1.0, 1.0, 1.0], 0.08, 0.02)

    def concat(*sets: GraspSet) -> GraspSet:
        return GraspSet(np.vstack([s.array for s in sets]))

    mean, scores = mean_grasp_score(concat(*[good] * 10, free, free), box)
    assert mean == pytest.approx(50.0) and len(scores) == 10
    mean, _ = mean_grasp_score(concat(*[good] * 9, free, good), box)
    assert mean == pytest.approx(45.0)
    mean, scores = mean_grasp_score(GraspSet(np.zeros((0, 17))), box)
    assert mean == 0.0 and len(scores) == 0


def test_crackers_box_top_down():
    points, normals = make_object("crackers_box", 0).surface_points(spacing=0.001)
    model = ObjectModelPoints(points, normals)
    top = [0.0, 0.0, points[:, 2].max()]
    across = grasp_scores(grasps(frame(-Z, Y), top, 0.08, 0.02), model)  # the 0.059 m thin axis
    assert across.collision_free[0] and across.s_fc[0] == 0.2 and across.score[0] > 40
    along = grasp_scores(grasps(frame(-Z, X), top, 0.10, 0.02), model)  # 0.16 m long: fingers hit it
    assert along.collision_free.tolist() == [False] and along.score.tolist() == [0.0]


def reference_scores(g: GraspSet, points: np.ndarray, normals: np.ndarray, radius: float = LINE_RADIUS):
    """Brute force over every model point, one grasp at a time: (S_n, S_fc) per grasp."""
    s_n, s_fc = [], []
    for R, t, w, h, d in zip(g.rotations, g.translations, g.widths, g.heights, g.depths):
        p = (points - t) @ R
        inside = (p[:, 0] >= 0) & (p[:, 0] <= d) & (np.abs(p[:, 1]) <= w / 2) & (np.abs(p[:, 2]) <= h / 2)
        s_n.append(int(np.sum(inside & (np.abs(normals @ R[:, 0]) > np.cos(np.deg2rad(30)) + 1e-12))))
        # The contacts (docs/rules.md since issue 7). Each jaw travels from its own end to the centre: before, jaw 1
        # took the largest s anywhere in [-w/2, w/2] and jaw 2 the smallest, so both could sit on one side.
        # And each point within the line radius stands for its tangent plane, crossed by the line at s*
        # (kept where within the radius of the point and |s*| <= w/2): before, the point's own s was taken.
        # Jaw 1: the largest s* in [0, w/2], jaw 2: the smallest in [-w/2, 0]; none on a side -> 2.
        near = ((p[:, 0] - d) ** 2 + p[:, 2] ** 2 <= radius**2) & (np.abs(p[:, 1]) <= w / 2 + radius)
        n_local = normals[near] @ R
        lift = np.full(near.sum(), np.inf)
        np.divide(
            (p[near, 0] - d) * n_local[:, 0] + p[near, 2] * n_local[:, 2],
            n_local[:, 1],
            out=lift,
            where=n_local[:, 1] != 0,
        )
        star = p[near, 1] + lift
        keep = ((p[near, 0] - d) ** 2 + p[near, 2] ** 2 + lift**2 <= radius**2) & (np.abs(star) <= w / 2)
        star = star[keep]
        upper, lower = star[star >= 0], star[star <= 0]
        if len(upper) == 0 or len(lower) == 0 or upper.max() == lower.min():
            s_fc.append(2.0)
            continue
        alpha = 0.0
        for s in (upper.max(), lower.min()):  # each jaw's contact, on the closing line
            contact = t + d * R[:, 0] + s * R[:, 1]
            n = normals[np.linalg.norm(points - contact, axis=1) <= radius].sum(axis=0)
            n = n / np.linalg.norm(n) if np.linalg.norm(n) > 1e-9 else n
            alpha = max(alpha, np.arccos(min(abs(n @ R[:, 1]), 1.0)))
        s_fc.append(next((mu for mu in FRICTION_COEFFICIENTS if alpha <= np.arctan(mu) + 1e-9), 2.0))
    return np.array(s_n), np.array(s_fc)


def random_surface_grasps(points: np.ndarray, normals: np.ndarray, n: int, seed: int) -> GraspSet:
    """Grasps approaching against the normal at random model points, random roll and dimensions."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(points), n)
    approach = -normals[idx]
    closing = np.cross(approach, rng.normal(size=(n, 3)))
    closing /= np.linalg.norm(closing, axis=1, keepdims=True)
    rotations = np.stack([approach, closing, np.cross(approach, closing)], axis=2)
    return GraspSet.from_poses(
        rotations,
        points[idx] + rng.normal(scale=0.005, size=(n, 3)),
        rng.uniform(0.01, 0.1, n),
        rng.choice([0.0, 0.01, 0.02, 0.03, 0.04], n),
        heights=rng.uniform(0.01, 0.03, n),
    )


@pytest.mark.parametrize("category", ["can", "crackers_box"])
def test_matches_brute_force_on_random_grasps(category):
    points, normals = make_object(category, 0).surface_points(spacing=0.001)
    model = ObjectModelPoints(points, normals)
    # 200 grasps (60 before issue 7): with each jaw stopping at the centre, 60 gave the crackers box only
    # 2 force-closure grasps, too few for the check below to mean anything; 200 give it 10
    g = random_surface_grasps(points, normals, 200, seed=1)
    s_n, s_fc = reference_scores(g, points, normals)
    assert np.array_equal(normal_aligned_count(g, model), s_n) and s_n.max() > 0
    assert np.array_equal(force_closure_coefficient(g, model), s_fc) and (s_fc < 2).sum() > 5


def test_batches_do_not_change_scores():
    points, normals = make_object("can", 0).surface_points(spacing=0.001)
    model = ObjectModelPoints(points, normals)
    g = random_surface_grasps(points, normals, 700, seed=2)  # more than one internal batch
    whole = grasp_scores(g, model)
    parts = [grasp_scores(g[i::5], model) for i in range(5)]
    for name in ("collision_free", "s_fc", "s_n", "score"):
        merged = np.empty_like(getattr(whole, name))
        for i, part in enumerate(parts):
            merged[i::5] = getattr(part, name)
        np.testing.assert_array_equal(getattr(whole, name), merged)
    assert whole.collision_free.any() and (~whole.collision_free).any()


def test_validation_and_no_mutation(box):
    points, normals = box_surface(BOX)
    before = points.copy()
    model = ObjectModelPoints(points, normals)
    g = grasps(TOP_DOWN_Y, TOP, 0.08, 0.02)
    array = g.array.copy()
    grasp_scores(g, model)
    np.testing.assert_array_equal(points, before)
    np.testing.assert_array_equal(g.array, array)
    assert not model.points.flags.writeable
    with pytest.raises(ValueError, match="normals"):
        ObjectModelPoints(points, normals[:-1])
    with pytest.raises(ValueError, match="non-finite"):
        ObjectModelPoints(np.full((3, 3), np.nan), normals[:3])
    with pytest.raises(ValueError, match="non-empty"):
        ObjectModelPoints(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="17"):
        grasp_scores(np.zeros((2, 16)), box)
    with pytest.raises(ValueError, match="rotation"):
        grasp_scores(grasps(2 * np.eye(3), TOP, 0.08, 0.02), box)
    with pytest.raises(ValueError, match="positive"):
        grasp_scores(grasps(TOP_DOWN_Y, TOP, 0.0, 0.02), box)
    with pytest.raises(ValueError, match="non-finite"):
        grasp_scores(np.full((1, 17), np.nan), box)
    wide = grasp_scores(grasps(TOP_DOWN_Y, TOP, 0.12, 0.02), box)  # wider than max_width: scored as given
    assert wide.s_fc.tolist() == [0.2]
