"""The paired timing studies' shared command line and frames: those `pcrgn seg eval --seeds 80` times."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pcrgn.perception.learned.collect import scene_views
from pcrgn.perception.learned.segmenter_eval import agent_frames

SCENE = 80
FRAMES = 20
ROUNDS = 3


def parser(description: str, out: Path) -> argparse.ArgumentParser:
    """`--views` (render only that many of the scene's views: a quick look), `--rounds` and `--out`
    (the JSON written, `out` by default: beside the study's script)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--views", type=int, default=None, help="render only N of scene 80's views (a quick look)")
    parser.add_argument("--rounds", type=int, default=ROUNDS, help="times each frame is timed")
    parser.add_argument("--out", type=Path, default=out, help="the JSON written")
    return parser


def timed_frames(views: int | None = None) -> list[np.ndarray]:
    """`FRAMES` frames spread evenly over scene `SCENE`'s collector views (or its first `views` planned
    ones), at the agent's 640x480."""
    images = [view.image for view in scene_views(SCENE, views=views)]
    return agent_frames(images[:: max(len(images) // FRAMES, 1)][:FRAMES])


def write(out: Path, result: dict) -> None:
    """The study's JSON in `out`."""
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")
