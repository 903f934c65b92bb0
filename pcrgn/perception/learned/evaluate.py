"""COCO mask AP of a segmenter's predictions (pycocotools), over the object categories and per category."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterable

import numpy as np
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES, coco_categories
from pcrgn.perception.learned.coco import encode_mask
from pcrgn.perception.learned.postprocess import Instances


def detections_to_coco(image_id: int, instances: Instances) -> list[dict]:
    return [
        {
            "image_id": image_id,
            "category_id": int(c) + 1,
            "segmentation": encode_mask(m),
            "score": float(s),
        }
        for c, s, m in zip(instances.classes, instances.scores, instances.masks)
    ]


def mask_ap(images: list[dict], annotations: list[dict], predictions: Iterable[dict], category_ids=OBJECT_IDS) -> dict:
    """`ap`, `ap50`, `ap75` (COCO's 0-1 scale) over `category_ids`, and `per_category` {name: {ap, ap50}}.

    `images` and `annotations` are COCO ground truth (iscrowd instances are ignored regions);
    `predictions` are COCO results with RLE segmentations."""
    truth = COCO()
    truth.dataset = {"images": images, "annotations": annotations, "categories": coco_categories()}
    with contextlib.redirect_stdout(io.StringIO()):
        truth.createIndex()
    predictions = list(predictions)
    empty = {"ap": 0.0, "ap50": 0.0, "ap75": 0.0}
    if not predictions:
        return {**empty, "per_category": {SEG_CATEGORIES[i - 1]: {"ap": 0.0, "ap50": 0.0} for i in category_ids}}
    with contextlib.redirect_stdout(io.StringIO()):
        result = truth.loadRes(predictions)
        evaluation = COCOeval(truth, result, "segm")
        evaluation.params.catIds = list(category_ids)
        evaluation.evaluate()
        evaluation.accumulate()
        evaluation.summarize()
    precision = evaluation.eval["precision"]  # (IoU thresholds, recall, categories, areas, max dets)
    per_category = {}
    for k, cid in enumerate(evaluation.params.catIds):
        p_all, p_50 = precision[:, :, k, 0, -1], precision[0, :, k, 0, -1]
        per_category[SEG_CATEGORIES[cid - 1]] = {
            "ap": float(p_all[p_all > -1].mean()) if np.any(p_all > -1) else None,
            "ap50": float(p_50[p_50 > -1].mean()) if np.any(p_50 > -1) else None,
        }
    stats = evaluation.stats
    return {"ap": float(stats[0]), "ap50": float(stats[1]), "ap75": float(stats[2]), "per_category": per_category}
