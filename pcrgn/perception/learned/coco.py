"""COCO records of collected frames: instance annotations with RLE masks, the merged file, counts.

One annotation per simulator instance visible in a frame (objects and furniture; walls, floor
and robot are background). Instances under `MIN_AREA` pixels are kept as ``iscrowd = 1`` so
that training and COCO's AP ignore them instead of counting them as misses.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils

from pcrgn.perception.learned.categories import MIN_AREA, OBJECT_IDS, SEG_CATEGORIES, category_id, coco_categories
from pcrgn.sim.house.spec import Instance

MAX_VIEWS = 10_000
"""Views per scene are numbered below this: image id = scene seed * MAX_VIEWS + view index."""
MAX_INSTANCES = 1_000
"""Annotation id = image id * MAX_INSTANCES + the annotation's position in its image."""


def image_id(scene_seed: int, view: int) -> int:
    if not 0 <= view < MAX_VIEWS:
        raise ValueError(f"view index must be in [0, {MAX_VIEWS}), got {view}")
    return scene_seed * MAX_VIEWS + view


def file_name(scene_seed: int, view: int) -> str:
    """The image's path relative to the dataset folder."""
    return f"images/{scene_seed:03d}_{view:03d}.png"


def encode_mask(mask: np.ndarray) -> dict:
    """A COCO RLE of a boolean (H, W) mask, its counts as str (JSON-ready)."""
    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    rle["counts"] = rle["counts"].decode("ascii")
    return rle


def decode_mask(rle: dict) -> np.ndarray:
    """The boolean (H, W) mask of a COCO RLE (counts as str or bytes)."""
    counts = rle["counts"]
    rle = {"size": rle["size"], "counts": counts.encode("ascii") if isinstance(counts, str) else counts}
    return mask_utils.decode(rle).astype(bool)


def annotate(labels: np.ndarray, instances: tuple[Instance, ...], image: int, min_area: int = MIN_AREA) -> list[dict]:
    """COCO annotations of an instance-id image (0 = background; ids index `instances` from 1);
    instances under `min_area` pixels are crowd."""
    annotations = []
    ids, areas = np.unique(labels, return_counts=True)
    for instance_id, area in zip(ids.tolist(), areas.tolist()):
        if instance_id <= 0:
            continue
        instance = instances[instance_id - 1]
        if instance.kind == "wall":
            continue
        mask = labels == instance_id
        rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
        bbox = [int(cols[0]), int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1)]
        annotations.append(
            {
                "id": image * MAX_INSTANCES + len(annotations),
                "image_id": image,
                "category_id": category_id(instance.category),
                "segmentation": encode_mask(mask),
                "area": int(area),
                "bbox": bbox,
                "iscrowd": int(area < min_area),
                "instance_id": int(instance_id),
            }
        )
    return annotations


def image_entry(scene_seed: int, view: int, width: int, height: int, camera: str, randomized: bool, **extra) -> dict:
    """The COCO `images` entry of a view, with where it came from."""
    return {
        "id": image_id(scene_seed, view),
        "file_name": file_name(scene_seed, view),
        "width": int(width),
        "height": int(height),
        "scene_seed": int(scene_seed),
        "view": int(view),
        "camera": camera,
        "randomized": bool(randomized),
        **extra,
    }


def coco_dataset(images: Iterable[dict], annotations: Iterable[dict], info: dict | None = None) -> dict:
    """A COCO dataset dict (loadable by `pycocotools.coco.COCO` once assigned to `.dataset`)."""
    images = sorted(images, key=lambda e: e["id"])
    annotations = sorted(annotations, key=lambda a: a["id"])
    return {"info": info or {}, "images": images, "annotations": annotations, "categories": coco_categories()}


def category_image_counts(annotations: Iterable[dict]) -> dict[str, int]:
    """Per category name (all of `SEG_CATEGORIES`), the number of images holding at least one
    non-crowd annotation of it."""
    seen: dict[int, set[int]] = {i + 1: set() for i in range(len(SEG_CATEGORIES))}
    for a in annotations:
        if not a["iscrowd"]:
            seen[a["category_id"]].add(a["image_id"])
    return {SEG_CATEGORIES[i - 1]: len(images) for i, images in seen.items()}


def dataset_stats(dataset: dict) -> dict:
    """Images, scenes, per-camera counts, and per-category image and instance counts."""
    annotations = dataset["annotations"]
    counts = category_image_counts(annotations)
    instances = dict.fromkeys(SEG_CATEGORIES, 0)
    for a in annotations:
        if not a["iscrowd"]:
            instances[SEG_CATEGORIES[a["category_id"] - 1]] += 1
    cameras: dict[str, int] = {}
    for entry in dataset["images"]:
        cameras[entry["camera"]] = cameras.get(entry["camera"], 0) + 1
    objects = [SEG_CATEGORIES[i - 1] for i in OBJECT_IDS]
    return {
        "images": len(dataset["images"]),
        "scenes": sorted({e["scene_seed"] for e in dataset["images"]}),
        "cameras": cameras,
        "annotations": len(annotations),
        "crowd_annotations": sum(a["iscrowd"] for a in annotations),
        "images_per_category": counts,
        "instances_per_category": instances,
        "min_object_images": min(counts[name] for name in objects),
    }


def write_json(path: Path, value, indent: int | None = None) -> None:
    """Write JSON atomically (a temporary file renamed into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    temporary.write_text(json.dumps(value, indent=indent, separators=None if indent else (",", ":")))
    os.replace(temporary, path)
