"""The arm planning study on a tiny run: its tables' keys and counts, and its script writing them."""

from __future__ import annotations

import json

import pytest

from studies.arm_planning.arm_planning import main
from studies.arm_planning.timing_laws import TIMINGS

pytestmark = pytest.mark.study


def test_tiny_run_measures_every_motion_law_and_simplifier(tmp_path) -> None:
    out = tmp_path / "arm_planning.json"
    main(["--pairs", "1", "--grasps", "1", "--variants", "1", "--out", str(out)])
    results = json.loads(out.read_text())
    assert set(results) == {"config", "ik_failures", "overall", "by_kind", "timing", "simplifiers", "records"}
    overall = results["overall"]
    motions = 1 + 4 * (not results["ik_failures"])
    assert overall["motions"] == len(results["records"]) == motions
    assert sum(s["motions"] for s in results["by_kind"].values()) == motions
    assert overall["sampled_penetration_max_m"] == 0.0 and overall["solved"] <= motions
    assert 0.0 <= overall["seconds_median"] <= overall["seconds_p95"] <= overall["seconds_max"]
    assert set(results["timing"]) == set(TIMINGS)
    for law in results["timing"].values():
        assert law["paths"] == overall["planned"]
    assert set(results["simplifiers"]) == {"shortcut", "max", "bspline", "none"}
    for record in results["records"]:
        assert record["ok"] or record["reason"]
        if record["ok"]:
            assert record["duration"] > 0 and record["executed_penetration_m"] >= 0.0
