"""What PCRGN sees of a target before it grasps: its approach, a head view, and the close hand views.

The collector is privileged (it reads the target's true centre, as the oracle does) but moves
and looks as `pcrgn.agents.pcrgn_agent.PcrgnAgent` does once the target is found: from the
episode's start pose it drives to `approach_pose` (the reachable pose with the shortest path
inside the search radius less the agent's margin, facing the target), looks at the target with
the head camera, then takes the agent's hand-camera viewpoints (`viewpoints.hand_view_poses`)
around it, skipping those the arm cannot reach. From each hand view it keeps what the agent
keeps: the target's masked points within `HAND_RANGE` of the camera and `TARGET_RADIUS` of the
centre, their dominant cluster, normals oriented to that camera, and the other points within
`SCENE_RADIUS` of the centre (the scene the detector checks collisions against). The head
view's target and scene points are kept beside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcrgn.geometry.frame import Frame
from pcrgn.grasp.normals import estimate_normals
from pcrgn.perception.clouds import masked_cloud
from pcrgn.perception.clustering import dominant_cluster
from pcrgn.search.viewpoints import (
    ARRIVAL_MARGIN,
    HAND_RANGE,
    MIN_VIEW_POINTS,
    PHYSICAL_MARGIN,
    SCENE_RADIUS,
    TARGET_RADIUS,
    hand_view_poses,
)
from pcrgn.sim.robot import aim_head


@dataclass
class Capture:
    """One piece's frames and clouds (world frame)."""

    frames: list[Frame]
    """The head frame first, then the hand frames that were reachable."""
    target: np.ndarray
    """(N, 3) fused hand-view target points (the head view's where no hand view saw it)."""
    normals: np.ndarray
    """(N, 3) their normals, oriented to the camera that saw each."""
    target_frame: np.ndarray
    """(N,) index into `frames` of the frame each target point comes from."""
    scene: np.ndarray
    """(M, 3) non-target points within SCENE_RADIUS of the centre, from the hand views."""
    head_target: np.ndarray
    head_scene: np.ndarray
    base: tuple[float, float, float]
    margin: float


def _target_mask(frame: Frame, instance_id: int) -> np.ndarray:
    return frame.segmentation == instance_id


@dataclass(frozen=True)
class Approach:
    """How one piece is taken: the episode (start pose), the stopping margin, the hand views' turn."""

    episode_seed: int
    margin: float
    pose: tuple[float, float, float]
    turn_offset: float = 0.0


def _approach(world, object_index: int, episode_seed: int, margin: float) -> Approach | None:
    """The pose PCRGN stops at from episode `episode_seed`'s start (a margin leaving no reachable
    pose falls back to ARRIVAL_MARGIN, as the agent under physical rules); None if none."""
    from pcrgn.search.rspc import approach_pose
    from pcrgn.sim.maps import SEARCH_RADIUS

    world.reset(world.house.seed, episode_seed, allow_segmentation=True)
    centre = world.object_position(object_index)
    x, y, _ = world.base
    pose = approach_pose(world.cost_map(), centre, (x, y), SEARCH_RADIUS, margin)
    if pose is None and margin != ARRIVAL_MARGIN:
        margin = ARRIVAL_MARGIN
        pose = approach_pose(world.cost_map(), centre, (x, y), SEARCH_RADIUS, margin)
    return None if pose is None else Approach(episode_seed, margin, tuple(float(v) for v in pose))


def plan_approaches(world, object_index: int, count: int, tries: int = 4, apart: float = 0.25) -> list[Approach]:
    """`count` approaches to an object, as different as the house allows, deterministically.

    Episode seeds 0..count * tries - 1 are tried (even ones stop ARRIVAL_MARGIN inside the search
    radius, odd ones PHYSICAL_MARGIN), and their stopping poses picked farthest-first, keeping
    only poses at least `apart` from those already picked: starts often lead to one same pose.
    When the house offers fewer distinct poses, the others repeat them with the hand views turned
    by a further pi / 4 each, so no two pieces are the same views."""
    found = [
        _approach(world, object_index, seed, ARRIVAL_MARGIN if seed % 2 == 0 else PHYSICAL_MARGIN)
        for seed in range(count * tries)
    ]
    found = [a for a in found if a is not None]
    if not found:
        return []
    xy = np.array([a.pose[:2] for a in found])
    chosen = [0]
    gap = np.linalg.norm(xy - xy[0], axis=1)
    while len(chosen) < count and gap.max() >= apart:
        k = int(np.argmax(gap))
        chosen.append(k)
        gap = np.minimum(gap, np.linalg.norm(xy - xy[k], axis=1))
    plan = [found[k] for k in chosen]
    for repeat in range(count - len(plan)):
        base = plan[repeat % len(chosen)]
        plan.append(Approach(base.episode_seed, base.margin, base.pose, (1 + repeat // len(chosen)) * np.pi / 4))
    return plan


def capture_piece(world, object_index: int, approach: Approach) -> Capture | None:
    """Start episode `approach.episode_seed`, drive to `approach.pose` as PCRGN does and take its
    views of object `object_index`; None when the drive fails."""
    from pcrgn.sim.planner import UnreachableGoal
    from pcrgn.sim.robot import ReachError

    world.reset(world.house.seed, approach.episode_seed, allow_segmentation=True)
    centre = world.object_position(object_index)
    instance = world.house.object_instance_id(object_index)
    margin, pose = approach.margin, approach.pose
    try:
        world.move_to(*pose)
    except UnreachableGoal:
        return None
    world.look(*aim_head(world.base, centre, world.config.robot))
    head = world.sensors("head", segmentation=True)
    mask = _target_mask(head, instance)
    head_target = masked_cloud(head, mask)
    head_target = head_target[np.linalg.norm(head_target - centre, axis=1) < TARGET_RADIUS]
    if len(head_target) >= MIN_VIEW_POINTS:
        head_target = head_target[dominant_cluster(head_target)]
    others = masked_cloud(head, ~mask)
    head_scene = others[np.linalg.norm(others - centre, axis=1) < SCENE_RADIUS]
    frames, points, normals, owner, scene = [head], [], [], [], []
    for hand in hand_view_poses(centre, world.base[:2], approach.turn_offset):
        try:
            world.move_hand(hand)
        except ReachError:
            continue
        frame = world.sensors("hand", segmentation=True)
        frames.append(frame)
        near = np.isfinite(frame.depth) & (frame.depth < HAND_RANGE)
        mask = _target_mask(frame, instance)
        cloud = masked_cloud(frame, near & mask)
        cloud = cloud[np.linalg.norm(cloud - centre, axis=1) < TARGET_RADIUS]
        if len(cloud) >= MIN_VIEW_POINTS:
            cloud = cloud[dominant_cluster(cloud)]
            points.append(cloud)
            normals.append(estimate_normals(cloud, viewpoint=frame.pose[:3, 3]))
            owner.append(np.full(len(cloud), len(frames) - 1, dtype=np.int8))
        rest = masked_cloud(frame, near & ~mask)
        scene.append(rest[np.linalg.norm(rest - centre, axis=1) < SCENE_RADIUS])
    if not points and len(head_target):  # as the agent: the head's cloud when no close view saw it
        points = [head_target]
        normals = [estimate_normals(head_target, viewpoint=head.pose[:3, 3])]
        owner = [np.zeros(len(head_target), dtype=np.int8)]
    empty = np.zeros((0, 3))
    return Capture(
        frames=frames,
        target=np.concatenate(points) if points else empty,
        normals=np.concatenate(normals) if normals else empty,
        target_frame=np.concatenate(owner) if owner else np.zeros(0, dtype=np.int8),
        scene=np.concatenate(scene) if scene else empty,
        head_target=head_target,
        head_scene=head_scene,
        base=world.base,
        margin=margin,
    )
