"""The Contact-GraspNet peer: its grasp frame converted to GraspNet rows (worked by hand), the
clear error where the optional extra is absent, and, where it is installed, the detector itself."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from pcrgn.geometry.grasp_quality import ObjectModelPoints, collision_free, grasp_scores
from pcrgn.geometry.gripper import clear_of_plane
from pcrgn.grasp.contact_graspnet import CGN_DEPTH, ROW_DEPTH, overhead_camera, to_graspnet_rows
from pcrgn.grasp.detector import GraspRequest
from pcrgn.grasp.registry import check_detector, make_detector
from tests.test_grasp_detector import box_on_table
from tests.test_grasp_labels import SMALL_BOX, box_model

INSTALLED = all(importlib.util.find_spec(name) is not None for name in ("cgn_pytorch", "torch_cluster"))


def cgn_pose(approach, closing, contact, width: float) -> np.ndarray:
    """A Contact-GraspNet hand-base pose whose contact (`t + 0.1034 z - (w/2) x`) is `contact`."""
    approach, closing = np.asarray(approach, float), np.asarray(closing, float)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = closing, np.cross(approach, closing), approach
    pose[:3, 3] = np.asarray(contact, float) - CGN_DEPTH * approach + width / 2 * closing
    return pose


def test_a_top_down_contact_grasp_becomes_the_row_worked_by_hand() -> None:
    """Down onto SMALL_BOX (0.08 x 0.03 x 0.06, top face at z = 0.03), closing along x, 9 cm
    open, the contact on the -x end face 1.5 cm below the top: the fingers' midpoint is the box's
    axis at z = 0.015, so the row's grasp point is 2 cm above it, 5 mm over the top face's
    centre, the approach its first column, the closing its second; as in the metric's
    hand-worked case for that grasp (tests/test_grasp_labels.py) it scores 50 (the top face lies
    between the grasp point and the fingertips, so it counts towards S_n)."""
    pose = cgn_pose([0, 0, -1], [1, 0, 0], [-0.045, 0.0, 0.015], width=0.09)
    row = to_graspnet_rows(pose[None], np.array([0.09]))
    assert np.allclose(row.rotations[0], [[0, 1, 0], [0, 0, -1], [-1, 0, 0]])  # height = a x b = -y
    assert np.isclose(np.linalg.det(row.rotations[0]), 1.0)
    assert np.allclose(row.translations[0], [0.0, 0.0, 0.035])
    assert row.depths[0] == ROW_DEPTH and row.widths[0] == 0.09
    fingertip_midpoint = row.translations[0] + row.depths[0] * row.rotations[0][:, 0]
    contact = fingertip_midpoint - row.widths[0] / 2 * row.rotations[0][:, 1]
    assert np.allclose(contact, [-0.045, 0.0, 0.015])
    assert np.isclose(grasp_scores(row, box_model(SMALL_BOX)).score[0], 50.0)


def test_the_fingers_midpoint_does_not_depend_on_the_width_it_predicted() -> None:
    """Its width head is often 0: the grasp closes from another width about the same midpoint."""
    pose = cgn_pose([1, 0, 0], [0, 1, 0], [0.1, -0.02, 0.5], width=0.04)
    narrow, wide = to_graspnet_rows(pose[None], np.array([0.0])), to_graspnet_rows(pose[None], np.array([0.1]))
    assert np.allclose(narrow.translations, wide.translations)
    assert np.allclose(narrow.translations[0] + ROW_DEPTH * np.array([1.0, 0, 0]), [0.1, 0.0, 0.5])


def test_the_fallback_camera_looks_straight_down_with_opencv_axes() -> None:
    camera = overhead_camera(np.array([1.0, 2.0, 0.7]), height=0.8)
    assert np.allclose(camera[:3, 2], [0, 0, -1]) and np.isclose(np.linalg.det(camera[:3, :3]), 1.0)
    assert np.allclose(camera[:3, 3], [1.0, 2.0, 1.5])


def test_it_takes_no_weights_file() -> None:
    with pytest.raises(ValueError, match="takes no weights"):
        check_detector("contact-graspnet@model.pt")


@pytest.mark.skipif(INSTALLED, reason="cgn-pytorch is installed here: the missing-extra error cannot happen")
def test_without_the_extra_it_is_one_clear_error() -> None:
    with pytest.raises(ValueError, match=r"install_contact_graspnet\.sh") as error:
        make_detector("contact-graspnet")
    assert "\n" not in str(error.value)


@pytest.mark.skipif(not INSTALLED, reason="the optional Contact-GraspNet extra is not installed")
def test_it_grasps_a_box_on_a_table_repeatably() -> None:
    target, table, height = box_on_table()
    request = GraspRequest(target, table, support_height=height)
    detector = make_detector("contact-graspnet")
    grasps, scores = detector.detect(request, np.random.default_rng(0))
    assert len(grasps) > 0
    assert np.all(np.diff(scores) <= 1e-9) and np.all((scores >= 0) & (scores <= 50))
    assert np.all(grasps.rotations[:, 2, 0] <= 0.2) and clear_of_plane(grasps, height, margin=0.0).all()
    assert np.linalg.norm(grasps.translations - target.mean(axis=0), axis=1).max() < 0.25
    again, _ = detector.detect(request, np.random.default_rng(0))
    assert np.array_equal(grasps.array, again.array)
    scene = ObjectModelPoints(table, np.tile([0.0, 0.0, 1.0], (len(table), 1)))
    assert collision_free(grasps, scene).all()
