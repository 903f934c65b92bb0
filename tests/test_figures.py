"""The pictures' parts: fixed depth scale, distinct grasps, labels that do not overlap, captions,
episode maps with their marks, and the schema of the results the pictures are drawn from."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from pcrgn.bench import results
from pcrgn.bench.results import stage_at, stage_times
from pcrgn.geometry.grasps import GraspSet
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.house import house
from pcrgn.sim.sensors import MAX_DEPTH
from pcrgn.viz.frames import NO_READING, captioned, depth_colours
from pcrgn.viz.grasps import distinct_grasps
from pcrgn.viz.labels import place_label
from pcrgn.viz.topdown import goal_tables, outcome, save_episode_map

BENCHMARK_RESULTS = sorted(Path("benchmarks/results").glob("*.json"))


def test_depth_has_one_fixed_scale_and_a_colour_for_no_reading() -> None:
    near = depth_colours(np.array([[1.0, np.inf]], dtype=np.float32))
    far = depth_colours(np.array([[1.0, MAX_DEPTH]], dtype=np.float32))
    assert (near[0, 0] == far[0, 0]).all()  # 1 m is one colour whatever else is in view
    assert tuple(near[0, 1]) == NO_READING
    assert tuple(far[0, 1]) != NO_READING


def _grasps(positions: list[list[float]], rotations: list[np.ndarray]) -> GraspSet:
    rows = np.zeros((len(positions), 17))
    rows[:, 1:4] = [0.08, 0.02, 0.02]  # width, height, depth
    for row, position, rotation in zip(rows, positions, rotations):
        row[4:13] = rotation.ravel()
        row[13:16] = position
    return GraspSet(rows)


def _about_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_distinct_grasps_drop_near_copies_of_a_better_grasp() -> None:
    half_turn_about_approach = np.diag([1.0, -1.0, -1.0])  # the approach is the rotation's x axis
    grasps = _grasps(
        [[0, 0, 0], [0.005, 0, 0], [0, 0, 0], [0.1, 0, 0], [0, 0, 0]],
        [_about_z(0.0), _about_z(0.1), _about_z(np.pi / 2), _about_z(0.0), half_turn_about_approach],
    )
    scores = np.array([40.0, 45.0, 30.0, 20.0, 35.0])
    assert distinct_grasps(grasps, scores).tolist() == [1, 2, 3]  # 0 and 4 copy 1; 2 is turned; 3 is far
    assert distinct_grasps(grasps, scores, count=2).tolist() == [1, 2]


def test_labels_that_would_overlap_are_moved_or_left_out() -> None:
    fig, ax = plt.subplots()
    labels = [place_label(ax, 0.5, 0.5, "a long label") for _ in range(20)]
    placed = [label for label in labels if label is not None]
    renderer = fig.canvas.get_renderer()
    boxes = [label.get_window_extent(renderer) for label in placed]
    assert 1 < len(placed) < 20
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])
    plt.close(fig)


def test_a_caption_sits_above_the_frame() -> None:
    image = np.full((24, 40, 3), 200, dtype=np.uint8)
    out = captioned(image, "head t=1.0", height=16)
    assert out.shape == (40, 40, 3) and (out[16:] == image).all() and out[:16].max() > 200  # white text on black


@pytest.fixture(scope="module")
def record(world) -> dict:
    return run_episode(EvalConfig("baseline", "easy", clock="sim"), 0, 0, world)


def test_a_fresh_record_has_path_times_and_matches_the_schema(record) -> None:
    times = record["trajectory_t"]
    assert len(times) == len(record["trajectory"]) and times[0] == 0.0
    assert all(a <= b for a, b in itertools.pairwise(times)) and times[-1] <= record["t_end"]
    assert record["t_search"] <= record["t_grasp"] <= record["t_end"]
    data = {**EvalConfig("baseline").header(), "episodes": [record], "aggregate": results.aggregate([record])}
    results.validate(data, "r.json")
    times = stage_times(record)
    assert [s for _, s in times] == ["START_NAV", "START_GSP", "START_NAV_GOAL", "FINISHED"]
    assert stage_at(times, record["t_search"] - 0.01) == "START_NAV" and stage_at(times, record["t_end"]) == "FINISHED"


@pytest.mark.parametrize("path", BENCHMARK_RESULTS, ids=lambda p: p.stem)
def test_the_published_results_match_the_schema(path: Path) -> None:
    results.read(path)


def test_schema_problems_are_named_with_their_place() -> None:
    data = json.loads(BENCHMARK_RESULTS[0].read_text())
    data["episodes"][2]["total"] = "high"
    with pytest.raises(ValueError, match=r"at episodes/2/total: 'high' is not of type 'number'"):
        results.validate(data, "r.json")


def test_an_episode_map_marks_the_task_and_says_why_it_failed(record, tmp_path) -> None:
    failed = {**record, "state": "FAILED", "failure": "the grasps scored 0"}
    assert outcome(failed).endswith("(FAILED: the grasps scored 0)")
    assert goal_tables(house(0), record["goal_room"])
    path = save_episode_map(tmp_path / "map.png", house(0), None, failed, "baseline")
    assert Image.open(path).size == (1650, 1200)
