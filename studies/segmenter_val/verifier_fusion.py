"""How the second look's probabilities should change the detections: the fusion and the runtime bar, on val.

Writes `verifier_fusion.json` beside this file (or `--out`). The segmenter runs once over the val views, without
its verifier, down to COCO's bar (0.05); the verifier reads each object detection once. Each
fusion (`verifier.Fusion`: alpha, relabel) is then scored on the same detections: COCO mask AP
over the object categories (the thin tools apart), and at each candidate runtime bar the
precision and recall of the object detections (`thin_tools.bar_counts`), with the detections
read down to the bar (prefilter 1.0) or half of it (0.5). `oracle relabel` is the bound: every
detection lying on an instance (mask IoU 0.5 or more) given that instance's category, scores
unchanged, same-class duplicates dropped. Run from the repository root:

    python -m studies.segmenter_val.verifier_fusion --val data/seg_val_full --verifier runs/verifier/best.pt
"""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict
from pathlib import Path

import numpy as np

from pcrgn.perception.learned.categories import OBJECT_IDS
from pcrgn.perception.learned.coco import encode_mask
from pcrgn.perception.learned.crops import LABELS, NOT_OBJECT, detection_label
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS, Instances, subset
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.verifier import Fusion, detection_crops, fuse, load_verifier, probabilities
from studies.segmenter_val import val_views
from studies.segmenter_val.thin_tools import BARS, TOOLS, bar_counts, overlaps, precision_recall

FUSIONS = [Fusion(alpha=a, relabel=r) for a in (0.3, 0.5, 0.7) for r in (True, False)]
PREFILTERS = (1.0, 0.5)


def objects_by_image(entries, annotations) -> dict[int, list[dict]]:
    by_image = {e["id"]: [] for e in entries}
    for a in annotations:
        if a["category_id"] in OBJECT_IDS:
            by_image[a["image_id"]].append(a)
    return by_image


def oracle_probabilities(found: Instances, index: np.ndarray, objects: list[dict]) -> np.ndarray:
    """A perfect second look's probabilities: one for the category of the instance a detection
    lies on (mask IoU 0.5 or more), else one for its own class (nothing to correct)."""
    truth = [a for a in objects if not a["iscrowd"]]
    probs = np.zeros((len(index), len(LABELS)))
    for row, i in enumerate(index):
        label = detection_label(encode_mask(found.masks[i]), truth)
        probs[row, label if label is not None and label != NOT_OBJECT else int(found.classes[i])] = 1.0
    return probs


def ap_terms(entries, annotations, views: list[tuple[int, Instances]]) -> dict:
    """COCO mask AP terms over the object categories, the thin tools' AP50 apart."""
    predictions = [p for image_id, found in views for p in detections_to_coco(image_id, found)]
    result = mask_ap(entries, annotations, predictions)
    tools = {f"{t}_ap50": result["per_category"][t]["ap50"] for t in TOOLS}
    tools = {k: None if v is None else round(v, 3) for k, v in tools.items()}  # None: none in these views
    return {"ap": round(result["ap"], 4), "ap50": round(result["ap50"], 4), **tools}


def bar_terms(objects: dict[int, list[dict]], views, probs, fusion: Fusion | None, prefilter: float) -> dict:
    """Per runtime bar: precision and recall of the object detections when those from `prefilter`
    x the bar are read again (`fusion`; None: not read) and kept from the bar."""
    counts = {bar: Counter() for bar in BARS}
    for (image_id, found), (index, p) in zip(views, probs):
        coco_objects = objects[image_id]
        for bar in BARS:
            low = found.scores >= bar * prefilter
            if fusion is not None:
                position = np.cumsum(low) - 1  # where each read detection lands in the subset
                chosen = low[index]
                read = fuse(subset(found, low), position[index][chosen], p[chosen], fusion)
            else:
                read = subset(found, low)
            kept = detections_to_coco(image_id, subset(read, read.scores >= bar))
            at_every_bar = {b: Counter() for b in BARS}  # all of `kept` passes `bar`: its count is the one
            bar_counts(kept, coco_objects, overlaps(kept, coco_objects), at_every_bar)
            counts[bar] += at_every_bar[bar]
    return {str(bar): precision_recall(c) for bar, c in counts.items()}


def main(argv: list[str] | None = None) -> None:
    parser = val_views.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json"))
    parser.add_argument("--verifier", type=Path, required=True, help="a trained verifier (a run's best.pt)")
    args = parser.parse_args(argv)
    images, entries, annotations = val_views.read(args)
    segmenter = LearnedSegmenter(postprocess=AP_POSTPROCESS, verifier=False)
    verifier, _ = load_verifier(args.verifier)
    views, probs = [], []
    for image, entry in zip(images, entries):
        found = segmenter.instances(image, entry["camera"])
        index, crops = detection_crops(image, found)
        views.append((entry["id"], found))
        probs.append((index, probabilities(verifier, crops)))
    objects = objects_by_image(entries, annotations)
    results = {"none": {**ap_terms(entries, annotations, views), "bars": bar_terms(objects, views, probs, None, 1.0)}}
    print("none", results["none"], flush=True)
    oracle = [oracle_probabilities(found, index, objects[i]) for (i, found), (index, _) in zip(views, probs)]
    relabelled = [
        (i, fuse(found, index, p, Fusion(alpha=0.0))) for (i, found), (index, _), p in zip(views, probs, oracle)
    ]
    results["oracle relabel"] = ap_terms(entries, annotations, relabelled)
    print("oracle relabel", results["oracle relabel"], flush=True)
    for fusion in FUSIONS:
        fused = [(i, fuse(found, index, p, fusion)) for (i, found), (index, p) in zip(views, probs)]
        name = f"alpha {fusion.alpha} relabel {fusion.relabel}"
        results[name] = {"fusion": asdict(fusion), **ap_terms(entries, annotations, fused)}
        for prefilter in PREFILTERS:
            results[name][f"bars_prefilter_{prefilter}"] = bar_terms(objects, views, probs, fusion, prefilter)
        print(name, results[name], flush=True)
    val_views.write(args, {"views": len(images), "verifier": str(args.verifier), **results})


if __name__ == "__main__":
    main()
