"""Camera pictures: RGB, a colour-mapped depth, and a segmentation overlay with labels."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pcrgn.geometry.frame import Frame


def depth_colours(depth: np.ndarray, max_depth: float | None = None) -> np.ndarray:
    """(H, W, 3) uint8 turbo colour map of depth; invalid pixels black."""
    valid = np.isfinite(depth)
    top = max_depth or (float(depth[valid].max()) if valid.any() else 1.0)
    scaled = np.clip(np.where(valid, depth, 0.0) / max(top, 1e-6), 0.0, 1.0)
    rgb = (plt.get_cmap("turbo")(scaled)[..., :3] * 255).astype(np.uint8)
    rgb[~valid] = 0
    return rgb


def instance_colours(ids: np.ndarray) -> np.ndarray:
    """(..., 3) float RGB (0-255) of each instance id: a fixed hash, so an id keeps its colour."""
    ids = np.asarray(ids, dtype=np.int64)
    return np.stack([(ids * 97) % 255, (ids * 57 + 80) % 255, (ids * 151 + 40) % 255], axis=-1).astype(float)


def label_mask(ax, mask: np.ndarray, text: str, alpha: float = 0.4) -> None:
    """Write `text` at the centre of `mask`'s pixels, white on a translucent black box."""
    rows, cols = np.nonzero(mask)
    box = {"facecolor": "black", "alpha": alpha, "pad": 1, "lw": 0}
    ax.text(cols.mean(), rows.mean(), text, fontsize=6, color="white", ha="center", bbox=box)


def segmentation_overlay(rgb: np.ndarray, segmentation: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """The RGB image with each instance tinted by a colour derived from its id."""
    ids = segmentation.astype(np.int64)
    palette = instance_colours(ids)
    mixed = np.where(ids[..., None] > 0, (1 - alpha) * rgb + alpha * palette, rgb)
    return mixed.astype(np.uint8)


def save_frame_strip(path: Path, frame: Frame) -> Path:
    """RGB | depth | segmentation (when the frame has it), labelled, as one PNG."""
    panels = [("RGB", frame.rgb), ("depth (m)", depth_colours(frame.depth))]
    if frame.segmentation is not None:
        panels.append(("instances", segmentation_overlay(frame.rgb, frame.segmentation)))
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4.2), dpi=110)
    for ax, (name, image) in zip(np.atleast_1d(axes), panels):
        ax.imshow(image)
        ax.set_title(f"{frame.camera} camera: {name}")
        ax.axis("off")
    if frame.segmentation is not None and frame.instances:
        ax = np.atleast_1d(axes)[-1]
        for instance, (category, name) in frame.instances.items():
            mask = frame.segmentation == instance
            if mask.sum() > 150 and category != "wall":
                label_mask(ax, mask, name)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
