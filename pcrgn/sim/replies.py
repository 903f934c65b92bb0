"""What the simulator's requests return and refuse with, apart from MuJoCo: the base motion carried
out (`Move`), where an object was put down (`Placement`), and the refusals of placement and
segmentation. Agents and the socket client import
them without the simulator; the arm's and the planner's refusals live beside their checks
(`robot.ReachError`, `planner.UnreachableGoal`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Move:
    """A base motion that was carried out."""

    path: np.ndarray
    """(K, 2) waypoints from the old to the new position."""
    length: float
    seconds: float


@dataclass(frozen=True)
class Placement:
    """Where an object was put down."""

    object_index: int
    furniture_index: int
    position: tuple[float, float, float]
    seconds: float


class PlacementError(ValueError):
    """A placement that cannot be done; the message says why."""


class SegmentationRefused(PermissionError):
    """Ground-truth segmentation was asked for in an episode that does not allow it."""
