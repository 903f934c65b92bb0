"""The oracle: a privileged reference agent, the ceiling every other agent is measured against.

It reads the target's true pose and model (declared privileged in every result), drives the
shortest path to the nearest pose that counts as arrived, submits the single best grasp found
by dense antipodal sampling on the true model (the mean over submitted grasps makes one best
grasp optimal; under physical rules, the best of the most reliable tier of
`pcrgn.grasp.physical`), then drives the shortest path to a goal-room table and places. With
MOMA's arm it first asks the referee, as if standing at several places around the target, which
grasps the arm can take from each, and stands where it can take the best.
"""

from __future__ import annotations

import contextlib

import numpy as np

from pcrgn.agents.base import Agent
from pcrgn.agents.reach import takeable
from pcrgn.bench.protocol import Client, PrivilegedView
from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import transform_points
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.grasp.physical import physical_order
from pcrgn.sim.costmap import CostMap
from pcrgn.sim.navigation import cell_centres, closest_pose, facing, near_point, near_rectangle
from pcrgn.sim.planner import path_distances
from pcrgn.sim.robot import ReachError, base_pose, grasps_within_reach

MARGIN = 0.1
"""Stay this far inside the scoring radii (m): the grid is 5 cm and the target may settle."""
PHYSICAL_REACH = 0.8
"""Under physical rules or with MOMA's arm, stand this close (2-D) so the arm can reach the grasp (m)."""
ARM_PLACE_REACH = 0.5
"""With MOMA's arm under physical rules, stand this close (2-D, m) to the goal table to place."""
ARM_STAND_REACHES = (PHYSICAL_REACH, 1.0, 1.2)
"""With MOMA's arm, the distances (2-D, m) within which stands are searched, in turn, until one
lets the arm take a grasp (a target far over a table or in a corner has no free floor nearer)."""
EXECUTION_CHECKS = 10
"""Under the physical rules, the most grasps from the chosen one on whose execution (its plans) the
arm is asked at the chosen stand."""
STAND_SECTORS = 8
"""With MOMA's arm, the bearings around the target in which a stand is tried besides the nearest."""
STAND_DISTANCE = 0.65
"""The distance (2-D) from the target of the stand tried in each bearing (m): the arm's easiest reach."""
STAND_CHECKS = 160
"""The most grasps checked for the arm at each stand tried."""


class OracleAgent(Agent):
    """Privileged: true target pose, shortest paths, best sampled grasp on the true model."""

    name = "oracle"
    privileged = True

    def __init__(self, seeds: int = 48, seed: int = 0):
        self.seeds, self.seed = seeds, seed

    def run(self, client: Client) -> None:
        truth = client.privileged
        costmap = client.cost_map()
        pose = truth.target_pose()
        target = pose[:3, 3]
        x, y, _ = client.base_pose()
        accept = near_point(costmap, target, client.rules.search_radius - MARGIN)
        if client.robot_kind != "free-hand":
            self._grasp_with_arm(client, costmap, accept)
            return
        goal = closest_pose(costmap, (x, y), accept)
        if client.rules.physical:  # closer, for the arm, where the floor allows
            goal = closest_pose(costmap, (x, y), accept & _within_reach(costmap, target)) or goal
        if goal is None:
            return
        client.move_to(goal[0], goal[1], facing(goal, target))
        if not client.declare_arrival():
            return
        candidates, scores, model, floor = self._candidates(truth)
        if len(candidates) == 0 or scores.max() <= 0:
            return
        if client.rules.physical:  # best score within reach and the most physically reliable tier
            x, y, yaw = client.base_pose()
            reachable = grasps_within_reach(candidates.hand_poses(), base_pose(x, y, yaw), client.robot)
            order = physical_order(candidates, scores, model, floor, reachable)
        else:
            order = np.argsort(-scores, kind="stable")
        if client.submit_grasps(candidates[order[:1]]) > 0:
            self._place(client, costmap)

    def _candidates(self, truth: PrivilegedView) -> tuple[GraspSet, np.ndarray, ObjectModelPoints, float]:
        """Dense antipodal grasps on the true model where it lies (no bottom-up approaches), their
        scores, the posed model and its lowest point's height."""
        pose = truth.target_pose()
        points, normals = truth.target_model.surface_points()
        world_points = transform_points(pose, points)
        world_normals = normals @ pose[:3, :3].T
        rng = np.random.default_rng([self.seed, self.task.scene_seed, self.task.episode_seed])
        candidates = antipodal_grasps(world_points, world_normals, self.seeds, rng)
        candidates = candidates[candidates.rotations[:, 2, 0] < 0.5]
        model = ObjectModelPoints(world_points, world_normals)
        return candidates, grasp_scores(candidates, model).score, model, float(world_points[:, 2].min())

    def _grasp_with_arm(self, client: Client, costmap: CostMap, accept: np.ndarray) -> None:
        """With MOMA's arm: stand where the arm can take the best grasp (`_arm_stand`), arrive, submit
        it (under physical rules the best of the most reliable tier), then place."""
        truth = client.privileged
        candidates, scores, model, floor = self._candidates(truth)
        if len(candidates) == 0 or scores.max() <= 0:
            return
        if client.rules.physical:
            order = physical_order(candidates, scores, model, floor, np.ones(len(candidates), dtype=bool))
        else:
            order = np.argsort(-scores, kind="stable")
        order = order[scores[order] > 0]
        target = truth.target_pose()[:3, 3]
        stand, best, feasible, tried = None, -1, False, set()
        for reach in ARM_STAND_REACHES:  # nearest first; farther where nothing near lets the arm take a grasp
            stand, best, feasible = _arm_stand(
                client, costmap, accept & _within_reach(costmap, target, reach), target, candidates, order, tried
            )
            if feasible:
                break
        if stand is None:  # no cell within the arm's reach: the nearest that counts as arrived
            nearest = closest_pose(costmap, client.base_pose()[:2], accept)
            if nearest is None:
                return
            stand, best = (*nearest[:2], facing(nearest[:2], target)), int(order[0])
        client.move_to(*stand)
        if not client.declare_arrival():
            return
        if client.rules.physical:  # executed: the first from `best` on whose plans the arm agrees
            ranked = order[np.flatnonzero(order == best)[0] :] if best in order else order
            executable = takeable(client, candidates, ranked, 1, most=EXECUTION_CHECKS)
            best = int(executable[0]) if len(executable) else best
        if client.submit_grasps(candidates[[best]]) > 0:
            self._place(client, costmap)

    def _place(self, client: Client, costmap: CostMap) -> None:
        """Drive the shortest path to a goal-room table, facing it, and place."""
        truth = client.privileged
        x, y, _ = client.base_pose()
        tables = [p.footprint for p in truth.house.furniture if p.category == "table" and p.room == self.task.goal_room]
        reach = client.rules.place_radius - MARGIN
        if client.rules.physical and client.robot_kind != "free-hand":
            reach = ARM_PLACE_REACH  # the arm sets the object down for real
        accept = np.zeros(costmap.shape, dtype=bool)
        for rect in tables:
            accept |= near_rectangle(costmap, rect, reach)
        goal = closest_pose(costmap, (x, y), accept)
        if goal is None:
            return
        nearest_table = min(tables, key=lambda r: np.hypot((r[0] + r[2]) / 2 - goal[0], (r[1] + r[3]) / 2 - goal[1]))
        client.move_to(
            goal[0],
            goal[1],
            facing(goal, ((nearest_table[0] + nearest_table[2]) / 2, (nearest_table[1] + nearest_table[3]) / 2)),
        )
        with contextlib.suppress(ReachError):  # the arm found no spot it reaches: the episode ends unplaced
            client.request_place()


def _within_reach(costmap: CostMap, target: np.ndarray, reach: float = PHYSICAL_REACH) -> np.ndarray:
    """Cells within `reach` (2-D) of the target, from where the arm can reach it."""
    return near_point(costmap, np.array([*target[:2], 0.0]), reach)


def _spread(ranked: np.ndarray, most: int = STAND_CHECKS) -> np.ndarray:
    """At most `most` of `ranked` (best first), in its order: the best half, then the rest sampled
    evenly (the best grasps are often alike, and a pose the arm cannot take rules out its twins)."""
    if len(ranked) <= most:
        return ranked
    head = most // 2
    tail = np.unique(np.linspace(head, len(ranked) - 1, most - head).round().astype(int))
    return ranked[np.concatenate([np.arange(head), tail])]


def _arm_stand(
    client: Client,
    costmap: CostMap,
    accept: np.ndarray,
    target: np.ndarray,
    candidates: GraspSet,
    order: np.ndarray,
    tried: set[tuple[float, float]],
) -> tuple[tuple[float, float, float] | None, int, bool]:
    """Where to stand with the arm, facing the target, the grasp to take from there, and whether the
    arm can take it: of the nearest reachable cell in `accept` and one free cell in each of
    STAND_SECTORS bearings around the target (the one nearest STAND_DISTANCE from it), the stand
    whose best grasp the arm can take (in `order`, best first; `_spread` over those approaching from
    the stand's side) ranks first in `order`; the nearest stand on a tie. Once a stand has given a
    grasp, the others are asked only about better-ranked ones. Stands in `tried` (found
    wanting by an earlier call) are skipped, and those checked here are added. When none can take
    any, the nearest stand and the best grasp (which the referee will refuse, with its reason);
    (None, -1, False) when no cell is reachable."""
    x, y, _ = client.base_pose()
    xs, ys = cell_centres(costmap)
    nearest = closest_pose(costmap, (x, y), accept)
    if nearest is None:
        return None, -1, False
    reachable = np.isfinite(path_distances(costmap, (x, y)))
    stands = [costmap.world_to_cell(nearest)]
    bearing = np.arctan2(ys - target[1], xs - target[0])
    gap = np.abs(np.hypot(xs - target[0], ys - target[1]) - STAND_DISTANCE)
    for sector in range(STAND_SECTORS):
        inside = accept & ~costmap.inflated & (np.floor((bearing + np.pi) / (2 * np.pi) * STAND_SECTORS) == sector)
        if inside.any():
            stands.append(np.unravel_index(np.argmin(np.where(inside, gap, np.inf)), gap.shape))
    approaches = candidates.rotations[:, :, 0]
    rank_of = np.full(len(candidates), len(order))
    rank_of[order] = np.arange(len(order))
    best_rank, choice = len(order), ((*nearest[:2], facing(nearest[:2], target)), int(order[0]))
    for cell in sorted(stands, key=lambda c: np.hypot(xs[c] - x, ys[c] - y)):
        stand_xy = (float(xs[cell]), float(ys[cell]))
        if not reachable[cell] or stand_xy in tried:
            continue  # not reachable from here, or no better than when it was checked before
        tried.add(stand_xy)
        stand = (*stand_xy, facing(stand_xy, target))
        towards = (target[:2] - np.asarray(stand_xy)) / max(np.linalg.norm(target[:2] - np.asarray(stand_xy)), 1e-9)
        sensible = _spread(order[(approaches[order, :2] @ towards >= -0.2) & (approaches[order, 2] <= 0.3)])
        sensible = sensible[rank_of[sensible] < best_rank]  # only a better grasp than found can change the choice
        taken = takeable(client, candidates, sensible, 1, most=len(sensible), stand=stand)
        if len(taken):
            best_rank, choice = int(rank_of[taken[0]]), (stand, int(taken[0]))
        if best_rank == 0:
            break
    return (*choice, best_rank < len(order))
