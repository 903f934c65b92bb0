"""The oracle: a privileged reference agent, the ceiling every other agent is measured against.

It reads the target's true pose and model (declared privileged in every result), drives the
shortest path to the nearest pose that counts as arrived, submits the single best grasp found
by dense antipodal sampling on the true model (the mean over submitted grasps makes one best
grasp optimal; under physical rules, the best of the most reliable tier of
`pcrgn.grasp.physical`), then drives the shortest path to a goal-room table and places.
"""

from __future__ import annotations

import numpy as np

from pcrgn.agents.base import Agent
from pcrgn.bench.protocol import Client
from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.geometry.transforms import transform_points
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.grasp.physical import physical_order
from pcrgn.sim.navigation import closest_pose, facing, near_point, near_rectangle
from pcrgn.sim.robot import base_pose, grasps_within_reach

MARGIN = 0.1
"""Stay this far inside the scoring radii (m): the grid is 5 cm and the target may settle."""
PHYSICAL_REACH = 0.8
"""Under physical rules, stand this close (2-D) so the arm can reach the grasp (m)."""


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
        goal = closest_pose(costmap, (x, y), accept)
        if client.rules.physical:  # closer, for the arm, where the floor allows
            goal = (
                closest_pose(
                    costmap, (x, y), accept & near_point(costmap, np.array([*target[:2], 0.0]), PHYSICAL_REACH)
                )
                or goal
            )
        if goal is None:
            return
        client.move_to(goal[0], goal[1], facing(goal, target))
        if not client.declare_arrival():
            return

        points, normals = truth.target_model.surface_points()
        world_points = transform_points(pose, points)
        world_normals = normals @ pose[:3, :3].T
        rng = np.random.default_rng([self.seed, self.task.scene_seed, self.task.episode_seed])
        candidates = antipodal_grasps(world_points, world_normals, self.seeds, rng)
        candidates = candidates[candidates.rotations[:, 2, 0] < 0.5]  # no bottom-up approaches
        model = ObjectModelPoints(world_points, world_normals)
        scores = grasp_scores(candidates, model).score
        if len(candidates) == 0 or scores.max() <= 0:
            return
        if client.rules.physical:  # best score within reach and the most physically reliable tier
            x, y, yaw = client.base_pose()
            reachable = grasps_within_reach(candidates.hand_poses(), base_pose(x, y, yaw), client.robot)
            order = physical_order(candidates, scores, model, float(world_points[:, 2].min()), reachable)
        else:
            order = np.argsort(-scores, kind="stable")
        if client.submit_grasps(candidates[order[:1]]) <= 0:
            return

        x, y, _ = client.base_pose()
        tables = [p.footprint for p in truth.house.furniture if p.category == "table" and p.room == self.task.goal_room]
        accept = np.zeros(costmap.shape, dtype=bool)
        for rect in tables:
            accept |= near_rectangle(costmap, rect, client.rules.place_radius - MARGIN)
        goal = closest_pose(costmap, (x, y), accept)
        if goal is None:
            return
        nearest_table = min(tables, key=lambda r: np.hypot((r[0] + r[2]) / 2 - goal[0], (r[1] + r[3]) / 2 - goal[1]))
        client.move_to(
            goal[0],
            goal[1],
            facing(goal, ((nearest_table[0] + nearest_table[2]) / 2, (nearest_table[1] + nearest_table[3]) / 2)),
        )
        client.request_place()
