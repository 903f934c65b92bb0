"""The arm-lift study on one episode with the arm: the oracle's grasp is executed and recorded."""

from __future__ import annotations

import json

import pytest

from studies.arm_lift.arm_lift import main


@pytest.mark.study
def test_one_episode_with_the_arm(tmp_path) -> None:
    out = tmp_path / "arm_lift.json"
    report = main(["--scenes", "0", "--robots", "moma", "--out", str(out)])
    summary = report["robots"]["moma"]["summary"]
    assert summary["episodes"] == 1 and summary["lifted"] == 1 and summary["max_penetration_m"] < 0.005
    record = json.loads(out.read_text())["robots"]["moma"]["records"][0]
    assert record["reason"] == "lifted" and record["grasp_sim_seconds"] > 0 and record["grasp_wall_seconds"] > 0
