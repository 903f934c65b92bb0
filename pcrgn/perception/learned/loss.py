"""YOLACT's training losses (Section 3 and its code): class with online hard negative mining,
box smooth-L1, mask BCE cropped to the box, and the semantic-segmentation auxiliary loss."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from pcrgn.perception.learned.boxes import box_iou, centre_to_corners, encode, match
from pcrgn.perception.learned.postprocess import box_crop


@dataclass(frozen=True)
class LossConfig:
    """Loss weights and matching thresholds (YOLACT's defaults where it has them)."""

    positive_iou: float = 0.5
    negative_iou: float = 0.4
    claimed_anchors: int = 1
    """Anchors each box claims as positives whatever their IoU, down to `claim_floor` (`boxes.match`)."""
    claim_floor: float = 0.3
    crowd_iou: float = 0.7
    """Anchors overlapping an ignored (crowd) instance this much are neither positive nor negative."""
    negatives_per_positive: int = 3
    box_weight: float = 1.5
    mask_weight: float = 2.0
    """Per-instance mean BCE in the box (YOLACT sums and uses 6.125 on its own normalisation)."""
    semantic_weight: float = 1.0
    max_masks: int = 100
    """Positives per image whose mask is trained (a random subset when more)."""

    def __post_init__(self):
        if self.claimed_anchors < 1:
            raise ValueError(f"each box claims at least its best anchor, got claimed_anchors={self.claimed_anchors}")
        if not 0.0 <= self.claim_floor <= self.positive_iou:
            raise ValueError(f"claim_floor must be in [0, positive_iou], got {self.claim_floor}")


@dataclass
class Target:
    """One image's ground truth at network resolution."""

    boxes: torch.Tensor
    """(G, 4) normalised corners."""
    classes: torch.Tensor
    """(G,) 0-based category index."""
    masks: torch.Tensor
    """(G, H, W) float 0/1."""
    crowd: torch.Tensor
    """(G,) bool: ignored instances (too small)."""


def yolact_loss(
    outputs: dict[str, torch.Tensor],
    anchors: torch.Tensor,
    targets: list[Target],
    config: LossConfig = LossConfig(),
    generator: torch.Generator | None = None,
) -> dict[str, torch.Tensor]:
    """The loss terms (`classes`, `boxes`, `masks`, `semantic`) and their weighted `total`."""
    proto_hw = outputs["prototypes"].shape[-2:]
    labels, box_targets, positive_index, positive_truth = [], [], [], []
    for target in targets:
        real = ~target.crowd
        truth_index, label = match(
            target.boxes[real],
            anchors,
            config.positive_iou,
            config.negative_iou,
            config.claimed_anchors,
            config.claim_floor,
        )
        if target.crowd.any():
            crowd_iou = box_iou(centre_to_corners(anchors), target.boxes[target.crowd]).max(dim=1).values
            label[(label == 0) & (crowd_iou > config.crowd_iou)] = -1
        real_index = real.nonzero().flatten()
        cls = label.clone()  # -1 neutral, 0 background; positives get their class + 1
        if len(real_index):
            cls[label == 1] = target.classes[real_index][truth_index[label == 1]] + 1
        labels.append(cls)
        positives = (label == 1).nonzero().flatten()
        box_targets.append(encode(target.boxes[real_index][truth_index[positives]], anchors[positives]))
        positive_index.append(positives)
        positive_truth.append(real_index[truth_index[positives]])
    labels = torch.stack(labels)  # (B, A): -1 neutral, 0 background, c+1 class
    num_pos = max(int((labels > 0).sum()), 1)

    # Classes: every positive, and the hardest negatives (by background loss), 3 per positive.
    logits = outputs["classes"]
    with torch.no_grad():
        background_loss = torch.logsumexp(logits, dim=-1) - logits[..., 0]
        background_loss[labels != 0] = -1.0
        rank = background_loss.argsort(dim=1, descending=True).argsort(dim=1)
        per_image_pos = (labels > 0).sum(dim=1, keepdim=True)
        hard = (rank < config.negatives_per_positive * per_image_pos.clamp(min=1)) & (labels == 0)
    chosen = (labels > 0) | hard
    class_loss = F.cross_entropy(logits[chosen], labels[chosen], reduction="sum") / num_pos

    # Boxes: smooth-L1 on the positives' encoded offsets.
    deltas = torch.cat([outputs["boxes"][b, idx] for b, idx in enumerate(positive_index)])
    box_loss = F.smooth_l1_loss(deltas, torch.cat(box_targets), reduction="sum") / num_pos

    # Masks: BCE at prototype resolution, within each instance's box, averaged per instance.
    mask_terms = []
    for b, (idx, truth) in enumerate(zip(positive_index, positive_truth)):
        if len(idx) == 0:
            continue
        if len(idx) > config.max_masks:
            pick = torch.randperm(len(idx), generator=generator)[: config.max_masks]
            idx, truth = idx[pick], truth[pick]
        target = targets[b]
        gt = F.interpolate(target.masks[None], size=proto_hw, mode="area")[0][truth]
        gt = (gt >= 0.5).float()
        logits_m = torch.einsum("khw,nk->nhw", outputs["prototypes"][b], outputs["coefficients"][b, idx])
        crop = box_crop(target.boxes[truth], proto_hw)
        bce = F.binary_cross_entropy_with_logits(logits_m, gt, reduction="none") * crop
        mask_terms.append(bce.sum(dim=(1, 2)) / crop.sum(dim=(1, 2)).clamp(min=1.0))
    mask_loss = torch.cat(mask_terms).mean() if mask_terms else outputs["prototypes"].sum() * 0.0

    # Semantic segmentation on P3: one binary map per class.
    semantic = outputs["semantic"]
    sem_target = torch.zeros_like(semantic)
    for b, target in enumerate(targets):
        if len(target.classes):
            small = F.interpolate(target.masks[None], size=semantic.shape[-2:], mode="area")[0]
            for c in target.classes.unique():
                sem_target[b, c] = small[target.classes == c].amax(dim=0)
    semantic_loss = F.binary_cross_entropy_with_logits(semantic, (sem_target >= 0.5).float()) * semantic.shape[1]

    terms = {"classes": class_loss, "boxes": box_loss, "masks": mask_loss, "semantic": semantic_loss}
    terms["total"] = (
        class_loss
        + config.box_weight * box_loss
        + config.mask_weight * mask_loss
        + config.semantic_weight * semantic_loss
    )
    return terms
