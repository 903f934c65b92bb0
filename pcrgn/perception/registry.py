"""Segmenters by name, in one place (`--segmenter`)."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from pcrgn.perception.segmenter import GroundTruthSegmenter, Segmenter


def _learned(flip: bool = False, verifier: bool = True, whole_frame: bool = False) -> Callable[[], Segmenter]:
    def make() -> Segmenter:
        from pcrgn.perception.learned.runtime import LearnedSegmenter
        from pcrgn.perception.learned.window import WindowConfig

        return LearnedSegmenter(flip=flip, verifier=verifier, fine_window=None if whole_frame else WindowConfig())

    return make


SEGMENTERS: dict[str, Callable[[], Segmenter]] = {
    "ground-truth": GroundTruthSegmenter,
    "learned": _learned(),
    "learned+flip": _learned(flip=True),
    "learned-no-verifier": _learned(verifier=False),
    "learned-whole-frame": _learned(whole_frame=True),
}
"""`learned+flip` also runs the network on each frame's mirror image and merges the two;
`learned-no-verifier` leaves out the second look at each detection (`learned/verifier.py`);
`learned-whole-frame` runs the head frames' fine pass on the whole frame, not only on the window
around what the coarse pass sees (`learned/window.py`)."""


def check_segmenter(name: str) -> str:
    if name not in SEGMENTERS:
        raise ValueError(f"unknown segmenter {name!r}; known: {', '.join(SEGMENTERS)}")
    return name


@cache
def shared_segmenter(name: str) -> Segmenter:
    """One segmenter of each name per process (the learned one loads its network once)."""
    return SEGMENTERS[check_segmenter(name)]()
