"""The exact box reference of the force-closure study, by hand, and the metric's agreement with it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcrgn.geometry.grasps import GraspSet
from studies.fc_agreement.fc_agreement import PRIMARY, SETTINGS, agreement, box_reference, main

HALF = np.array([0.025, 0.015, 0.01])  # the 5 x 3 x 2 cm box of the study, centred on the origin


def line(closing, centre, width: float) -> GraspSet:
    """One grasp whose closing line runs along `closing` through `centre` (any approach, depth 0.02)."""
    b = np.asarray(closing, float) / np.linalg.norm(closing)
    a = np.cross(b, [0.3, -0.2, 0.9])
    a /= np.linalg.norm(a)
    rotation = np.column_stack([a, b, np.cross(a, b)])
    return GraspSet.from_poses(rotation[None], (np.asarray(centre, float) - 0.02 * a)[None], width, 0.02)


C40, S40 = np.cos(np.deg2rad(40)), np.sin(np.deg2rad(40))
C25, S25 = np.cos(np.deg2rad(25)), np.sin(np.deg2rad(25))


@pytest.mark.parametrize(
    "closing, centre, width, expected",
    [
        # along x through the centre: crossings s = -+0.025 (faces x = -+0.025, normals along b) -> 0.2
        ((1, 0, 0), (0, 0, 0), 0.08, 0.2),
        # w = 0.04: the jaws start at -+0.02, inside the box, and meet no face before the centre -> 2
        ((1, 0, 0), (0, 0, 0), 0.04, 2.0),
        # centre at x = 0.03, 5 mm past the face: crossings s = -0.055 (past -w/2) and -0.005, jaw 1 none -> 2
        ((1, 0, 0), (0.03, 0, 0), 0.08, 2.0),
        # centre at x = 0.02, inside: crossings s = +0.005 and -0.045; with w = 0.08 jaw 2 starts at -0.04,
        # inside the box, and meets nothing -> 2; with w = 0.10 it starts at -0.05 and meets -0.045 -> 0.2
        ((1, 0, 0), (0.02, 0, 0), 0.08, 2.0),
        ((1, 0, 0), (0.02, 0, 0), 0.10, 0.2),
        # 2 mm above the top face z = 0.01: the line misses the box -> 2
        ((1, 0, 0), (0, 0, 0.012), 0.08, 2.0),
        # b = (cos 40, sin 40, 0) through the centre: it leaves through y = +0.015 at s = 0.015 / sin 40 = 0.0233
        # (before x = 0.025 at 0.025 / cos 40 = 0.0326), normal +y at arccos(sin 40) = 50 deg from b, and enters
        # symmetrically: 50 <= arctan(1.2) = 50.19 deg -> 1.2
        ((C40, S40, 0), (0, 0, 0), 0.08, 1.2),
        # b = (cos 25, sin 25, 0): leaves through x = 0.025 at 0.0276 (y = 0.015 only at 0.0355), at 25 deg:
        # arctan(0.4) = 21.8 < 25 <= arctan(0.6) = 30.96 -> 0.6
        ((C25, S25, 0), (0, 0, 0), 0.08, 0.6),
    ],
)
def test_box_reference_by_hand(closing, centre, width: float, expected: float):
    assert box_reference(line(closing, centre, width), HALF).tolist() == [expected]


# Measured when the tangent-plane contacts and the 1.5 mm line radius were adopted (issue 7; the figures
# and the rules compared are in BENCHMARKS.md): 98.7%, 95.5% and 97.7% agreement, 88.2% where either says
# force-closure. The bars sit just below, above every rule the metric used before (at most 95.7%, 89.5%,
# 91.3% and 69.4%), so a return to any of them fails here.
BARS = {
    "box 5x3x2 cm, centres within 1 cm": 0.98,
    "box 5x3x2 cm, centres inside": 0.95,
    "box 3x2x1.5 cm, centres within 5 mm": 0.97,
}


@pytest.mark.parametrize("name", list(SETTINGS))
def test_force_closure_agrees_with_the_exact_box(name: str):
    """2000 random grasps per box, seed 0: the metric's force-closure yes/no agrees with the exact reference."""
    size, margin = SETTINGS[name]
    result = agreement(size, margin, n=2000, seed=0)
    assert result["agreement"] >= BARS[name], result
    if name == PRIMARY:
        assert result["agreement_where_either_force_closure"] >= 0.85, result
    assert 0.05 < result["reference_force_closure"] < 0.6  # neither side trivial


@pytest.mark.study
def test_the_study_writes_each_setting_s_agreement(tmp_path, capsys) -> None:
    out = tmp_path / "fc_agreement.json"
    main(["--grasps", "100", "--seed", "1", "--out", str(out)])
    result = json.loads(out.read_text())
    assert list(result) == list(SETTINGS)
    for name, figures in result.items():
        assert figures["grasps"] == 100 and figures["size"] == list(SETTINGS[name][0])
        assert figures["model_only"] + figures["reference_only"] == round(100 * (1 - figures["agreement"]))
    assert f"| {PRIMARY} |" in capsys.readouterr().out
