"""Text labels that do not overlap: each is tried at a few offsets around its anchor and dropped
when every one of them would cover a label already on the same axes or leave the axes.

Call it after the figure's layout is final (after `tight_layout`), since overlaps are measured
in display pixels.
"""

from __future__ import annotations

from weakref import WeakKeyDictionary

import matplotlib.pyplot as plt
from matplotlib.text import Text
from matplotlib.transforms import Bbox

OFFSETS = ((0, 0), (0, 7), (0, -7), (12, 0), (-12, 0), (0, 14), (0, -14), (12, 7), (-12, -7), (12, -7), (-12, 7))
"""Points from the anchor, nearest first."""

_placed: WeakKeyDictionary[plt.Axes, list[Bbox]] = WeakKeyDictionary()


def place_label(ax: plt.Axes, x: float, y: float, text: str, pad: float = 1.0, **style) -> Text | None:
    """Write `text` centred near data point (x, y), inside `ax`, where it overlaps no label placed
    before on `ax`; returns the label, or None when there was no free place (it is left out)."""
    renderer = ax.figure.canvas.get_renderer()
    taken = _placed.setdefault(ax, [])
    frame = ax.get_window_extent(renderer)
    style = {"ha": "center", "va": "center", **style}
    for dx, dy in OFFSETS:
        label = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", **style)
        box = label.get_window_extent(renderer).expanded(1.0, 1.0).padded(pad)
        inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
        if inside and not any(box.overlaps(other) for other in taken):
            taken.append(box)
            return label
        label.remove()
    return None
