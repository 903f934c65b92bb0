"""The report's labels, grouping and plots, on hand-made results files."""

from __future__ import annotations

import pytest
from PIL import Image

from pcrgn.bench.report import markdown_table, plot_scores, plot_time_to_find, variant


def _results(agent: str, track: str, rules: str = "mrgnc", clock: str = "sim", segmentation: bool = True) -> dict:
    episodes = [
        {"total": total, "t_search": t_search}
        for total, t_search in ((90.0, 12.0), (60.0, 30.0), (0.0, None))  # the last never found its target
    ]
    aggregate = {"mean": 50.0, "ci95": 5.0, "n": 3, "mean_search": 30.0}
    return {
        "agent": agent,
        "track": track,
        "rules": rules,
        "clock": clock,
        "segmentation": segmentation,
        "episodes": episodes,
        "aggregate": aggregate,
    }


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (_results("pcrgn", "easy"), "pcrgn"),  # easy allows masks by default
        (_results("pcrgn", "easy", rules="physical", clock="realtime"), "pcrgn (physical, realtime)"),
        (_results("pcrgn", "easy", segmentation=False), "pcrgn (no masks)"),
        (_results("oracle", "search", segmentation=False), "oracle"),  # search has no masks by default
        (_results("oracle", "search"), "oracle (GT masks)"),
        (_results("baseline", "grasp"), "baseline"),
    ],
)
def test_variant_names_only_what_differs_from_the_track_default(data: dict, expected: str) -> None:
    assert variant(data) == expected


def test_table_has_a_row_per_file_with_missing_terms_dashed() -> None:
    table = markdown_table([_results("pcrgn", "easy"), _results("oracle", "grasp")]).splitlines()
    assert len(table) == 4
    assert table[2].startswith("| pcrgn | easy | mrgnc | sim | yes | 3 | 50.0 ± 5.0 | 30.0 | - |")


def test_plots_have_one_panel_per_track_present(tmp_path) -> None:
    files = [_results("pcrgn", "easy"), _results("oracle", "easy"), _results("pcrgn", "grasp")]
    assert plot_scores(files, tmp_path / "scores.png") == ["easy", "grasp"]
    assert plot_time_to_find(files, tmp_path / "found.png") == ["easy"]  # the grasp track's search is not scored
    assert plot_time_to_find([_results("pcrgn", "grasp")], tmp_path / "none.png") == []
    for name in ("scores.png", "found.png", "none.png"):
        assert Image.open(tmp_path / name).size[0] > 300
