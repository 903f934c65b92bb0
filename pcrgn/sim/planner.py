"""The path planner the challenge provides: shortest collision-free path on the inflated cost map.

Search is over 8-connected free cells (diagonal steps cost sqrt 2 and may not cut the corner of
an inflated cell), run as Dijkstra in C through `scipy.sparse.csgraph` (faster than a CPython
A*), then smoothed by greedy line-of-sight shortcutting. Pure numpy/scipy.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from pcrgn.sim.costmap import CostMap


class UnreachableGoal(ValueError):
    """The planner cannot produce a path; the message says why."""


_GRAPHS: weakref.WeakKeyDictionary[CostMap, sparse.csr_matrix] = weakref.WeakKeyDictionary()
_LABELS: weakref.WeakKeyDictionary[CostMap, np.ndarray] = weakref.WeakKeyDictionary()


def plan_path(costmap: CostMap, start_xy: Sequence[float], goal_xy: Sequence[float]) -> np.ndarray:
    """(K, 2) world waypoints from ``start_xy`` to ``goal_xy`` (first/last exactly those points), K >= 2.

    Every segment is collision-free on the inflated grid: it only crosses free cells (exact traversal).
    Raises `UnreachableGoal` when either end is not free or no path joins them.
    """
    start = _finite_point(start_xy, "start_xy")
    goal = _finite_point(goal_xy, "goal_xy")
    start_cell = _free_start_cell(costmap, start)
    if not costmap.in_bounds(goal):
        raise UnreachableGoal(f"goal {_fmt(goal)} is outside the map")
    if not costmap.is_free(goal):
        raise UnreachableGoal(f"goal {_fmt(goal)} is in an obstacle (inflated cost map)")
    goal_cell = costmap.world_to_cell(goal)
    labels = _labels(costmap)
    if labels[start_cell] != labels[goal_cell]:
        raise UnreachableGoal(f"no collision-free path from {_fmt(start)} to {_fmt(goal)}")
    if start_cell == goal_cell:
        return np.array([start, goal])

    width = costmap.shape[1]
    source = start_cell[0] * width + start_cell[1]
    target = goal_cell[0] * width + goal_cell[1]
    _, predecessors = csgraph.dijkstra(_graph(costmap), directed=False, indices=source, return_predecessors=True)
    nodes = [target]
    while nodes[-1] != source:
        nodes.append(int(predecessors[nodes[-1]]))
    rows, cols = np.divmod(np.array(nodes[::-1]), width)
    centres = np.stack(costmap.cell_to_world(rows, cols), axis=1)
    raw = np.vstack([start, centres, goal])
    return _shortcut(costmap, raw)


def path_distances(costmap: CostMap, start_xy: Sequence[float]) -> np.ndarray:
    """(H, W) grid path length (m) from the start's cell to every cell; inf where unreachable.

    Eight-connected moves without corner cutting, so it slightly overestimates the smoothed
    path that `plan_path` returns; use it to choose among goals, then plan to the chosen one.
    """
    start = _finite_point(start_xy, "start_xy")
    row, col = _free_start_cell(costmap, start)
    width = costmap.shape[1]
    distances = csgraph.dijkstra(_graph(costmap), directed=False, indices=row * width + col)
    return distances.reshape(costmap.shape) * costmap.resolution


def path_length(path: np.ndarray) -> float:
    """Total Euclidean length of a (K, 2) polyline."""
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 2:
        raise ValueError(f"path must have shape (K, 2), got {path.shape}")
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def reachable_mask(costmap: CostMap, start_xy: Sequence[float]) -> np.ndarray:
    """(H, W) bool: free cells joined to the start's cell by 8-connected moves without corner cutting.

    Diagonal moves are allowed only when both side cells are free, so this equals the
    4-connected component of the free space containing the start.
    """
    start = _finite_point(start_xy, "start_xy")
    start_cell = _free_start_cell(costmap, start)
    labels = _labels(costmap)
    return labels == labels[start_cell]


def nearest_reachable(
    costmap: CostMap, reachable: np.ndarray, target_xy: Sequence[float], max_distance: float
) -> tuple[float, float] | None:
    """Centre of the reachable cell nearest to ``target_xy`` within ``max_distance`` (2-D), or None."""
    target = _finite_point(target_xy, "target_xy")
    if (
        not isinstance(max_distance, (int, float, np.integer, np.floating))
        or not math.isfinite(max_distance)
        or max_distance < 0
    ):
        raise ValueError(f"max_distance must be a finite number >= 0, got {max_distance!r}")
    reachable = np.asarray(reachable)
    if reachable.shape != costmap.shape or reachable.dtype != bool:
        raise ValueError(
            f"reachable must be a boolean array of shape {costmap.shape}, got {reachable.dtype} {reachable.shape}"
        )
    height, width = costmap.shape
    res, (ox, oy) = costmap.resolution, costmap.origin
    col0 = max(0, math.floor((target[0] - max_distance - ox) / res))
    col1 = min(width, math.floor((target[0] + max_distance - ox) / res) + 1)
    row0 = max(0, math.floor((target[1] - max_distance - oy) / res))
    row1 = min(height, math.floor((target[1] + max_distance - oy) / res) + 1)
    if col0 >= col1 or row0 >= row1:
        return None
    xs, ys = costmap.cell_to_world(np.arange(row0, row1), np.arange(col0, col1))
    dist = np.hypot(xs[None, :] - target[0], ys[:, None] - target[1])
    candidates = reachable[row0:row1, col0:col1] & ~costmap.inflated[row0:row1, col0:col1]
    dist = np.where(candidates & (dist <= max_distance), dist, np.inf)
    best = int(np.argmin(dist))
    row, col = divmod(best, col1 - col0)
    if not math.isfinite(dist[row, col]):
        return None
    return float(xs[col]), float(ys[row])


def _free_start_cell(costmap: CostMap, start: np.ndarray) -> tuple[int, int]:
    if not costmap.in_bounds(start):
        raise UnreachableGoal(f"start {_fmt(start)} is not free (outside the map)")
    if not costmap.is_free(start):
        raise UnreachableGoal(f"start {_fmt(start)} is not free (in an obstacle on the inflated cost map)")
    return costmap.world_to_cell(start)


def _labels(costmap: CostMap) -> np.ndarray:
    """4-connected component labels of the free cells (0 on inflated cells), cached per cost map."""
    labels = _LABELS.get(costmap)
    if labels is None:
        labels, _ = ndimage.label(~costmap.inflated)
        _LABELS[costmap] = labels
    return labels


def _graph(costmap: CostMap) -> sparse.csr_matrix:
    """Undirected 8-connected grid graph over free cells, no corner cutting; cached per cost map."""
    graph = _GRAPHS.get(costmap)
    if graph is not None:
        return graph
    free = ~costmap.inflated
    height, width = free.shape
    index = np.arange(height * width).reshape(height, width)
    sources, targets, weights = [], [], []

    def add(mask: np.ndarray, a: np.ndarray, b: np.ndarray, cost: float) -> None:
        sources.append(a[mask])
        targets.append(b[mask])
        weights.append(np.full(int(mask.sum()), cost))

    add(free[:, :-1] & free[:, 1:], index[:, :-1], index[:, 1:], 1.0)  # right
    add(free[:-1, :] & free[1:, :], index[:-1, :], index[1:, :], 1.0)  # up
    square = free[:-1, :-1] & free[:-1, 1:] & free[1:, :-1] & free[1:, 1:]  # all four cells of a 2x2 block
    add(square, index[:-1, :-1], index[1:, 1:], math.sqrt(2.0))  # up-right
    add(square, index[:-1, 1:], index[1:, :-1], math.sqrt(2.0))  # up-left
    graph = sparse.csr_matrix(
        (np.concatenate(weights), (np.concatenate(sources), np.concatenate(targets))),
        shape=(height * width, height * width),
    )
    _GRAPHS[costmap] = graph
    return graph


def _shortcut(costmap: CostMap, raw: np.ndarray) -> np.ndarray:
    """Greedy string pulling: from each kept waypoint jump to the farthest later one in line of sight."""
    kept = [0]
    while kept[-1] < len(raw) - 1:
        i = kept[-1]
        visible = _segments_free(costmap, raw[i], raw[i + 1 :])
        later = np.flatnonzero(visible)
        kept.append(i + 1 + int(later[-1]) if later.size else i + 1)  # raw neighbours are always visible
    return raw[kept].copy()


def _segments_free(costmap: CostMap, origin: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(M,) bool: whether each segment origin->ends[m] lies entirely on free cells.

    A coarse pass (a sample every 2 cells) first rejects most blocked segments cheaply: any sample
    on an inflated cell proves a segment blocked. The survivors get the exact cell traversal.
    """
    free = _samples_free(costmap, _coarse_samples(costmap, origin, ends), len(ends))
    survivors = np.flatnonzero(free)
    traversal = _traversal_samples(costmap, origin, ends[survivors])
    free[survivors] = _samples_free(costmap, traversal, len(survivors))
    return free


def _coarse_samples(costmap: CostMap, origin: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(segment index, point) samples at most two cells apart along each segment, ends included."""
    deltas = ends - origin
    counts = np.ceil(np.linalg.norm(deltas, axis=1) / (2.0 * costmap.resolution)).astype(np.int64) + 1
    segment = np.repeat(np.arange(len(ends)), counts)
    first = np.cumsum(counts) - counts
    t = (np.arange(counts.sum()) - first[segment]) / np.maximum(counts - 1, 1)[segment]
    return segment, origin + t[:, None] * deltas[segment]


def _traversal_samples(costmap: CostMap, origin: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(segment index, point) samples hitting every cell each segment passes through.

    The parameters where a segment crosses grid lines split it into pieces that each lie in one
    cell; the midpoints of the pieces, plus the crossings and ends themselves (which covers a
    segment passing exactly through a grid vertex), visit every cell the segment touches.
    """
    res = costmap.resolution
    g0 = (origin - np.asarray(costmap.origin)) / res
    deltas = (ends - origin) / res
    every = np.arange(len(ends))
    segments, params = [every, every], [np.zeros(len(ends)), np.ones(len(ends))]
    for axis in (0, 1):
        a, d = g0[axis], deltas[:, axis]
        first_line = np.floor(np.minimum(a, a + d)) + 1
        counts = np.maximum(np.ceil(np.maximum(a, a + d)) - first_line, 0).astype(np.int64)
        segment = np.repeat(np.arange(len(ends)), counts)
        offset = np.arange(counts.sum()) - (np.cumsum(counts) - counts)[segment]
        segments.append(segment)
        params.append((first_line[segment] + offset - a) / d[segment])  # counts > 0 implies d != 0
    segment, t = np.concatenate(segments), np.concatenate(params)
    order = np.lexsort((t, segment))
    segment, t = segment[order], t[order]
    same = segment[1:] == segment[:-1]
    segment = np.concatenate([segment, segment[1:][same]])
    t = np.concatenate([t, 0.5 * (t[1:] + t[:-1])[same]])
    return segment, origin + t[:, None] * (ends - origin)[segment]


def _samples_free(costmap: CostMap, samples: tuple[np.ndarray, np.ndarray], count: int) -> np.ndarray:
    """(count,) bool: per segment, whether all its sample points lie on free cells inside the map."""
    segment, points = samples
    res, (ox, oy) = costmap.resolution, costmap.origin
    cols = np.floor((points[:, 0] - ox) / res).astype(np.int64)
    rows = np.floor((points[:, 1] - oy) / res).astype(np.int64)
    height, width = costmap.shape
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    ok = inside.copy()
    ok[inside] = ~costmap.inflated[rows[inside], cols[inside]]
    return np.bincount(segment, weights=~ok, minlength=count) == 0


def _finite_point(xy: Sequence[float], name: str) -> np.ndarray:
    point = np.asarray(xy, dtype=np.float64)
    if point.shape != (2,):
        raise ValueError(f"{name} must be an (x, y) point, got shape {point.shape}")
    if not np.all(np.isfinite(point)):
        raise ValueError(f"{name} must be finite, got {tuple(point.tolist())}")
    return point


def _fmt(point: np.ndarray) -> str:
    return f"({point[0]:.3f}, {point[1]:.3f})"
