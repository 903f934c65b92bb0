"""Val mask AP of segmenter weights under per-camera network inputs, on the 640x480 val views.

Writes `input_variants.json` beside this file: for each variant, COCO mask AP / AP50 / AP75 over
the object categories and AP / AP50 over the furniture categories (and the table alone), every
view scored at its camera's inputs, the network alone (a verifier beside the weights is left
out). Run from the repository root:

    python benchmarks/studies/segmenter_val_full/input_variants.py --val data/seg_val_full \\
        --third runs/shipped_third.pt

`--third`: the third schedule's 320x240 weights (shipped before; in git history at
pcrgn/perception/learned/shipped/segmenter.pt of commit 8f6abd6) for the reference row.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
from pcrgn.perception.learned.report import collected_views
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.weights import SHIPPED

FINE, COARSE = (480, 640), (240, 320)
FURNITURE_IDS = tuple(range(len(OBJECT_IDS) + 1, len(SEG_CATEGORIES) + 1))


def score(segmenter: LearnedSegmenter, images, entries, annotations) -> dict:
    predictions = []
    for image, entry in zip(images, entries):
        predictions += detections_to_coco(entry["id"], segmenter.instances(image, entry["camera"]))
    objects = mask_ap(entries, annotations, [dict(p) for p in predictions])
    furniture = mask_ap(entries, annotations, [dict(p) for p in predictions], FURNITURE_IDS)
    return {
        "objects": {k: round(objects[k], 3) for k in ("ap", "ap50", "ap75")},
        "furniture": {k: round(furniture[k], 3) for k in ("ap", "ap50")},
        "table_ap": round(furniture["per_category"]["table"]["ap"], 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--val", type=Path, required=True, help="val views collected with --scale 1")
    parser.add_argument("--third", type=Path, required=True, help="the third schedule's 320x240 weights")
    args = parser.parse_args()
    torch.set_num_threads(1)
    images, entries, annotations = collected_views(args.val)
    variants = {
        "third schedule, 320x240 for every camera": (args.third, {}),
        "shipped, 640x480 for every camera": (SHIPPED, {"head": [FINE], "hand": [FINE]}),
        "shipped, hand frames at 320x240": (SHIPPED, {"head": [FINE], "hand": [COARSE]}),
        "shipped as it runs: head in two passes, hand at 320x240": (
            SHIPPED,
            {"head": [FINE, COARSE], "hand": [COARSE]},
        ),
    }
    results = {}
    for name, (weights, inputs) in variants.items():
        segmenter = LearnedSegmenter(
            weights, backend="torch", postprocess=AP_POSTPROCESS, inputs=inputs, verifier=False
        )
        results[name] = score(segmenter, images, entries, annotations)
        print(name, results[name], flush=True)
    out = Path(__file__).with_suffix(".json")
    out.write_text(json.dumps({"val": str(args.val), "views": len(images), "variants": results}, indent=2))


if __name__ == "__main__":
    main()
