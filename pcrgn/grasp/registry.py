"""Grasp detectors by name, in one place (`--detector`)."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path

from pcrgn.grasp.detector import AntipodalDetector, GraspDetector


def _analytic(weights: Path | None = None) -> GraspDetector:
    return AntipodalDetector()


def _learned(rerank: bool) -> Callable[[Path | None], GraspDetector]:
    def make(weights: Path | None = None) -> GraspDetector:
        from pcrgn.grasp.learned.runtime import LearnedGraspDetector

        return LearnedGraspDetector(weights, rerank=rerank)

    return make


DETECTORS: dict[str, Callable[[Path | None], GraspDetector]] = {
    "analytic": _analytic,
    "learned": _learned(rerank=False),
    "learned+rerank": _learned(rerank=True),
}
"""Each takes the weights file of the learned ones (None: the shipped weights; the analytic detector has none)."""


def check_detector(name: str) -> str:
    if name not in DETECTORS:
        raise ValueError(f"unknown grasp detector {name!r}; known: {', '.join(DETECTORS)}")
    return name


def make_detector(name: str, weights: Path | None = None) -> GraspDetector:
    """A fresh detector by its registered name."""
    return DETECTORS[check_detector(name)](weights)


@cache
def shared_detector(name: str) -> GraspDetector:
    """One detector of each name per process (the learned one loads its network once; detectors keep
    no state between requests)."""
    return make_detector(name)
