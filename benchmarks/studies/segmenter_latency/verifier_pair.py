"""The verifier's cost a head frame: the shipped segmenter with and without it, timed in turn on each
of the 20 head frames `pcrgn seg eval --seeds 80` times (three rounds, one thread), and the second
look alone (crops and the verifier's batch) on the segmenter-alone detections. Timing the two in
turn, frame by frame, keeps the machine's drift out of their difference. Writes
`verifier_pair.json` beside this file. Run from the repository root on an idle machine:

    python benchmarks/studies/segmenter_latency/verifier_pair.py
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

import torch

from pcrgn.perception.learned.report import agent_frames, rendered_views
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.verifier import detection_crops, probabilities


def median_ms(seconds: list[float]) -> float:
    return round(1000 * statistics.median(seconds), 1)


def main() -> None:
    torch.set_num_threads(1)
    images, _, _ = rendered_views([80])
    frames = agent_frames(images[:: max(len(images) // 20, 1)][:20])  # the frames `seg eval` times
    with_verifier, alone = LearnedSegmenter(), LearnedSegmenter(verifier=False)
    with_verifier.instances(frames[0])  # warm-up
    alone.instances(frames[0])
    times = {"with_verifier": [], "alone": [], "second_look": []}
    crops_per_frame = []
    for _ in range(3):
        for frame in frames:
            started = time.perf_counter()
            found = alone.instances(frame)
            times["alone"].append(time.perf_counter() - started)
            started = time.perf_counter()
            with_verifier.instances(frame)
            times["with_verifier"].append(time.perf_counter() - started)
            started = time.perf_counter()
            index, crops = detection_crops(frame, found)
            probabilities(with_verifier.verifier, crops)
            times["second_look"].append(time.perf_counter() - started)
            crops_per_frame.append(len(index))
    result = {f"{name}_ms": median_ms(values) for name, values in times.items()}
    result["crops_per_frame"] = round(statistics.mean(crops_per_frame), 2)
    print(result)
    Path(__file__).with_name("verifier_pair.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
