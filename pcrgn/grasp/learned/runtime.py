"""`LearnedGraspDetector`: the trained grasp network behind the `GraspDetector` interface.

The target's fused cloud is sampled to the network's N points (FPS; or, for a network trained on
GSNet's input, the target and scene together at random), centred, decoded into
grasps (`decode.py`), moved back to the world, and filtered as the analytic detector's are
(`detector.feasible`: no bottom-up approach, clear of the support, clear of the observed scene).
With `rerank`, the best `rerank_top` survivors are scored again by the benchmark's metric on the
observed cloud (the analytic detector's scorer) and ranked by that: the learned proposals with
the analytic judgement ("learned + analytic re-ranking").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pcrgn.geometry.grasp_quality import grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.detector import GraspDetector, GraspRequest, feasible, observed_surface
from pcrgn.grasp.learned.data import network_input
from pcrgn.grasp.learned.decode import decode, network_grid
from pcrgn.grasp.learned.grasp_weights import load_weights
from pcrgn.threads import torch_threads

MIN_POINTS = 20
"""Fewer target points than this: no grasp (as the analytic detector)."""


class LearnedGraspDetector(GraspDetector):
    """GSNet-style learned grasps on the target's points (see the module docstring)."""

    def __init__(
        self,
        weights: Path | None = None,
        rerank: bool = False,
        rerank_top: int = 48,
        per_seed: int = 4,
        max_up: float = 0.2,
        support_margin: float = 0.0,
        threads: int = 1,
    ):
        """`threads`: torch CPU threads while detecting (1: two threads on a loaded 2-core machine
        thrash in the sparse convolutions' scatter-adds, measured 1-8 s a call against 0.15 s)."""
        self.network, self.info = load_weights(weights)
        self.threads = threads
        self.grid = network_grid(self.network)
        self.rerank, self.rerank_top, self.per_seed = rerank, rerank_top, per_seed
        self.max_up, self.support_margin = max_up, support_margin

    def detect(self, request: GraspRequest, rng: np.random.Generator) -> tuple[GraspSet, np.ndarray]:
        if len(request.target) < MIN_POINTS:
            return GraspSet(np.zeros((0, 17))), np.zeros(0)
        chosen = network_input(request.target, request.scene, self.network.config, rng)
        points = np.concatenate([request.target, request.scene])[chosen]
        centre = points.mean(axis=0)
        with torch_threads(self.threads):
            decoded = decode(self.network, points - centre, self.grid, self.per_seed)
        shift = np.eye(4)
        shift[:3, 3] = centre
        grasps = decoded.grasps.transformed(shift)
        keep = feasible(grasps, request, self.max_up, self.support_margin)
        grasps, scores = grasps[keep], decoded.scores[keep]
        if self.rerank and len(grasps):
            grasps = grasps[np.arange(min(self.rerank_top, len(grasps)))]
            scores = grasp_scores(grasps, observed_surface(request)).score
            order = np.argsort(-scores, kind="stable")
            grasps, scores = grasps[order], scores[order]
        return grasps, scores
