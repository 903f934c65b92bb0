"""PCRGN's close look before it commits to a target or a table (`PcrgnAgent._close_look`)."""

from __future__ import annotations

import numpy as np

from pcrgn.agents.pcrgn_agent import PcrgnAgent, _best_sighting
from pcrgn.agents.pcrgn_config import DEFAULT_CONFIG
from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.frame import Frame
from pcrgn.perception.object_map import ObservedObject
from pcrgn.perception.pipeline import Perception
from pcrgn.perception.segmenter import Detection, GroundTruthSegmenter, Segmenter
from pcrgn.sim.robot import RobotConfig, aim_head

INTRINSICS = Intrinsics(64, 48, 50.0, 50.0, 32.0, 24.0)
SIGHTING = (DEFAULT_CONFIG.same_sighting, DEFAULT_CONFIG.recentre)
"""`_best_sighting`'s grouping and recentring distances, as the agent passes them."""


class _Wall(Segmenter):
    """Sees one apple: the image's central 8 x 8 pixels, on a wall 1 m in front of the camera."""

    name = "wall"

    def detect(self, frame: Frame) -> list[Detection]:
        mask = np.zeros((48, 64), dtype=bool)
        mask[20:28, 28:36] = True
        return [Detection("apple", mask, 0.9)]


class _Client:
    """Just what a close look uses: the base, the head, the robot and a head frame."""

    robot = RobotConfig()

    def __init__(self):
        self.looks: list[tuple[float, float]] = []

    def base_pose(self) -> tuple[float, float, float]:
        return (0.0, 0.0, 0.0)

    def look(self, pan: float, tilt: float) -> float:
        self.looks.append((pan, tilt))
        return 0.1

    def time(self) -> float:
        return 1.0

    def sensors(self, camera: str, segmentation: bool = False) -> Frame:
        depth = np.ones((48, 64), dtype=np.float32)  # camera at the origin, the wall at z = 1
        return Frame(camera, np.zeros((48, 64, 3), np.uint8), depth, INTRINSICS, np.eye(4), 1.0)


def _agent(segmenter: Segmenter) -> tuple[PcrgnAgent, _Client]:
    agent, client = PcrgnAgent(segmenter=segmenter, detector="analytic"), _Client()
    agent.client, agent.segmenter, agent.perception = client, segmenter, Perception(segmenter, cluster=False)
    return agent, client


def _apple(centre: tuple[float, float, float], key: int = 0) -> ObservedObject:
    offsets = np.random.default_rng(0).uniform(-0.02, 0.02, (50, 3))
    return ObservedObject(key, "apple", np.asarray(centre) + offsets, 0.0, 2)


def test_a_close_look_confirms_what_it_sees_again_and_rejects_what_it_does_not() -> None:
    """The apple the look sees is the wall's 8 x 8 central pixels, 1 m ahead: a map apple there is
    confirmed with those 64 points, one 1 m to the side is not, nor a map bowl at the seen apple
    (another category)."""
    agent, client = _agent(_Wall())
    seen = agent._close_look(_apple((0.0, 0.0, 1.0)))
    assert len(client.looks) == 1 and seen is not None
    assert len(seen) == 64 and np.allclose(seen[:, 2], 1.0) and np.abs(seen[:, :2]).max() < 0.08
    assert agent._close_look(_apple((1.0, 0.0, 1.0), key=5)) is None
    bowl = ObservedObject(7, "bowl", _apple((0.0, 0.0, 1.0)).points, 0.0, 2)
    assert agent._close_look(bowl) is None


def test_a_close_look_cannot_reject_what_something_nearer_hides() -> None:
    """A map apple 1.5 m ahead lies behind the wall at 1 m: none of its 50 points is seen, so a
    target's look keeps the far views' sighting (its own points); the wall's apple is 0.5 m from
    it, too far to confirm it."""
    agent, _ = _agent(_Wall())
    hidden = _apple((0.0, 0.0, 1.5), key=3)
    assert agent._close_look(hidden, hidden_stands=True) is hidden.points
    assert agent._close_look(hidden) is None  # a table's look (the default) rejects what it cannot see


def test_ground_truth_masks_are_trusted_without_a_look() -> None:
    agent, client = _agent(GroundTruthSegmenter())
    apple = _apple((5.0, 5.0, 0.5))
    assert agent._close_look(apple) is apple.points and client.looks == []


def test_the_head_aims_at_a_point() -> None:
    """From (0, 0) facing +y, a point 1 m ahead on the floor: no pan, and a tilt whose tangent is
    the head's height over the distance; a point behind is clipped to the pan limit."""
    robot = RobotConfig()
    pan, tilt = aim_head((0.0, 0.0, np.pi / 2), np.array([0.0, 1.0, 0.0]), robot)
    assert abs(pan) < 1e-9 and abs(np.tan(tilt) - robot.head_height) < 1e-9
    behind, _ = aim_head((0.0, 0.0, 0.0), np.array([-1.0, -1e-6, 1.3]), robot)
    assert abs(behind) <= robot.pan_limit and abs(behind) > robot.pan_limit - 1e-3


def test_the_last_resort_is_the_best_rejected_candidate_approached_again(monkeypatch) -> None:
    """With nothing unrejected left, the largest rejected apple of the room is approached and
    returned; without any candidate, nothing is."""
    agent, _ = _agent(_Wall())
    agent.task = type("Task", (), {"target_category": "apple"})()
    small = agent.perception.map.add("apple", _apple((1.0, 1.0, 0.5)).points[:20], 0.0)
    large = agent.perception.map.add("apple", _apple((2.0, 1.0, 0.5)).points, 0.0)
    agent.rejected = {small.key, large.key}
    approached = []
    monkeypatch.setattr(agent, "_approach", lambda target: approached.append(target.key) or True)
    room = (0.0, 0.0, 3.0, 3.0)
    assert agent._target(room) is None
    assert agent._last_resort(room) is large and approached == [large.key]
    assert agent._last_resort((5.0, 5.0, 6.0, 6.0)) is None and approached == [large.key]


def test_the_grasp_moves_to_the_object_the_hand_views_saw_best() -> None:
    """Val house 73, episode 2, as its hand views saw it: a screwdriver taken for the scissors
    at the centre (0.52, 0.65, 0.31), the true scissors 0.21 m away (0.63, 0.74): the grasp
    moves to the mean of the true one's two sightings."""
    centre = np.array([7.44, 7.83, 0.74])
    true = np.array([7.61, 7.96, 0.73])
    sightings = [
        (0.52, centre),
        (0.65, centre + [0.0, 0.01, 0.0]),
        (0.63, true),
        (0.74, true + [0.0, 0.01, 0.0]),
        (0.31, centre - [0.01, 0.0, 0.0]),
    ]
    assert np.allclose(_best_sighting(sightings, centre, *SIGHTING), true + [0.0, 0.005, 0.0])


def test_the_grasp_stays_where_the_hand_views_saw_best_or_saw_nothing() -> None:
    centre = np.zeros(3)
    aside = np.array([0.25, 0.0, 0.0])
    assert _best_sighting([], centre, *SIGHTING) is None
    assert _best_sighting([(0.7, centre), (0.6, aside)], centre, *SIGHTING) is None  # the one looked at scores higher
    near = np.array([0.9 * DEFAULT_CONFIG.recentre, 0.0, 0.0])
    assert _best_sighting([(0.5, centre), (0.8, near)], centre, *SIGHTING) is None  # too near to be another object
    assert np.allclose(_best_sighting([(0.5, centre), (0.8, aside)], centre, *SIGHTING), aside)
