"""The arm-world study on one house, one table side and one hand pose: both robots are timed and
the motion is recorded with its IK and planning times; the rest candidates' study on the chosen rest."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.model import arm_world
from pcrgn.viz.robot import REACH
from studies.arm_world import rest_candidates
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


@pytest.mark.study
def test_the_chosen_rest_folds_over_the_base_and_moves_straight_to_a_grasp(tmp_path) -> None:
    chosen = "folded, hand right (chosen)"
    row = rest_candidates.main(["--grasps", "2", "--only", chosen, "--out", str(tmp_path / "rest.json")])[chosen]
    assert list(row["q"]) == ArmConfig().rest.tolist()
    assert row["past_base_m"] < 0.055 and row["head_frame_share"] == 0.0 and row["hand_m"][2] > 0.75
    assert row["moves"]["to pre-grasp"]["solved"] >= 1 and row["moves"]["to pre-grasp"]["planned"] == 0


@pytest.mark.study
def test_the_head_sees_the_arm_reach_out_and_not_at_rest() -> None:
    shares = rest_candidates.head_view_shares(arm_world(), {"rest": ArmConfig().rest, "reach": np.array(REACH)})
    assert shares["rest"] == (0.0, 0.0) and shares["reach"][1] > 0.2
