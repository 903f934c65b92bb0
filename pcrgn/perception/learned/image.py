"""From the agent's frames to the network's resolution (numpy only); masks come back at the
frame's own resolution from the mask assembly (`postprocess.py`).

The collector stores images exactly as the runtime will feed them, so train and test see the
same resampling.
"""

from __future__ import annotations

import numpy as np


def downsample_rgb(rgb: np.ndarray, factor: int) -> np.ndarray:
    """(H/f, W/f, 3) uint8: the mean of each f x f block (H and W must divide by f)."""
    if factor == 1:
        return rgb
    h, w, c = rgb.shape
    if h % factor or w % factor:
        raise ValueError(f"image {w}x{h} does not divide by the downsampling factor {factor}")
    if factor == 2:  # the runtime's case, in integers: the same values, a tenth of the time
        total = rgb[0::2, 0::2].astype(np.uint16) + rgb[0::2, 1::2] + rgb[1::2, 0::2] + rgb[1::2, 1::2]
        quotient, remainder = total >> 2, total & 3
        # rint of total / 4: up from a remainder of 3, and from 2 (a tie) to the even neighbour
        return (quotient + (remainder == 3) + ((remainder == 2) & (quotient & 1).astype(bool))).astype(np.uint8)
    blocks = rgb.reshape(h // factor, factor, w // factor, factor, c).astype(np.float32)
    return np.rint(blocks.mean(axis=(1, 3))).astype(np.uint8)


def downsample_labels(labels: np.ndarray, factor: int) -> np.ndarray:
    """(..., H/f, W/f): the label of each block's pixel nearest its centre (labels are never mixed),
    over the last two axes (a label image, or a stack of instance masks)."""
    if factor == 1:
        return labels
    h, w = labels.shape[-2:]
    if h % factor or w % factor:
        raise ValueError(f"labels {w}x{h} do not divide by the downsampling factor {factor}")
    return labels[..., factor // 2 :: factor, factor // 2 :: factor]
