"""The arm-reach study on one cell: the hand reaches a 0.7 m table top 0.6 m out, down and level."""

from __future__ import annotations

import json

import pytest

from studies.arm_reach.reach import main


@pytest.mark.study
def test_one_table_cell_is_reached_both_ways(tmp_path) -> None:
    out = tmp_path / "reach.json"
    result = main(["--distances", "0.6", "--heights", "0.7", "--restarts", "4", "--out", str(out)])
    assert result["reached"] == {"down": 1, "forward": 1} and result["total"] == 1
    cell = json.loads(out.read_text())["cells"][0]
    assert 0.0 <= cell["down"]["lift_m"] <= 0.49 and len(cell["forward"]["q"]) == 7
