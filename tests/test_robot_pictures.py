"""Pictures of MOMA's arm in its house: `robot.png` of `scene show` and `demo` with `--robot moma`,
the camera that keeps walls out of the way, and the recorder's moments that the demo draws."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pcrgn.runner.recording import MOMENTS, MomentsClient, Recorder, record_episode
from pcrgn.runner.run import EvalConfig
from pcrgn.sim.world import World, WorldConfig
from pcrgn.viz.robot import (
    HOUSE_DISTANCE,
    HOUSE_PANEL,
    capture_moment,
    clear_distance,
    house_pictures,
    house_view,
)
from pcrgn.viz.scene import show_scene

CAPTION = 16
"""Pixels of a panel's caption bar (`captioned`)."""


@pytest.fixture(scope="module")
def moma() -> World:
    """MOMA in house 64 at episode 0's start (the oracle finishes this episode in seconds)."""
    world = World(WorldConfig(robot_kind="moma"))
    world.reset(64, 0, allow_segmentation=True)
    return world


def test_a_ray_passes_through_the_robot_and_stops_at_the_house(moma) -> None:
    x, y, _ = moma.base
    start = np.array([x, y, 2.0])  # over the head: straight down runs through head, mast, arm and base
    assert clear_distance(moma, start, np.array([0.0, 0.0, -1.0])) == pytest.approx(2.0, abs=1e-3)  # the floor
    assert clear_distance(moma, start, np.array([0.0, 0.0, 1.0])) == np.inf  # no ceiling
    _, _, xmax, _ = moma.house.bounds
    across = clear_distance(moma, np.array([x, y, 1.0]), np.array([1.0, 0.0, 0.0]))
    assert 0.3 < across < xmax - x + 0.2  # a wall or furniture before the house's outer wall


def test_the_camera_sees_the_robot_with_nothing_in_the_way(moma) -> None:
    view = house_view(moma, moma.base)
    azimuth, elevation = np.radians(view.azimuth), np.radians(view.elevation)
    forward = np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    assert clear_distance(moma, np.array(view.lookat), -forward) > view.distance
    x, y, _ = moma.base
    assert np.hypot(view.lookat[0] - x, view.lookat[1] - y) < 0.5 and view.distance <= HOUSE_DISTANCE


def test_pictures_of_two_moments_differ_and_leave_the_world_as_it_was(moma) -> None:
    start = capture_moment(moma, "start")
    before = moma.scene.data.qpos.copy()
    raised = capture_moment(moma, "raised")
    raised.qpos[moma.scene.model.jnt_qposadr[moma.scene.model.joint(moma.scene.arm.joint_names[0]).id]] = 0.45
    pictures = house_pictures(moma, [start, raised])
    width, height = HOUSE_PANEL
    assert [p.shape for p in pictures] == [(height + CAPTION, width, 3)] * 2
    assert np.abs(pictures[0][CAPTION:].astype(int) - pictures[1][CAPTION:]).sum(axis=2).astype(bool).mean() > 0.005
    assert np.array_equal(moma.scene.data.qpos, before)


def test_scene_show_draws_moma_in_its_house_and_the_free_hand_as_before(tmp_path) -> None:
    paths = show_scene(64, 0, tmp_path / "moma", robot="moma")
    assert [p.name for p in paths] == ["map.png", "head.png", "hand.png", "robot.png"]
    assert np.asarray(Image.open(paths[-1])).shape == (HOUSE_PANEL[1] + CAPTION, HOUSE_PANEL[0], 3)
    paths = show_scene(64, 0, tmp_path / "free", width=320, height=240, robot="free-hand")
    assert [p.name for p in paths] == ["map.png", "head.png", "hand.png"]


class _Client:
    """A client whose scored requests return at once."""

    privileged = None

    def __init__(self) -> None:
        self.calls: list[str] = []

    def time(self) -> float:
        return 1.5 * len(self.calls)

    def submit_grasps(self, grasps: object) -> float:
        self.calls.append("submit_grasps")
        return 40.0

    def request_place(self) -> bool:
        raise RuntimeError("the episode is over")


def test_the_moments_client_forwards_and_notes_only_requests_that_returned() -> None:
    client, noted = _Client(), []
    wrapped = MomentsClient(client, noted.append)
    assert wrapped.privileged is None and wrapped.time() == 0.0
    assert wrapped.submit_grasps("grasps") == 40.0 and client.calls == ["submit_grasps"]
    with pytest.raises(RuntimeError):
        wrapped.request_place()
    assert noted == [MOMENTS["submit_grasps"]]


class _Agent:
    privileged = False

    def run(self, client: object) -> None:
        self.client = client


def test_without_a_world_the_recorder_hands_the_agent_its_client_and_keeps_no_moments() -> None:
    agent, client = _Agent(), _Client()
    recorder = Recorder(agent)
    recorder.run(client)
    assert agent.client is client and recorder.moments == []


def test_the_recorder_keeps_moma_at_the_start_the_grasp_and_the_placement(moma, tmp_path) -> None:
    config = EvalConfig("oracle", "easy", clock="sim", robot="moma")
    result, recording = record_episode(config, 64, 0, moma)
    assert result["state"] == "FINISHED"
    captions = [m.caption for m in recording.moments]
    assert captions[0] == "start, t = 0.0 s" and captions[1].startswith("grasps submitted, t = ")
    assert captions[2].startswith("placement, t = ") and len(captions) == 3
    target = moma.scene.object_qpos[result["target"]["index"]]
    moved = recording.moments[2].qpos[target : target + 3] - recording.moments[0].qpos[target : target + 3]
    assert np.linalg.norm(moved[:2]) > 1.0  # the target was placed in another room
    assert recording.moments[2].base != recording.moments[0].base


@pytest.mark.slow
def test_the_demo_with_moma_writes_the_robot_at_its_three_moments(tmp_path) -> None:
    from pcrgn.demo import run_demo

    assert run_demo(tmp_path, 64, 0, robot="moma")["state"] == "FINISHED"
    picture = np.asarray(Image.open(tmp_path / "robot.png"))
    assert picture.shape == (HOUSE_PANEL[1] + CAPTION, 3 * HOUSE_PANEL[0], 3)
