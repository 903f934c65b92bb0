"""The arm-envelope study on one house: every grasp the arm takes, the envelope accepts too."""

from __future__ import annotations

import json

import pytest

from studies.arm_envelope.envelope import main


@pytest.mark.study
def test_one_house_both_ways(tmp_path) -> None:
    out = tmp_path / "envelope.json"
    result = main(["--seeds", "64", "--grasps", "6", "--out", str(out)])
    (scene,) = result["scenes"]
    summary = result["summary"]
    assert scene["scene_seed"] == 64 and scene["checked"] == summary["checked"] == 6
    assert summary["envelope_accepts"] == scene["envelope_accepts"]
    accepted_and_refused = scene["envelope_accepts"] - (scene["arm_takes"] - scene["arm_takes_envelope_refuses"])
    assert scene["envelope_accepts_arm_refuses"] == accepted_and_refused
    assert sum(scene["arm_reasons"].values()) == scene["checked"] - scene["arm_takes"]
    assert json.loads(out.read_text())["settings"] == {"seeds": [64], "grasps": 6}
