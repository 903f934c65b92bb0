"""A complete minimal agent: look around the target room, walk to the target, grasp it top-down,
carry it to a table of the goal room.

It sees only what `pcrgn.bench.protocol.Client` gives every agent, and uses ground-truth masks,
so it scores on the easy and grasp tracks (elsewhere it stops at the room). Score it with

    pcrgn eval --agent examples.minimal_agent:MinimalAgent --seeds 80,81 --clock sim --out out/minimal.json

or from Python with `pcrgn.evaluate("examples.minimal_agent:MinimalAgent", seeds=[80, 81], clock="sim")`.
"""

from __future__ import annotations

import numpy as np

from pcrgn.agents.base import Agent
from pcrgn.agents.baseline import top_down_grasps
from pcrgn.bench.protocol import Client
from pcrgn.perception.clouds import masked_cloud
from pcrgn.sim.navigation import cell_centres, closest_pose, facing, near_point

PANS = (-2.4, -1.6, -0.8, 0.0, 0.8, 1.6, 2.4)
TILT = 0.5
INSET = 0.8
"""Stand at least this far inside a room's walls when looking around it (m)."""


class MinimalAgent(Agent):
    """Find, grasp and place with ground-truth masks and the planner; no retries."""

    name = "minimal"

    def run(self, client: Client) -> None:
        self.client, self.costmap, self.rooms = client, client.cost_map(), client.rooms()
        if not client.segmentation_allowed or not self.go_into(self.task.target_room):
            return
        target = self.look_for(self.task.target_category, self.task.target_room)
        if target is None or not self.go_near(near_point(self.costmap, target.mean(axis=0), 1.2), target):
            return
        if not client.declare_arrival() or client.submit_grasps(top_down_grasps(target)) <= 0:
            return
        client.stow_hand()
        if self.go_into(self.task.goal_room):
            table = self.look_for("table", self.task.goal_room)
            if table is not None:
                xs, ys = cell_centres(self.costmap)
                gaps = np.min(np.hypot(xs[..., None] - table[::20, 0], ys[..., None] - table[::20, 1]), axis=-1)
                self.go_near(gaps < 1.0, table)
        client.request_place()

    def go_into(self, room: str) -> bool:
        """Drive to the nearest reachable spot at least INSET inside `room`."""
        x0, y0, x1, y1 = self.rooms[room]
        xs, ys = cell_centres(self.costmap)
        inside = (xs > x0 + INSET) & (xs < x1 - INSET) & (ys > y0 + INSET) & (ys < y1 - INSET)
        return self.go_near(inside, None)

    def go_near(self, accept: np.ndarray, target: np.ndarray | None) -> bool:
        """Drive to the nearest reachable cell where `accept` holds, facing `target` when given."""
        x, y, yaw = self.client.base_pose()
        goal = closest_pose(self.costmap, (x, y), accept)
        if goal is None:
            return False
        self.client.move_to(goal[0], goal[1], yaw if target is None else facing(goal, target.mean(axis=0)))
        return True

    def look_for(self, category: str, room: str) -> np.ndarray | None:
        """Pan the head around; the largest world cloud of `category` seen inside `room`, if any."""
        x0, y0, x1, y1 = self.rooms[room]
        best = None
        for pan in PANS:
            self.client.look(pan, TILT)
            frame = self.client.sensors("head", segmentation=True)
            for instance, (seen, _) in (frame.instances or {}).items():
                cloud = masked_cloud(frame, frame.segmentation == instance)
                if seen != category or len(cloud) < 20:
                    continue
                cx, cy = cloud[:, :2].mean(axis=0)
                if x0 <= cx <= x1 and y0 <= cy <= y1 and (best is None or len(cloud) > len(best)):
                    best = cloud
        return best
