"""Grasp detectors by name, in one place (`--detector`).

A detector spec is a registered name, or `name@WEIGHTS` for a learned detector with other weights
than the shipped ones (a training run's best.pt, say), so that results files record exactly
which network grasped."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path

from pcrgn.grasp.detector import AntipodalDetector, CombinedDetector, GraspDetector


def _analytic(weights: Path | None = None) -> GraspDetector:
    return AntipodalDetector()


def _learned(rerank: bool) -> Callable[[Path | None], GraspDetector]:
    def make(weights: Path | None = None) -> GraspDetector:
        from pcrgn.grasp.learned.runtime import LearnedGraspDetector

        return LearnedGraspDetector(weights, rerank=rerank)

    return make


def _analytic_and_learned(weights: Path | None = None) -> GraspDetector:
    """The analytic candidates and the learned ones re-ranked, all scored by the metric on the
    observed cloud, merged: the learned proposals add grasps the antipodal sampler misses."""
    return CombinedDetector([_analytic(), _learned(rerank=True)(weights)])


def _contact_graspnet(width: str) -> Callable[[Path | None], GraspDetector]:
    def make(weights: Path | None = None) -> GraspDetector:
        from pcrgn.grasp.contact_graspnet import ContactGraspNetDetector

        return ContactGraspNetDetector(width=width)

    return make


DETECTORS: dict[str, Callable[[Path | None], GraspDetector]] = {
    "analytic": _analytic,
    "learned": _learned(rerank=False),
    "learned+rerank": _learned(rerank=True),
    "analytic+learned": _analytic_and_learned,
    "contact-graspnet": _contact_graspnet("open"),
    "contact-graspnet+widths": _contact_graspnet("predicted"),
}
"""Each takes the weights file of the learned ones (None: the shipped weights). The analytic
detector has none; Contact-GraspNet's (an optional extra, `scripts/install_contact_graspnet.sh`)
come inside its package. `contact-graspnet` closes from the full opening, `+widths` from the
widths it predicts."""
WITHOUT_WEIGHTS = frozenset({"analytic", "contact-graspnet", "contact-graspnet+widths"})
"""The detectors that take no weights file (`NAME@WEIGHTS` is refused)."""

DEFAULT_DETECTOR = "analytic+learned"
"""PCRGN's detector when none is named: on the grasp track it beat the analytic detector on the
val split (96.7 against 95.7), where it was chosen, and on the test split (95.2 against 90.9)."""


def parse_detector(spec: str) -> tuple[str, Path | None]:
    """(registered name, weights or None) of a detector spec; ValueError for an unknown name."""
    name, _, weights = spec.partition("@")
    if name not in DETECTORS:
        raise ValueError(f"unknown grasp detector {name!r}; known: {', '.join(DETECTORS)} (or NAME@WEIGHTS)")
    if weights and name in WITHOUT_WEIGHTS:
        raise ValueError(f"the {name} detector takes no weights file")
    return name, Path(weights) if weights else None


def check_detector(spec: str) -> str:
    parse_detector(spec)
    return spec


def make_detector(name: str, weights: Path | None = None) -> GraspDetector:
    """A fresh detector by its spec (a name, or name@WEIGHTS) or by name and weights."""
    name, in_spec = parse_detector(name)
    return DETECTORS[name](weights or in_spec)


@cache
def shared_detector(spec: str) -> GraspDetector:
    """One detector of each spec per process (the learned one loads its network once; detectors keep
    no state between requests)."""
    return make_detector(spec)
