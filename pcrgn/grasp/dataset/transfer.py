"""Object labels onto a piece: transferred by pose to the observed points, and the scene's collisions.

Transfer: an observed world point p of instance (category, seed) at pose (R, t) maps to the
instance's frame, q = R^T (p - t), then to its prototype's, scale * q (`sharing.py`). Its label
is that of the prototype's nearest label point, if the point lies within `tolerance` of the
prototype's dense surface (else index -1: mask bleed, or a part the scaling maps badly). Under the
identity scale and the true pose a model point gets its own label point's label exactly.

Scene collisions: the grid grasps of the object's label points, placed on the instance (label
point / scale, the grid's rotation turned by R, the labelled width) and tested against the scene
around it (the other objects' models and the furniture and walls near it, as points) by the
benchmark's collision detector, `collision_free`. They are evaluated for the grasps that score
above 0 on the object (a grasp scoring 0 is no positive label, whatever the scene) and set True
(colliding) elsewhere, like the object's own colliding grasps.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.geometry.grasp_quality import ObjectModelPoints, collision_free
from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.labels.cull import _reach
from pcrgn.grasp.labels.grid import GraspGrid
from pcrgn.grasp.labels.score import ObjectLabels, _NearCollisionPoints
from pcrgn.grasp.labels.sharing import Assignment

TOLERANCE = 0.005
"""m: an observed point farther than this from the (scaled) model surface gets no label."""
SCENE_MARGIN = 0.12
"""m: scene geometry within the object's radius plus this can touch a gripper at its points."""
SCENE_SPACING = 0.003
"""m: point spacing of the scene's sampled surfaces (the detector voxelises them at 1 cm)."""


@dataclass(frozen=True, eq=False)
class LabelledModel:
    """A prototype's labels with its dense model, for transfers."""

    labels: ObjectLabels
    model_points: np.ndarray
    """(M, 3) the prototype's dense model points (its frame)."""
    grid: GraspGrid

    @cached_property
    def model_tree(self) -> cKDTree:
        return cKDTree(self.model_points)

    @cached_property
    def label_tree(self) -> cKDTree:
        return cKDTree(self.labels.points)


@dataclass(frozen=True)
class Transfer:
    """Per observed point: its label point (-1: none), and how far it is from the surface and it."""

    index: np.ndarray
    surface_distance: np.ndarray
    label_distance: np.ndarray


def to_prototype(points: np.ndarray, rotation: np.ndarray, position: np.ndarray, scale) -> np.ndarray:
    """World points of the instance at (rotation, position) in its prototype's frame."""
    return ((np.asarray(points, dtype=float) - position) @ rotation) * np.asarray(scale)


def transfer(
    points: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    assignment: Assignment,
    model: LabelledModel,
    tolerance: float = TOLERANCE,
) -> Transfer:
    """The label point of each observed world point (see the module docstring)."""
    if len(points) == 0:
        return Transfer(np.zeros(0, dtype=np.int32), np.zeros(0), np.zeros(0))
    local = to_prototype(points, rotation, position, assignment.scale)
    surface, _ = model.model_tree.query(local)
    distance, index = model.label_tree.query(local)
    index = np.where(surface <= tolerance, index, -1).astype(np.int32)
    return Transfer(index, surface, distance)


def placed_grasps(
    model: LabelledModel,
    assignment: Assignment,
    rotation: np.ndarray,
    position: np.ndarray,
    point: np.ndarray,
    view: np.ndarray,
    angle: np.ndarray,
    depth: np.ndarray,
) -> GraspSet:
    """Grid grasps (label point, view, angle, depth) of the prototype placed on the instance in the world."""
    labels, grid = model.labels, model.grid
    local = labels.points[point] / np.asarray(assignment.scale)
    rotations = np.einsum("ij,njk->nik", rotation, grid.rotations[view, angle])
    return GraspSet.from_poses(
        rotations,
        local @ rotation.T + position,
        labels.width[point, view, angle, depth],
        grid.depths[depth],
        heights=grid.settings.height,
    )


def _box_surface(
    centre, half, rotation: np.ndarray, origin, spacing: float, near: tuple[np.ndarray, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Points and outward normals on the faces of a box (centre, half sizes in a frame at (rotation, origin)).

    `near` = (world point, radius) keeps only the grid points within the radius's cube around the
    point: the same points a full sampling cropped to that ball keeps, without sampling whole walls.
    """
    points, normals = [], []
    centre, half = np.asarray(centre, dtype=float), np.asarray(half, dtype=float)
    local = None if near is None else rotation.T @ (np.asarray(near[0], dtype=float) - origin) - centre
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        u, v = (np.linspace(-half[k], half[k], max(2, int(2 * half[k] / spacing) + 1)) for k in others)
        if local is not None:
            u = u[np.abs(u - local[others[0]]) <= near[1]]
            v = v[np.abs(v - local[others[1]]) <= near[1]]
        uu, vv = (a.ravel() for a in np.meshgrid(u, v, indexing="ij"))
        for sign in (-1.0, 1.0):
            if local is not None and (len(uu) == 0 or abs(sign * half[axis] - local[axis]) > near[1]):
                continue
            face = np.zeros((len(uu), 3))
            face[:, others[0]], face[:, others[1]], face[:, axis] = uu, vv, sign * half[axis]
            normal = np.zeros(3)
            normal[axis] = sign
            points.append(face + centre)
            normals.append(np.tile(normal, (len(face), 1)))
    if not points:
        return np.zeros((0, 3)), np.zeros((0, 3))
    points, normals = np.concatenate(points), np.concatenate(normals)
    return points @ rotation.T + origin, normals @ rotation.T


def scene_model(world, target: int, spacing: float = SCENE_SPACING) -> ObjectModelPoints | None:
    """The scene around object `target` as points: the other objects' models at their settled poses,
    and the furniture and wall boxes, kept within the target's radius plus SCENE_MARGIN."""
    from pcrgn.geometry.transforms import rotation_z
    from pcrgn.sim.house.spec import WALL_HEIGHT

    house, scene = world.house, world.scene
    centre = world.object_position(target)
    radius = float(np.linalg.norm(scene.object_models[target].extents) / 2) + SCENE_MARGIN
    points, normals = [], []
    for k, model in enumerate(scene.object_models):
        position, rotation = scene.object_pose(k)
        if k == target or np.linalg.norm(position - centre) > radius + np.linalg.norm(model.extents) / 2:
            continue
        p, n = model.surface_points(spacing)
        points.append(p @ rotation.T + position)
        normals.append(n @ rotation.T)
    for piece in house.furniture:
        rotation, origin = rotation_z(piece.yaw), np.array([*piece.position, 0.0])
        for box in piece.model.boxes:
            world_centre = rotation @ np.asarray(box.center) + origin
            if np.linalg.norm(world_centre - centre) > radius + np.linalg.norm(box.half_size):
                continue
            p, n = _box_surface(box.center, box.half_size, rotation, origin, spacing, (centre, radius))
            points.append(p)
            normals.append(n)
    for wall in house.walls:
        wall_centre = np.array([*wall.center, WALL_HEIGHT / 2])
        half = np.array([wall.size[0] / 2, wall.size[1] / 2, WALL_HEIGHT / 2])
        if np.linalg.norm(wall_centre - centre) > radius + np.linalg.norm(half):
            continue
        p, n = _box_surface(wall_centre, half, np.eye(3), np.zeros(3), spacing, (centre, radius))
        points.append(p)
        normals.append(n)
    if not points:
        return None
    points, normals = np.concatenate(points), np.concatenate(normals)
    near = np.linalg.norm(points - centre, axis=1) <= radius
    return ObjectModelPoints(points[near], normals[near]) if near.any() else None


def scene_collision(
    model: LabelledModel,
    assignment: Assignment,
    rotation: np.ndarray,
    position: np.ndarray,
    scene: ObjectModelPoints | None,
) -> np.ndarray:
    """(P, V, A, D) bool: the grid grasp collides with the scene (True where not evaluated: score 0)."""
    labels, grid = model.labels, model.grid
    gripper = grid.settings.gripper
    out = np.ones(labels.score.shape, dtype=bool)
    positive = labels.score > 0
    if scene is None:
        out[positive] = False
        return out
    points = scene.collision_points(gripper.voxel_size)
    tree = cKDTree(points)
    whole, _ = _reach(grid)
    for i in range(len(labels.points)):
        view, angle, depth = np.nonzero(positive[i])
        if len(view) == 0:
            continue
        point = np.full(len(view), i)
        grasps = placed_grasps(model, assignment, rotation, position, point, view, angle, depth)
        near = points[tree.query_ball_point(grasps.translations[0], whole)]
        if len(near) == 0:
            out[i, view, angle, depth] = False
            continue
        free = collision_free(grasps, _NearCollisionPoints(near, gripper.voxel_size), gripper)
        out[i, view, angle, depth] = ~free
    return out
