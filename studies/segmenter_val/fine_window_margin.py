"""How wide the fine pass's window should be: val mask AP and agreement with the whole frame for
several margins (`WindowConfig.margin`), the shipped segmenter and verifier.

Agreement: of the object detections the whole-frame fine pass makes at the runtime bar, the
fraction the window also makes (same category, mask IoU 0.5 or more) at that bar; a window that
loses one loses what the agent's close look sees. Writes `fine_window_margin.json` beside this
file (or `--out`). Run from the repository root:

    python -m studies.segmenter_val.fine_window_margin --val data/seg_val_full
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from pcrgn.perception.learned.categories import OBJECT_IDS
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS, Instances
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.window import WindowConfig
from studies.segmenter_val import val_views
from studies.segmenter_val.fine_window import window_fraction

MARGINS = (32, 64, 96)
SAME = 0.5


def reproduced(reference: Instances, found: Instances) -> list[bool]:
    """For each object detection of `reference`, whether `found` has one of its category on it."""
    hits = []
    for c, m in zip(reference.classes, reference.masks):
        if c + 1 not in OBJECT_IDS:
            continue
        same = [w for k, w in zip(found.classes, found.masks) if k == c]
        best = max((np.logical_and(m, w).sum() / np.logical_or(m, w).sum() for w in same), default=0.0)
        hits.append(bool(best >= SAME))
    return hits


def main(argv: list[str] | None = None) -> None:
    args = val_views.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json")).parse_args(argv)
    images, entries, annotations = val_views.read(args)
    heads = [(image, entry) for image, entry in zip(images, entries) if entry["camera"] == "head"]
    head_entries = [entry for _, entry in heads]
    head_ids = {entry["id"] for entry in head_entries}
    head_annotations = [a for a in annotations if a["image_id"] in head_ids]
    whole = LearnedSegmenter(fine_window=None)
    results = {}
    for margin in MARGINS:
        config = WindowConfig(margin=margin)
        at_bar = LearnedSegmenter(fine_window=config)
        for_ap = LearnedSegmenter(postprocess=AP_POSTPROCESS, fine_window=config)
        hits, fractions, seconds, predictions = [], [], [], []
        for image, entry in heads:
            reference = whole.instances(image, "head")
            started = time.perf_counter()
            found = at_bar.instances(image, "head")
            seconds.append(time.perf_counter() - started)
            fractions.append(window_fraction(at_bar, image))
            hits += reproduced(reference, found)
            predictions += detections_to_coco(entry["id"], for_ap.instances(image, "head"))
        objects = mask_ap(head_entries, head_annotations, predictions)
        results[f"margin {margin}"] = {
            "head_views_object_ap": round(objects["ap"], 4),
            "head_views_object_ap50": round(objects["ap50"], 4),
            "agreement": round(float(np.mean(hits)), 4),
            "whole_frame_detections": len(hits),
            "mean_window": round(float(np.mean(fractions)), 3),
            "head_frame_ms": round(1000 * statistics.median(seconds), 1),
        }
        print(margin, results[f"margin {margin}"], flush=True)
    val_views.write(args, {"head_views": len(heads), "margins": results})


if __name__ == "__main__":
    main()
