"""Where PCRGN stands and looks: its head's look-around pans and tilts, how far inside the search
radius it stops, and the hand camera's close views of the target.

One module, because the data collectors must take their frames as the agent does: the segmenter's
views (`perception.learned.views`) and the grasp network's captures (`grasp.dataset.capture`)
read the same constants and build the same poses as `agents.pcrgn_agent.PcrgnAgent`, whose
tunable config (`PcrgnConfig`) takes its defaults from here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pcrgn.geometry.transforms import make_pose

ROOM_PANS = (0.0, 0.8, 1.6, 2.4, -0.8, -1.6, -2.4)
"""Head pans of a look around a room, in order (rad)."""
FURNITURE_PANS = (0.0, 0.7, -0.7)
"""Head pans of a look at furniture the search drove to (rad)."""
ROOM_TILT, FURNITURE_TILT = 0.45, 0.65
"""Head tilts of those looks (rad, positive looks down)."""
ARRIVAL_MARGIN = 0.3
"""How far inside the search radius the robot stops when approaching the target (m)."""
PHYSICAL_MARGIN = 0.55
"""Under physical rules, how far inside the search radius it stops, when it can: the arm must reach (m)."""

HAND_VIEWS = ((0.0, 0.28, 0.16), (1.0, 0.25, 0.16), (-1.0, 0.25, 0.16), (np.pi, 0.25, 0.12))
"""Hand-camera viewpoints around the target: (turn about it from the robot's side, rad; height
above it, m; distance out from it, m). The last looks back from beyond the target, at faces the
robot's side cannot see."""
HAND_RANGE = 1.0
"""A hand view keeps the points nearer than this to its camera (m)..."""
TARGET_RADIUS = 0.2
"""...takes as the target's those of its mask within this of the target's centre (m)..."""
MIN_VIEW_POINTS = 30
"""...keeping their dominant cluster when they are at least this many..."""
SCENE_RADIUS = 0.25
"""...and as the scene (for the grasp's collision check) the others within this of the centre (m)."""


def hand_view_pose(
    centre: np.ndarray,
    base_xy: Sequence[float],
    turn: float,
    height: float,
    distance: float,
    aim: np.ndarray | None = None,
) -> np.ndarray | None:
    """The hand's 4x4 world pose (gripper frame: x the camera's view) for one viewpoint around
    `centre`: `turn` about it from the side of the base at `base_xy`, `height` above it and
    `distance` out from it, looking at `aim` (the centre by default). None where the view is
    degenerate (the eye on the aim point, or straight above it)."""
    centre = np.asarray(centre)
    back = np.array([base_xy[0] - centre[0], base_xy[1] - centre[1]])
    back /= max(np.linalg.norm(back), 1e-9)
    c, s = np.cos(turn), np.sin(turn)
    side = np.array([c * back[0] - s * back[1], s * back[0] + c * back[1], 0.0])
    eye = centre + np.array([0.0, 0.0, height]) + distance * side
    approach = (centre if aim is None else np.asarray(aim)) - eye
    if np.linalg.norm(approach) < 1e-6:
        return None
    approach /= np.linalg.norm(approach)
    closing = np.cross(approach, [0.0, 0.0, 1.0])
    if np.linalg.norm(closing) < 1e-6:
        return None
    closing /= np.linalg.norm(closing)
    return make_pose(np.stack([approach, closing, np.cross(approach, closing)], axis=1), eye)


def hand_view_poses(centre: np.ndarray, base_xy: Sequence[float], turn_offset: float = 0.0) -> list[np.ndarray]:
    """The hand poses of `HAND_VIEWS` around `centre` from a base at `base_xy`, in order, each
    turned by `turn_offset` more about the target (0 for the agent's own); degenerate ones left out."""
    poses = [
        hand_view_pose(centre, base_xy, turn + turn_offset, height, distance) for turn, height, distance in HAND_VIEWS
    ]
    return [pose for pose in poses if pose is not None]
