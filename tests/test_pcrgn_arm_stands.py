"""PCRGN with the arm, where the hand views from its first stand were few: the second stand round
the target, and the stand the grasp is taken from."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.agents.pcrgn_agent import PcrgnAgent
from pcrgn.bench.rules import Rules
from pcrgn.geometry.grasps import GraspSet
from pcrgn.sim.costmap import build_costmap

TARGET = np.array([2.0, 2.0, 0.8])
FIRST, SECOND = (3.0, 2.0, np.pi), (2.0, 3.0, -np.pi / 2)


class _Client:
    """A client on an open floor whose arm takes, from each stand, the grasps `takes[stand]` lists."""

    robot_kind = "moma"
    rules = Rules()

    def __init__(self, takes: dict[tuple, set[int]]) -> None:
        self.takes, self.pose, self.drives = takes, FIRST, []

    def base_pose(self) -> tuple[float, float, float]:
        return self.pose

    def move_to(self, x: float, y: float, yaw: float) -> None:
        self.pose = (x, y, yaw)
        self.drives.append(self.pose)

    def grasp_refusals(self, grasps: GraspSet, frame: str = "world") -> list[str]:
        taken = self.takes[self.pose]
        return ["" if round(width * 1000) in taken else "out of reach" for width in grasps.widths]


def _agent(client: _Client) -> PcrgnAgent:
    agent = PcrgnAgent(segmenter="ground-truth", detector="analytic")
    agent.client, agent.stands = client, [FIRST, SECOND]
    return agent


def _grasps(n: int) -> GraspSet:
    """`n` grasps told apart by their width in mm (1, 2, ...)."""
    rotations = np.repeat(np.eye(3)[None], n, axis=0)
    return GraspSet.from_poses(rotations, np.zeros((n, 3)), np.arange(1, n + 1) / 1000, 0.02)


def test_the_grasp_is_taken_from_the_stand_whose_best_takeable_grasp_ranks_first() -> None:
    client = _Client({FIRST: {4, 5}, SECOND: {2, 5}})
    feasible = _agent(client)._takeable_from_best_stand(_grasps(6), np.arange(6), 1)
    assert feasible.tolist() == [1] and client.pose == SECOND  # grasp 2 ranks above grasp 4
    client = _Client({FIRST: {2}, SECOND: {3}})
    assert _agent(client)._takeable_from_best_stand(_grasps(6), np.arange(6), 1).tolist() == [1]
    assert client.pose == FIRST and client.drives == [SECOND, FIRST]  # looked there, came back


def test_the_best_grasp_taken_from_here_needs_no_drive() -> None:
    client = _Client({FIRST: {1}, SECOND: {1}})
    assert _agent(client)._takeable_from_best_stand(_grasps(3), np.arange(3), 1).tolist() == [0]
    assert client.drives == []


def test_the_second_stand_lies_round_the_target_within_the_arrival_margins() -> None:
    client = _Client({})
    agent = _agent(client)
    agent.costmap = build_costmap((0.0, 0.0, 5.0, 5.0), [])
    x, y, yaw = agent._second_stand(TARGET)
    turned = np.arctan2(y - TARGET[1], x - TARGET[0]) - np.arctan2(FIRST[1] - TARGET[1], FIRST[0] - TARGET[0])
    assert abs(np.angle(np.exp(1j * turned))) >= agent.config.second_stand_turn
    within = client.rules.search_radius - agent.config.physical_margin
    assert np.hypot(np.hypot(x - TARGET[0], y - TARGET[1]), TARGET[2]) < within
    assert yaw == pytest.approx(np.arctan2(TARGET[1] - y, TARGET[0] - x))  # facing the target


@pytest.mark.parametrize(
    ("robot", "physical", "expected"),
    [
        ("moma", True, [(0.55, 0.4), (0.3, 0.4), (0.55, 0.0), (0.3, 0.0)]),
        ("moma", False, [(0.55, 0.0), (0.3, 0.0)]),
        ("free-hand", True, [(0.55, 0.0), (0.3, 0.0)]),
        ("free-hand", False, [(0.3, 0.0)]),
    ],
)
def test_stands_keep_the_folded_arm_clear_of_furniture_first_under_the_physical_rules(
    robot, physical, expected
) -> None:
    client = _Client({})
    client.robot_kind, client.rules = robot, Rules(name="physical" if physical else "mrgnc")
    assert _agent(client)._stand_rules() == expected
