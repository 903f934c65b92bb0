"""What the project's training loops share: the run config, the run folder, the learning-rate
schedule, the curves.

A run folder holds `config.json` (a resumed run must have the same config, bar its step count),
`log.txt` (time-stamped, also printed), atomically written checkpoints, `history.json` and
`curves.png`. Used by the segmenter (`pcrgn seg train`), its verifier (`pcrgn seg verifier`) and
the grasp network (`pcrgn grasp train`).
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import ClassVar

import torch


@dataclass(frozen=True)
class TrainingConfig:
    """The fields every run config has, and their checks. Each network's config derives from it
    with its own defaults and fields; `to_dict` is its `config.json`, keyed by the fields' names."""

    steps: int = 6000
    batch_size: int = 8
    lr: float = 2e-3
    """Peak AdamW learning rate, after a linear warm-up, decayed by a cosine to 5% of it."""
    weight_decay: float = 1e-4
    warmup: int = 200
    checkpoint_every: int = 100
    eval_every: int = 500
    log_every: int = 20
    seed: int = 0
    threads: int = 2
    """Torch CPU threads."""

    counts: ClassVar[tuple[str, ...]] = (
        "steps",
        "batch_size",
        "checkpoint_every",
        "eval_every",
        "log_every",
        "threads",
    )
    """The fields that must be at least 1."""

    def __post_init__(self) -> None:
        for name in self.counts:
            if getattr(self, name) < 1:
                raise ValueError(f"{type(self).__name__}.{name} must be at least 1, got {getattr(self, name)}")
        if self.lr <= 0 or self.warmup < 0:
            raise ValueError(f"{type(self).__name__}: lr must be positive and warmup non-negative")

    def to_dict(self) -> dict:
        return asdict(self)

    def rate(self, step: int) -> float:
        """The learning rate of step `step` (`cosine_rate`)."""
        return cosine_rate(self.lr, self.warmup, self.steps, step)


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

    def resume(self, model: torch.nn.Module, optimiser: torch.optim.Optimizer) -> dict | None:
        """The saved state, with the model, optimiser and torch RNG restored, if the run has a
        checkpoint; None (and nothing touched) if it has none."""
        checkpoint = self.folder / "checkpoint.pt"
        if not checkpoint.exists():
            return None
        saved = torch.load(checkpoint, weights_only=False)
        model.load_state_dict(saved["model"])
        optimiser.load_state_dict(saved["optimiser"])
        torch.set_rng_state(saved["torch_rng"])
        self.log(f"resumed at step {saved['state']['step']}")
        return saved["state"]

    def checkpoint(self, model: torch.nn.Module, optimiser: torch.optim.Optimizer, state: dict) -> None:
        """Everything a resume needs, written atomically, and the history beside it."""
        payload = {
            "model": model.state_dict(),
            "optimiser": optimiser.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "state": state,
        }
        self.save("checkpoint.pt", payload)
        (self.folder / "history.json").write_text(json.dumps(state["history"], indent=1))


def start_state(run: Run, model, optimiser, best_key: str, init: Path | None, load, what: str) -> dict:
    """The state to train from: the run's checkpoint if it has one; otherwise a new state, the model
    first loaded from `init` by `load` (path -> (model, info)) when given, and `what` logged."""
    state = run.resume(model, optimiser)
    if state is not None:
        return state
    if init is not None:
        start, _ = load(init)
        if start.config != model.config:
            raise ValueError(f"{init} has another shape ({start.config}) than this run's model ({model.config})")
        model.load_state_dict(start.state_dict())
        run.log(f"initialised from {init}")
    run.log(f"training {what}; config in config.json")
    return new_state(best_key)


def optimiser_step(model: torch.nn.Module, optimiser: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    """One update on `loss`, gradients clipped to norm 10."""
    optimiser.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
    optimiser.step()


def new_state(best_key: str) -> dict:
    """A run's state before its first step: step, wall seconds, loss and validation history, best metric."""
    return {"step": 0, "history": {"loss": [], "val": []}, best_key: -1.0, "wall": 0.0}


class LossLog:
    """Running means of the loss terms, appended to the history and logged every `every` steps
    and at the last one, with the rate and the time left."""

    def __init__(self, terms: tuple[str, ...], every: int, steps: int):
        self.terms, self.every, self.steps = terms, every, steps
        self.running = dict.fromkeys(terms, 0.0)

    def add(self, run: Run, state: dict, terms: dict, note: str = "") -> None:
        """Count step `state["step"]`'s terms (already taken); log when due."""
        for k in self.terms:
            self.running[k] += float(terms[k].detach())
        step = state["step"]
        if step % self.every and step != self.steps:
            return
        n = self.every if step % self.every == 0 else step % self.every
        means = {k: self.running[k] / n for k in self.terms}
        state["history"]["loss"].append({"step": step, **means})
        self.running = dict.fromkeys(self.terms, 0.0)
        rate = state["wall"] / step
        run.log(
            f"step {step}/{self.steps} "
            + " ".join(f"{k} {v:.4g}" for k, v in means.items())
            + note
            + f" {rate:.2f} s/step eta {(self.steps - step) * rate / 60:.0f} min"
        )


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
