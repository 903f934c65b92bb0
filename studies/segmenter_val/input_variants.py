"""Val mask AP of segmenter weights under per-camera network inputs, on the 640x480 val views.

Writes `input_variants.json` beside this file (or `--out`): for each variant, COCO mask AP / AP50 / AP75 over
the object categories and AP / AP50 over the furniture categories (and the table alone), every
view scored at its camera's inputs, the network alone (a verifier beside the weights is left
out). Run from the repository root:

    python -m studies.segmenter_val.input_variants --val data/seg_val_full --third runs/shipped_third.pt

`--third`: the third schedule's 320x240 weights (shipped before; in git history at
pcrgn/perception/learned/shipped/segmenter.pt of commit 8f6abd6) for the reference row.
"""

from __future__ import annotations

from pathlib import Path

from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.segmenter_weights import SHIPPED
from studies.segmenter_val import val_views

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


def main(argv: list[str] | None = None) -> None:
    parser = val_views.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json"))
    parser.add_argument("--third", type=Path, required=True, help="the third schedule's 320x240 weights")
    args = parser.parse_args(argv)
    images, entries, annotations = val_views.read(args)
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
    val_views.write(args, {"views": len(images), "variants": results})


if __name__ == "__main__":
    main()
