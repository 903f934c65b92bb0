"""Your own segmenter and grasp detector inside the PCRGN agent.

`PcrgnAgent` takes any `Segmenter` (instance masks of one RGB-D frame) and any `GraspDetector`
(ranked grasps for one target cloud); the navigation, search and placement stay the paper's.
The two below are stand-ins to replace with your models: ground-truth masks eroded by a pixel
(as a network's masks fall short of the edges), and the analytic detector with your own rule
on top (here: prefer grasps that come from above). Score it on the easy track with

    pcrgn eval --agent examples.own_perception_agent:MyPcrgnAgent --seeds 80 --clock sim --out out/mine.json
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from pcrgn.agents.pcrgn_agent import PcrgnAgent
from pcrgn.geometry.frame import Frame
from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.detector import AntipodalDetector, GraspDetector, GraspRequest
from pcrgn.perception.segmenter import Detection, GroundTruthSegmenter, Segmenter


class ErodedMasks(Segmenter):
    """Ground-truth instances, each mask eroded by one pixel: replace `detect` with your network."""

    name = "eroded-ground-truth"
    needs_ground_truth = True

    def __init__(self) -> None:
        self.truth = GroundTruthSegmenter()

    def detect(self, frame: Frame) -> list[Detection]:
        eroded = [Detection(d.category, ndimage.binary_erosion(d.mask), d.score) for d in self.truth.detect(frame)]
        return [d for d in eroded if d.mask.any()]


class FromAbove(GraspDetector):
    """The analytic detector's grasps, re-ranked so that those approaching from above come first."""

    def __init__(self) -> None:
        self.inner = AntipodalDetector()

    def detect(self, request: GraspRequest, rng: np.random.Generator) -> tuple[GraspSet, np.ndarray]:
        grasps, scores = self.inner.detect(request, rng)
        downward = -grasps.rotations[:, 2, 0]  # the approach axis is the rotation's first column
        order = np.argsort(-(scores + 10.0 * downward), kind="stable")
        return grasps[order], scores[order]


class MyPcrgnAgent(PcrgnAgent):
    """PCRGN with the segmenter and detector above."""

    name = "my-pcrgn"

    def __init__(self) -> None:
        super().__init__(segmenter=ErodedMasks(), detector=FromAbove())
