"""Object-level grasp labels: the grid, hand-worked label cases, eq. (2)/(3), the cull, the cache, sharing.

Models are synthetic 1 mm point grids with exact outward normals (as tests/test_grasp_metric_cases.py
builds them), so the counts the metric makes are known. Frame: R = [approach a | closing b | height c].
"""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.geometry.grasp_quality import ObjectModelPoints, collision_free, grasp_scores
from pcrgn.geometry.pointcloud import voxel_downsample
from pcrgn.grasp.labels import cache, score
from pcrgn.grasp.labels.cull import CullPoints, candidates_at, grid_widths
from pcrgn.grasp.labels.driver import labels_for, object_model
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings, fibonacci_views, grid_rotations
from pcrgn.grasp.labels.score import LabelDriftError, ObjectLabels, label_object, min_max
from pcrgn.grasp.labels.sharing import Instance, assign, choose_prototypes
from tests.test_grasp_metric_cases import box_surface, cells

MM = 0.001
GRID = GraspGrid()


def box_model(size) -> ObjectModelPoints:
    """Origin-centred box, 1 mm cell centres on each face, exact outward normals."""
    return ObjectModelPoints(*box_surface(size))


def cylinder_model(radius: float, height: float) -> ObjectModelPoints:
    """An upright closed cylinder: its side and both caps, ~1 mm apart, outward normals."""
    n_theta = round(2 * np.pi * radius / MM)
    theta = (np.arange(n_theta) + 0.5) * 2 * np.pi / n_theta
    tt, zz = (g.ravel() for g in np.meshgrid(theta, cells(round(height / MM)), indexing="ij"))
    side_n = np.stack([np.cos(tt), np.sin(tt), np.zeros_like(tt)], axis=1)
    side = side_n * radius + zz[:, None] * [0, 0, 1.0]
    gx, gy = (g.ravel() for g in np.meshgrid(cells(round(2 * radius / MM)), cells(round(2 * radius / MM))))
    disc = np.hypot(gx, gy) < radius
    caps, caps_n = [], []
    for sign in (1.0, -1.0):
        caps.append(np.stack([gx[disc], gy[disc], np.full(disc.sum(), sign * height / 2)], axis=1))
        caps_n.append(np.tile([0, 0, sign], (disc.sum(), 1)))
    return ObjectModelPoints(np.vstack([side, *caps]), np.vstack([side_n, *caps_n]))


def nearest(model: ObjectModelPoints, point) -> int:
    return int(np.argmin(np.linalg.norm(model.points - np.asarray(point), axis=1)))


# ----- the grid ---------------------------------------------------------------------------------------
def test_views_and_rotations_follow_graspnet():
    views = fibonacci_views(300)
    assert views.shape == (300, 3) and np.allclose(np.linalg.norm(views, axis=1), 1)
    # graspnetAPI generate_views: z_i = (2i + 1) / N - 1, azimuth 2 pi i phi
    phi = (np.sqrt(5) - 1) / 2
    assert np.isclose(views[7, 2], 15 / 300 - 1) and np.isclose(
        np.arctan2(views[7, 1], views[7, 0]) % (2 * np.pi), (2 * np.pi * 7 * phi) % (2 * np.pi)
    )
    rot = grid_rotations(views, np.arange(12) * np.pi / 12)
    assert rot.shape == (300, 12, 3, 3)
    flat = rot.reshape(-1, 3, 3)
    assert np.allclose(flat @ flat.transpose(0, 2, 1), np.eye(3)) and np.allclose(np.linalg.det(flat), 1)
    assert np.allclose(rot[:, :, :, 0], -views[:, None, :])  # approach towards the point
    assert np.allclose(rot[:, 0, 2, 1], 0)  # angle 0: the closing axis is horizontal (graspnetAPI's axis_y)
    # angle k turns the closing axis about the approach by k pi / 12
    cos = np.einsum("vi,vi->v", rot[:, 0, :, 1], rot[:, 3, :, 1])
    assert np.allclose(cos, np.cos(np.pi / 4))


def test_label_points_lie_on_the_model_and_follow_the_spacing():
    model = box_model((0.08, 0.03, 0.06))
    index = GRID.label_points(model.points)
    area = len(model.points) * MM**2  # 0.0180 m^2 at 1 cm spacing -> 180, capped to 160
    assert len(index) == min(160, int(np.ceil(area / 0.01**2))) and len(np.unique(index)) == len(index)
    # spread: no two label points closer than a few millimetres
    pts = model.points[index]
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts))
    assert d.min() > 0.004


# ----- hand-worked label cases ------------------------------------------------------------------------
SMALL_BOX = (0.08, 0.03, 0.06)  # top face z = +0.03; 0.08 across x fits the opening with the margin (0.09)


def test_box_top_face_from_above_scores_the_maximum():
    """Top-face centre, the view nearest straight down (4.7 deg off, the Fibonacci pole): with the
    closing axis within 7.5 deg of x (some in-plane angle), the jaws close on the two end faces
    (normals +-x, antipodal at mu = 0.2: 20 * 1.8 = 36), the fingers at +-0.045 clear the 0.08 box,
    the base stays 2 cm above the top face, and about half of the top face's 0.08 x 0.02 band lies in
    the closing volume, ~800 points with normal +z > 500 (14): score 50 at every depth."""
    model = box_model(SMALL_BOX)
    i = nearest(model, (0.0, 0.0, 0.03))
    labels = label_object(model, GRID, point_index=[i])
    v = int(np.argmax(GRID.views[:, 2]))  # approach -view: the view at the top looks down
    best_angle = int(np.argmax(np.abs(GRID.rotations[v, :, 0, 1])))  # closing axis nearest x
    assert np.abs(GRID.rotations[v, best_angle, 0, 1]) > np.cos(np.deg2rad(7.5))
    assert np.allclose(labels.score[0, v, best_angle], 50.0)
    assert np.all(labels.s_fc[0, v, best_angle] == np.float32(0.2))
    assert np.all(labels.s_n[0, v, best_angle] >= 500)
    assert labels.score.max() == 50.0
    # closing along y instead (across the 0.03 side, 90 deg from x): still clear and antipodal
    # (mu 0.2), but the band across the top face is only 0.03 wide: ~300 points < 500
    across = int(np.argmax(np.abs(GRID.rotations[v, :, 1, 1])))
    assert np.all(labels.s_fc[0, v, across] == np.float32(0.2)) and np.all(labels.s_n[0, v, across] < 500)
    assert np.all((labels.score[0, v, across] > 36) & (labels.score[0, v, across] < 50))


def test_box_wider_than_the_opening_scores_zero_at_a_face_centre():
    """A 0.15 m cube: at a face centre, whatever the view, some part of the gripper is inside it: from
    outside the fingers (at most 0.10 apart) cut the face, which reaches 0.075 > 0.06 from the centre;
    along the face the base plate lies on it; from inside the fingers cut it again. Every grasp is
    in collision, every score 0, and the point's quality-graspness 0."""
    model = box_model((0.15, 0.15, 0.15))
    i = nearest(model, (0.0, 0.0, 0.075))
    labels = label_object(model, GRID, point_index=[i])
    assert labels.collision.all() and not labels.score.any()
    assert labels.quality_graspness_raw[0] == 0 and labels.graspness(0.8)[0] == 0
    assert labels.meta["scored_grasps"] == 0  # all culled: nothing needed the costly terms


def test_cylinder_side_labels():
    """Upright cylinder r = 0.03, h = 0.12, a side point at mid-height facing the view nearest the
    horizon (0.19 deg off). Angle 0 closes horizontally (width 0.06 + 0.01) along the chord at
    depth d, at 0.03 - d from the axis: its contacts' normals lie asin((0.03 - d) / 0.03) off the
    line, 41.8 deg at d = 0.01 (mu 1.0: 20), 19.5 deg at 0.02 and 0.04 (mu 0.4: 32), 0 at 0.03
    (mu 0.2: 36); the +-30 deg arc of the front in the 2 cm band, ~630 points, is within every depth
    (it ends 4 mm in) and counts for S_n (> 500: 14). So 34, 46, 50, 46. The width is the chord
    the jaws' slab holds, out to the fingertips. Angle 90 deg closes along
    the axis: the 0.12 m side fills the jaws' slab past the 0.10 m opening, the fingers cut it:
    collision, score 0."""
    model = cylinder_model(0.03, 0.12)
    v = int(np.argmin(np.abs(GRID.views[:, 2])))
    direction = GRID.views[v] * [1, 1, 0]
    direction /= np.linalg.norm(direction)
    i = nearest(model, 0.03 * direction)
    labels = label_object(model, GRID, point_index=[i])
    assert np.allclose(labels.score[0, v, 0], [34.0, 46.0, 50.0, 46.0])
    assert np.allclose(labels.s_fc[0, v, 0], [1.0, 0.4, 0.2, 0.4]) and np.all(labels.s_n[0, v, 0] > 500)
    # width: the chord within the jaws' slab (up to the fingertips, d + 1.5 mm), plus 0.01
    reach = np.minimum(np.array([0.01, 0.02, 0.03, 0.04]) + 0.0015, 0.03)
    assert np.allclose(labels.width[0, v, 0], 2 * np.sqrt(0.03**2 - (0.03 - reach) ** 2) + 0.01, atol=0.001)
    assert np.all(labels.collision[0, v, 6]) and not labels.score[0, v, 6].any()
    assert labels.quality_graspness_raw[0] == pytest.approx(labels.score[0].mean())


# ----- eq. (2), eq. (3), GSNet's graspness on a toy grid ----------------------------------------------
def toy_labels() -> ObjectLabels:
    score = np.zeros((3, 2, 1, 2), dtype=np.float32)
    score[0] = [[[50, 10]], [[0, 0]]]  # mean 15
    score[1] = [[[20, 20]], [[20, 20]]]  # mean 20
    s_fc = np.full(score.shape, np.nan, dtype=np.float32)
    collision = np.ones(score.shape, dtype=bool)
    collision[0, 0], collision[1] = False, False
    s_fc[0, 0] = [[0.2, 2.0]]  # one force-closure grasp of 4 at point 0
    s_fc[1] = [[[0.6, 1.0]], [[0.8, 2.0]]]  # mu <= 0.8: 2 of 4 at point 1
    return ObjectLabels(
        np.zeros((3, 3)),
        np.tile([0, 0, 1.0], (3, 1)),
        score,
        np.full(score.shape, 0.05),
        collision,
        s_fc,
        np.zeros(score.shape, np.int16),
    )


def test_quality_graspness_eq2_eq3_and_gsnet_graspness():
    labels = toy_labels()
    assert np.allclose(labels.quality_graspness_raw, [15.0, 20.0, 0.0])  # eq. (2): the mean over V x A x D
    assert np.allclose(labels.quality_graspness, [0.75, 1.0, 0.0])  # eq. (3): (q - 0) / (20 - 0)
    assert np.allclose(labels.graspness(0.8), [0.25, 0.5, 0.0])
    assert np.allclose(labels.graspness(1.2), [0.25, 0.75, 0.0])
    scene = np.zeros(labels.score.shape, dtype=bool)
    scene[1, 0] = True  # the scene takes the first view of point 1
    assert np.allclose(labels.graspness(0.8, scene), [0.25, 0.25, 0.0])
    assert np.array_equal(min_max(np.array([3.0, 3.0])), [0.0, 0.0])  # constant: all zero


# ----- the cull, the drift check --------------------------------------------------------------------------
def test_cull_drops_only_colliding_grasps():
    """Exhaustively on a reduced grid at two points of the mug: every grasp the cull drops is in
    collision at its measured width (by collision_free, the benchmark's test)."""
    grid = GraspGrid(LabelSettings(views=60, angles=6))
    model = object_model("mug", 3, grid.settings)
    cull = CullPoints(model.collision_points(0.01), voxel_downsample(model.points, grid.settings.width_voxel))
    V, A, D = grid.settings.shape
    v, a, d = (x.ravel() for x in np.meshgrid(np.arange(V), np.arange(A), np.arange(D), indexing="ij"))
    for i in grid.label_points(model.points)[:2]:
        point = model.points[i]
        cand = candidates_at(grid, point, cull)
        kept = np.zeros((V, A, D), dtype=bool)
        kept[cand.view, cand.angle, cand.depth] = True
        width = grid_widths(grid, point, cull, v, a, d, cand.slab_y[v, a, d])
        free = collision_free(grid.grasps(np.broadcast_to(point, (len(v), 3)), v, a, d, width), model)
        assert not np.any(free.reshape(V, A, D) & ~kept)
        assert np.all(cand.width <= 0.1) and np.all(cand.width >= grid.settings.width_margin)


def test_labels_agree_with_grasp_scores_and_a_drift_is_an_error(monkeypatch):
    grid = GraspGrid(LabelSettings(views=40, angles=4, min_points=3, max_points=3))
    model = object_model("can", 5, grid.settings)
    labels = label_object(model, grid)
    assert labels.meta["checked_grasps"] > 0
    at = np.argwhere(labels.score > 0)[:20]
    i, v, a, d = at.T
    again = grasp_scores(grid.grasps(labels.points[i], v, a, d, labels.width[i, v, a, d]), model)
    assert np.array_equal(again.score.astype(np.float32), labels.score[i, v, a, d])
    monkeypatch.setattr(
        score, "combine", lambda c, s_fc, s_n: c * (14.0 * np.minimum(s_n / 400, 1.0) + 20 * (2 - s_fc))
    )
    with pytest.raises(LabelDriftError):
        label_object(model, grid)


# ----- the cache --------------------------------------------------------------------------------------------
def test_cache_key_follows_model_metric_and_settings(tmp_path, monkeypatch):
    settings = LabelSettings(views=12, angles=2, depths=(0.02,), min_points=2, max_points=2)
    first = labels_for("plum", 11, tmp_path, settings)
    assert not first["cached"] and cache.label_path(tmp_path, "plum", 11).exists()
    assert labels_for("plum", 11, tmp_path, settings)["cached"]
    model = object_model("plum", 11, settings)
    key = cache.label_key("plum", 11, model.points, model.normals, settings)
    loaded = cache.load_if_current(cache.label_path(tmp_path, "plum", 11), key["key"])
    assert loaded is not None and loaded.meta["metric"] == cache.metric_version()
    other = cache.label_key("plum", 11, model.points, model.normals, LabelSettings(views=12, angles=3))
    assert other["key"] != key["key"]
    assert cache.label_key("plum", 11, model.points[::-1], model.normals[::-1], settings)["key"] != key["key"]
    # another version of grasp_quality.py (its edge handling edited, say): the file is stale and redone
    monkeypatch.setattr(cache, "metric_version", lambda: "edited")
    assert cache.load_if_current(cache.label_path(tmp_path, "plum", 11), key["key"]) is not None  # old key
    assert not labels_for("plum", 11, tmp_path, settings)["cached"]
    assert cache.load(cache.label_path(tmp_path, "plum", 11)).meta["metric"] == "edited"


def test_metric_version_hashes_the_metric_source(tmp_path, monkeypatch):
    source = tmp_path / "grasp_quality.py"
    source.write_text("A = 1\n")
    fake = type("M", (), {"__file__": str(source)})
    monkeypatch.setattr(cache, "_METRIC_MODULES", (fake,))
    before = cache.metric_version()
    source.write_text("A = 2\n")
    assert cache.metric_version() != before


# ----- sharing --------------------------------------------------------------------------------------------
def test_prototypes_and_assignment():
    rng = np.random.default_rng(0)
    instances = [
        Instance("can", s, tuple(0.066 * rng.uniform(0.9, 1.1) * np.array([1.0, 1.0, 1.53]))) for s in range(30)
    ]
    protos = choose_prototypes(instances, 3)
    assert len(protos["can"]) == 3 and all(p in instances for p in protos["can"])
    assert protos == choose_prototypes(list(reversed(instances)), 3)  # deterministic, order-free
    for p in protos["can"]:
        a = assign(p, protos)
        assert a.exact and a.scale == (1.0, 1.0, 1.0)
    other = assign(instances[5], protos)
    target = next(p for p in protos["can"] if p.seed == other.prototype)
    assert np.allclose(np.array(instances[5].extents) * other.scale, target.extents)
    with pytest.raises(ValueError, match="no prototype"):
        assign(Instance("mug", 1, (0.1, 0.1, 0.1)), protos)
