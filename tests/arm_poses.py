"""Named arm configurations the arm tests share."""

from __future__ import annotations

import numpy as np

HAND_FORWARD = np.array((0.0, 0.0, 5.38, 5.47, 0.0, 2.45, 0.0))
"""The arm's first rest: the lift lowest, the hand 0.55 m ahead of the base and 0.50 m high, pointing
forward and 45 degrees down, clear of everything on a bare base: where tests put boxes at the hand."""
