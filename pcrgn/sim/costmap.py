"""2-D occupancy grid of the house, as the challenge gives it to the agent (pure numpy/scipy).

Grid layout: cell ``(row, col)`` covers ``x in [ox + col*res, ox + (col+1)*res)`` and
``y in [oy + row*res, oy + (row+1)*res)`` where ``(ox, oy)`` is `CostMap.origin`; its centre is
``(ox + (col+0.5)*res, oy + (row+0.5)*res)``. Rows index y, columns index x.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import ndimage

MAX_RESOLUTION = 0.05


@dataclass(frozen=True)
class Footprint:
    """An obstacle's 2-D footprint: a rectangle of full ``size`` (sx, sy) at ``center``, turned by ``yaw``."""

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        center = _finite_pair(self.center, "Footprint.center")
        size = _finite_pair(self.size, "Footprint.size")
        if size[0] <= 0 or size[1] <= 0:
            raise ValueError(f"Footprint.size must be positive, got {self.size!r}")
        if not _is_finite_number(self.yaw):
            raise ValueError(f"Footprint.yaw must be a finite number, got {self.yaw!r}")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "yaw", float(self.yaw))


@dataclass(frozen=True, eq=False)
class CostMap:
    """Occupancy grid plus its robot-radius inflation.

    ``occupied`` marks obstacle cells (not inflated). ``inflated`` marks cells where the robot
    centre cannot be: within ``robot_radius`` of an occupied cell centre, or so close to the map
    edge that the robot disc would leave the house. Compared by identity (it holds arrays).
    """

    occupied: np.ndarray
    inflated: np.ndarray
    resolution: float
    origin: tuple[float, float]
    robot_radius: float

    def __post_init__(self) -> None:
        occupied, inflated = np.asarray(self.occupied), np.asarray(self.inflated)
        if occupied.ndim != 2 or occupied.dtype != bool or inflated.dtype != bool:
            raise ValueError("occupied and inflated must be 2-D boolean arrays")
        if occupied.shape != inflated.shape:
            raise ValueError(f"occupied {occupied.shape} and inflated {inflated.shape} shapes differ")
        _check_resolution(self.resolution)
        _finite_pair(self.origin, "origin")
        if not _is_finite_number(self.robot_radius) or self.robot_radius < 0:
            raise ValueError(f"robot_radius must be a finite number >= 0, got {self.robot_radius!r}")

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the grid."""
        return self.occupied.shape

    def world_to_cell(self, xy: np.ndarray | Sequence[float]) -> tuple[int, int] | tuple[np.ndarray, np.ndarray]:
        """(row, col) of the cell containing ``xy`` (a point, or (N, 2) points -> index arrays).

        Indices are not clipped: points outside the map give out-of-range indices (see `in_bounds`).
        """
        points = np.asarray(xy, dtype=np.float64)
        if points.shape[-1:] != (2,) or points.ndim > 2:
            raise ValueError(f"xy must be a 2-vector or an (N, 2) array, got shape {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError(f"xy must be finite, got {xy!r}")
        cols = np.floor((points[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        rows = np.floor((points[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        if points.ndim == 1:
            return int(rows), int(cols)
        return rows, cols

    def cell_to_world(
        self, row: int | np.ndarray, col: int | np.ndarray
    ) -> tuple[float, float] | tuple[np.ndarray, np.ndarray]:
        """World (x, y) of a cell centre (scalars, or index arrays -> coordinate arrays)."""
        x = self.origin[0] + (np.asarray(col, dtype=np.float64) + 0.5) * self.resolution
        y = self.origin[1] + (np.asarray(row, dtype=np.float64) + 0.5) * self.resolution
        if x.ndim == 0 and y.ndim == 0:
            return float(x), float(y)
        return x, y

    def in_bounds(self, xy: np.ndarray | Sequence[float]) -> bool:
        """Whether the point lies inside the grid."""
        row, col = self.world_to_cell(_point(xy))
        height, width = self.shape
        return 0 <= row < height and 0 <= col < width

    def is_free(self, xy: np.ndarray | Sequence[float]) -> bool:
        """Whether the robot centre may be at ``xy``: in bounds and not inflated."""
        if not self.in_bounds(xy):
            return False
        row, col = self.world_to_cell(_point(xy))
        return not bool(self.inflated[row, col])

    @cached_property
    def distance_field(self) -> np.ndarray:
        """(H, W) distance in metres from each cell centre to the nearest occupied cell centre (inf if none)."""
        return _distance_to_occupied(self.occupied, self.resolution)

    def clearance(self, xy: np.ndarray | Sequence[float]) -> float:
        """Distance (m) from the cell containing ``xy`` to the nearest occupied cell; 0 outside the map."""
        if not self.in_bounds(xy):
            return 0.0
        row, col = self.world_to_cell(_point(xy))
        return float(self.distance_field[row, col])


def build_costmap(
    bounds: tuple[float, float, float, float],
    footprints: Sequence[Footprint],
    resolution: float = MAX_RESOLUTION,
    robot_radius: float = 0.3,
) -> CostMap:
    """Rasterise obstacle footprints over ``bounds = (xmin, ymin, xmax, ymax)`` and inflate by ``robot_radius``.

    A cell is occupied when its centre lies inside a footprint. Each footprint side is first
    widened to at least one cell's extent in its direction (``res * (|cos| + |sin|)``), which is
    what makes any footprint cover at least one cell and any wall, even a thin or diagonal one,
    a 4-connected barrier that nothing can slip through diagonally. A cell is inflated when its
    centre is within ``robot_radius`` of an occupied cell centre or of the map edge.
    """
    if len(bounds) != 4 or not all(_is_finite_number(b) for b in bounds):
        raise ValueError(f"bounds must be four finite numbers (xmin, ymin, xmax, ymax), got {bounds!r}")
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    if xmax <= xmin or ymax <= ymin:
        raise ValueError(f"bounds must have xmax > xmin and ymax > ymin, got {bounds!r}")
    resolution = _check_resolution(resolution)
    if not _is_finite_number(robot_radius) or robot_radius < 0:
        raise ValueError(f"robot_radius must be a finite number >= 0, got {robot_radius!r}")
    for index, footprint in enumerate(footprints):
        if not isinstance(footprint, Footprint):
            raise ValueError(f"footprints[{index}] must be a Footprint, got {type(footprint).__name__}")

    width = _cell_count(xmax - xmin, resolution)
    height = _cell_count(ymax - ymin, resolution)
    occupied = np.zeros((height, width), dtype=bool)
    for footprint in footprints:
        _rasterise(occupied, footprint, (xmin, ymin), resolution)

    eps = 1e-9 * max(1.0, robot_radius)
    inflated = _distance_to_occupied(occupied, resolution) <= robot_radius + eps
    xs = xmin + (np.arange(width) + 0.5) * resolution
    ys = ymin + (np.arange(height) + 0.5) * resolution
    edge_x = np.minimum(xs - xmin, xmax - xs)
    edge_y = np.minimum(ys - ymin, ymax - ys)
    inflated |= np.minimum(edge_y[:, None], edge_x[None, :]) < robot_radius - eps

    occupied.flags.writeable = False
    inflated.flags.writeable = False
    return CostMap(occupied, inflated, resolution, (xmin, ymin), float(robot_radius))


def _rasterise(grid: np.ndarray, footprint: Footprint, origin: tuple[float, float], resolution: float) -> None:
    """Mark, in place, every cell whose centre is inside the (minimum-width widened) footprint."""
    c, s = math.cos(footprint.yaw), math.sin(footprint.yaw)
    cell_extent = resolution * (abs(c) + abs(s))  # a cell's width along either rectangle axis
    eps = 1e-9 * resolution
    half_x = max(footprint.size[0], cell_extent) / 2.0 + eps
    half_y = max(footprint.size[1], cell_extent) / 2.0 + eps
    reach_x = abs(c) * half_x + abs(s) * half_y
    reach_y = abs(s) * half_x + abs(c) * half_y
    cx, cy = footprint.center
    height, width = grid.shape
    col0 = max(0, math.floor((cx - reach_x - origin[0]) / resolution))
    col1 = min(width, math.ceil((cx + reach_x - origin[0]) / resolution))
    row0 = max(0, math.floor((cy - reach_y - origin[1]) / resolution))
    row1 = min(height, math.ceil((cy + reach_y - origin[1]) / resolution))
    if col0 >= col1 or row0 >= row1:
        return
    dx = origin[0] + (np.arange(col0, col1) + 0.5) * resolution - cx
    dy = origin[1] + (np.arange(row0, row1) + 0.5) * resolution - cy
    local_x = c * dx[None, :] + s * dy[:, None]
    local_y = -s * dx[None, :] + c * dy[:, None]
    grid[row0:row1, col0:col1] |= (np.abs(local_x) <= half_x) & (np.abs(local_y) <= half_y)


def _distance_to_occupied(occupied: np.ndarray, resolution: float) -> np.ndarray:
    if not occupied.any():
        return np.full(occupied.shape, np.inf)
    return ndimage.distance_transform_edt(~occupied, sampling=resolution)


def _cell_count(length: float, resolution: float) -> int:
    """Cells needed to cover ``length``, not adding a sliver cell for floating-point noise."""
    return max(1, math.ceil(length / resolution - 1e-9))


def _check_resolution(resolution: float) -> float:
    if not _is_finite_number(resolution) or not 0 < resolution <= MAX_RESOLUTION:
        raise ValueError(f"resolution must be in (0, {MAX_RESOLUTION}] metres per cell, got {resolution!r}")
    return float(resolution)


def _is_finite_number(value: object) -> bool:
    return (
        isinstance(value, (int, float, np.integer, np.floating))
        and not isinstance(value, bool)
        and math.isfinite(value)
    )


def _finite_pair(value: object, name: str) -> tuple[float, float]:
    try:
        pair = tuple(value)  # type: ignore[arg-type]
    except TypeError:
        raise ValueError(f"{name} must be a pair of finite numbers, got {value!r}") from None
    if len(pair) != 2 or not all(_is_finite_number(v) for v in pair):
        raise ValueError(f"{name} must be a pair of finite numbers, got {value!r}")
    return float(pair[0]), float(pair[1])


def _point(xy: np.ndarray | Sequence[float]) -> np.ndarray:
    point = np.asarray(xy, dtype=np.float64)
    if point.shape != (2,):
        raise ValueError(f"xy must be a single (x, y) point, got shape {point.shape}")
    return point
