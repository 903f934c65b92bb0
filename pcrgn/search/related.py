"""Related objects r = {c, pc, v, delta, P} of RSPC (paper, Section 4.2): furniture that the
target object usually stands on, which the robot visits to find it.

delta is the minimum distance from the robot centre to any obstacle cell (the clearance on
the cost map's occupied grid) at the pose from which the robot inspects the furniture: at
least the base radius (0.3 m, what the cost map is inflated by) plus a gap that lets the
head camera (1.3 m high, ~45 deg vertical field of view, tilting down) see the furniture's top:

- table 0.6, bar_counter 0.6: tops at 0.70-0.95 m, 0.3 m gap; close enough to see the top's
  far half, far enough not to touch it while turning.
- cabinet 0.5: a small, low top (0.45-1.0 m wide, 0.5-0.85 m high); closer, to see down onto it.
- shelf 0.7: several levels up to ~1.3 m high; stepping back puts more levels in one view.
- bed 0.7, sofa 0.7: low (~0.5 m), large surfaces; stepping back shows more of the surface.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pcrgn.search.priors import support_prior

DELTA: dict[str, float] = {
    "table": 0.6,
    "bar_counter": 0.6,
    "cabinet": 0.5,
    "shelf": 0.7,
    "bed": 0.7,
    "sofa": 0.7,
}
"""Per furniture category, delta (m): the clearance required at the inspection pose."""


class MapObject(Protocol):
    """What RSPC reads of an `ObservedObject`."""

    key: int
    category: str
    points: np.ndarray


class ObjectMapLike(Protocol):
    """What RSPC reads of an `ObjectMap`: its objects of one category."""

    def objects(self, category: str | None = None) -> Sequence[MapObject]: ...


@dataclass
class RelatedObject:
    """One furniture instance that may hold the target: the paper's r = {c, pc, v, delta, P}.

    ``key`` is the object map's key for the instance, so two tables are two related objects.
    """

    key: int
    category: str
    """c: the furniture category."""
    priority: float
    """P: the prior probability that the target stands on this category."""
    delta: float
    """delta: the clearance (m) required at the inspection pose."""
    points: np.ndarray | None = None
    """pc: the (N, 3) world point cloud, None until seen."""
    visited: bool = False
    """v: whether a goal near it has been handed out."""

    @property
    def centroid(self) -> np.ndarray | None:
        """Mean of the cloud (3,), or None when unseen."""
        return None if self.points is None else self.points.mean(axis=0)


def delta_for(category: str) -> float:
    """delta of a furniture category; an unknown category lists the known ones."""
    try:
        return DELTA[category]
    except KeyError:
        raise ValueError(f"no delta for furniture category {category!r}; known: {', '.join(DELTA)}") from None


def related_objects(
    target_category: str,
    priors: dict,
    object_map: ObjectMapLike,
    previous: Sequence[RelatedObject] = (),
) -> list[RelatedObject]:
    """Algorithm 1, line 3: the related objects of the target, clouds taken from the object map.

    Every mapped instance of a support category in the target's prior becomes a related
    object; visited flags are carried over from ``previous`` by key, so re-running this after
    each observation only refreshes the clouds. Inputs are not mutated.
    """
    visited = {r.key for r in previous if r.visited}
    related = []
    for category, priority in support_prior(priors, target_category).items():
        delta = delta_for(category)
        for observed in object_map.objects(category):
            points = np.asarray(observed.points, dtype=np.float64)
            related.append(
                RelatedObject(
                    key=observed.key,
                    category=category,
                    priority=float(priority),
                    delta=delta,
                    points=points if len(points) else None,
                    visited=observed.key in visited,
                )
            )
    return related
