"""The fine pass's window, timed: the shipped segmenter (its fine pass on the window around what the
coarse pass sees) against the same segmenter with its fine pass over the whole frame, in turn on
each of the 20 head frames `pcrgn seg eval --seeds 80` times (three rounds), at one thread and at
two, with the mean window. Timing the two in turn, frame by frame, keeps the machine's drift out
of their ratio. Writes `fine_window_pair.json` beside this file (or `--out`). Run from the
repository root on an idle machine:

    python -m studies.segmenter_latency.fine_window_pair
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
import torch

from pcrgn.perception.learned.runtime import LearnedSegmenter
from studies.segmenter_latency import frames as timing


def main(argv: list[str] | None = None) -> None:
    args = timing.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json")).parse_args(argv)
    frames = timing.timed_frames(args.views)
    result = {}
    for threads in (1, 2):
        torch.set_num_threads(threads)  # the verifier's batch runs on torch
        variants = {
            "window": LearnedSegmenter(threads=threads),
            "whole_frame": LearnedSegmenter(threads=threads, fine_window=None),
        }
        times = {name: [] for name in variants}
        windows = []
        for segmenter in variants.values():
            segmenter.instances(frames[0])  # warm-up
        for _ in range(args.rounds):
            for frame in frames:
                for name, segmenter in variants.items():
                    started = time.perf_counter()
                    segmenter.instances(frame)
                    times[name].append(time.perf_counter() - started)
                y0, y1, x0, x1 = variants["window"].last_fine_window
                windows.append((y1 - y0) * (x1 - x0) / (frame.shape[0] * frame.shape[1]))
        medians = {f"{name}_ms": round(1000 * statistics.median(values), 1) for name, values in times.items()}
        result[f"threads_{threads}"] = {
            **medians,
            "ratio": round(medians["window_ms"] / medians["whole_frame_ms"], 3),
            "mean_window": round(float(np.mean(windows)), 3),
        }
        print(threads, result[f"threads_{threads}"], flush=True)
    timing.write(args.out, result)


if __name__ == "__main__":
    main()
