"""The shipped grasp network: its file checks out, and on fixed clouds (objects seen from the
agent's hand-view side on a table) its top grasps score what was measured on the true models."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.grasp.detector import AntipodalDetector, CombinedDetector, GraspRequest
from pcrgn.grasp.labels.driver import object_model
from pcrgn.grasp.labels.grid import LabelSettings
from pcrgn.grasp.learned.grasp_weights import SHIPPED, check_manifest
from pcrgn.grasp.learned.runtime import LearnedGraspDetector
from pcrgn.grasp.registry import make_detector
from pcrgn.sim.assets.objects import make_object
from pcrgn.weights_format import manifest_path

TABLE = 0.75
GOLDEN = (
    ("can", 11, 0.3),
    ("mug", 5, 1.0),
    ("crackers_box", 3, 0.5),
    ("apple", 7, 0.0),
    ("banana", 2, 0.7),
    ("drill", 4, 2.0),
)
"""(category, object seed, yaw) of the fixed clouds."""
MEASURED = {
    "can": (50.0, 50.0),
    "mug": (44.093, 46.0),
    "crackers_box": (42.058, 50.0),
    "apple": (50.0, 46.0),
    "banana": (34.914, 39.42),
    "drill": (40.539, 42.0),
}
"""Per cloud, measured for the shipped weights (2026-12-16): the top grasp's predicted score and
its true score on the posed model (0-50). The predicted score is checked to 0.05; the true score
to within 4 below, so that a near-tie re-ordered by float rounding on another CPU does not fail
while a wrong or damaged network does."""


def golden_request(category: str, seed: int, yaw: float) -> tuple[GraspRequest, ObjectModelPoints]:
    """The object stood on a table at `yaw`: the model points that face one of three hand-view eyes
    (the robot's side and its two flanks, as PCRGN's hand views), with their normals, and the table
    top around it as the scene. Also the posed true model the grasps are scored on."""
    model = object_model(category, seed, LabelSettings())
    extents = make_object(category, seed).extents
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    centre = np.array([1.0, 0.5, TABLE + extents[2] / 2])
    posed = ObjectModelPoints.posed(model.points, model.normals, rotation, centre)
    eyes = centre + np.array([[-0.3, 0.0, 0.16], [-0.2, 0.2, 0.16], [-0.2, -0.2, 0.16]])
    seen = np.zeros(len(posed.points), dtype=bool)
    for eye in eyes:
        seen |= np.einsum("ij,ij->i", posed.normals, eye - posed.points) > 0
    grid = np.mgrid[-0.25:0.25:0.005, -0.25:0.25:0.005].reshape(2, -1).T + centre[:2]
    table = np.column_stack([grid, np.full(len(grid), TABLE)])
    table = table[np.linalg.norm(grid - centre[:2], axis=1) > 0.6 * np.linalg.norm(extents[:2])]
    return GraspRequest(posed.points[seen], table, TABLE, posed.normals[seen]), posed


def test_the_shipped_file_matches_its_manifest() -> None:
    assert manifest_path(SHIPPED).is_file()
    assert check_manifest(SHIPPED)["bytes"] == SHIPPED.stat().st_size
    assert SHIPPED.stat().st_size < 20_000_000  # the repository's limit per weights file
    manifest = json.loads(manifest_path(SHIPPED).read_text())
    assert "pcrgn grasp" in manifest["command"]


@pytest.fixture(scope="module")
def detector() -> LearnedGraspDetector:
    return LearnedGraspDetector()


@pytest.mark.golden
@pytest.mark.parametrize("category, seed, yaw", GOLDEN)
def test_golden_clouds_give_the_measured_top_grasps(detector, category, seed, yaw) -> None:
    request, posed = golden_request(category, seed, yaw)
    grasps, predicted = detector.detect(request, np.random.default_rng(0))
    assert len(grasps) > 0 and np.all(np.diff(predicted) <= 1e-6)  # best first
    assert np.all((predicted >= 0) & (predicted <= 50))
    predicted_top, true_top = MEASURED[category]
    assert predicted[0] == pytest.approx(predicted_top, abs=0.05)
    true = float(grasp_scores(grasps[np.arange(1)], posed).score[0])
    assert true >= true_top - 4.0, (category, true)


def test_the_registry_builds_the_shipped_detectors_by_name() -> None:
    plain, reranked = make_detector("learned"), make_detector("learned+rerank")
    assert isinstance(plain, LearnedGraspDetector) and not plain.rerank
    assert isinstance(reranked, LearnedGraspDetector) and reranked.rerank
    combined = make_detector("analytic+learned")
    assert isinstance(combined, CombinedDetector)
    assert [type(part) for part in combined.parts] == [AntipodalDetector, LearnedGraspDetector]
    assert combined.parts[1].rerank
