"""Val mask AP of the shipped segmenter (with its verifier) as the head camera's fine pass sees the
whole frame or only the window around what its coarse pass finds (`window.py`), at two bars.

Writes `fine_window.json` beside this file (or `--out`): per variant the object and furniture AP, the thin
tools' AP50, the head views' mean window (a fraction of the frame; 1 for the whole frame) and
the median time of a head view (one thread, the variants timed in turn view by view). Run from
the repository root:

    python -m studies.segmenter_val.fine_window --val data/seg_val_full
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.window import WindowConfig
from studies.segmenter_val import val_views
from studies.segmenter_val.input_variants import FURNITURE_IDS

VARIANTS = {"whole frame": None, "window, bar 0.02": WindowConfig(bar=0.02), "window, bar 0.05": WindowConfig(bar=0.05)}
TOOLS = ("screwdriver", "scissors")


def window_fraction(segmenter: LearnedSegmenter, image: np.ndarray) -> float:
    """The share of the frame the fine pass of the last `instances` call on `image` saw."""
    window = segmenter.last_fine_window
    if window is None:
        return 1.0
    y0, y1, x0, x1 = window
    return (y1 - y0) * (x1 - x0) / (image.shape[0] * image.shape[1])


def main(argv: list[str] | None = None) -> None:
    args = val_views.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json")).parse_args(argv)
    images, entries, annotations = val_views.read(args)
    segmenters = {
        name: LearnedSegmenter(postprocess=AP_POSTPROCESS, fine_window=config) for name, config in VARIANTS.items()
    }
    predictions = {name: [] for name in VARIANTS}
    fractions = {name: [] for name in VARIANTS}
    seconds = {name: [] for name in VARIANTS}
    for image, entry in zip(images, entries):
        for name, segmenter in segmenters.items():
            started = time.perf_counter()
            found = segmenter.instances(image, entry["camera"])
            if entry["camera"] == "head":
                seconds[name].append(time.perf_counter() - started)
                fractions[name].append(window_fraction(segmenter, image))
            predictions[name] += detections_to_coco(entry["id"], found)
    results = {}
    for name in VARIANTS:
        objects = mask_ap(entries, annotations, [dict(p) for p in predictions[name]])
        furniture = mask_ap(entries, annotations, [dict(p) for p in predictions[name]], FURNITURE_IDS)
        results[name] = {
            "objects": {k: round(objects[k], 4) for k in ("ap", "ap50", "ap75")},
            "furniture": {k: round(furniture[k], 4) for k in ("ap", "ap50")},
            **{f"{t}_ap50": round(objects["per_category"][t]["ap50"], 3) for t in TOOLS},
            "head_window": round(float(np.mean(fractions[name])), 3),
            "head_view_ms": round(1000 * statistics.median(seconds[name]), 1),
        }
        print(name, results[name], flush=True)
    val_views.write(args, {"views": len(images), "variants": results})


if __name__ == "__main__":
    main()
