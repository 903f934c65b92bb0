"""The fine pass's window, timed: the shipped segmenter (its fine pass on the window around what the
coarse pass sees) against the same segmenter with its fine pass over the whole frame, in turn on
each of the 20 head frames `pcrgn seg eval --seeds 80` times (three rounds), at one thread and at
two, with the mean window. Timing the two in turn, frame by frame, keeps the machine's drift out
of their ratio. Writes `fine_window_pair.json` beside this file. Run from the repository root on
an idle machine:

    python benchmarks/studies/segmenter_latency/fine_window_pair.py
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from pcrgn.perception.learned.report import agent_frames, rendered_views
from pcrgn.perception.learned.runtime import LearnedSegmenter

ROUNDS = 3


def main() -> None:
    images, _, _ = rendered_views([80])
    frames = agent_frames(images[:: max(len(images) // 20, 1)][:20])  # the frames `seg eval` times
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
        for _ in range(ROUNDS):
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
    Path(__file__).with_name("fine_window_pair.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
