"""Grasp detectors by name, in one place (`--detector`)."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from pcrgn.grasp.detector import AntipodalDetector, GraspDetector


def _learned(rerank: bool = False) -> Callable[[], GraspDetector]:
    def make() -> GraspDetector:
        from pcrgn.grasp.learned.runtime import LearnedGraspDetector

        return LearnedGraspDetector(rerank=rerank)

    return make


DETECTORS: dict[str, Callable[[], GraspDetector]] = {
    "analytic": AntipodalDetector,
    "learned": _learned(),
    "learned+rerank": _learned(rerank=True),
}


def check_detector(name: str) -> str:
    if name not in DETECTORS:
        raise ValueError(f"unknown grasp detector {name!r}; known: {', '.join(DETECTORS)}")
    return name


def make_detector(name: str) -> GraspDetector:
    """A fresh detector by its registered name."""
    return DETECTORS[check_detector(name)]()


@cache
def shared_detector(name: str) -> GraspDetector:
    """One detector of each name per process (the learned one loads its network once; detectors keep
    no state between requests)."""
    return make_detector(name)
