"""The grasp dataset: label transfer by pose, scene collision labels, a tiny end-to-end collection, the CLI."""

from __future__ import annotations

import shutil
import time
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from pcrgn.cli import app
from pcrgn.geometry.grasp_quality import ObjectModelPoints
from pcrgn.grasp.dataset import collect as collect_module
from pcrgn.grasp.dataset import layout
from pcrgn.grasp.dataset.capture import Approach
from pcrgn.grasp.dataset.collect import CollectConfig, collect, quota_plan, same_approach
from pcrgn.grasp.dataset.transfer import LabelledModel, _box_surface, placed_grasps, scene_collision, transfer
from pcrgn.grasp.labels.grid import GraspGrid
from pcrgn.grasp.labels.score import label_object
from pcrgn.grasp.labels.sharing import Assignment
from pcrgn.sim.assets.objects import CATEGORIES
from pcrgn.sim.house import house
from tests.conftest import TINY_LABELS
from tests.test_grasp_labels import SMALL_BOX, box_model, nearest

R = Rotation.from_euler("xyz", [0.2, -0.4, 1.3]).as_matrix()
T = np.array([1.5, -0.7, 0.9])
GRID = GraspGrid()


@pytest.fixture(scope="module")
def box_labels():
    """The small box's labels at three points: top-face centre, and the +y face at mid-height and
    5 mm above the bottom edge."""
    model = box_model(SMALL_BOX)
    points = [nearest(model, p) for p in ((0, 0, 0.03), (0, 0.015, 0.0), (0, 0.015, -0.025))]
    return model, label_object(model, GRID, point_index=points)


def test_transfer_is_exact_under_a_known_pose(box_labels):
    model, labels = box_labels
    labelled = LabelledModel(labels, model.points, GRID)
    same = Assignment("box", 1, 1, (1.0, 1.0, 1.0))
    moved = transfer(labels.points @ R.T + T, R, T, same, labelled)
    assert np.array_equal(moved.index, [0, 1, 2]) and np.allclose(moved.surface_distance, 0, atol=1e-12)
    # an instance 5% longer in x, 2% thinner in z: its points map back onto the prototype's
    scale = (1 / 1.05, 1.0, 1 / 0.98)
    instance_points = labels.points / np.array(scale)
    moved = transfer(instance_points @ R.T + T, R, T, Assignment("box", 2, 1, scale), labelled)
    assert np.array_equal(moved.index, [0, 1, 2])
    # off the surface (2 cm out along the top normal): no label
    off = transfer((labels.points[:1] + [0, 0, 0.02]) @ R.T + T, R, T, same, labelled)
    assert off.index[0] == -1 and off.surface_distance[0] > 0.019
    # placed grasps are the grid's, turned and moved with the object
    g = placed_grasps(labelled, same, R, T, np.array([0]), np.array([5]), np.array([2]), np.array([1]))
    assert np.allclose(g.rotations[0], R @ GRID.rotations[5, 2]) and np.allclose(
        g.translations[0], R @ labels.points[0] + T
    )


def test_scene_collision_labels_on_a_table(box_labels):
    """The box stands on a table (a 0.4 x 0.4 x 0.02 slab whose top is the box's bottom, z = -0.03),
    everything turned by (R, T). Side grasps closing along x at the +y face: at mid-height the
    gripper's 2 cm height band (z in +-0.01) is clear of the table; 5 mm above the bottom edge it
    reaches 5 mm into the table: collision. From above at the top centre: clear. Grasps scoring 0
    on the box are not evaluated (True)."""
    model, labels = box_labels
    labelled = LabelledModel(labels, model.points, GRID)
    plate, normals = _box_surface((0, 0, -0.04), (0.2, 0.2, 0.01), R, T, 0.003)
    scene = ObjectModelPoints(plate, normals)
    collision = scene_collision(labelled, Assignment("box", 1, 1, (1.0, 1.0, 1.0)), R, T, scene)
    assert np.all(collision[labels.score <= 0])
    side = int(np.argmin(np.linalg.norm(GRID.views - [0, 1, 0], axis=1)))  # approach -y, towards the face
    along_x = int(np.argmax(np.abs(GRID.rotations[side, :, 0, 1])))
    assert np.all(labels.score[1, side, along_x] > 0) and np.all(labels.score[2, side, along_x] > 0)
    assert not collision[1, side, along_x].any()
    assert collision[2, side, along_x].all()
    top = int(np.argmax(GRID.views[:, 2]))
    best = np.unravel_index(np.argmax(labels.score[0, top]), labels.score[0, top].shape)
    assert labels.score[0, top][best] == 50 and not collision[0, top][best]
    assert not collision[0][labels.score[0] > 0].all() and collision[2][labels.score[2] > 0].any()


def test_box_surface_cropped_keeps_exactly_the_points_near():
    """Sampling only near a point gives the full sampling's points within the radius, in order, for a
    turned box and a point off its centre; a point beyond the radius of every face gives nothing."""
    centre, half = (0.1, -0.05, 0.3), (0.8, 0.02, 0.6)
    full, full_n = _box_surface(centre, half, R, T, 0.01)
    for point, radius in (((0.3, 0.1, 0.5), 0.15), ((-0.5, 0.0, 0.2), 0.3)):
        world = R @ np.asarray(point) + T
        keep = np.linalg.norm(full - world, axis=1) <= radius
        near, near_n = _box_surface(centre, half, R, T, 0.01, (world, radius))
        near_keep = np.linalg.norm(near - world, axis=1) <= radius
        assert keep.sum() > 0 and len(near) < len(full)
        assert np.array_equal(near[near_keep], full[keep]) and np.array_equal(near_n[near_keep], full_n[keep])
    empty, _ = _box_surface(centre, half, R, T, 0.01, (R @ np.array([5.0, 5.0, 5.0]) + T, 0.2))
    assert empty.shape == (0, 3)


def test_tiny_collection_writes_labelled_pieces(tiny_grasp_data):
    out, _, stats, _ = tiny_grasp_data
    pieces = layout.list_pieces(out)
    assert stats["pieces"] == len(pieces) == 2 and stats["pieces_per_category"] == {"mug": 2}
    piece = layout.load_piece(pieces[0])
    n = len(piece["points"])
    assert n > 100 and piece["normals"].shape == (n, 3) and piece["label_index"].shape == (n,)
    labelled = piece["label_index"] >= 0
    assert labelled.mean() > 0.8 and np.all(piece["label_index"] < 4)
    assert np.all(np.isfinite(piece["quality_graspness"][labelled]))
    assert np.all((piece["quality_graspness"][labelled] >= 0) & (piece["quality_graspness"][labelled] <= 1))
    assert np.all(np.isnan(piece["quality_graspness"][~labelled]))
    assert piece["camera_poses"].shape[0] == len(piece.meta["cameras"]) and piece.meta["cameras"][0] == "head"
    assert piece.meta["category"] == "mug" and piece.meta["exact_labels"]  # every instance of house 0 is a prototype
    # frames in GraspNet's layout: depth in mm, labels the instance ids
    depth = np.asarray(Image.open(pieces[0] / "depth" / "0000.png"))
    label = np.asarray(Image.open(pieces[0] / "label" / "0000.png"))
    assert depth.dtype == np.uint16 and depth.shape == (120, 160) and (label == 1).any()
    collision, _ = layout.load_collision(out / piece.meta["collision_file"])
    assert collision.shape == (4, 12, 2, 1)
    start = time.perf_counter()
    layout.load_piece(pieces[1])
    assert time.perf_counter() - start < 0.05
    # the two pieces differ: another stopping pose, or the same one with the hand views turned
    other = layout.load_piece(pieces[1]).meta
    assert (piece.meta["base"], piece.meta["hand_turn_offset"]) != (other["base"], other["hand_turn_offset"])


def test_collection_resumes_and_refuses_other_settings(tiny_grasp_data):
    out, config, _, _ = tiny_grasp_data
    again = collect([0], out, config)
    assert again["run"]["scenes"][0]["pieces"] == 0 and again["run"]["scenes"][0]["skipped"] == 2
    other = CollectConfig(
        pieces_per_object=2, objects_per_scene=1, camera=(160, 120), settings=TINY_LABELS, target_voxel=0.004
    )
    with pytest.raises(ValueError, match="use another --out"):
        collect([0], out, other)


def test_more_pieces_later_never_repeat_a_finished_pieces_views(tiny_grasp_data, tmp_path, monkeypatch):
    """Asking for a third piece after two: when the plan for three holds one of the first two's
    approaches at index 2 (here forced), that piece is skipped as repeated, not captured again."""
    out, config, _, _ = tiny_grasp_data
    copy = tmp_path / "more"
    shutil.copytree(out, copy)
    first = layout.piece_meta(layout.list_pieces(copy)[0])
    again = Approach(first["episode_seed"], first["margin"], tuple(first["base"]), first["hand_turn_offset"])
    real = collect_module.plan_approaches
    monkeypatch.setattr(collect_module, "plan_approaches", lambda *a, **k: [*real(*a, **k)[:2], again])
    scene = collect([0], copy, replace(config, pieces_per_object=3))["run"]["scenes"][0]
    assert (scene["pieces"], scene["repeated"], scene["unreachable"]) == (0, 1, 0)
    assert len(layout.list_pieces(copy)) == 2


def test_same_approach_means_the_same_stopping_pose_and_hand_turn():
    meta = {"base": [1.0, 2.0, np.pi - 0.001], "hand_turn_offset": 0.0}
    assert same_approach(Approach(0, 0.3, (1.004, 2.0, -np.pi + 0.004)), meta)  # yaw wraps
    assert not same_approach(Approach(0, 0.3, (1.02, 2.0, np.pi)), meta)
    assert not same_approach(Approach(0, 0.3, (1.0, 2.0, np.pi - 0.05)), meta)
    assert not same_approach(Approach(0, 0.3, (1.0, 2.0, np.pi), np.pi / 4), meta)


def test_quota_plan_drops_a_category_once_its_pieces_are_planned():
    first = [o.category for o in house(0).objects]
    full = first[0]
    n = first.count(full)
    # 3 pieces per target: house 0 plans 3 n of `full`, exactly the quota, so house 1 skips it;
    # a category house 0 lacks is still wanted in house 1.
    plan = quota_plan([0, 1], CollectConfig(pieces_per_object=3, min_pieces_per_category=3 * n))
    assert plan[0] == CATEGORIES
    assert full not in plan[1]
    absent = [c for c in CATEGORIES if c not in first]
    assert set(absent) <= set(plan[1])
    # one piece short of the quota: still open in house 1
    assert full in quota_plan([0, 1], CollectConfig(pieces_per_object=3, min_pieces_per_category=3 * n + 1))[1]
    # only the first target per house counts under objects_per_scene
    capped = quota_plan([0, 1], CollectConfig(pieces_per_object=3, objects_per_scene=1, min_pieces_per_category=3))
    assert full not in capped[1] and set(capped[1]) == set(CATEGORIES) - {full}
    with pytest.raises(ValueError, match="at least 1"):
        CollectConfig(min_pieces_per_category=0)


def test_cli_show_and_collect_arguments(tiny_grasp_data, tmp_path):
    out, *_ = tiny_grasp_data
    runner = CliRunner()
    png = tmp_path / "piece.png"
    result = runner.invoke(app, ["grasp", "show", str(out), "--out", str(png), "--grasps", "5"])
    assert result.exit_code == 0, result.output
    assert png.exists() and Image.open(png).size[0] > 500
    bad = runner.invoke(app, ["grasp", "collect", "--split", "train", "--seeds", "0", "--out", str(tmp_path / "x")])
    assert bad.exit_code != 0 and "exactly one" in bad.output
    bad = runner.invoke(app, ["grasp", "collect", "--seeds", "0", "--out", str(tmp_path / "x"), "--categories", "cup"])
    assert bad.exit_code != 0 and "unknown categories" in bad.output


def test_pieces_record_a_moma_robot_and_refuse_another(tiny_grasp_data, tmp_path):
    """A free-hand piece records no robot (its meta is as before the setting); MOMA's pieces record
    "moma", take only the hand views the arm takes, and neither is resumed by the other robot."""
    out, config, _, _ = tiny_grasp_data
    assert "robot" not in config.header() and CollectConfig(robot="moma").header()["robot"] == "moma"
    assert all("robot" not in layout.piece_meta(p) for p in layout.list_pieces(out))
    with pytest.raises(ValueError, match="'robot': 'free-hand'"):
        collect([0], out, replace(config, robot="moma"))
    moma = tmp_path / "moma"
    shutil.copytree(out / "grasp_label", moma / "grasp_label")
    one = replace(config, pieces_per_object=1, robot="moma")
    stats = collect([0], moma, one)
    pieces = layout.list_pieces(moma)
    assert stats["pieces"] == len(pieces) == 1 and stats["run"]["config"]["robot"] == "moma"
    piece = layout.load_piece(pieces[0])
    assert piece.meta["robot"] == "moma" and piece.meta["cameras"][0] == "head" and len(piece["points"]) > 100
    with pytest.raises(ValueError, match="'robot': 'moma'"):
        collect([0], moma, replace(one, robot="free-hand"))
    with pytest.raises(ValueError, match="unknown robot 'kuka'"):
        CollectConfig(robot="kuka")
    bad = CliRunner().invoke(app, ["grasp", "collect", "--seeds", "0", "--out", str(tmp_path / "x"), "--robot", "kuka"])
    assert bad.exit_code == 2 and "kuka" in bad.output
