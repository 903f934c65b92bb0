"""Training of the grasp network: resumable, validated, logged (`pcrgn grasp train`).

One dataset folder holds the train and val houses' pieces; training draws train pieces, validation
scores the first `val_limit` val pieces. The run folder (`pcrgn.training.Run`) holds the config,
the log, `checkpoint.pt` (written atomically every `checkpoint_every` steps), `best.pt` (the
weights with the best validation top-1 label score), `history.json` and `curves.png`. The batch
of step s is drawn from `np.random.default_rng([seed, s])`, so a resumed run sees exactly the
batches it would have.

Validation decodes each val piece's grasps as the detector does and looks them up in the labels
(`decode.label_scores`): the mean label score (0..50, scene collisions included) of the top grasp
and of the top 10, on the fused hand views and on the head view alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch

from pcrgn.grasp.learned.data import LABEL_KINDS, GraspPieces, collate
from pcrgn.grasp.learned.decode import decode, label_scores
from pcrgn.grasp.learned.grasp_weights import load_weights, save_weights
from pcrgn.grasp.learned.loss import LOSS_TERMS, grasp_loss
from pcrgn.grasp.learned.model import GraspNetConfig, GraspNetwork
from pcrgn.sim.splits import split_seeds
from pcrgn.training import LossLog, Run, TrainingConfig, optimiser_step, plot_curves, start_state

VAL_TERMS = {"top1": "top-1 label score", "top10": "top-10 mean", "head_top1": "top-1, head view only"}


@dataclass(frozen=True)
class GraspTrainConfig(TrainingConfig):
    """How the grasp network is trained."""

    batch_size: int = 4
    lr: float = 1e-3
    checkpoint_every: int = 50
    threads: int = 1
    val_limit: int = 100
    """Val pieces scored at each evaluation (the first ones)."""
    head_share: float = 0.25
    """Share of samples that show the head view alone (the detector should work from it)."""
    label: str = "quality"
    """Graspness targets: quality (eq. 3) or plain (GSNet's), for the ablation."""
    model: GraspNetConfig = field(default_factory=GraspNetConfig)

    counts: ClassVar[tuple[str, ...]] = (*TrainingConfig.counts, "val_limit")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0 <= self.head_share <= 1:
            raise ValueError(f"GraspTrainConfig.head_share must be in [0, 1], got {self.head_share}")
        if self.label not in LABEL_KINDS:
            raise ValueError(f"unknown label kind {self.label!r}; known: {', '.join(LABEL_KINDS)}")


def validate(network: GraspNetwork, pieces: GraspPieces, limit: int) -> dict:
    """Mean label scores of the decoded grasps on the first `limit` pieces (module docstring)."""
    network.eval()
    top1, top10, head_top1 = [], [], []
    config = network.config
    for i in range(min(limit, len(pieces))):
        for head in (False, True):
            cloud = pieces.cloud(i, config, np.random.default_rng([1, i]), head=head, augment=False)
            scores = label_scores(decode(network, cloud.points, pieces.grid), cloud, pieces.grid)
            if head:
                head_top1.append(scores[0])
            else:
                top1.append(scores[0])
                top10.append(scores[:10].mean())
    network.train()
    return {"top1": float(np.mean(top1)), "top10": float(np.mean(top10)), "head_top1": float(np.mean(head_top1))}


def train(
    data: Path,
    out: Path,
    config: GraspTrainConfig = GraspTrainConfig(),
    init: Path | None = None,
    seeds: tuple[list[int], list[int]] | None = None,
) -> dict:
    """Train (or resume) a run in `out` on the train and val pieces in `data`; the run's summary.

    `init`: a weights file to start a new run from (e.g. the shipped detector); ignored on resume.
    `seeds`: (train, val) scene seeds instead of the train and val splits."""
    torch.set_num_threads(config.threads)
    train_seeds, val_seeds = seeds or (split_seeds("train"), split_seeds("val"))
    train_set = GraspPieces(data, seeds=train_seeds, label=config.label)
    val_set = GraspPieces(data, seeds=val_seeds, label=config.label)
    if train_set.network_grid() != {k: getattr(config.model, k) for k in ("views", "angles", "depths")}:
        raise ValueError(f"{data}'s labels use the grid {train_set.network_grid()}, not the model's")
    run = Run(out, config.to_dict())
    torch.manual_seed(config.seed)  # the initial weights
    network = GraspNetwork(config.model)
    optimiser = torch.optim.AdamW(network.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    what = f"on {len(train_set)} pieces, validating on {len(val_set)}"
    state = start_state(run, network, optimiser, "best", init, load_weights, what)
    losses = LossLog(LOSS_TERMS, config.log_every, config.steps)
    started = time.perf_counter() - state["wall"]
    while state["step"] < config.steps:
        step = state["step"]
        for group in optimiser.param_groups:
            group["lr"] = config.rate(step)
        rng = np.random.default_rng([config.seed, step])
        picks = rng.choice(len(train_set), size=min(config.batch_size, len(train_set)), replace=False)
        batch = collate([train_set.sample(int(i), config.model, rng, config.head_share) for i in picks])
        terms = grasp_loss(network, batch)
        optimiser_step(network, optimiser, terms["total"])
        state["step"] = step = step + 1
        state["wall"] = time.perf_counter() - started
        losses.add(run, state, terms)
        if step % config.eval_every == 0 or step == config.steps:
            metrics = validate(network, val_set, config.val_limit)
            state["history"]["val"].append({"step": step, **metrics})
            run.log(f"val step {step}: " + " ".join(f"{k} {v:.2f}" for k, v in metrics.items()))
            if metrics["top1"] > state["best"]:
                state["best"] = metrics["top1"]
                save_weights(run.folder / "best.pt", network, {"step": step, "val": metrics, "label": config.label})
                run.log(f"best so far: saved best.pt (step {step})")
            plot_curves(state["history"], run.folder / "curves.png", LOSS_TERMS, VAL_TERMS, "label score (0..50)")
        if step % config.checkpoint_every == 0 or step == config.steps:
            run.checkpoint(network, optimiser, state)
    summary = {"steps": state["step"], "best_val_top1": state["best"], "wall_s": round(state["wall"], 1)}
    run.log(f"done: {summary}")
    return summary
