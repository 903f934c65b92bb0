"""Where the second look prefers another object category: a second detection, and the mirror image's crop, on val.

Writes `verifier_second_class.json` beside this file (or `--out`). The shipped segmenter (its fine pass on the
window) runs once over the val views, without its verifier, down to COCO's bar (0.05); the
verifier reads each object detection's crop, and its mirror image. Four fusions are scored on
the same detections: the shipped one (alpha 0.5, no relabel) and "second class" (where the
verifier prefers another object category, the detection also stands for that one: a copy with
that category, the same mask and segmenter score, fused by that category's probability), each
with the verifier's probabilities of the crop alone or the mean of the crop's and its mirror
image's. Terms as in
`verifier_fusion.py`: COCO mask AP over the object categories (the thin tools apart), and the
precision and recall of the object detections at each candidate runtime bar. Run from the
repository root:

    python -m studies.segmenter_val.verifier_second_class --val data/seg_val_full

(the verifier trained with all eight symmetries of the crop: `--verifier runs/verifier_sym/best.pt
--out studies/segmenter_val/verifier_second_class_all_symmetries.json`).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from pcrgn.perception.learned.crops import NOT_OBJECT
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS, Instances
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.learned.verifier import (
    SHIPPED_VERIFIER,
    Fusion,
    detection_crops,
    fuse,
    load_verifier,
    probabilities,
)
from studies.segmenter_val import val_views
from studies.segmenter_val.verifier_fusion import ap_terms, bar_terms, objects_by_image

SHIPPED = Fusion(alpha=0.5, relabel=False)


def with_second_classes(found: Instances, index: np.ndarray, probs: np.ndarray):
    """`found`, `index` and `probs` with a copy of each read detection whose verifier prefers another
    object category, of that category (the shipped fusion then scores it by that category's
    probability)."""
    best = probs[:, :NOT_OBJECT].argmax(1)
    rows = np.flatnonzero(probs[np.arange(len(index)), best] > probs[np.arange(len(index)), found.classes[index]])
    if len(rows) == 0:
        return found, index, probs
    copies = index[rows]
    found = Instances(
        np.concatenate([found.boxes, found.boxes[copies]]),
        np.concatenate([found.classes, best[rows]]).astype(found.classes.dtype),
        np.concatenate([found.scores, found.scores[copies]]),
        np.concatenate([found.masks, found.masks[copies]]),
    )
    added = len(found) - len(rows) + np.arange(len(rows))
    return found, np.concatenate([index, added]), np.concatenate([probs, probs[rows]])


def main(argv: list[str] | None = None) -> None:
    parser = val_views.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json"))
    parser.add_argument("--verifier", type=Path, default=SHIPPED_VERIFIER, help="a verifier (default: the shipped one)")
    args = parser.parse_args(argv)
    images, entries, annotations = val_views.read(args)
    segmenter = LearnedSegmenter(postprocess=AP_POSTPROCESS, verifier=False)
    verifier, _ = load_verifier(args.verifier)
    views, plain, mirrored = [], [], []
    for image, entry in zip(images, entries):
        found = segmenter.instances(image, entry["camera"])
        index, crops = detection_crops(image, found)
        views.append((entry["id"], found))
        direct = probabilities(verifier, crops)
        plain.append((index, direct))
        mirrored.append((index, (direct + probabilities(verifier, np.ascontiguousarray(crops[..., ::-1]))) / 2))
    objects = objects_by_image(entries, annotations)
    results = {}
    for reading, probs in (("crop", plain), ("crop and mirror", mirrored)):
        for name in ("shipped", "second class"):
            read_views, read_probs = views, probs
            if name == "second class":
                read = [with_second_classes(found, index, p) for (_, found), (index, p) in zip(views, probs)]
                read_views = [(i, found) for (i, _), (found, _, _) in zip(views, read)]
                read_probs = [(index, p) for _, index, p in read]
            fused = [(i, fuse(found, index, p, SHIPPED)) for (i, found), (index, p) in zip(read_views, read_probs)]
            key = f"{name}, {reading}"
            results[key] = {
                "fusion": asdict(SHIPPED),
                **ap_terms(entries, annotations, fused),
                "bars": bar_terms(objects, read_views, read_probs, SHIPPED, 1.0),
            }
            print(key, {k: v for k, v in results[key].items() if k != "bars"}, results[key]["bars"]["0.3"], flush=True)
    val_views.write(args, {"views": len(images), "verifier": str(args.verifier), **results})


if __name__ == "__main__":
    main()
