"""A collected COCO set as training samples: images in memory, masks decoded per sample, augmentation.

A set collected at 640x480 trains a network whose input is 320x240 on two kinds of sample: the
whole frame block-averaged to the input, exactly as the runtime feeds a 320x240 network, and a
320x240 window at full resolution, the scale at which that network, anchors unchanged in pixels,
sees whole 640x480 frames (`YolactConfig.at_input`). Each step costs what a 320x240 step costs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image
from pycocotools import mask as mask_utils

from pcrgn.perception.learned.categories import MIN_AREA, OBJECT_IDS, SEG_CATEGORIES
from pcrgn.perception.learned.image import downsample_labels, downsample_rgb
from pcrgn.perception.learned.loss import Target

WHOLE_FRAME = 0.5
"""Chance that a sample of a set larger than the network's input is the whole frame, downsampled."""


class SegDataset:
    """The images and annotations of a collected folder (`images/`, `annotations.json`)."""

    def __init__(self, root: Path | str, limit: int | None = None):
        root = Path(root)
        path = root / "annotations.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path} not found: collect a set with `pcrgn seg collect --out {root}`")
        coco = json.loads(path.read_text())
        names = [c["name"] for c in sorted(coco["categories"], key=lambda c: c["id"])]
        if tuple(names) != SEG_CATEGORIES:
            raise ValueError(f"{path}: its category table differs from the segmenter's (SEG_CATEGORIES)")
        self.root = root
        self.images_info = sorted(coco["images"], key=lambda i: i["id"])[:limit]
        keep = {i["id"] for i in self.images_info}
        self.annotations: dict[int, list[dict]] = {i: [] for i in keep}
        for a in coco["annotations"]:
            if a["image_id"] in keep:
                self.annotations[a["image_id"]].append(a)
        self.images = np.stack([np.asarray(Image.open(root / i["file_name"]).convert("RGB")) for i in self.images_info])
        self.height, self.width = self.images.shape[1:3]

    def __len__(self) -> int:
        return len(self.images_info)

    def sample(
        self, index: int, rng: np.random.Generator | None = None, size: tuple[int, int] | None = None
    ) -> tuple[torch.Tensor, Target]:
        """Image (3, H, W) in 0..1 and its target; augmented when `rng` is given. With `size` (h, w),
        a whole fraction of the images' own, and `rng`: the whole frame downsampled to `size` or a
        window of that size at full resolution (module docstring)."""
        anns = self.annotations[self.images_info[index]["id"]]
        rgb = self.images[index]
        if anns:
            masks = mask_utils.decode([a["segmentation"] for a in anns]).transpose(2, 0, 1)
        else:
            masks = np.zeros((0, self.height, self.width), dtype=np.uint8)
        classes = torch.tensor([a["category_id"] - 1 for a in anns], dtype=torch.long)
        if rng is not None and size is not None and size != (self.height, self.width):
            rgb, masks = reduce_to_input(rgb, masks, anns, size, rng)
        image = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float() / 255.0
        masks = torch.from_numpy(np.ascontiguousarray(masks)).float()
        if rng is not None:
            image, masks = augment(image, masks, rng)
        return image, make_target(masks, classes)


def reduce_to_input(
    rgb: np.ndarray, masks: np.ndarray, anns: list[dict], size: tuple[int, int], rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The frame at `size`: downsampled whole (`WHOLE_FRAME` of the time), else a full-resolution
    window holding the centre of a random object instance (anywhere in it), or anywhere if none."""
    (h, w), (height, width) = size, rgb.shape[:2]
    factor = width // w
    if factor < 1 or (height, width) != (h * factor, w * factor):
        raise ValueError(f"images {width}x{height} are not a whole multiple of the network's input {w}x{h}")
    if rng.random() < WHOLE_FRAME:
        return downsample_rgb(rgb, factor), downsample_labels(masks, factor)
    objects = [a for a in anns if a["category_id"] in OBJECT_IDS and not a["iscrowd"]]
    if objects:
        x, y, bw, bh = objects[int(rng.integers(len(objects)))]["bbox"]
        cx, cy = x + bw / 2, y + bh / 2
        y0 = int(np.clip(cy - rng.uniform(0, h), 0, height - h))
        x0 = int(np.clip(cx - rng.uniform(0, w), 0, width - w))
    else:
        y0, x0 = int(rng.integers(0, height - h + 1)), int(rng.integers(0, width - w + 1))
    return rgb[y0 : y0 + h, x0 : x0 + w], masks[:, y0 : y0 + h, x0 : x0 + w]


def make_target(masks: torch.Tensor, classes: torch.Tensor) -> Target:
    """Boxes from the masks themselves (so crops and flips need no box bookkeeping); empty masks dropped,
    small ones marked crowd."""
    area = masks.sum(dim=(1, 2))
    present = area > 0
    masks, classes, area = masks[present], classes[present], area[present]
    h, w = masks.shape[-2:]
    if len(masks) == 0:
        return Target(torch.zeros((0, 4)), classes, masks, torch.zeros(0, dtype=torch.bool))
    rows, cols = masks.amax(dim=2) > 0, masks.amax(dim=1) > 0
    ys, xs = torch.arange(h), torch.arange(w)
    y1 = torch.where(rows, ys, h).amin(dim=1)
    y2 = torch.where(rows, ys, -1).amax(dim=1) + 1
    x1 = torch.where(cols, xs, w).amin(dim=1)
    x2 = torch.where(cols, xs, -1).amax(dim=1) + 1
    boxes = torch.stack([x1 / w, y1 / h, x2 / w, y2 / h], dim=1).float()
    return Target(boxes, classes, masks, area < MIN_AREA)


def augment(image: torch.Tensor, masks: torch.Tensor, rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Horizontal flip; a zoom into a random crop (half the time, up to 1.6x); brightness, contrast and
    per-channel gain jitter."""
    if rng.random() < 0.5:
        image, masks = image.flip(-1), masks.flip(-1)
    h, w = image.shape[-2:]
    if rng.random() < 0.5:
        zoom = rng.uniform(1.0, 1.6)
        ch, cw = round(h / zoom), round(w / zoom)
        y0, x0 = int(rng.integers(0, h - ch + 1)), int(rng.integers(0, w - cw + 1))
        image = F.interpolate(image[None, :, y0 : y0 + ch, x0 : x0 + cw], size=(h, w), mode="bilinear")[0]
        if len(masks):
            masks = F.interpolate(masks[None, :, y0 : y0 + ch, x0 : x0 + cw], size=(h, w), mode="nearest")[0]
    gain = torch.from_numpy(rng.uniform(0.9, 1.1, size=(3, 1, 1))).float()
    brightness, contrast = rng.uniform(-0.1, 0.1), rng.uniform(0.8, 1.2)
    mean = image.mean()
    image = ((image - mean) * contrast + mean + brightness) * gain
    return image.clamp(0.0, 1.0), masks


def collected_views(folder: Path) -> tuple[list[np.ndarray], list[dict], list[dict]]:
    """(images, COCO image entries, annotations) of a collected folder, to score or harvest whole."""
    data = SegDataset(folder)
    annotations = [a for info in data.images_info for a in data.annotations[info["id"]]]
    return list(data.images), data.images_info, annotations


def collate(samples: list[tuple[torch.Tensor, Target]]) -> tuple[torch.Tensor, list[Target]]:
    return torch.stack([s[0] for s in samples]), [s[1] for s in samples]
