"""The first grasp detector: normals, antipodal candidates, filters and what gets submitted."""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.grasp_quality import GripperModel, ObjectModelPoints, collision_free, grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.gripper import clear_of_plane, gripper_points
from pcrgn.geometry.pointcloud import voxel_downsample
from pcrgn.geometry.transforms import transform_points
from pcrgn.grasp.detector import (
    AntipodalDetector,
    CombinedDetector,
    GraspDetector,
    GraspRequest,
    choose_submission,
    feasible,
    scene_within_reach,
)
from pcrgn.grasp.normals import estimate_normals
from pcrgn.sim.assets.objects import make_object


def test_normals_of_a_sphere_point_outwards() -> None:
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(3000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    points = 0.04 * directions + np.array([1.0, 2.0, 0.8])
    normals = estimate_normals(points)
    assert np.mean(np.einsum("ni,ni->n", normals, directions) > 0.95) > 0.98


def test_normals_towards_a_viewpoint() -> None:
    xs, ys = np.meshgrid(np.linspace(0, 0.1, 20), np.linspace(0, 0.1, 20))
    plane = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    normals = estimate_normals(plane, viewpoint=np.array([0.05, 0.05, -1.0]))
    assert np.allclose(normals, [0.0, 0.0, -1.0], atol=1e-6)


def test_normals_inside_a_bowl_face_the_camera_above_it() -> None:
    """A hemisphere's inside, seen from above: normals point inwards, towards the camera."""
    rng = np.random.default_rng(1)
    directions = rng.normal(size=(3000, 3))
    directions[:, 2] = -np.abs(directions[:, 2])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    inside = 0.06 * directions
    normals = estimate_normals(inside, viewpoint=np.array([0.0, 0.0, 0.4]))
    assert np.mean(np.einsum("ni,ni->n", normals, -directions) > 0.9) > 0.95


def box_on_table(category: str = "sugar_box", seed: int = 3) -> tuple[np.ndarray, np.ndarray, float]:
    """An object's true surface standing on a table at 0.75 m, and the table's top points."""
    model = make_object(category, seed)
    points, _ = model.surface_points()
    pose = np.eye(4)
    pose[:3, 3] = [2.0, 1.0, 0.75 - model.bottom_z]
    world = transform_points(pose, points)
    xs, ys = np.meshgrid(np.arange(1.7, 2.3, 0.005), np.arange(0.7, 1.3, 0.005))
    table = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.75)], axis=1)
    return world, table, 0.75


def test_detector_ranks_filters_and_scores_on_the_observed_cloud() -> None:
    target, table, height = box_on_table()
    request = GraspRequest(target, table, support_height=height)
    grasps, scores = AntipodalDetector(seeds=24).detect(request, np.random.default_rng(1))
    assert len(grasps) > 10
    assert np.all(np.diff(scores) <= 1e-9)  # best first
    assert np.all(grasps.rotations[:, 2, 0] <= 0.2)  # no bottom-up approaches
    assert clear_of_plane(grasps, height, margin=0.0).all()
    scene = ObjectModelPoints(table, np.tile([0.0, 0.0, 1.0], (len(table), 1)))
    assert collision_free(grasps, scene).all()
    assert scores[0] > 40  # a box has near-perfect antipodal grasps
    # The prediction on the observed cloud agrees with the score on the true model.
    truth = grasp_scores(grasps[:5], ObjectModelPoints(target, estimate_normals(target))).score
    assert np.abs(truth - scores[:5]).max() < 8.0


def test_detector_without_a_cloud_returns_nothing() -> None:
    grasps, scores = AntipodalDetector().detect(
        GraspRequest(np.zeros((5, 3)), np.zeros((0, 3))), np.random.default_rng(0)
    )
    assert len(grasps) == 0 and len(scores) == 0


class FixedDetector(GraspDetector):
    """Returns the given grasps (identity rotations at x = their score) with those scores."""

    def __init__(self, scores: list[float]):
        self.scores = np.asarray(scores, dtype=float)

    def detect(self, request, rng):
        translations = np.column_stack([self.scores, np.zeros((len(self.scores), 2))])
        return GraspSet.from_poses(np.tile(np.eye(3), (len(self.scores), 1, 1)), translations, 0.05, 0.02), self.scores


def test_combined_detector_merges_candidates_best_first() -> None:
    request = GraspRequest(np.zeros((30, 3)), np.zeros((0, 3)))
    combined = CombinedDetector([FixedDetector([40.0, 10.0]), FixedDetector([]), FixedDetector([45.0, 40.0, 5.0])])
    grasps, scores = combined.detect(request, np.random.default_rng(0))
    assert list(scores) == [45.0, 40.0, 40.0, 10.0, 5.0]
    assert np.array_equal(grasps.translations[:, 0], scores)  # each grasp kept with its own score
    assert len(CombinedDetector([FixedDetector([])]).detect(request, np.random.default_rng(0))[0]) == 0


def test_gripper_points_of_an_identity_grasp() -> None:
    grasp = GraspSet.from_poses(np.eye(3), [0.0, 0.0, 0.0], 0.08, 0.02)
    points = gripper_points(grasp)[0]
    assert points[:, 0].max() == np.float64(0.02)  # fingertips at the depth
    assert np.isclose(points[:, 1].max(), 0.05)  # outer face of a finger: w/2 + 0.01
    assert clear_of_plane(grasp, -0.05)[0] and not clear_of_plane(grasp, 0.0)[0]


def test_choose_submission_keeps_only_near_best_grasps() -> None:
    grasps = GraspSet.from_poses(np.tile(np.eye(3), (5, 1, 1)), np.zeros((5, 3)), 0.05, 0.02)
    assert len(choose_submission(grasps, np.array([48.0, 47.5, 46.5, 46.0, 30.0]))) == 3
    assert len(choose_submission(grasps, np.array([48.0, 40.0, 39.0, 30.0, 20.0]))) == 1
    assert len(choose_submission(grasps[:0], np.zeros(0))) == 0


def test_a_flat_object_is_taken_with_the_fingertips_at_the_support() -> None:
    """Scissors lie flat, 8 mm thick: a top-down grasp closes at its fingertips, so they must come
    within a few mm of the table. Kept 5 mm above the support, the detector has nothing good."""
    target, table, height = box_on_table("scissors", 0)
    assert np.ptp(target[:, 2]) < 0.01
    request = GraspRequest(target, table, support_height=height)
    model = ObjectModelPoints(target, estimate_normals(target))
    best = {}
    for margin in (0.0, 0.005):
        grasps, _ = AntipodalDetector(seeds=48, support_margin=margin).detect(request, np.random.default_rng(0))
        assert clear_of_plane(grasps, height, margin=margin).all()
        best[margin] = grasp_scores(grasps, model).score.max() if len(grasps) else 0.0
    assert best[0.0] > 25 and best[0.0] > best[0.005] + 20  # here about 38 against 0


def tilted_wall(thickness: float = 0.006, tilt_deg: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    """Both faces of a wall whose mid-plane is x = 0.02 + z tan(tilt), 1 mm grids over |y|, |z| <= 2 cm,
    normals +-(cos tilt, 0, -sin tilt)."""
    t = np.deg2rad(tilt_deg)
    normal = np.array([np.cos(t), 0.0, -np.sin(t)])
    along = np.array([np.sin(t), 0.0, np.cos(t)])  # in the wall, in the xz plane
    u, v = (g.ravel() for g in np.meshgrid(np.arange(-20, 21) * 0.001, np.arange(-20, 21) * 0.001))
    mid = np.array([0.02, 0.0, 0.0]) + u[:, None] * along + v[:, None] * np.array([0.0, 1.0, 0.0])
    points = np.vstack([mid + thickness / 2 * normal, mid - thickness / 2 * normal])
    normals = np.vstack([np.tile(normal, (len(mid), 1)), np.tile(-normal, (len(mid), 1))])
    return points, normals


def test_a_snapped_grasp_is_recentred_on_the_wall_it_crosses() -> None:
    """A horizontal closing line (along x, at z = 0) centred at x = 0 crosses the 30 deg wall at
    x = 0.017 and 0.023: both on one side of its centre, so the metric's jaws (each stops at the
    centre) find one contact -> S_fc 2. Re-centred, the line's centre moves to the wall's middle
    x = 0.02 (crossings at s = -+0.003, within the unchanged 0.06 width): each jaw meets a face at
    30 deg to the line -> arctan(0.4) = 21.8 < 30 <= arctan(0.6) = 30.96 -> S_fc 0.6."""
    from scipy.spatial import cKDTree

    from pcrgn.geometry.grasp_quality import force_closure_coefficient
    from pcrgn.grasp.antipodal import _recentre

    points, normals = tilted_wall()
    model = ObjectModelPoints(points, normals)
    rotation = np.column_stack([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # a = -z, b = x
    t = np.array([[0.0, 0.0, 0.02]])  # depth 0.02: the line's centre at the origin
    before = GraspSet.from_poses(rotation[None], t, 0.06, 0.02)
    assert force_closure_coefficient(before, model).tolist() == [2.0]
    moved, widths = _recentre(cKDTree(points), points, rotation[None], t, np.array([0.06]), 0.02)
    assert np.allclose(moved[0], [0.02, 0.0, 0.02], atol=5e-4) and widths.tolist() == [0.06]
    after = GraspSet.from_poses(rotation[None], moved, widths, 0.02)
    assert force_closure_coefficient(after, model).tolist() == [0.6]


def test_snapped_variants_on_a_bowl_stay_force_closure() -> None:
    """On the bowl's true model, the snapped variants (the odd blocks: plain, snapped per depth) are
    force-closure nearly as often as the plain ones: here 92% against 100%. Without re-centring,
    snapping a pair across the tilted wall left the wall beside the line's centre, and 43% were
    (measured when the metric's jaws were made to stop at the centre, issue 7)."""
    from pcrgn.geometry.grasp_quality import force_closure_coefficient
    from pcrgn.grasp.antipodal import GSNET_DEPTHS, antipodal_grasps

    points, normals = make_object("bowl", 0).surface_points()
    grasps = antipodal_grasps(points, normals, 16, np.random.default_rng(0))
    block = len(grasps) // (2 * len(GSNET_DEPTHS))
    snapped = (np.arange(len(grasps)) // block) % 2 == 1
    fc = force_closure_coefficient(grasps, ObjectModelPoints(points, normals)) < 2
    assert fc[~snapped].mean() > 0.8
    assert fc[snapped].mean() > 0.85 * fc[~snapped].mean()


def test_the_scene_crop_changes_no_collision_answer() -> None:
    """The filter tests collisions on the scene points within the grippers' reach only: on a
    scene spread over a room, with grasps of every width and depth near its middle, each grasp's
    answer matches the test on the whole scene, and the crop drops most of the scene."""
    rng = np.random.default_rng(3)
    scene = rng.uniform([-1.0, -1.0, 0.0], [1.0, 1.0, 1.0], size=(20000, 3))
    scene = np.concatenate([scene, rng.normal([0.0, 0.0, 0.5], 0.04, size=(3000, 3))])
    rows = np.zeros((400, 17))
    rows[:, 0] = 1.0
    rows[:, 1] = rng.uniform(0.01, 0.1, 400)
    rows[:, 2] = 0.02
    rows[:, 3] = rng.uniform(0.0, 0.04, 400)
    rotations = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(400)])
    rotations[np.linalg.det(rotations) < 0, :, 0] *= -1
    rows[:, 4:13] = rotations.reshape(-1, 9)
    rows[:, 13:16] = rng.normal([0.0, 0.0, 0.5], 0.06, size=(400, 3))
    grasps = GraspSet(rows)
    whole = collision_free(grasps, ObjectModelPoints(scene, np.tile([0.0, 0.0, 1.0], (len(scene), 1))))
    request = GraspRequest(np.zeros((0, 3)), scene)
    kept = feasible(grasps, request, max_up=1.0)
    near = scene_within_reach(grasps, scene, GripperModel())
    assert 0 < whole.sum() < len(grasps)
    assert np.array_equal(kept, np.flatnonzero(whole))
    assert len(near) < 0.25 * len(voxel_downsample(scene, 0.01))


def test_the_scene_crop_keeps_a_point_at_the_grippers_farthest_corner() -> None:
    """A grasp turned so that its gripper's farthest corner (the approach box's back, past the
    jaw at full opening) points along x, with one scene point just inside that corner: the crop
    keeps it and the grasp collides, as on the whole scene."""
    gripper = GripperModel()
    width, depth, height = 0.1, 0.04, 0.02
    back = gripper.finger_length + gripper.finger_width + gripper.approach_dist
    corner = np.array([depth - back, width / 2 + gripper.finger_width, height / 2]) * 0.98
    direction = corner / np.linalg.norm(corner)
    axis = np.cross(direction, [1.0, 0.0, 0.0])
    angle = np.arccos(direction[0])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]]) / np.linalg.norm(axis)
    rotation = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    grasps = GraspSet.from_poses(rotation[None], np.zeros((1, 3)), width, depth, heights=height)
    scene = np.array([rotation @ corner, [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])
    assert np.isclose(scene[0, 0], np.linalg.norm(corner)) and np.allclose(scene[0, 1:], 0, atol=1e-9)
    whole = collision_free(grasps, ObjectModelPoints(scene, np.tile([0.0, 0.0, 1.0], (3, 1))))
    assert not whole[0]
    assert len(feasible(grasps, GraspRequest(np.zeros((0, 3)), scene), max_up=1.0)) == 0
    assert len(scene_within_reach(grasps, scene, gripper)) == 1
