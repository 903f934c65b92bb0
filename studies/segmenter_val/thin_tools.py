"""Why the thin tools score low: the val views' object instances and the tools' detections, per export.

Writes `thin_tools.json` beside this file (or `--out`). For each `--export` (a `pcrgn seg export` folder, its
default backend, the network alone: a verifier beside the weights is left out), every val view's
detections down to the AP bar (0.05) are scored four ways:
- `instances`: for each object instance, the best-overlapping detection of its own category has
  mask IoU 0.5 or more (`right`), else one of another category does (`wrong_class`), else none
  (`missed`);
- `tool_detections`: the screwdriver and scissors detections at the runtime bar (0.3), by what
  their mask lies on (IoU 0.5 with an instance of their category: `true`; IoU 0.3 or more with
  another object instance: that instance's category; otherwise `background`);
- `cross_class`: COCO mask AP with the lower-scoring of two object detections of different
  categories whose masks overlap by IoU above 0.5 dropped, or its score halved, against none;
- `bars`: at each candidate runtime bar, the precision, recall and F1 of the object detections
  (each, best score first, true if it overlaps a still unmatched instance of its category by mask
  IoU 0.5 or more), the measure the runtime bar is chosen by.
Run from the repository root:

    python -m studies.segmenter_val.thin_tools --val data/seg_val_full \\
        --export mild=runs/export_mild --export claimed4=pcrgn/perception/learned/shipped

(`runs/export_mild`: the weights shipped before, `pcrgn/perception/learned/shipped/` of commit
4eceec3.)
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
from pycocotools import mask as coco_mask

from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
from pcrgn.perception.learned.runtime import LearnedSegmenter
from studies.segmenter_val import val_views

TOOLS = ("screwdriver", "scissors")
RUNTIME_BAR = 0.3
BARS = (0.2, 0.3, 0.4, 0.5, 0.6)


def instance_outcomes(found: list[dict], objects: list[dict], ious: np.ndarray, outcomes: dict[str, Counter]) -> None:
    """Count each object instance of one view as right, wrong_class or missed (`ious`: found x objects)."""
    for j, annotation in enumerate(objects):
        if annotation["iscrowd"]:
            continue
        own = [i for i, p in enumerate(found) if p["category_id"] == annotation["category_id"]]
        best_own = max((ious[i, j] for i in own), default=0.0)
        kind = "right" if best_own >= 0.5 else ("wrong_class" if found and ious[:, j].max() >= 0.5 else "missed")
        outcomes[SEG_CATEGORIES[annotation["category_id"] - 1]][kind] += 1


def tool_landings(found: list[dict], objects: list[dict], ious: np.ndarray, landings: dict[str, Counter]) -> None:
    """Count each tool detection at the runtime bar by what its mask lies on (`ious`: found x objects)."""
    for i, p in enumerate(found):
        name = SEG_CATEGORIES[p["category_id"] - 1]
        if name not in TOOLS or p["score"] < RUNTIME_BAR:
            continue
        best = int(np.argmax(ious[i])) if objects else -1
        if best >= 0 and ious[i, best] >= 0.5 and objects[best]["category_id"] == p["category_id"]:
            where = "true"
        elif best >= 0 and ious[i, best] >= 0.3:
            where = SEG_CATEGORIES[objects[best]["category_id"] - 1]
        else:
            where = "background"
        landings[name][where] += 1


def overlaps(predictions: list[dict], annotations: list[dict]) -> np.ndarray:
    """(P, A) mask IoU of predictions and annotations (RLE both)."""
    if not predictions or not annotations:
        return np.zeros((len(predictions), len(annotations)))
    truth = [a["segmentation"] for a in annotations]
    return np.asarray(coco_mask.iou([p["segmentation"] for p in predictions], truth, [0] * len(truth)))


def bar_counts(found: list[dict], objects: list[dict], ious: np.ndarray, counts: dict[float, Counter]) -> None:
    """Count one view's true and false object detections at each of `BARS`, and its instances
    (`ious`: found x objects)."""
    real = [j for j, a in enumerate(objects) if not a["iscrowd"]]
    ranked = [i for i, p in enumerate(found) if p["category_id"] in OBJECT_IDS]
    ranked.sort(key=lambda i: -found[i]["score"])
    for bar in BARS:
        unmatched = set(real)
        for i in ranked:
            p = found[i]
            if p["score"] < bar:
                break
            own = [j for j in unmatched if objects[j]["category_id"] == p["category_id"] and ious[i, j] >= 0.5]
            if own:
                unmatched.discard(max(own, key=lambda j: ious[i, j]))
            counts[bar]["true" if own else "false"] += 1
        counts[bar]["instances"] += len(real)


def precision_recall(counts: Counter) -> dict:
    detections = counts["true"] + counts["false"]
    precision, recall = counts["true"] / max(detections, 1), counts["true"] / max(counts["instances"], 1)
    f1 = 2 * precision * recall / max(precision + recall, 1e-9)
    return {"precision": round(precision, 3), "recall": round(recall, 3), "f1": round(f1, 3), "detections": detections}


def cross_class(predictions: dict[int, list[dict]], factor: float) -> list[dict]:
    """The detections with each object detection that overlaps a higher-scoring one of another
    object category by mask IoU above 0.5 scaled by `factor` (0: dropped)."""
    out = []
    for found in predictions.values():
        objects = [p for p in found if p["category_id"] in OBJECT_IDS]
        ious = overlaps(objects, objects)
        for i, p in enumerate(objects):
            beaten = any(
                q["score"] > p["score"] and q["category_id"] != p["category_id"] and ious[i, j] > 0.5
                for j, q in enumerate(objects)
            )
            if not beaten:
                out.append(p)
            elif factor > 0:
                out.append({**p, "score": p["score"] * factor})
    return out


def study(segmenter: LearnedSegmenter, images, entries, annotations) -> dict:
    by_image = {e["id"]: [] for e in entries}
    for a in annotations:
        by_image[a["image_id"]].append(a)
    predictions: dict[int, list[dict]] = {}
    outcomes = {n: Counter() for n in SEG_CATEGORIES[: len(OBJECT_IDS)]}
    landings = {n: Counter() for n in TOOLS}
    counts = {bar: Counter() for bar in BARS}
    for image, entry in zip(images, entries):
        found = detections_to_coco(entry["id"], segmenter.instances(image, entry["camera"]))
        predictions[entry["id"]] = found
        objects = [a for a in by_image[entry["id"]] if a["category_id"] in OBJECT_IDS]
        ious = overlaps(found, objects)  # one matrix a view serves the three counts
        instance_outcomes(found, objects, ious, outcomes)
        tool_landings(found, objects, ious, landings)
        bar_counts(found, objects, ious, counts)
    everything = [p for found in predictions.values() for p in found]
    plain = mask_ap(entries, annotations, [dict(p) for p in everything])
    variants = {"none": plain}
    for name, factor in (("dropped", 0.0), ("halved", 0.5)):
        variants[name] = mask_ap(entries, annotations, [dict(p) for p in cross_class(predictions, factor)])
    return {
        "objects": {k: round(plain[k], 4) for k in ("ap", "ap50", "ap75")},
        "per_category": {n: {k: round(v, 3) for k, v in c.items()} for n, c in plain["per_category"].items()},
        "instances": {n: dict(c) for n, c in outcomes.items()},
        "tool_detections": {n: dict(c.most_common()) for n, c in landings.items()},
        "bars": {str(bar): precision_recall(c) for bar, c in counts.items()},
        "cross_class": {
            name: {
                "ap": round(r["ap"], 4),
                "ap50": round(r["ap50"], 4),
                **{f"{t}_ap50": round(r["per_category"][t]["ap50"], 3) for t in TOOLS},
            }
            for name, r in variants.items()
        },
    }


def main(argv: list[str] | None = None) -> None:
    parser = val_views.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json"))
    parser.add_argument("--export", action="append", required=True, help="NAME=FOLDER of a `pcrgn seg export`")
    args = parser.parse_args(argv)
    images, entries, annotations = val_views.read(args)
    results = {}
    for named in args.export:
        name, folder = named.split("=", 1)
        segmenter = LearnedSegmenter(Path(folder) / "segmenter.pt", postprocess=AP_POSTPROCESS, verifier=False)
        results[name] = {"backend": segmenter.backend, **study(segmenter, images, entries, annotations)}
        print(name, {k: results[name][k] for k in ("objects", "cross_class", "bars")}, flush=True)
    val_views.write(args, {"views": len(images), "exports": results})


if __name__ == "__main__":
    main()
