"""Crops of object detections for the second look (`verifier.py`): their geometry and their harvest.

A crop is a square window around a mask's extent, with some context, cut from the frame at its
own resolution and resized to `CROP_SIZE`: three colour channels and the mask as a fourth, so the
second look knows which thing in the window it is asked about. At full resolution a screwdriver
is tens of pixels long, where the network's class head sees it across a cell or two.

The harvest runs the segmenter over a collected set and labels each object detection by the
ground truth: the category of the instance it overlaps by mask IoU `SAME` or more, `NOT_OBJECT`
where it overlaps every instance by less than `OTHER` (a part of furniture, a shadow, a piece of
another object), and no label in between. Each ground-truth instance adds its own crop too, its
window jittered, so every category has clean examples besides the network's.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from pycocotools import mask as mask_utils

from pcrgn.perception.learned.categories import OBJECT_IDS, SEG_CATEGORIES

CROP_SIZE = 48
"""Side of a crop in pixels, after resizing."""
CONTEXT = 1.3
"""A crop's window is this many times the longer side of the mask's extent..."""
MIN_WINDOW = 24
"""...and at least this many pixels wide."""
NOT_OBJECT = len(OBJECT_IDS)
"""The label (after the object categories' 0-based indices) of a detection that is no object."""
LABELS: tuple[str, ...] = tuple(SEG_CATEGORIES[: len(OBJECT_IDS)]) + ("not_object",)
SAME, OTHER = 0.5, 0.25
"""Mask IoU with an instance from which a detection is that instance, and under which (with every
instance) it is no object."""
JITTER = 0.15
"""Ground-truth crops: the window's centre moves and its side scales by up to this fraction."""


def mask_extent(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """(x1, y1, x2, y2) of a boolean mask's pixels, exclusive of x2 and y2; None when it is empty."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return None
    return float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1)


def window(extent: tuple[float, float, float, float], shift=(0.0, 0.0), scale: float = 1.0) -> tuple[int, int, int]:
    """(x0, y0, side) of the square window around an extent: centred on it (moved by `shift`, in
    sides), `CONTEXT` times its longer side (times `scale`), at least `MIN_WINDOW`."""
    x1, y1, x2, y2 = extent
    side = max(MIN_WINDOW, round(CONTEXT * max(x2 - x1, y2 - y1) * float(scale)))
    cx, cy = (x1 + x2) / 2 + float(shift[0]) * side, (y1 + y2) / 2 + float(shift[1]) * side
    return round(cx - side / 2), round(cy - side / 2), side


def crop(rgb: np.ndarray, mask: np.ndarray, box: tuple[int, int, int]) -> np.ndarray:
    """(4, CROP_SIZE, CROP_SIZE) uint8: the window `box` (x0, y0, side) of the image and of the mask
    (255 inside), zero where the window leaves the frame, resized with antialiasing."""
    x0, y0, side = box
    h, w = mask.shape
    patch = np.zeros((side, side, 4), dtype=np.uint8)
    xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + side, w), min(y0 + side, h)
    if xa < xb and ya < yb:
        patch[ya - y0 : yb - y0, xa - x0 : xb - x0, :3] = rgb[ya:yb, xa:xb]
        patch[ya - y0 : yb - y0, xa - x0 : xb - x0, 3] = mask[ya:yb, xa:xb] * 255
    tensor = torch.from_numpy(patch).permute(2, 0, 1)[None].float()
    if side != CROP_SIZE:
        tensor = F.interpolate(tensor, size=(CROP_SIZE, CROP_SIZE), mode="bilinear", antialias=side > CROP_SIZE)
    return tensor[0].round().clamp(0, 255).to(torch.uint8).numpy()


def detection_label(mask_rle: dict, truth: list[dict]) -> int | None:
    """A detection's label from the view's object instances (COCO annotations, crowds left out):
    the best-overlapping one's category from IoU `SAME`, `NOT_OBJECT` under `OTHER`, else None."""
    if not truth:
        return NOT_OBJECT
    ious = np.asarray(mask_utils.iou([mask_rle], [a["segmentation"] for a in truth], [0] * len(truth)))[0]
    best = int(np.argmax(ious))
    if ious[best] >= SAME:
        return truth[best]["category_id"] - 1
    return NOT_OBJECT if ious[best] < OTHER else None


def view_samples(
    rgb: np.ndarray, detections: list[dict], annotations: list[dict], rng: np.random.Generator
) -> list[tuple[np.ndarray, int, int, float]]:
    """One view's samples: (crop, label, source, score), source 0 for a ground-truth instance (score
    1) and 1 for a detection. `detections` and `annotations` are COCO dicts with RLE masks; only
    object categories count."""
    truth = [a for a in annotations if a["category_id"] in OBJECT_IDS and not a["iscrowd"]]
    samples = []
    for source, items in ((0, truth), (1, [d for d in detections if d["category_id"] in OBJECT_IDS])):
        for item in items:
            mask = mask_utils.decode(item["segmentation"]).astype(bool)
            extent = mask_extent(mask)
            label = item["category_id"] - 1 if source == 0 else detection_label(item["segmentation"], truth)
            if extent is None or label is None:
                continue
            if source == 0:
                box = window(extent, rng.uniform(-JITTER, JITTER, 2), 1.0 + rng.uniform(-JITTER, JITTER))
            else:
                box = window(extent)
            samples.append((crop(rgb, mask, box), label, source, float(item.get("score", 1.0))))
    return samples


def harvest(folder: Path, out: Path, segmenter, seed: int = 0, progress: bool = True, part_views: int = 500) -> dict:
    """Crops of every view of a collected `folder`: its ground-truth object instances and the
    segmenter's object detections (at COCO's low bar), labelled; written to `out` (.npz) with
    `crops` (N, 4, S, S) uint8, `labels`, `sources` and the detections' `scores`. Returns counts.

    Resumable: every `part_views` views are saved in `<out>.parts/` with the jitter's random state
    after them, so a harvest interrupted and run again skips the parts it has and writes exactly
    what an uninterrupted one writes."""
    from pcrgn.parallel import job_progress
    from pcrgn.perception.learned.data import collected_views
    from pcrgn.perception.learned.evaluate import detections_to_coco

    images, entries, annotations = collected_views(folder)
    by_image: dict[int, list[dict]] = {e["id"]: [] for e in entries}
    for a in annotations:
        by_image[a["image_id"]].append(a)
    out = Path(out)
    parts = out.with_name(out.stem + ".parts")
    parts.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    arrays: list[dict[str, np.ndarray]] = []
    with job_progress("crops", "{task.fields[crops]} crops") as bar:
        task = bar.add_task("views", total=len(images), crops=0, visible=progress)
        for start in range(0, len(images), part_views):
            part = parts / f"{start:06d}.npz"
            if not part.is_file():
                samples = []
                for image, entry in zip(images[start : start + part_views], entries[start : start + part_views]):
                    found = detections_to_coco(entry["id"], segmenter.instances(image, entry["camera"]))
                    samples += view_samples(image, found, by_image[entry["id"]], rng)
                _save_samples(part, samples, json.dumps(rng.bit_generator.state))
            with np.load(part) as data:
                arrays.append({k: data[k] for k in data.files})
            rng.bit_generator.state = json.loads(str(arrays[-1].pop("rng_state")))
            bar.update(
                task, advance=len(images[start : start + part_views]), crops=sum(len(a["labels"]) for a in arrays)
            )
    merged = {k: np.concatenate([a[k] for a in arrays]) for k in _arrays([])} if arrays else _arrays([])
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **merged)
    shutil.rmtree(parts)
    return {"views": len(images), "crops": len(merged["labels"]), "from_detections": int(merged["sources"].sum())}


def _arrays(samples: list[tuple[np.ndarray, int, int, float]]) -> dict[str, np.ndarray]:
    crops, labels, sources, scores = zip(*samples) if samples else ((), (), (), ())
    return {
        "crops": np.stack(crops) if crops else np.zeros((0, 4, CROP_SIZE, CROP_SIZE), np.uint8),
        "labels": np.asarray(labels, dtype=np.int64),
        "sources": np.asarray(sources, dtype=np.int64),
        "scores": np.asarray(scores, dtype=np.float32),
    }


def _save_samples(path: Path, samples: list, rng_state: str) -> None:
    """One part of a harvest, written atomically, with the random state after it."""
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    np.savez_compressed(tmp, **_arrays(samples), rng_state=np.asarray(rng_state))
    tmp.replace(path)
