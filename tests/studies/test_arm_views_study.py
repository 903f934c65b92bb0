"""The arm-views study on a few views of one house: both robots, AP, the robot's pixels, the map."""

from __future__ import annotations

import json

import pytest

from studies.arm_views.arm_views import main


@pytest.mark.study
def test_a_few_views_of_one_house_both_ways(tmp_path) -> None:
    out = tmp_path / "arm_views.json"
    result = main(["--seeds", "65", "--views", "4", "--out", str(out)])
    free, moma = result["free-hand"], result["moma"]
    assert free["frames"] == 4 and 1 <= moma["frames"] <= 4
    assert set(free["robot_labels"]) <= {0} and set(moma["robot_labels"]) <= {0}
    assert 0.0 <= moma["ap_common_views"]["ap"] <= 1.0 and moma["ap_common_views"]["views"] == moma["frames"]
    assert moma["map_entries_of_robot"]["filtered"] == 0 and free["true_objects_filtered"] == 0
    assert len(json.loads(out.read_text())["views"]["moma"]) == moma["frames"]
