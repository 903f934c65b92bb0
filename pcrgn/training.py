"""What the project's training loops share: the run folder, the learning-rate schedule, the curves.

A run folder holds `config.json` (a resumed run must have the same config, bar its step count),
`log.txt` (time-stamped, also printed), atomically written checkpoints, `history.json` and
`curves.png`. Used by the segmenter (`pcrgn seg train`) and the grasp network (`pcrgn grasp train`).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import torch


def cosine_rate(peak: float, warmup: int, steps: int, step: int) -> float:
    """A linear warm-up to `peak` over `warmup` steps, then a cosine decay to 5% of it at `steps`."""
    if step < warmup:
        return peak * (step + 1) / warmup
    progress = (step - warmup) / max(steps - warmup, 1)
    return peak * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(progress, 1.0))))


class Run:
    """A run folder: its log, atomic checkpoint writes, and the guard against resuming another run."""

    def __init__(self, folder: Path, config: dict):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        saved = self.folder / "config.json"
        if saved.exists():
            theirs = json.loads(saved.read_text())
            differ = sorted(k for k in config if k != "steps" and theirs.get(k) != json.loads(json.dumps(config[k])))
            if differ:
                raise ValueError(
                    f"{self.folder} holds a run with another config ({', '.join(differ)}); use a new --out"
                )
        saved.write_text(json.dumps(config, indent=2))

    def log(self, line: str) -> None:
        stamped = f"{time.strftime('%Y-%m-%d %H:%M:%S')} {line}"
        print(stamped, flush=True)
        with open(self.folder / "log.txt", "a") as f:
            f.write(stamped + "\n")

    def save(self, name: str, payload: dict) -> None:
        tmp = self.folder / f".{name}.tmp"
        torch.save(payload, tmp)
        os.replace(tmp, self.folder / name)


def plot_curves(
    history: dict, path: Path, loss_terms: tuple[str, ...], val_terms: dict[str, str], val_axis: str, limits=None
) -> None:
    """Loss terms (log scale) and validation metrics against the step: `history` holds
    {"loss": [{step, term...}], "val": [{step, metric...}]}; `val_terms` maps metric -> legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    steps = [h["step"] for h in history["loss"]]
    for k in loss_terms:
        left.plot(steps, [h[k] for h in history["loss"]], label=k, linewidth=2.0 if k == "total" else 1.0)
    left.set(xlabel="step", ylabel="loss", yscale="log", title="training loss")
    left.legend()
    val_steps = [h["step"] for h in history["val"]]
    for (k, label), marker in zip(val_terms.items(), "os^v"):
        right.plot(val_steps, [h[k] for h in history["val"]], f"{marker}-", label=label)
    right.set(xlabel="step", ylabel=val_axis, title="validation")
    if limits is not None:
        right.set_ylim(*limits)
    right.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
