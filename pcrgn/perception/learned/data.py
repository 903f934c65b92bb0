"""A collected COCO set as training samples: images in memory, masks decoded per sample, augmentation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image
from pycocotools import mask as mask_utils

from pcrgn.perception.learned.categories import MIN_AREA, SEG_CATEGORIES
from pcrgn.perception.learned.loss import Target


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

    def sample(self, index: int, rng: np.random.Generator | None = None) -> tuple[torch.Tensor, Target]:
        """Image (3, H, W) in 0..1 and its target; augmented when `rng` is given."""
        anns = self.annotations[self.images_info[index]["id"]]
        image = torch.from_numpy(self.images[index]).permute(2, 0, 1).float() / 255.0
        if anns:
            masks = torch.from_numpy(mask_utils.decode([a["segmentation"] for a in anns])).permute(2, 0, 1).float()
        else:
            masks = torch.zeros((0, self.height, self.width))
        classes = torch.tensor([a["category_id"] - 1 for a in anns], dtype=torch.long)
        if rng is not None:
            image, masks = augment(image, masks, rng)
        return image, make_target(masks, classes)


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


def collate(samples: list[tuple[torch.Tensor, Target]]) -> tuple[torch.Tensor, list[Target]]:
    return torch.stack([s[0] for s in samples]), [s[1] for s in samples]
