"""PCRGN, the paper's agent: a state machine (navigation, grasping, placement) over the
perception, search and grasp modules.

Navigation: look around in the target room; while the target is unseen, RSPC sends the
robot to the related furniture (tables, counters, ...) by priority, then explores the room;
once seen, a reachable pose within the search radius, and arrival. Grasping: close hand-camera
views of the target, fused with the head views; the grasp detector on that cloud; the best
few grasps submitted. Placement: a table of the goal room from the object map (or found by
looking around there), a pose within reach of it, and the request. A failed step is retried
another way (another view, another goal) while time remains.

With a learned segmenter, what the map holds may be a false detection seen from afar: before
declaring arrival at a target or placing at a table, the robot looks straight at it from where
it stopped, and goes on searching if its category is not seen there again (unless something
nearer hides the target from there).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, fields

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.agents.base import Agent
from pcrgn.agents.pcrgn_config import DEFAULT_CONFIG, PcrgnConfig
from pcrgn.agents.reach import takeable
from pcrgn.agents.shipped_weights import grasp_detector_weights, segmenter_weights
from pcrgn.bench.protocol import Client
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.detector import (
    SUBMITTED,
    GraspDetector,
    GraspRequest,
    choose_submission,
    observed_surface,
)
from pcrgn.grasp.normals import estimate_normals
from pcrgn.grasp.physical import physical_order
from pcrgn.grasp.registry import DEFAULT_DETECTOR, shared_detector
from pcrgn.perception.clouds import masked_cloud, visible_points
from pcrgn.perception.clustering import dominant_cluster
from pcrgn.perception.object_map import ObservedObject
from pcrgn.perception.pipeline import ROBOT_BODY_RADIUS, Perception
from pcrgn.perception.registry import check_segmenter, shared_segmenter
from pcrgn.perception.segmenter import Detection, Segmenter
from pcrgn.search.priors import load_priors
from pcrgn.search.rspc import RSPC, approach_pose
from pcrgn.search.viewpoints import (
    HAND_RANGE,
    MIN_VIEW_POINTS,
    SCENE_RADIUS,
    TARGET_RADIUS,
    hand_view_poses,
)
from pcrgn.sim.navigation import cell_centres, closest_pose, facing, near_point
from pcrgn.sim.planner import UnreachableGoal
from pcrgn.sim.robot import ReachError, aim_head, base_pose, grasps_within_reach

ARM_PLACE_DISTANCE = 0.5
"""With the arm under the physical rules, stop this close (2-D, m) to the goal table's points."""
SAME_STAND = 0.15
"""Base positions closer than this (m) are one stand (a drive may stop a little short of its goal)."""


@dataclass
class HandViews:
    """What the close views gave: per view, target points, their normals, other points, and the
    hand camera's pose; and, with a learned segmenter, every detection of the target's category
    near where they looked, as (score, centroid)."""

    points: list[np.ndarray]
    normals: list[np.ndarray]
    scene: list[np.ndarray]
    cameras: list[np.ndarray]
    sightings: list[tuple[float, np.ndarray]]


def _best_sighting(
    sightings: list[tuple[float, np.ndarray]], centre: np.ndarray, same: float, recentre: float
) -> np.ndarray | None:
    """Where the hand views saw the target's category with the highest score, grouping sightings
    less than `same` apart as one object: its mean centroid, when it is at least `recentre` from
    `centre` (the object they looked at); None when the best is that one, or
    when they saw none. A false detection that the head views confirmed is often seen from
    close up beside the true object, which scores higher there."""
    groups: list[list[np.ndarray]] = []
    for _, point in sorted(sightings, key=lambda sighting: -sighting[0]):
        group = next((g for g in groups if np.linalg.norm(g[0] - point) < same), None)
        if group is None:
            groups.append([point])
        else:
            group.append(point)
    if not groups:
        return None
    best = np.mean(groups[0], axis=0)
    return best if np.linalg.norm(best - centre) >= recentre else None


class PcrgnAgent(Agent):
    """The paper's agent; its segmenter and grasp detector are pluggable."""

    name = "pcrgn"

    def __init__(
        self,
        segmenter: Segmenter | str | None = None,
        detector: GraspDetector | str | None = None,
        config: PcrgnConfig = DEFAULT_CONFIG,
    ):
        """`segmenter`: a Segmenter, a registered name, or None for the track's own: ground truth
        where the track gives masks, the learned segmenter where it does not. `detector`: a
        GraspDetector, a registered name, or None for `DEFAULT_DETECTOR` (the analytic candidates
        merged with the shipped network's, re-ranked). `config`: the tuned constants (`PcrgnConfig`)."""
        self.segmenter_choice = check_segmenter(segmenter) if isinstance(segmenter, str) else segmenter
        if isinstance(detector, GraspDetector):
            self.detector = detector
        else:
            self.detector = shared_detector(detector or DEFAULT_DETECTOR)
        self.config = config

    def provenance(self) -> dict[str, str | None]:
        """The shipped segmenter's, verifier's and grasp network's digests and the segmenter's
        backend, recorded whichever of them the track and the detector use."""
        return segmenter_weights() | grasp_detector_weights()

    def reset(self, task) -> None:
        super().reset(task)
        self.rng = np.random.default_rng([self.config.seed, task.scene_seed, task.episode_seed])
        self.rejected: set[int] = set()
        self.stands: list[tuple[float, float, float]] = []  # where the hand views of the target were taken
        """Keys of map objects a close look did not confirm."""

    # ----- the state machine ------------------------------------------------------------------
    def run(self, client: Client) -> None:
        self.client = client
        self.segmenter = self._segmenter_for(client)
        robot_radius = None if client.robot_kind == "free-hand" else ROBOT_BODY_RADIUS
        self.perception = Perception(self.segmenter, cluster=self.config.cluster, robot_radius=robot_radius)
        self.costmap = client.cost_map()
        self.rooms = client.rooms()
        target = self.navigate()
        if target is None or not client.declare_arrival():
            return
        if self.grasp(target) <= 0:
            return
        self.place()

    def navigate(self) -> ObservedObject | None:
        """Find the target in its room and stop within the search radius of it."""
        room = self.rooms[self.task.target_room]
        search = RSPC(self.task.target_category, room, load_priors(), self.costmap)
        if self._inside(self._xy(), room):
            self._look_around_room()
        else:
            self._enter(room)
        while self.client.time_left() > self.config.search_reserve:
            target = self._target(room)
            if target is not None and self._approach(target):
                if self._close_look(target, hidden_stands=True) is not None:
                    return target
                self.rejected.add(target.key)
                continue
            search.update(self.perception.map)
            goal = search.next_goal(self._xy())
            if goal is None:
                return target or self._last_resort(room)
            try:
                self.client.move_to(goal.x, goal.y, goal.yaw)
            except UnreachableGoal:
                continue
            if goal.reason == "explore":
                self._look_around_room()
            else:
                self.look_around(self.config.furniture_pans, self.config.furniture_tilt)
        return self._target(room) or self._last_resort(room)

    def grasp(self, target: ObservedObject) -> float:
        """Close views with the hand camera, then the detector on the fused cloud; submit. When the
        hand views saw an object of the target's category elsewhere with more confidence than the
        one they looked at (only a learned segmenter's sightings are weighed), they look again at
        that one."""
        views = self._hand_views(target.centroid)
        if self.client.robot_kind != "free-hand":
            self.stands = [self.client.base_pose()]
            if len(views.points) < self.config.arm_views:
                views = self._views_from_second_stand(target, views)
        elsewhere = _best_sighting(views.sightings, target.centroid, self.config.same_sighting, self.config.recentre)
        if elsewhere is not None:
            views = self._hand_views(elsewhere)
        target = self._target(self.rooms[self.task.target_room]) or target
        lowest = np.concatenate(views.points) if elsewhere is not None and views.points else target.points
        support = float(np.percentile(lowest[:, 2], 1))
        if views.points:
            request = GraspRequest(
                np.concatenate(views.points),
                np.concatenate(views.scene),
                support_height=support,
                normals=np.concatenate(views.normals),
                viewpoint=views.cameras[0],
            )
        else:  # no close view was within reach: the head camera's fused cloud
            request = GraspRequest(target.points, np.zeros((0, 3)), support_height=support)
        grasps, scores = self.detector.detect(request, self.rng)
        if len(grasps) == 0 and views.points:  # recovery: the head views' fused cloud instead
            request = GraspRequest(target.points, request.scene, support_height=support)
            grasps, scores = self.detector.detect(request, self.rng)
        self.last_grasps = (request, grasps, scores)
        if len(grasps) == 0:
            return self.client.submit_grasps(np.zeros((0, 17)))
        arm = self.client.robot_kind != "free-hand"
        if self.client.rules.physical:  # the first grasp is executed: reachable and reliable first
            x, y, yaw = self.client.base_pose()
            reachable = (
                np.ones(len(grasps), dtype=bool)  # the arm's own check follows, best first
                if arm
                else grasps_within_reach(grasps.hand_poses(), base_pose(x, y, yaw), self.client.robot)
            )
            order = physical_order(grasps, scores, observed_surface(request), support, reachable)
            if arm:
                feasible = self._takeable_from_best_stand(grasps, order, 1)
                order = feasible if len(feasible) else order
            return self.client.submit_grasps(grasps[order[:1]])
        if arm:  # only what the arm can take from here counts: the best of those
            feasible = self._takeable_from_best_stand(grasps, np.arange(len(grasps)), SUBMITTED)
            if len(feasible):
                grasps, scores = grasps[feasible], scores[feasible]
        return self.client.submit_grasps(choose_submission(grasps, scores))

    def place(self) -> bool:
        """Drive to a goal-room table and request placement."""
        with contextlib.suppress(ReachError):  # refused, the arm stays out: the first drive stows it or is refused
            self.client.stow_hand()
        room = self.rooms[self.task.goal_room]
        entered = 0
        for _ in range(self.config.place_tries):
            if entered == self.config.place_room_entries:
                break
            tables = [
                t
                for t in self.perception.map.objects("table")
                if self._inside(t.centroid, room) and t.key not in self.rejected
            ]
            if tables:
                table = min(tables, key=lambda t: np.linalg.norm(t.centroid[:2] - np.array(self._xy())))
                if self._go_near_table(table.points, room):
                    seen = self._close_look(table)
                    if seen is None:
                        self.rejected.add(table.key)
                        continue
                    if not self.segmenter.needs_ground_truth and not self._within(seen, self._place_distance()):
                        self._go_near_table(seen, room)  # the close look's table, not the far view's
                    placed = self._request_place()
                    if placed is not None:
                        return placed
                    self.rejected.add(table.key)  # the arm could not set it down there
                    continue
            self._enter(room, explore=entered)
            entered += 1
        return bool(self._request_place())

    def _request_place(self) -> bool | None:
        """The scored placement; None where the arm refused it before anything moved (physical rules:
        no spot on the table in its reach), so that another table or stand can be tried."""
        try:
            return self.client.request_place()
        except ReachError:
            return None

    def _place_distance(self) -> float:
        """How close (2-D) to the goal table to stop: the arm sets the object down for real under the
        physical rules, and reaches only so far."""
        if self.client.rules.physical and self.client.robot_kind != "free-hand":
            return min(self.config.place_distance, ARM_PLACE_DISTANCE)
        return self.config.place_distance

    # ----- perception -------------------------------------------------------------------------
    def _segmenter_for(self, client: Client) -> Segmenter:
        choice = self.segmenter_choice
        if isinstance(choice, Segmenter):
            return choice
        return shared_segmenter(choice or ("ground-truth" if client.segmentation_allowed else "learned"))

    def look_around(self, pans: tuple[float, ...], tilt: float) -> None:
        for pan in pans:
            self.client.look(pan, tilt)
            self._observe("head")

    def _look_around_room(self) -> None:
        self.look_around(self.config.room_pans, self.config.room_tilt)

    def _observe(self, camera: str) -> tuple[Frame, list[Detection]]:
        """Capture a frame, segment it once, and fuse what it shows into the object map."""
        frame = self.client.sensors(
            camera, segmentation=self.segmenter.needs_ground_truth and self.client.segmentation_allowed
        )
        if self.segmenter.needs_ground_truth and frame.segmentation is None:
            return frame, []
        detections = self.segmenter.detect(frame)
        self.perception.observe(frame, self.client.time(), detections)
        return frame, detections

    def _target(self, room, rejected_too: bool = False) -> ObservedObject | None:
        """The largest target-category object seen inside the target room (of those a close look
        did not reject, unless `rejected_too`)."""
        candidates = [
            o
            for o in self.perception.map.objects(self.task.target_category)
            if self._inside(o.centroid, room) and (rejected_too or o.key not in self.rejected)
        ]
        return max(candidates, key=lambda o: len(o.points)) if candidates else None

    def _last_resort(self, room) -> ObservedObject | None:
        """With the search over and no candidate left, the best one a close look rejected,
        approached again (a true target can score low from close up)."""
        target = self._target(room, rejected_too=True)
        if target is not None:
            self._approach(target)
        return target

    def _close_look(self, obj: ObservedObject, hidden_stands: bool = False) -> np.ndarray | None:
        """Does a close look from here see `obj`'s category again, near its cloud? The cloud it
        sees there (its dominant cluster), or None. With ground-truth masks (no false
        detections) `obj`'s own points, without a look; with a learned segmenter, the head looks
        straight at the object and its candidate detections of that category are tested. With
        `hidden_stands` (a target, not a table: a table's far cloud can hold stray points), when
        something nearer hides the object from here (`PcrgnConfig.hidden`) the look cannot tell
        and `obj`'s own points are returned."""
        if self.segmenter.needs_ground_truth:
            return obj.points
        self.client.look(*aim_head(self.client.base_pose(), obj.centroid, self.client.robot))
        frame, _ = self._observe("head")
        valid = np.isfinite(frame.depth)
        for detection in self.segmenter.candidates(frame, self.config.confirm_score):
            if detection.category == obj.category:
                cloud = masked_cloud(frame, detection.mask & valid)
                if len(cloud) and obj.tree.query(cloud)[0].min() < self.config.confirm_distance:
                    return cloud[dominant_cluster(cloud)] if len(cloud) >= 30 else cloud
        if not hidden_stands:
            return None
        in_frame, seen = visible_points(frame, obj.points)
        return obj.points if in_frame and seen < self.config.hidden * in_frame else None

    def _hand_views(self, centre: np.ndarray) -> HandViews:
        """Look at the target at `centre` with the hand camera from several sides (`HAND_VIEWS` of
        `search.viewpoints`, the far one included, reaching over it). Each view gives the target's
        cloud with normals oriented to that camera, and the points around it that are not the
        target (for the collision check)."""
        x, y, _ = self.client.base_pose()
        views = HandViews([], [], [], [], [])
        # a view needs no grasp's precision: the arm takes it within MoveIt's tolerances (the frame
        # carries the camera's true pose)
        move = self.client.move_hand if self.client.robot_kind == "free-hand" else self.client.set_eef_pose
        for pose in hand_view_poses(centre, (x, y)):
            try:
                move(pose)
            except ReachError:
                continue
            frame, detections = self._observe("hand")
            near = np.isfinite(frame.depth) & (frame.depth < HAND_RANGE)
            wanted = [d for d in detections if d.category == self.task.target_category]
            mask = np.logical_or.reduce([d.mask for d in wanted]) if wanted else np.zeros_like(near)
            views.sightings += self._sightings(frame, wanted, near, centre)
            cloud = masked_cloud(frame, near & mask)
            cloud = cloud[np.linalg.norm(cloud - centre, axis=1) < TARGET_RADIUS]
            if len(cloud) >= MIN_VIEW_POINTS:
                cloud = cloud[dominant_cluster(cloud)]
                views.points.append(cloud)
                views.normals.append(estimate_normals(cloud, viewpoint=frame.pose[:3, 3]))
                views.cameras.append(frame.pose)
            others = masked_cloud(frame, near & ~mask)
            views.scene.append(others[np.linalg.norm(others - centre, axis=1) < SCENE_RADIUS])
        return views

    def _views_from_second_stand(self, target: ObservedObject, first: HandViews) -> HandViews:
        """With the arm: drive to a second stand round the target (`_second_stand`) and add its hand
        views to `first`'s; the grasp is then taken from there. `first` alone where there is none."""
        stand = self._second_stand(target.centroid)
        if stand is None:
            return first
        try:
            self.client.move_to(*stand)
        except UnreachableGoal:
            return first
        self.stands.append(self.client.base_pose())
        self.client.look(*aim_head(self.client.base_pose(), target.centroid, self.client.robot))
        self._observe("head")  # the map's cloud of the target gains this side too
        more = self._hand_views(target.centroid)
        return HandViews(*(getattr(first, f.name) + getattr(more, f.name) for f in fields(HandViews)))

    def _takeable_from_best_stand(self, grasps: GraspSet, order: np.ndarray, wanted: int) -> np.ndarray:
        """`takeable` from whichever of the stands the views were taken from (`self.stands`) the arm
        can take the best-ranked grasp of `order`, the robot left standing there; from here alone
        where there was one stand, or the best grasp can be taken from here."""
        feasible = takeable(self.client, grasps, order, wanted)
        here = self.client.base_pose()
        others = [s for s in self.stands if np.hypot(s[0] - here[0], s[1] - here[1]) > SAME_STAND]
        if not others or (len(feasible) and feasible[0] == order[0]):
            return feasible

        def rank(found: np.ndarray) -> int:
            return int(np.flatnonzero(order == found[0])[0]) if len(found) else len(order)

        best, best_stand = feasible, here
        for stand in others:
            try:
                self.client.move_to(*stand)
            except UnreachableGoal:
                continue
            there = takeable(self.client, grasps, order, wanted)
            if rank(there) < rank(best):
                best, best_stand = there, self.client.base_pose()
        if best_stand != self.client.base_pose():
            self.client.move_to(*best_stand)
        return best

    def _second_stand(self, centre: np.ndarray) -> tuple[float, float, float] | None:
        """The free cell nearest by path within the arrival margins of `centre` whose bearing from it
        is at least `second_stand_turn` from the robot's now, facing it; None where there is none."""
        xs, ys = cell_centres(self.costmap)
        x, y = self._xy()
        bearing = np.arctan2(ys - centre[1], xs - centre[0])
        turned = np.abs(np.angle(np.exp(1j * (bearing - np.arctan2(y - centre[1], x - centre[0])))))
        radius = self.client.rules.search_radius
        for margin in (self.config.physical_margin, self.config.arrival_margin):
            accept = near_point(self.costmap, centre, radius - margin) & (turned >= self.config.second_stand_turn)
            goal = closest_pose(self.costmap, (x, y), accept)
            if goal is not None:
                return goal[0], goal[1], facing(goal, centre)
        return None

    def _sightings(
        self, frame: Frame, detections: list[Detection], valid: np.ndarray, centre: np.ndarray
    ) -> list[tuple[float, np.ndarray]]:
        """(score, centroid) of each detection whose cloud (pixels in `valid`) is centred within
        `PcrgnConfig.sighting_radius` of `centre`; none with ground-truth masks, which have no
        false detections to weigh."""
        if self.segmenter.needs_ground_truth:
            return []
        found = []
        for detection in detections:
            cloud = masked_cloud(frame, valid & detection.mask)
            if len(cloud):
                middle = cloud.mean(axis=0)
                if np.linalg.norm(middle - centre) < self.config.sighting_radius:
                    found.append((detection.score, middle))
        return found

    # ----- motion -----------------------------------------------------------------------------
    def _xy(self) -> tuple[float, float]:
        x, y, _ = self.client.base_pose()
        return (x, y)

    @staticmethod
    def _inside(point, room) -> bool:
        return room[0] <= point[0] <= room[2] and room[1] <= point[1] <= room[3]

    @staticmethod
    def _cells_inside(xs: np.ndarray, ys: np.ndarray, room) -> np.ndarray:
        """Which cost-map cells (centres `xs`, `ys`) lie strictly inside the room's rectangle."""
        return (xs > room[0]) & (xs < room[2]) & (ys > room[1]) & (ys < room[3])

    def _within(self, points: np.ndarray, distance: float) -> bool:
        """Whether the base stands within `distance` (2-D) of some of `points`."""
        return bool(np.linalg.norm(points[:, :2] - np.array(self._xy()), axis=1).min() < distance)

    def _approach(self, target: ObservedObject) -> bool:
        """Stop near the target, facing it, at the first of `_stand_rules` that some reachable cell meets."""
        radius = self.client.rules.search_radius
        for margin, clearance in self._stand_rules():
            pose = approach_pose(self.costmap, target.centroid, self._xy(), radius, margin, clearance)
            if pose is not None:
                self.client.move_to(*pose)
                self._observe("head")
                return True
        return False

    def _stand_rules(self) -> list[tuple[float, float]]:
        """(margin inside the search radius, clearance from obstacles) of the stands tried, in order:
        the physical margin where the arm must reach or grasps are executed, then the arrival
        margin; with the arm under the physical rules, both first with the folded arm kept out from
        under furniture (`arm_stand_clearance`)."""
        config = self.config
        margins = [config.arrival_margin]
        if self.client.rules.physical or self.client.robot_kind != "free-hand":
            margins.insert(0, config.physical_margin)
        rules = [(margin, 0.0) for margin in margins]
        if self.client.rules.physical and self.client.robot_kind != "free-hand":
            rules = [(margin, config.arm_stand_clearance) for margin in margins] + rules
        return rules

    def _enter(self, room, explore: int = 0) -> None:
        """Drive into a room (its most open reachable spot, or another on a retry) and look around."""
        xs, ys = cell_centres(self.costmap)
        inside = self._cells_inside(xs, ys, room)
        clearance = self.costmap.distance_field
        accept = inside & (clearance >= np.percentile(clearance[inside & ~self.costmap.inflated], 70 - 20 * explore))
        goal = closest_pose(self.costmap, self._xy(), accept)
        if goal is None:
            return
        centre = ((room[0] + room[2]) / 2, (room[1] + room[3]) / 2)
        self.client.move_to(goal[0], goal[1], facing(goal, centre))
        self._look_around_room()

    def _go_near_table(self, points: np.ndarray, room) -> bool:
        """Stop within `PcrgnConfig.place_distance` of a table's points. With a learned segmenter,
        inside the goal room: a learned table's cloud can carry stray points along a wall, and a
        stop beside them on the wall's other side was 2.5 m from the table (val episodes)."""
        xs, ys = cell_centres(self.costmap)
        gap, _ = cKDTree(points[::5, :2]).query(np.stack([xs.ravel(), ys.ravel()], axis=1))
        accept = gap.reshape(xs.shape) < self._place_distance()
        if not self.segmenter.needs_ground_truth:
            accept &= self._cells_inside(xs, ys, room)
        goal = closest_pose(self.costmap, self._xy(), accept)
        if goal is None:
            return False
        self.client.move_to(goal[0], goal[1], facing(goal, points.mean(axis=0)))
        return True
