"""The physical-rules preference tiers (`pcrgn.grasp.physical`), on a box standing on a table."""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.grasp_quality import ObjectModelPoints
from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.physical import execution_tiers, physical_order, physical_tiers
from tests.test_grasp_metric_cases import box_surface

SIZE = (0.06, 0.06, 0.10)
"""A 6 x 6 x 10 cm box on a table at z = 0 (its centre at z = 5 cm)."""


def side_grasp(tip_in: float, depth: float, height: float = 0.05) -> np.ndarray:
    """A GraspNet row approaching along +x, closing along y, with the fingertip line `tip_in`
    inside the box's near face (x = -3 cm) at `height`."""
    tips_x = -SIZE[0] / 2 + tip_in
    grasp = GraspSet.from_poses(np.eye(3), [tips_x - depth, 0.0, height], 0.08, depth)
    return grasp.array[0]


def test_tiers_prefer_deep_grasps_that_hold_inside_the_fingers_and_clear_the_table():
    points, normals = box_surface(SIZE)
    model = ObjectModelPoints(points + [0.0, 0.0, SIZE[2] / 2], normals)
    rows = [
        side_grasp(tip_in=0.02, depth=0.03),  # the inset line (1.5 cm back) still meets both faces; deep
        side_grasp(tip_in=0.02, depth=0.02),  # holds inside, but shallow
        side_grasp(tip_in=0.01, depth=0.03),  # the inset line is 5 mm in front of the box; deep
        side_grasp(tip_in=0.01, depth=0.01),  # neither
        side_grasp(tip_in=0.02, depth=0.03, height=0.008),  # the fingers (2 cm tall) meet the table
    ]
    assert list(physical_tiers(GraspSet(np.stack(rows)), model, support_height=0.0)) == [0, 1, 2, 3, 4]


def test_the_executed_grasp_is_one_that_scores_and_is_within_reach():
    """The order for the one executed grasp: a grasp predicted to score 0 goes after every other
    (it earns nothing even if it lifts), an unreachable one after the reachable; then the tiers,
    then the predicted score."""
    points, normals = box_surface(SIZE)
    model = ObjectModelPoints(points + [0.0, 0.0, SIZE[2] / 2], normals)
    rows = [
        side_grasp(tip_in=0.02, depth=0.03),  # tier 0, predicted 0
        side_grasp(tip_in=0.02, depth=0.03),  # tier 0, out of reach
        side_grasp(tip_in=0.01, depth=0.01),  # tier 3, predicted 30
        side_grasp(tip_in=0.01, depth=0.03),  # tier 2, predicted 20
        side_grasp(tip_in=0.01, depth=0.03),  # tier 2, predicted 25
    ]
    scores = np.array([0.0, 50.0, 30.0, 20.0, 25.0])
    reachable = np.array([True, False, True, True, True])
    order = physical_order(GraspSet(np.stack(rows)), scores, model, 0.0, reachable)
    assert list(order) == [4, 3, 2, 1, 0]
    assert list(execution_tiers(GraspSet(np.stack(rows)), scores, model, 0.0, reachable)) == [20, 10, 3, 2, 2]
