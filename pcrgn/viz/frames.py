"""Camera pictures: RGB, depth in metres on each camera's fixed scale, and a segmentation overlay with labels.

Each camera's depth is coloured on one scale that never changes (`DEPTH_SCALES`), so two pictures
from one camera compare by colour: the head's is the sensor's whole range, the hand's the reach of
the arm. Pixels with no reading (nothing within the sensor's range) are grey, a colour the depth
map never uses.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.patches import Patch
from PIL import Image, ImageDraw

from pcrgn.geometry.frame import Frame
from pcrgn.sim.sensors import MAX_DEPTH
from pcrgn.viz.labels import place_label

DEPTH_MAP = "turbo"
NO_READING = (128, 128, 128)
"""The colour of depth pixels without a reading."""
DEPTH_SCALES = {"head": MAX_DEPTH, "hand": 1.0}
"""The top of each camera's depth scale (m). The hand looks at its target from 0.3-0.6 m, which on
the head's 0-4 m would all be one blue; a reading beyond the top takes the top colour."""


def depth_colours(depth: np.ndarray, max_depth: float = MAX_DEPTH) -> np.ndarray:
    """(H, W, 3) uint8 colours of depth on the fixed scale 0..`max_depth` m; no reading grey."""
    valid = np.isfinite(depth)
    scaled = np.clip(np.where(valid, depth, 0.0) / max_depth, 0.0, 1.0)
    rgb = (plt.get_cmap(DEPTH_MAP)(scaled)[..., :3] * 255).astype(np.uint8)
    rgb[~valid] = NO_READING
    return rgb


def depth_colourbar(fig: plt.Figure, ax: plt.Axes, camera: str) -> None:
    """Under the depth image `ax`: a colour bar in metres on `camera`'s scale (an arrow at its top
    end where farther readings exist), and the key of the no-reading colour. The figure needs a
    bottom margin of about 0.6 inch for them."""
    top = DEPTH_SCALES[camera]
    cax = ax.inset_axes((0.02, -0.1, 0.55, 0.04))
    mappable = ScalarMappable(Normalize(0.0, top), DEPTH_MAP)
    extend = "max" if top < MAX_DEPTH else "neither"
    bar = fig.colorbar(mappable, cax=cax, orientation="horizontal", extend=extend)
    beyond = f", beyond {top:g} m the top colour" if top < MAX_DEPTH else ""
    bar.set_label(f"{camera} camera depth (m): fixed 0-{top:g} m scale{beyond}", fontsize=8, labelpad=1)
    bar.ax.tick_params(labelsize=7)
    no_reading = f"no reading\n(nothing within {MAX_DEPTH:g} m)"
    key = Patch(fc=np.array(NO_READING) / 255, ec="black", lw=0.5, label=no_reading)
    ax.legend(handles=[key], loc="upper left", bbox_to_anchor=(0.62, -0.06), fontsize=7, frameon=False)


def instance_colours(ids: np.ndarray) -> np.ndarray:
    """(..., 3) float RGB (0-255) of each instance id: a fixed hash, so an id keeps its colour."""
    ids = np.asarray(ids, dtype=np.int64)
    return np.stack([(ids * 97) % 255, (ids * 57 + 80) % 255, (ids * 151 + 40) % 255], axis=-1).astype(float)


def label_mask(ax: plt.Axes, mask: np.ndarray, text: str, alpha: float = 0.4) -> None:
    """Write `text` near the centre of `mask`'s pixels, white on a translucent black box, where it
    covers no other label of `ax` (else it is left out)."""
    rows, cols = np.nonzero(mask)
    box = {"facecolor": "black", "alpha": alpha, "pad": 1, "lw": 0}
    place_label(ax, cols.mean(), rows.mean(), text, fontsize=6, color="white", bbox=box)


def segmentation_overlay(rgb: np.ndarray, segmentation: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """The RGB image with each instance tinted by a colour derived from its id."""
    ids = segmentation.astype(np.int64)
    palette = instance_colours(ids)
    mixed = np.where(ids[..., None] > 0, (1 - alpha) * rgb + alpha * palette, rgb)
    return mixed.astype(np.uint8)


def frame_picture(frame: Frame, width: int = 320, alpha: float = 0.35) -> np.ndarray:
    """The frame's RGB, masks tinted where it has them, downscaled to about `width` pixels."""
    image = frame.rgb if frame.segmentation is None else segmentation_overlay(frame.rgb, frame.segmentation, alpha)
    step = max(1, image.shape[1] // width)
    return np.ascontiguousarray(image[::step, ::step])


def captioned(image: np.ndarray, text: str, height: int = 16) -> np.ndarray:
    """`image` under a black caption bar holding `text` in white."""
    picture = Image.new("RGB", (image.shape[1], image.shape[0] + height))
    picture.paste(Image.fromarray(image), (0, height))
    ImageDraw.Draw(picture).text((4, 2), text, fill="white")
    return np.asarray(picture)


def frame_strip(frame: Frame) -> plt.Figure:
    """RGB | depth (the camera's fixed scale, colour bar) | segmentation (when the frame has it)."""
    panels = [("RGB", frame.rgb), ("depth", depth_colours(frame.depth, DEPTH_SCALES[frame.camera]))]
    if frame.segmentation is not None:
        panels.append(("instances", segmentation_overlay(frame.rgb, frame.segmentation)))
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4.6), dpi=110)
    axes = np.atleast_1d(axes)
    for ax, (name, image) in zip(axes, panels):
        ax.imshow(image)
        ax.set_title(f"{frame.camera} camera: {name}, t = {frame.time:.1f} s")
        ax.axis("off")
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    depth_colourbar(fig, axes[1], frame.camera)
    if frame.segmentation is not None and frame.instances:
        # The largest instances are labelled first, so a crowded view keeps the labels that matter.
        sizes = {i: int((frame.segmentation == i).sum()) for i in frame.instances}
        for instance in sorted(sizes, key=sizes.get, reverse=True):
            category, name = frame.instances[instance]
            if sizes[instance] > 150 and category != "wall":
                label_mask(axes[-1], frame.segmentation == instance, name)
    return fig


def save_frame_strip(path: Path, frame: Frame) -> Path:
    """Write `frame_strip` as one PNG."""
    fig = frame_strip(frame)
    fig.savefig(path)
    plt.close(fig)
    return path
