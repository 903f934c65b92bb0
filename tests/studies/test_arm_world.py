"""The arm-world study on one house, one table side and one hand pose: both robots are timed and
the motion is recorded with its IK and planning times."""

from __future__ import annotations

import json

import pytest

from studies.arm_world.arm_world import main


@pytest.mark.study
def test_one_pose_over_one_table(tmp_path) -> None:
    out = tmp_path / "arm_world.json"
    result = main(
        ["--houses", "0", "--resets", "1", "--tables", "1", "--distances", "0.1", "--rises", "0.1", "--out", str(out)]
    )
    assert set(result["timings"]) == {"free-hand", "moma"}
    assert result["move_hand"]["attempts"] == 1 and result["move_hand"]["outcomes"] == {"reached": 1}
    record = json.loads(out.read_text())["records"][0]
    assert record["motion"] == "move_hand" and record["ik_s"] > 0 and record["planning_s"] > 0
