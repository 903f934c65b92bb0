"""The baseline, modelled on the MRGNC organizers' agent (docs/rules.md).

It drives to a fixed pose per room (the free spot nearest the room's centre), looks around,
and with ground-truth segmentation (easy mode only) picks out the target by category inside
the target room. If the target is not in view it visits the tables it saw first, then the
other furniture, nearest first, looking again at each. It grasps top-down at the top of the
target's ground-truth-masked hand-camera cloud, closing across the cloud's principal axis,
then drives to the goal room's fixed pose, finds a table the same way and places. Without
segmentation it cannot recognise anything, and declares arrival at the room's fixed pose.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.agents.base import Agent
from pcrgn.agents.reach import takeable
from pcrgn.agents.shipped_weights import grasp_detector_weights
from pcrgn.bench.protocol import Client
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import make_pose
from pcrgn.grasp.detector import GraspRequest
from pcrgn.grasp.registry import shared_detector
from pcrgn.perception.clouds import masked_cloud
from pcrgn.perception.segmenter import GroundTruthSegmenter
from pcrgn.sim.navigation import cell_centres, closest_pose, facing, near_point
from pcrgn.sim.planner import UnreachableGoal
from pcrgn.sim.robot import ReachError

ROOM_PANS = (-2.4, -1.6, -0.8, 0.0, 0.8, 1.6, 2.4)
FURNITURE_PANS = (-0.7, 0.0, 0.7)
TILT = 0.45
APPROACH_DISTANCE = 1.0
"""How close (2-D) the baseline drives to furniture and to the target (m)."""
ARRIVAL_DISTANCE = 1.2
"""How close (3-D, from the floor) to the target it stands to declare arrival (m)."""
ARM_REACH = 0.8
"""With MOMA's arm, also this close (2-D), for the arm to reach the target (m)."""
SURFACES = ("table", "bar_counter", "cabinet", "shelf", "sofa", "bed")
"""Where it looks for the target, tables first."""
TOP_GRASPS = 10
"""Grasps it submits (all scored, as the organisers' baseline submitted its detector's top ten)."""
SCENE_RADIUS = 0.25
"""m: the hand view's other points this close to the target go to a detector's collision check."""


class BaselineAgent(Agent):
    """Fixed room poses, look around, tables first, ground-truth masks, top-down grasps."""

    name = "baseline"

    def __init__(self, detector: str | None = None) -> None:
        """`detector`: a registered grasp detector to grasp with instead of the top-down grasps
        (the organisers' baseline used Contact-GraspNet); its first `TOP_GRASPS` are submitted."""
        self.segmenter = GroundTruthSegmenter()
        self.detector_spec = detector
        self.detector = shared_detector(detector) if detector is not None else None
        self.rng = np.random.default_rng(0)

    def provenance(self) -> dict[str, str | None]:
        """The grasp network's digest when its detector has one; nothing for its top-down grasps."""
        return grasp_detector_weights(self.detector_spec) if self.detector_spec is not None else {}

    def run(self, client: Client) -> None:
        self.client = client
        self.costmap = client.cost_map()
        rooms = client.rooms()
        self.room = rooms[self.task.target_room]
        self._go_to_room_pose(self.room)
        target, furniture = self._look_around(ROOM_PANS)
        for _, cloud in sorted(furniture, key=self._visit_order):
            if target is not None:
                break
            if self._go_near(cloud, APPROACH_DISTANCE):
                target, _ = self._look_around(FURNITURE_PANS, tilt=0.7)
        if target is None:
            client.declare_arrival()  # nothing recognised: a blind guess at the room pose
            return
        centre = target.mean(axis=0)
        accept = near_point(self.costmap, centre, ARRIVAL_DISTANCE)
        if client.robot_kind != "free-hand":  # and within the arm's reach of it
            accept &= near_point(self.costmap, np.array([*centre[:2], 0.0]), ARM_REACH)
        x, y, _ = client.base_pose()
        goal = closest_pose(self.costmap, (x, y), accept)
        if goal is not None:
            client.move_to(goal[0], goal[1], facing(goal, centre))
        if not client.declare_arrival():
            return
        cloud, scene, camera = self._hand_view(centre)
        cloud = cloud if len(cloud) >= 30 else target
        if self.detector is None:
            grasps = top_down_grasps(cloud)
        else:
            support = float(np.percentile(cloud[:, 2], 1))
            grasps, _ = self.detector.detect(GraspRequest(cloud, scene, support, viewpoint=camera), self.rng)
            grasps = grasps[:TOP_GRASPS]
        if client.robot_kind != "free-hand":  # only what the arm can take from here counts
            feasible = takeable(client, grasps, np.arange(len(grasps)), len(grasps))
            grasps = grasps[feasible] if len(feasible) else grasps
        if client.submit_grasps(grasps) <= 0:
            return
        client.stow_hand()
        self.room = rooms[self.task.goal_room]
        self._go_to_room_pose(self.room)
        _, furniture = self._look_around(ROOM_PANS)
        tables = [cloud for category, cloud in furniture if category == "table"]
        if tables:
            self._go_near(min(tables, key=self._distance), APPROACH_DISTANCE)
        client.request_place()

    # ----- helpers ----------------------------------------------------------------------------
    def _go_to_room_pose(self, bounds: tuple[float, float, float, float]) -> None:
        xs, ys = cell_centres(self.costmap)
        centre = ((bounds[0] + bounds[2]) / 2, (bounds[1] + bounds[3]) / 2)
        inside = (xs > bounds[0]) & (xs < bounds[2]) & (ys > bounds[1]) & (ys < bounds[3])
        order = np.where(inside & ~self.costmap.inflated, np.hypot(xs - centre[0], ys - centre[1]), np.inf)
        for flat in np.argsort(order, axis=None)[:50]:
            row, col = np.unravel_index(flat, order.shape)
            try:
                self.client.move_to(float(xs[row, col]), float(ys[row, col]), 0.0)
                return
            except UnreachableGoal:
                continue

    def _look_around(
        self, pans: tuple[float, ...], tilt: float = TILT
    ) -> tuple[np.ndarray | None, list[tuple[str, np.ndarray]]]:
        """Pan the head; return the target's cloud (largest view) and the furniture clouds seen."""
        target, furniture = None, {}
        if not self.client.segmentation_allowed:
            return None, []
        for pan in pans:
            self.client.look(pan, tilt)
            frame = self.client.sensors("head", segmentation=True)
            for detection in self.segmenter.detect(frame):
                cloud = masked_cloud(frame, detection.mask)
                if len(cloud) < 10 or not self._in_room(cloud.mean(axis=0)):
                    continue
                if detection.category == self.task.target_category and (target is None or len(cloud) > len(target)):
                    target = cloud
                elif detection.category in SURFACES:
                    key = detection.instance_id
                    if key not in furniture or len(cloud) > len(furniture[key][1]):
                        furniture[key] = (detection.category, cloud)
        return target, list(furniture.values())

    def _in_room(self, point: np.ndarray) -> bool:
        x0, y0, x1, y1 = self.room
        return x0 <= point[0] <= x1 and y0 <= point[1] <= y1

    def _distance(self, cloud: np.ndarray) -> float:
        x, y, _ = self.client.base_pose()
        return float(np.min(np.hypot(cloud[:, 0] - x, cloud[:, 1] - y)))

    def _visit_order(self, item: tuple[str, np.ndarray]) -> tuple[int, float]:
        category, cloud = item
        return SURFACES.index(category), self._distance(cloud)

    def _go_near(self, cloud: np.ndarray, distance: float) -> bool:
        """Drive to the cheapest pose within `distance` (2-D) of the cloud, facing it."""
        xs, ys = cell_centres(self.costmap)
        gap, _ = cKDTree(cloud[::10, :2]).query(np.stack([xs.ravel(), ys.ravel()], axis=1))
        x, y, _ = self.client.base_pose()
        goal = closest_pose(self.costmap, (x, y), gap.reshape(xs.shape) < distance)
        if goal is None:
            return False
        self.client.move_to(goal[0], goal[1], facing(goal, cloud.mean(axis=0)))
        return True

    def _hand_view(self, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """From the hand camera held above the target: its ground-truth-masked cloud (the largest
        instance of its category), the other points within `SCENE_RADIUS` of `centre`, and the
        camera's pose (None: out of reach, nothing seen)."""
        nothing = np.zeros((0, 3))
        x, y, _ = self.client.base_pose()
        towards = np.array([x - centre[0], y - centre[1], 0.0])
        towards /= max(np.linalg.norm(towards), 1e-9)
        eye = centre + np.array([0.0, 0.0, 0.35]) + 0.15 * towards
        approach = (centre - eye) / np.linalg.norm(centre - eye)
        closing = np.cross(approach, [0.0, 0.0, 1.0])
        closing /= np.linalg.norm(closing)
        pose = make_pose(np.stack([approach, closing, np.cross(approach, closing)], axis=1), eye)
        move = self.client.move_hand if self.client.robot_kind == "free-hand" else self.client.set_eef_pose
        try:
            move(pose)  # with the arm, within MoveIt's tolerances: a view needs no grasp's precision
        except ReachError:
            return nothing, nothing, None
        frame = self.client.sensors("hand", segmentation=True)
        masks = [d.mask for d in self.segmenter.detect(frame) if d.category == self.task.target_category]
        if not masks:
            return nothing, nothing, frame.pose
        clouds = [masked_cloud(frame, mask) for mask in masks]
        best = int(np.argmax([len(c) for c in clouds]))
        others = masked_cloud(frame, ~masks[best])
        return clouds[best], others[np.linalg.norm(others - centre, axis=1) < SCENE_RADIUS], frame.pose


def top_down_grasps(cloud: np.ndarray, count: int = 10, depth: float = 0.02) -> GraspSet:
    """`count` top-down grasps at the cloud's centroid: the first closes across the principal
    horizontal axis, the others turn away from it in equal steps over half a turn (a generic
    detector's top ten, all submitted, as the organizers' baseline did)."""
    centre = cloud.mean(axis=0)
    flat = cloud[:, :2] - centre[:2]
    _, vectors = np.linalg.eigh(flat.T @ flat)
    minor = float(np.arctan2(vectors[1, 0], vectors[0, 0]))
    approach = np.array([0.0, 0.0, -1.0])
    rotations, widths = [], []
    for k in range(count):
        angle = minor + (np.pi * k / count) * (1 if k % 2 else -1) * (1 if k else 0)
        closing = np.array([np.cos(angle), np.sin(angle), 0.0])
        rotations.append(np.stack([approach, closing, np.cross(approach, closing)], axis=1))
        widths.append(min(float(np.ptp(flat @ closing[:2])) + 0.02, 0.10))
    return GraspSet.from_poses(np.array(rotations), np.tile(centre, (count, 1)), np.array(widths), depth)
