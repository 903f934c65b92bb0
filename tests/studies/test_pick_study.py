"""The pick study: PCRGN's own candidates executed one by one, the first being what it submitted."""

from __future__ import annotations

import json

import pytest

from studies.physical_rules.pick_study import _pairs, main, summarise


@pytest.mark.study
def test_the_first_try_is_the_grasp_pcrgn_submitted(tmp_path) -> None:
    out = tmp_path / "pick_study.json"
    main(["--pairs", "64:0", "--top", "2", "--out", str(out)])
    result = json.loads(out.read_text())
    assert result["config"] == {"pairs": [[64, 0]], "top": 2}
    (record,) = result["records"]
    first, second = record["tries"]
    assert first["rank"] == 0 and second["rank"] == 1
    assert first["true_score"] == pytest.approx(record["episode_grasp_score"])
    assert (first["tier"], -first["predicted"]) <= (second["tier"], -second["predicted"])
    assert all(t["scores"] == (t["lifted"] and t["true_score"] > 0) for t in record["tries"])
    summary = result["summary"]
    assert summary["episodes"] == 1 and [r["n"] for r in summary["by_rank"]] == [1, 1]
    assert summary["first_lifts_and_scores"] == int(first["scores"])


def test_summary_counts_by_rank_and_bad_pairs_are_refused() -> None:
    tries = [{"scores": s} for s in (False, True)]
    summary = summarise([{"tries": tries}, {"tries": tries[:1]}])
    assert summary["first_lifts_and_scores"] == 0 and summary["some_try_lifts_and_scores"] == 1
    assert summary["by_rank"] == [{"rank": 0, "n": 2, "lift_and_score": 0}, {"rank": 1, "n": 1, "lift_and_score": 1}]
    assert _pairs("64:0,65:2") == [(64, 0), (65, 2)]
    with pytest.raises(SystemExit, match="SCENE:EPISODE"):
        _pairs("64")
