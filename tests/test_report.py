"""The report's labels, grouping and plots, on hand-made results files."""

from __future__ import annotations

import itertools

import matplotlib.pyplot as plt
import pytest
from PIL import Image

from pcrgn.runner.results_report import (
    box_label,
    category_tables,
    markdown_table,
    plot_scores,
    plot_time_to_find,
    run_folder,
    score_figure,
    variant,
)


def _results(agent: str, track: str, rules: str = "mrgnc", clock: str = "sim", segmentation: bool = True) -> dict:
    episodes = [
        {"total": total, "t_search": t_search, "target": {"category": category}}
        for total, t_search, category in (
            (90.0, 12.0, "mug"),
            (60.0, 30.0, "mug"),
            (0.0, None, "sugar_box"),  # never found its target
        )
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


def test_box_labels_follow_the_tables_order_and_do_not_overlap() -> None:
    files = [
        _results("pcrgn", "easy"),
        _results("examples.tiny_agent:TinyAgent", "easy"),
        _results("my_agents.search_first:SearchFirstAgent", "easy", clock="realtime"),
        _results("baseline", "easy"),
    ]
    fig, _ = score_figure(files)
    fig.canvas.draw()
    labels = fig.axes[0].get_xticklabels()
    assert [label.get_text() for label in labels] == [box_label(variant(d)) for d in files]  # as the table's rows
    assert box_label(variant(files[2])) == "my_agents.search_first:\nSearchFirstAgent\n(realtime)"
    boxes = [label.get_window_extent() for label in labels]
    assert not any(a.overlaps(b) for a, b in itertools.pairwise(boxes))
    plt.close(fig)


def test_category_tables_average_each_target_per_run() -> None:
    oracle = _results("oracle", "grasp")
    oracle["episodes"] = oracle["episodes"][:2]  # the oracle ran no sugar box episode
    text = category_tables([_results("pcrgn", "grasp"), oracle])
    assert text.splitlines()[0] == "### grasp track, by target category"
    assert "| target | oracle | pcrgn |" in text  # runs sorted by variant
    assert "| mug | 75.0 (2) | 75.0 (2) |" in text  # (90 + 60) / 2
    assert "| sugar box | - | 0.0 (1) |" in text


def test_run_folders_tell_clock_and_masks_apart() -> None:
    runs = [
        _results("pcrgn", "easy"),
        _results("pcrgn", "easy", clock="realtime"),
        _results("pcrgn", "search", segmentation=False),
        _results("pcrgn", "search"),
    ]
    assert len({run_folder(d) for d in runs}) == 4
