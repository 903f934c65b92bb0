"""The MOMA benchmark's summary on hand-made files: unchanged free-hand records, the wall ratio, the arm's costs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from studies.moma_benchmark.summary import main


def _write(folder: Path, name: str, episodes: list[dict]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(json.dumps({"episodes": episodes}))


def _episode(seed: int, total: float, wall: float, **more) -> dict:
    return {"scene_seed": seed, "episode_seed": 0, "total": total, "wall_s": wall, **more}


@pytest.mark.study
def test_the_summary_tells_unchanged_records_the_wall_ratio_and_the_deepest_contact(tmp_path) -> None:
    committed, rerun, moma = tmp_path / "committed", tmp_path / "rerun", tmp_path / "moma"
    _write(committed, "pcrgn_easy.json", [_episode(80, 90.0, 5.0), _episode(81, 80.0, 5.0)])
    new_fields = {"max_penetration_m": 0.0, "arm_ik_s": None, "arm_motions": []}  # the arm's, empty
    _write(rerun, "pcrgn_easy.json", [_episode(80, 90.0, 4.0, **new_fields), _episode(81, 80.5, 4.0)])
    arm = {"arm_ik_s": 0.1, "arm_planning_s": 0.5, "arm_motions": [{}], "arm_refusals": []}
    _write(moma, "pcrgn_easy_moma.json", [_episode(80, 85.0, 6.0, max_penetration_m=0.002, **arm)])
    out = tmp_path / "summary.json"
    result = main(["--committed", str(committed), "--rerun", str(rerun), "--moma", str(moma), "--out", str(out)])
    (check,) = result["free_hand_unchanged"]
    assert check["identical"] == 1 and check["rows"] == [{"episode": [81, 0], "differs": ["total"]}]
    (ratio,) = result["wall_ratio"]
    assert ratio["ratio"] == pytest.approx(6.0 / 4.0)
    assert result["arm"]["max_penetration_m"] == 0.002 and result["arm"]["deepest_episode"] == [80, 0]
    assert json.loads(out.read_text()) == result
