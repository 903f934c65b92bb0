"""The oracle's stand search with the arm (`oracle._arm_stand`): it picks the stand whose best
takeable grasp ranks first (the nearest stand on a tie), and once a stand has given a grasp it asks
the other stands only about better-ranked ones."""

from __future__ import annotations

import numpy as np

from pcrgn.agents.oracle import _arm_stand
from pcrgn.geometry.grasps import GraspSet
from pcrgn.sim.costmap import build_costmap
from pcrgn.sim.navigation import near_point

TARGET = np.array([3.0, 3.0, 0.8])
DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""A hand whose approach points straight down: sensible from every stand."""


class _Privileged:
    def __init__(self, takes) -> None:
        self.takes, self.asked = takes, []

    def grasp_refusals_from(self, stand, grasps: GraspSet) -> list[str]:
        indices = [round(w * 1000) for w in grasps.widths]
        self.asked += [(stand[:2], i) for i in indices]
        return ["" if self.takes(stand, i) else "out of reach" for i in indices]


class _Client:
    def __init__(self, takes) -> None:
        self.privileged = _Privileged(takes)

    def base_pose(self) -> tuple[float, float, float]:
        return (1.0, 1.0, 0.0)


def _search(takes):
    costmap = build_costmap((0.0, 0.0, 6.0, 6.0), [], 0.05, 0.3)
    grasps = GraspSet.from_poses(
        np.repeat(DOWN[None], 40, axis=0), np.tile(TARGET, (40, 1)), np.arange(40) / 1000, 0.02
    )
    order = np.arange(40)[::-1]  # the widest first: rank r is grasp 39 - r
    client = _Client(takes)
    accept = near_point(costmap, TARGET, 1.2)
    found = _arm_stand(client, costmap, accept, TARGET, grasps, order, set())
    return found, client.privileged.asked, order


def test_the_stand_with_the_best_ranked_takeable_grasp_is_chosen_and_worse_grasps_are_not_asked() -> None:
    _, asked, order = _search(lambda stand, i: False)
    stands = list(dict.fromkeys(s for s, _ in asked))  # every stand, in the order visited
    assert len(stands) >= 5

    def takes(stand, i: int) -> bool:  # each stand takes every grasp from its own rank on
        return 39 - i >= 12 - 3 * stands.index(stand[:2]) % 9

    (stand, grasp, feasible), asked, order = _search(takes)
    ranks = {s: min(r for r in range(40) if takes(s, order[r])) for s in stands}
    best = min(ranks.values())
    expected = next(s for s in stands if ranks[s] == best)
    assert feasible and stand[:2] == expected and grasp == order[best]
    first = stands[0]
    for s, i in asked:
        if s != first:  # after the first stand's grasp, only better ones are asked about
            assert 39 - i < ranks[first]
    assert len(asked) < sum(ranks[s] + 1 for s in stands)


def test_with_nothing_takeable_every_stand_is_asked_about_every_grasp_and_the_best_is_given() -> None:
    (stand, grasp, feasible), asked, order = _search(lambda stand, i: False)
    assert stand is not None and not feasible and grasp == order[0]
    assert len(asked) == 40 * len({s for s, _ in asked})  # every stand asked about every grasp
