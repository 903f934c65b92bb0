"""The grasp-label rate study's script on one label point of one apple."""

from __future__ import annotations

import json

import pytest

from pcrgn.grasp.labels.grid import LabelSettings
from studies.grasp_label_rate.rate import main


@pytest.mark.study
def test_one_label_point_gives_both_rates_and_a_projection(tmp_path) -> None:
    out = tmp_path / "rate.json"
    main(
        ["--scenes", "0", "--categories", "apple", "--per-category", "1", "--points", "1"]
        + ["--scorer-grasps", "20", "--out", str(out)]
    )
    result = json.loads(out.read_text())
    assert list(result["per_category"]) == ["apple"] and result["instances"] == 1
    views, angles, depths = LabelSettings().shape
    assert result["labeller"]["grid_grasps"] == views * angles * depths  # one label point's grid
    assert 0 < result["labeller"]["scored_grasps"] <= result["labeller"]["grid_grasps"]
    assert result["benchmark_scorer"]["grasps"] == 20 and result["benchmark_scorer"]["grasps_per_second"] > 0
    projection = result["projection_prototypes"]
    assert projection["models"] == 1 and projection["hours"] > 0
