"""The verifier's cost a head frame: the shipped segmenter with and without it, timed in turn on each
of the 20 head frames `pcrgn seg eval --seeds 80` times (three rounds, one thread), and the second
look alone (crops and the verifier's batch) on the segmenter-alone detections. Timing the two in
turn, frame by frame, keeps the machine's drift out of their difference. Writes
`verifier_pair.json` beside this file (or `--out`). Run from the repository root on an idle machine:

    python -m studies.segmenter_latency.verifier_pair
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import torch

from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.verifier import detection_crops, probabilities
from studies.segmenter_latency import frames as timing


def median_ms(seconds: list[float]) -> float:
    return round(1000 * statistics.median(seconds), 1)


def main(argv: list[str] | None = None) -> None:
    args = timing.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json")).parse_args(argv)
    torch.set_num_threads(1)
    frames = timing.timed_frames(args.views)
    with_verifier, alone = LearnedSegmenter(), LearnedSegmenter(verifier=False)
    with_verifier.instances(frames[0])  # warm-up
    alone.instances(frames[0])
    times = {"with_verifier": [], "alone": [], "second_look": []}
    crops_per_frame = []
    for _ in range(args.rounds):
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
    timing.write(args.out, result)


if __name__ == "__main__":
    main()
