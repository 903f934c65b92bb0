"""Which grasps the robot can take from where it stands, asked of the referee as MoveIt would be.

With MOMA's arm a submitted grasp counts only where the arm can take it (IK at the pre-grasp and
the grasp, a free approach: `Client.grasp_refusals`), so the agents drop the others before they
submit. Each check costs IK, so the candidates are checked best first, a batch at a time, and the
search stops at the first `wanted` the arm accepts.
"""

from __future__ import annotations

import numpy as np

from pcrgn.bench.protocol import Client
from pcrgn.geometry.grasps import GraspSet

BATCH = 10
"""Grasps checked per request."""
MOST_CHECKED = 60
"""The most candidates checked for one submission; the rest are taken as refused."""


def takeable(
    client: Client,
    grasps: GraspSet,
    order: np.ndarray,
    wanted: int,
    most: int = MOST_CHECKED,
    stand: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """The first `wanted` indices of `order` (indices of `grasps`, best first) whose grasp the
    robot can take from where it stands, in that order; fewer when `most` checks find fewer. With
    `stand` (x, y, yaw; privileged agents only), as if the base stood there."""
    order = np.asarray(order, dtype=int)[:most]
    kept: list[int] = []
    for start in range(0, len(order), BATCH):
        batch = order[start : start + BATCH]
        if stand is None:
            refusals = client.grasp_refusals(grasps[batch])
        else:
            refusals = client.privileged.grasp_refusals_from(stand, grasps[batch])
        kept += [int(index) for index, refusal in zip(batch, refusals) if not refusal]
        if len(kept) >= wanted:
            break
    return np.array(kept[:wanted], dtype=int)
