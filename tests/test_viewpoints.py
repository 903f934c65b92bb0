"""PCRGN's hand-camera viewpoints (`search.viewpoints`), which the agent and both data collectors take."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.agents.pcrgn_agent import PcrgnAgent
from pcrgn.geometry.transforms import is_rotation
from pcrgn.search.viewpoints import HAND_VIEWS, hand_view_pose, hand_view_poses
from pcrgn.sim.robot import ReachError

CENTRE = np.array([1.0, 2.0, 0.8])
BASE_XY = (3.0, 2.0)
"""The base stands 2 m along +x from the target: the robot's side is +x."""


def _check_looks_at(pose: np.ndarray, point: np.ndarray) -> None:
    """A proper rotation whose x axis (the camera's view) points from the hand at `point`, with a
    level closing axis."""
    assert is_rotation(pose[:3, :3])
    view = (point - pose[:3, 3]) / np.linalg.norm(point - pose[:3, 3])
    assert pose[:3, 0] == pytest.approx(view)
    assert pose[2, 1] == pytest.approx(0.0)


@pytest.mark.parametrize(
    ("turn", "side"),
    [(0.0, (1.0, 0.0)), (np.pi / 2, (0.0, 1.0)), (np.pi, (-1.0, 0.0))],
    ids=["the robot's side", "a flank", "beyond the target"],
)
def test_a_view_stands_its_turn_about_the_target_from_the_robots_side(turn, side):
    pose = hand_view_pose(CENTRE, BASE_XY, turn, height=0.25, distance=0.16)
    assert pose[:3, 3] == pytest.approx(CENTRE + [0.16 * side[0], 0.16 * side[1], 0.25])
    _check_looks_at(pose, CENTRE)


def test_a_view_looks_at_its_aim_point():
    aim = CENTRE + [0.03, -0.02, 0.01]
    pose = hand_view_pose(CENTRE, BASE_XY, 1.0, 0.25, 0.16, aim)
    assert pose[:3, 3] == pytest.approx(hand_view_pose(CENTRE, BASE_XY, 1.0, 0.25, 0.16)[:3, 3])
    _check_looks_at(pose, aim)


def test_a_degenerate_view_is_none():
    eye = CENTRE + [0.16, 0.0, 0.25]
    assert hand_view_pose(CENTRE, BASE_XY, 0.0, 0.25, 0.16, aim=eye) is None  # the eye on the aim
    assert hand_view_pose(CENTRE, BASE_XY, 0.0, 0.25, 0.16, aim=eye - [0, 0, 0.3]) is None  # straight down


def test_the_views_are_hand_views_in_order_turned_by_the_offset():
    for offset in (0.0, np.pi / 4):
        poses = hand_view_poses(CENTRE, BASE_XY, turn_offset=offset)
        assert len(poses) == len(HAND_VIEWS) == 4
        for pose, (turn, height, distance) in zip(poses, HAND_VIEWS):
            assert np.array_equal(pose, hand_view_pose(CENTRE, BASE_XY, turn + offset, height, distance))
    assert hand_view_poses(CENTRE, BASE_XY)[3][0, 3] < CENTRE[0]  # the last looks back from beyond


class _ArmOutOfReach:
    """A client whose free hand refuses every hand pose, noting each one asked for."""

    robot_kind = "free-hand"

    def __init__(self) -> None:
        self.asked: list[np.ndarray] = []

    def base_pose(self) -> tuple[float, float, float]:
        return (*BASE_XY, 0.3)

    def move_hand(self, pose: np.ndarray) -> float:
        self.asked.append(pose)
        raise ReachError("out of reach")


def test_the_agent_asks_for_exactly_these_views():
    agent, client = PcrgnAgent(segmenter="ground-truth", detector="analytic"), _ArmOutOfReach()
    agent.client = client
    views = agent._hand_views(CENTRE)
    assert views.points == [] and views.scene == []
    expected = hand_view_poses(CENTRE, BASE_XY)
    assert len(client.asked) == len(expected)
    assert all(np.array_equal(asked, pose) for asked, pose in zip(client.asked, expected))
