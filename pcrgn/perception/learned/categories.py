"""The one category table shared by the collector, training, evaluation and the runtime.

COCO category ids are 1-based positions in `SEG_CATEGORIES`; 0 is background in the network.
Objects come first (the AP goals are over them), then the furniture that RSPC and placement use.
"""

from __future__ import annotations

from pcrgn.sim.assets.furniture import FURNITURE_CATEGORIES
from pcrgn.sim.assets.objects import CATEGORIES as OBJECT_CATEGORIES

SEG_CATEGORIES: tuple[str, ...] = tuple(OBJECT_CATEGORIES) + tuple(FURNITURE_CATEGORIES)
"""Every category the segmenter knows, in COCO-id order (id = index + 1)."""

OBJECT_IDS: tuple[int, ...] = tuple(range(1, len(OBJECT_CATEGORIES) + 1))
"""COCO ids of the graspable object categories (the ones the AP goals average over)."""

FRAME_SIZE = (480, 640)
"""(height, width) of the agent's head and hand frames, which the segmenter is given."""

NETWORK_SCALE = 2
"""The shipped network's default: the agent's 640x480 frames downsampled by this factor (320x240)."""

SCALES = (1, 2)
"""Factors a data set can be collected at: 640x480 as rendered, or 320x240."""

MIN_AREA = 16
"""Instances smaller than this many pixels at network resolution are marked `iscrowd` (ignored
by training and by COCO's AP): a few pixels carry no shape, and the agent closes in on what it
wants before it needs a mask (an apple 4 m away is about 6x6 px at 320x240)."""


def min_area(scale: int) -> int:
    """`MIN_AREA` in pixels of a set collected at `scale`: the same instances are ignored at 640x480
    (64 px) as at 320x240 (16 px)."""
    if scale not in SCALES:
        raise ValueError(f"collection scale must be one of {SCALES}, got {scale}")
    return MIN_AREA * (NETWORK_SCALE // scale) ** 2


def category_id(category: str) -> int:
    """The COCO id of `category`; ValueError listing the known ones."""
    try:
        return SEG_CATEGORIES.index(category) + 1
    except ValueError:
        raise ValueError(f"unknown segmentation category {category!r}; known: {', '.join(SEG_CATEGORIES)}") from None


def coco_categories() -> list[dict]:
    """The `categories` list of a COCO file, with a supercategory of object or furniture."""
    return [
        {"id": i + 1, "name": name, "supercategory": "object" if i < len(OBJECT_CATEGORIES) else "furniture"}
        for i, name in enumerate(SEG_CATEGORIES)
    ]
