"""Training of the segmenter: resumable, validated, logged (`pcrgn seg train`).

A run folder (`pcrgn.training.Run`) holds `config.json`, `log.txt`, `checkpoint.pt` (everything needed to resume,
written atomically every `checkpoint_every` steps), `best.pt` (the weights with the best
validation mask AP so far), `history.json` and `curves.png`. The batch of step s is drawn from
`np.random.default_rng([seed, s])`, so a resumed run sees exactly the batches it would have.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch

from pcrgn.perception.learned.data import SegDataset, collate
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.loss import LossConfig, yolact_loss
from pcrgn.perception.learned.model import Yolact, YolactConfig
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS, PostprocessConfig, detect
from pcrgn.perception.learned.segmenter_weights import load_weights, save_weights
from pcrgn.training import LossLog, Run, TrainingConfig, optimiser_step, start_state
from pcrgn.training import plot_curves as curves

LOSS_TERMS = ("classes", "boxes", "masks", "semantic", "total")


@dataclass(frozen=True)
class TrainConfig(TrainingConfig):
    """How a segmenter is trained."""

    weight_decay: float = 5e-4
    val_limit: int = 300
    """Validation images scored at each evaluation (the first ones of the val set)."""
    model: YolactConfig = field(default_factory=YolactConfig)
    loss: LossConfig = field(default_factory=LossConfig)

    counts: ClassVar[tuple[str, ...]] = (*TrainingConfig.counts, "val_limit")


def batch_for(dataset: SegDataset, config: TrainConfig, step: int):
    rng = np.random.default_rng([config.seed, step])
    indices = rng.choice(len(dataset), size=min(config.batch_size, len(dataset)), replace=False)
    size = (config.model.input_height, config.model.input_width)
    return collate([dataset.sample(int(i), rng, size) for i in indices])


def validate(model: Yolact, dataset: SegDataset, limit: int, post: PostprocessConfig = AP_POSTPROCESS) -> dict:
    """Mask AP over the object categories on the first `limit` images of `dataset`, each whole at
    its own size (a 640x480 set scores the network as `YolactConfig.at_input` ships it)."""
    model.eval()
    predictions = []
    count = min(limit, len(dataset))
    anchors = model.anchors_at(dataset.height, dataset.width)
    with torch.no_grad():
        for start in range(0, count, 8):
            images = torch.stack([dataset.sample(i)[0] for i in range(start, min(start + 8, count))])
            outputs = model(images)
            for offset, instances in enumerate(detect(outputs, anchors, images.shape[-2:], post)):
                predictions += detections_to_coco(dataset.images_info[start + offset]["id"], instances)
    model.train()
    infos = dataset.images_info[:count]
    annotations = [a for info in infos for a in dataset.annotations[info["id"]]]
    return mask_ap(infos, annotations, predictions)


def train(data: Path, val_data: Path, out: Path, config: TrainConfig = TrainConfig(), init: Path | None = None) -> dict:
    """Train (or resume) a run in `out`; returns the run's summary (best val AP, steps, wall time).

    `init`: a weights file to start a new run from (e.g. the shipped segmenter, to go on training
    in a later session, since checkpoints are not kept in the repository); ignored on resume."""
    torch.set_num_threads(config.threads)
    run = Run(out, config.to_dict())
    train_set, val_set = SegDataset(data), SegDataset(val_data, limit=config.val_limit)
    torch.manual_seed(config.seed)  # the initial weights
    model = Yolact(config.model)
    optimiser = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    what = f"{len(train_set)} images, validating on {len(val_set)}"
    state = start_state(run, model, optimiser, "best_ap", init, load_weights, what)
    losses = LossLog(LOSS_TERMS, config.log_every, config.steps)
    started = time.perf_counter() - state["wall"]
    while state["step"] < config.steps:
        step = state["step"]
        for group in optimiser.param_groups:
            group["lr"] = config.rate(step)
        images, targets = batch_for(train_set, config, step)
        generator = torch.Generator().manual_seed(config.seed * 1_000_003 + step)
        terms = yolact_loss(model(images), model.anchors, targets, config.loss, generator)
        optimiser_step(model, optimiser, terms["total"])
        state["step"] = step = step + 1
        state["wall"] = time.perf_counter() - started
        losses.add(run, state, terms, f" lr {config.rate(step - 1):.2e}")
        if step % config.eval_every == 0 or step == config.steps:
            metrics = validate(model, val_set, config.val_limit)
            state["history"]["val"].append({"step": step, "ap": metrics["ap"], "ap50": metrics["ap50"]})
            run.log(
                f"val step {step}: mask AP {metrics['ap']:.3f} AP50 {metrics['ap50']:.3f} AP75 {metrics['ap75']:.3f}"
            )
            if metrics["ap"] > state["best_ap"]:
                state["best_ap"] = metrics["ap"]
                save_weights(
                    run.folder / "best.pt",
                    model,
                    {"step": step, "val": {k: metrics[k] for k in ("ap", "ap50", "ap75")}},
                )
                run.log(f"best so far: saved best.pt (step {step})")
            plot_curves(state["history"], run.folder / "curves.png")
        if step % config.checkpoint_every == 0 or step == config.steps:
            run.checkpoint(model, optimiser, state)
    summary = {"steps": state["step"], "best_val_ap": state["best_ap"], "wall_s": round(state["wall"], 1)}
    run.log(f"done: {summary}")
    return summary


def plot_curves(history: dict, path: Path) -> None:
    """Loss terms and validation mask AP against the step."""
    curves(history, path, LOSS_TERMS, {"ap": "mask AP", "ap50": "mask AP50"}, "COCO AP (object categories)", (0, 1))
