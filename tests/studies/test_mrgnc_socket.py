"""The socket parity study: episodes driven over `pcrgn serve` score exactly what in-process ones score."""

from __future__ import annotations

import json

import pytest

from pcrgn.sim.world import World
from studies.mrgnc_socket.parity import compare, main


def test_pcrgn_over_the_socket_scores_exactly_as_in_process(world: World) -> None:
    report = compare("pcrgn", [(0, 1)], world)
    assert report["identical"] == 1, report["rows"]


@pytest.mark.study
def test_the_parity_script_finds_the_baseline_s_episode_identical(tmp_path, capsys) -> None:
    out = tmp_path / "parity.json"
    main(["--scenes", "0", "--agents", "baseline", "--camera", "320x240", "--out", str(out)])
    (report,) = json.loads(out.read_text())["agents"]
    (row,) = report["rows"]
    assert report["agent"] == "baseline" and report["identical"] == 1 and row["differs"] == []
    assert row["in_process"] == row["socket"] == report["mean_socket"]
    assert "baseline on easy: 1/1 episodes identical" in capsys.readouterr().out
