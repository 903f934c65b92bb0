"""The pictures' parts: each camera's fixed depth scale, distinct grasps drawn as whole grippers
inside their views, labels that do not overlap, captions, episode maps with their marks, and the
schema of the results the pictures are drawn from."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.text import Text
from matplotlib.transforms import Bbox
from PIL import Image

from pcrgn.bench import results
from pcrgn.bench.results import stage_at, stage_times
from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GraspSet
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.house import house
from pcrgn.sim.sensors import MAX_DEPTH
from pcrgn.viz.frames import DEPTH_SCALES, NO_READING, captioned, depth_colours, frame_strip
from pcrgn.viz.grasps import distinct_grasps, grasp_figure, gripper_boxes
from pcrgn.viz.labels import place_label
from pcrgn.viz.topdown import (
    PAGE_STYLE,
    REFUSAL_COLOUR,
    episode_figure,
    goal_tables,
    outcome,
    save_episode_map,
    to_pixels,
)

BENCHMARK_RESULTS = sorted(Path("benchmarks/results").glob("*.json"))


def test_depth_has_one_fixed_scale_and_a_colour_for_no_reading() -> None:
    near = depth_colours(np.array([[1.0, np.inf]], dtype=np.float32))
    far = depth_colours(np.array([[1.0, MAX_DEPTH]], dtype=np.float32))
    assert (near[0, 0] == far[0, 0]).all()  # 1 m is one colour whatever else is in view
    assert tuple(near[0, 1]) == NO_READING
    assert tuple(far[0, 1]) != NO_READING


def _overlapping(boxes: list[Bbox]) -> bool:
    return any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])


def _strip_scale(frame: Frame) -> tuple[np.ndarray, float]:
    """The depth panel's pixels and the top of its colour bar, in the frame's strip."""
    fig = frame_strip(frame)
    panel = fig.axes[1]
    (bar,) = panel.child_axes  # the colour bar, under the panel: its x axis runs over the scale
    image, top = np.asarray(panel.get_images()[0].get_array()), bar.get_xlim()[1]
    plt.close(fig)
    return image, top


@pytest.mark.parametrize("camera", ["head", "hand"])
def test_each_camera_colours_depth_on_its_own_fixed_scale(camera: str) -> None:
    depth = np.tile(np.linspace(0.3, 0.6, 40, dtype=np.float32), (30, 1))  # the hand's view of its target
    rgb = np.zeros((30, 40, 3), np.uint8)
    frame = Frame(camera, rgb, depth, Intrinsics.default(40, 30), np.eye(4), 0.0)
    image, top = _strip_scale(frame)
    assert top == DEPTH_SCALES[camera] and (image == depth_colours(depth, top)).all()
    spread = np.abs(image[0, -1].astype(int) - image[0, 0].astype(int)).sum()  # 0.6 m against 0.3 m
    assert (spread > 200) == (camera == "hand")  # on the head's 0-4 m the hand's view is one blue
    assert DEPTH_SCALES["head"] == MAX_DEPTH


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


def test_a_gripper_is_fingers_base_plate_and_tail_in_the_rules_dimensions() -> None:
    grasps = _grasps([[0, 0, 0]], [np.eye(3)])  # width 0.08, height 0.02, depth 0.02; approach along x
    fingers, _, plate, tail = gripper_boxes(grasps)[0]
    low, high = fingers.min(axis=0), fingers.max(axis=0)
    assert np.allclose(low, [-0.04, 0.04, -0.01]) and np.allclose(high, [0.02, 0.05, 0.01])  # 0.06 long, 0.01 wide
    assert np.allclose(plate.min(axis=0), [-0.05, -0.05, -0.01]) and np.allclose(plate.max(axis=0), [-0.04, 0.05, 0.01])
    assert np.isclose(tail.max(axis=0)[0], -0.05) and np.isclose(np.ptp(tail[:, 1]), 0.01)


@pytest.fixture
def grasp_picture():
    """A 3 cm cloud and five distinct grasps whose grippers reach well beyond it."""
    target = np.random.default_rng(0).uniform(-0.015, 0.015, (500, 3)) + [1.0, 2.0, 0.8]
    down = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # approach straight down
    rotations = [_about_z(0.0), _about_z(np.pi / 2), _about_z(np.pi), down, _about_z(np.pi / 4)]
    grasps = _grasps([[1.0, 2.0, 0.8]] * 5, rotations)
    fig = grasp_figure(target, grasps, np.array([50.0, 40, 30, 20, 10]), target + [0, 0, -0.05])
    yield fig, grasps
    plt.close(fig)


def test_every_gripper_lies_inside_both_views(grasp_picture) -> None:
    fig, grasps = grasp_picture
    corners = gripper_boxes(grasps).reshape(-1, 3)
    oblique, top = fig.axes[:2]
    for ax, limits in (
        (oblique, (oblique.get_xlim(), oblique.get_ylim(), oblique.get_zlim())),
        (top, (top.get_xlim(), top.get_ylim())),
    ):
        for axis, (low, high) in enumerate(limits):
            assert low <= corners[:, axis].min() and corners[:, axis].max() <= high, (ax.name, axis)
    assert len(top.collections[-1].get_paths()) == 5 * 4 * 6  # every grasp drawn: 4 boxes of 6 faces


def _drawn_texts(fig: plt.Figure) -> list[Text]:
    """Every text the figure shows: titles, axis labels and the tick labels inside their axis's view."""
    texts = list(fig.texts)  # the title over the panels
    for ax in fig.axes:
        texts.append(ax.title)
        for axis in (ax.xaxis, ax.yaxis, getattr(ax, "zaxis", None)):
            if axis is None:
                continue
            low, high = sorted(axis.get_view_interval())
            ticks = zip(axis.get_majorticklocs(), axis.get_ticklabels())
            texts += [axis.label] + [label for at, label in ticks if low - 1e-9 <= at <= high + 1e-9]
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def test_a_grasp_pictures_labels_do_not_overlap(grasp_picture) -> None:
    fig, _ = grasp_picture
    texts = _drawn_texts(fig)
    renderer = fig.canvas.get_renderer()
    fig.draw(renderer)  # after listing the ticks, which resets where a 3-D axes put their labels
    assert len(texts) > 20  # the titles, the axis labels and the ticks are all measured
    assert not _overlapping([t.get_window_extent(renderer) for t in texts])


def test_the_replay_pages_map_text_is_readable_where_it_is_shown() -> None:
    shown_width = 800  # pixels: the replay column of the page at its widest
    points_to_pixels = shown_width / (72 * PAGE_STYLE.size[0])
    sizes = (PAGE_STYLE.room, PAGE_STYLE.furniture, PAGE_STYLE.objects, PAGE_STYLE.legend, PAGE_STYLE.title)
    assert min(sizes) * points_to_pixels >= 11


def test_labels_that_would_overlap_are_moved_or_left_out() -> None:
    fig, ax = plt.subplots()
    labels = [place_label(ax, 0.5, 0.5, "a long label") for _ in range(20)]
    placed = [label for label in labels if label is not None]
    renderer = fig.canvas.get_renderer()
    assert 1 < len(placed) < 20
    assert not _overlapping([label.get_window_extent(renderer) for label in placed])
    plt.close(fig)


def test_a_caption_sits_above_the_frame() -> None:
    image = np.full((24, 40, 3), 200, dtype=np.uint8)
    out = captioned(image, "head t=1.0", height=16)
    assert out.shape == (40, 40, 3) and (out[16:] == image).all() and out[:16].max() > 200  # white text on black


@pytest.fixture(scope="module")
def record(world) -> dict:
    return run_episode(EvalConfig("baseline", "easy", clock="sim", robot="free-hand"), 0, 0, world)


def test_a_fresh_record_has_path_times_and_matches_the_schema(record) -> None:
    times = record["trajectory_t"]
    assert len(times) == len(record["trajectory"]) and times[0] == 0.0
    assert all(a <= b for a, b in itertools.pairwise(times)) and times[-1] <= record["t_end"]
    assert record["t_search"] <= record["t_grasp"] <= record["t_end"]
    data = {
        **EvalConfig("baseline", robot="free-hand").header(),
        "episodes": [record],
        "aggregate": results.aggregate([record]),
    }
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


def _map_near(episode: dict, point: tuple[float, float], radius: int = 5) -> tuple[np.ndarray, list[str]]:
    """The episode map's RGB pixels within `radius` of world `point`, and its legend's texts."""
    fig, ax = episode_figure(house(0), None, episode, "baseline")
    ((column, row),) = to_pixels(fig, ax, np.array([point]))
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    plt.close(fig)
    c, r = round(column), round(row)
    return rgb[r - radius : r + radius + 1, c - radius : c + radius + 1], legend


def test_an_episode_map_crosses_out_where_an_arm_motion_was_refused(record) -> None:
    x, y = record["trajectory"][len(record["trajectory"]) // 2]
    refusal = {"what": "execute_grasp", "t": 12.0, "x": x, "y": y, "yaw": 0.3, "reason": "pre-grasp pose: out of reach"}
    red = np.array([int(REFUSAL_COLOUR[i : i + 2], 16) for i in (1, 3, 5)])
    near, legend = _map_near({**record, "arm_refusals": [refusal]}, (x, y))
    assert (np.abs(near.astype(int) - red).max(axis=2) < 30).sum() > 20  # the cross's red at the base's cell
    assert "arm motion refused" in legend
    near, legend = _map_near({**record, "arm_refusals": []}, (x, y))  # the free hand's records
    assert not (np.abs(near.astype(int) - red).max(axis=2) < 30).any() and "arm motion refused" not in legend
