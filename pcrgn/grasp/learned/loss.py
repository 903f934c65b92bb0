"""The grasp network's loss: GSNet's terms and weights (graspness, approach views, crop scores, widths)."""

from __future__ import annotations

import torch
from torch.nn.functional import smooth_l1_loss

from pcrgn.grasp.learned.model import GraspNetwork

LOSS_TERMS = ("graspness", "views", "scores", "widths", "total")
WEIGHTS = {"graspness": 10.0, "views": 100.0, "scores": 15.0, "widths": 10.0}
"""GSNet's weights of its terms (its objectness term has no counterpart: the input is the target)."""


def grasp_loss(network: GraspNetwork, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Each term (smooth L1, mean over its elements) and their weighted total, for a collated batch."""
    features, graspness = network(batch["points"])
    views = network.views(features, batch["seeds"])
    scores, widths = network.grasps(batch["points"], features, batch["seeds"], batch["frames"])
    positive = batch["crop_score"] > 0
    terms = {
        "graspness": smooth_l1_loss(graspness, batch["graspness"]),
        "views": smooth_l1_loss(views, batch["view_target"]),
        "scores": smooth_l1_loss(scores, batch["crop_score"]),
        "widths": smooth_l1_loss(widths[positive], batch["crop_width"][positive])
        if positive.any()
        else widths.sum() * 0.0,
    }
    terms["total"] = sum(WEIGHTS[k] * v for k, v in terms.items())
    return terms
