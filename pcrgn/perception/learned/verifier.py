"""The second look: a small CNN that reads each object detection again in a full-resolution crop.

The segmenter's class head sees a thin tool across a cell or two of its stride-8 and stride-16
maps; the tools and small fruit take each other's labels there. The verifier reads the
detection's crop (`crops.py`: the window at the frame's own resolution, with the mask as a fourth
channel) and gives a probability for each object category and for "no object". `reread` fuses it
with the segmenter's score: the detection takes the verifier's category where the verifier
prefers it, its score becomes `score ** (1 - alpha) * p ** alpha`, and duplicates of one class
that the relabelling made are suppressed. Furniture detections pass unchanged.

Trained by `pcrgn seg verifier` on crops harvested from the train set (`crops.harvest`);
resumable, validated on the val set's crops, logged like every run of the project.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from pcrgn.perception.learned.boxes import box_iou
from pcrgn.perception.learned.categories import OBJECT_IDS
from pcrgn.perception.learned.crops import CROP_SIZE, LABELS, NOT_OBJECT, crop, mask_extent, window
from pcrgn.perception.learned.postprocess import Instances, subset
from pcrgn.training import LossLog, Run, TrainingConfig, optimiser_step, start_state
from pcrgn.training import plot_curves as curves
from pcrgn.weights_format import WeightsError, load_payload, load_state, read_manifest, recorded_sha256, save_payload

FORMAT = "pcrgn-verifier-v1"
VERIFIER_FILE = "verifier.pt"
"""The verifier's file name; `LearnedSegmenter` runs the one beside its weights."""
SHIPPED_VERIFIER = Path(__file__).parent / "shipped" / VERIFIER_FILE
REBUILD = "see BENCHMARKS.md, 'The second look', for the commands that rebuild it (pcrgn seg verifier)"


@dataclass(frozen=True)
class VerifierConfig:
    width: int = 32
    """Channels of the first convolution; the later ones use 2x and 4x this."""

    def __post_init__(self):
        if self.width < 1:
            raise ValueError(f"VerifierConfig.width must be positive, got {self.width}")


def _conv(cin: int, cout: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class Verifier(nn.Module):
    """(B, 4, 48, 48) uint8 crops -> (B, len(LABELS)) logits: five 3x3 convolutions (three strided),
    global average pooling, one linear layer; about 17 M multiply-adds a crop."""

    def __init__(self, config: VerifierConfig | None = None):
        super().__init__()
        self.config = config = config or VerifierConfig()
        w = config.width
        self.features = nn.Sequential(
            _conv(4, w, 2), _conv(w, 2 * w, 2), _conv(2 * w, 2 * w, 1), _conv(2 * w, 4 * w, 2), _conv(4 * w, 4 * w, 1)
        )
        self.classify = nn.Linear(4 * w, len(LABELS))

    def forward(self, crops: torch.Tensor) -> torch.Tensor:
        x = crops.float() / 255.0
        x = torch.cat([(x[:, :3] - 0.45) / 0.25, x[:, 3:]], dim=1)
        return self.classify(self.features(x).mean(dim=(2, 3)))


# ----- weights --------------------------------------------------------------------------------
def save_verifier(path: Path, model: Verifier, info: dict | None = None) -> None:
    payload = {
        "format": FORMAT,
        "config": asdict(model.config),
        "labels": list(LABELS),
        "state_dict": model.state_dict(),
    }
    save_payload(path, {**payload, "info": info or {}})


def load_verifier(path: Path | None = None) -> tuple[Verifier, dict]:
    """The verifier (eval mode) and its info (`fusion` among it, once exported) from `path`."""
    path = Path(path) if path is not None else SHIPPED_VERIFIER
    payload = load_payload(path, FORMAT, "verifier", REBUILD)
    if tuple(payload["labels"]) != LABELS:
        raise WeightsError(f"{path} was trained on another category table; {REBUILD}")
    model = Verifier(VerifierConfig(**payload["config"]))
    load_state(model, payload, path, REBUILD)
    return model.eval(), payload["info"]


def check_pairing(verifier: Path, weights: Path) -> None:
    """WeightsError where the manifest of a shipped verifier (`pcrgn seg ship-verifier`) names other
    segmenter weights than `weights`: it learnt another network's detections. Reads the two
    manifests only; loading each file checks it against its own."""
    served = read_manifest(verifier).get("segmenter_sha256")
    if served is not None and served != recorded_sha256(weights):
        raise WeightsError(
            f"{verifier} was shipped for other segmenter weights than {weights} (SHA-256 {served[:16]}...): "
            "harvest and train one on these weights (`pcrgn seg verifier --weights ...`) and ship it "
            "(`pcrgn seg ship-verifier`), or run without it (`verifier=False`, `--no-verifier`)"
        )


# ----- fusion at run time ---------------------------------------------------------------------
@dataclass(frozen=True)
class Fusion:
    """How the verifier's probabilities change a detection (module docstring)."""

    alpha: float = 0.5
    """Weight of the verifier's probability in the fused score (0: the segmenter's score alone)."""
    relabel: bool = True
    """Whether a detection takes the verifier's category where the verifier prefers it."""
    nms_iou: float = 0.5
    """After relabelling, a box overlapping a higher-scoring one of its class by more than this goes."""
    prefilter: float = 1.0
    """The segmenter's detections are read down to this fraction of the runtime bar (the fused
    score may lift one over it)."""
    score_threshold: float | None = None
    """The runtime bar of the fused scores, chosen with the fusion on val; None keeps the
    segmenter's own (`pcrgn seg export --score-threshold`)."""

    def __post_init__(self):
        if not 0.0 <= self.alpha <= 1.0:
            raise ValueError(f"Fusion.alpha must be in [0, 1], got {self.alpha}")
        if not 0.0 < self.nms_iou <= 1.0:
            raise ValueError(f"Fusion.nms_iou must be in (0, 1], got {self.nms_iou}")
        if not 0.0 < self.prefilter <= 1.0:
            raise ValueError(f"Fusion.prefilter must be in (0, 1], got {self.prefilter}")
        if self.score_threshold is not None and not 0.0 <= self.score_threshold < 1.0:
            raise ValueError(f"Fusion.score_threshold must be in [0, 1), got {self.score_threshold}")


def detection_crops(rgb: np.ndarray, found: Instances) -> tuple[np.ndarray, np.ndarray]:
    """(positions, crops) of the object detections with pixels: their index in `found` and their
    (N, 4, S, S) crops."""
    index, crops = [], []
    for i, (label, mask) in enumerate(zip(found.classes, found.masks)):
        extent = mask_extent(mask) if int(label) + 1 in OBJECT_IDS else None
        if extent is not None:
            index.append(i)
            crops.append(crop(rgb, mask, window(extent)))
    empty = np.zeros((0, 4, CROP_SIZE, CROP_SIZE), np.uint8)
    return np.asarray(index, dtype=np.int64), (np.stack(crops) if crops else empty)


def probabilities(model: Verifier, crops: np.ndarray) -> np.ndarray:
    """(N, len(LABELS)) softmax of the verifier over crops."""
    if len(crops) == 0:
        return np.zeros((0, len(LABELS)), np.float32)
    with torch.no_grad():
        return torch.softmax(model(torch.from_numpy(crops)), dim=1).numpy()


def fuse(found: Instances, index: np.ndarray, probs: np.ndarray, fusion: Fusion) -> Instances:
    """`found` with the detections at `index` rescored (and relabelled) by their probabilities,
    then same-class duplicates suppressed and all sorted by score."""
    classes, scores = found.classes.copy(), found.scores.astype(np.float64).copy()
    for i, p in zip(index, probs):
        label = int(classes[i])
        if fusion.relabel:
            best = int(np.argmax(p[:NOT_OBJECT]))
            label = best if p[best] > p[label] else label
        classes[i] = label
        scores[i] = scores[i] ** (1.0 - fusion.alpha) * float(p[label]) ** fusion.alpha
    order = np.argsort(-scores, kind="stable")
    keep: list[int] = []
    boxes = torch.from_numpy(found.boxes.astype(np.float32))
    ious = box_iou(boxes, boxes).numpy() if len(boxes) else np.zeros((0, 0))
    for i in order:
        if not any(classes[k] == classes[i] and ious[i, k] > fusion.nms_iou for k in keep):
            keep.append(int(i))
    rescored = Instances(found.boxes, classes, scores.astype(found.scores.dtype), found.masks)
    return subset(rescored, np.asarray(keep, dtype=np.int64))


def reread(model: Verifier, rgb: np.ndarray, found: Instances, fusion: Fusion, bar: float = 0.0) -> Instances:
    """The detections of `rgb` after the second look, those scoring under `bar` dropped."""
    index, crops = detection_crops(rgb, found)
    fused = fuse(found, index, probabilities(model, crops), fusion)
    return subset(fused, fused.scores >= bar)


# ----- training ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class VerifierTrainConfig(TrainingConfig):
    """How a verifier is trained."""

    steps: int = 3000
    batch_size: int = 128
    warmup: int = 100
    eval_every: int = 250
    log_every: int = 50
    label_smoothing: float = 0.05
    all_symmetries: bool = False
    """Augment with all eight symmetries of the square crop (vertical flips and transposes too), not
    only horizontal flips: a tool lying on a table shows any of them."""
    model: VerifierConfig = field(default_factory=VerifierConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 <= self.label_smoothing < 1.0:
            raise ValueError(f"VerifierTrainConfig.label_smoothing must be in [0, 1), got {self.label_smoothing}")


def load_crops(path: Path) -> dict[str, np.ndarray]:
    """A harvested crop file (`crops.harvest`)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: harvest crops first (`pcrgn seg verifier` does)")
    with np.load(path) as data:
        return {k: data[k] for k in ("crops", "labels", "sources", "scores")}


def augment(crops: torch.Tensor, rng: np.random.Generator, all_symmetries: bool = False) -> torch.Tensor:
    """Horizontal flips of half the crops (with `all_symmetries`, then vertical flips of half and
    transposes of half: each of the square's eight symmetries alike) and a colour gain of 0.9-1.1
    per channel (the mask untouched)."""
    flip = torch.from_numpy(rng.random(len(crops)) < 0.5)
    crops = torch.where(flip[:, None, None, None], crops.flip(-1), crops)
    if all_symmetries:
        for turn in (lambda c: c.flip(-2), lambda c: c.transpose(-1, -2)):
            chosen = torch.from_numpy(rng.random(len(crops)) < 0.5)
            crops = torch.where(chosen[:, None, None, None], turn(crops), crops)
    crops = crops.float()
    gain = torch.from_numpy(rng.uniform(0.9, 1.1, size=(len(crops), 3, 1, 1))).float()
    crops[:, :3] = (crops[:, :3] * gain).clamp(0, 255)
    return crops


def evaluate(model: Verifier, data: dict[str, np.ndarray]) -> dict:
    """Accuracy of the verifier on the detections' crops of a harvested set (and on all of them)."""
    model.eval()
    with torch.no_grad():
        predicted = (
            np.concatenate(
                [
                    model(torch.from_numpy(data["crops"][i : i + 512])).argmax(1).numpy()
                    for i in range(0, len(data["crops"]), 512)
                ]
            )
            if len(data["crops"])
            else np.zeros(0, np.int64)
        )
    model.train()
    right = predicted == data["labels"]
    detections = data["sources"] == 1
    return {
        "accuracy": float(right.mean()) if len(right) else 0.0,
        "detection_accuracy": float(right[detections].mean()) if detections.any() else 0.0,
    }


def train_verifier(
    train_crops: Path, val_crops: Path, out: Path, config: VerifierTrainConfig = VerifierTrainConfig()
) -> dict:
    """Train (or resume) a verifier run in `out` on harvested crops; best.pt is the weights with the
    best val accuracy on the detections' crops. Returns the run's summary."""
    torch.set_num_threads(config.threads)
    run = Run(out, config.to_dict())
    train_set, val_set = load_crops(train_crops), load_crops(val_crops)
    if len(train_set["labels"]) == 0:
        raise ValueError(f"{train_crops} holds no crops")
    torch.manual_seed(config.seed)
    model = Verifier(config.model)
    optimiser = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    what = f"{len(train_set['labels'])} crops, validating on {len(val_set['labels'])}"
    state = start_state(run, model, optimiser, "best_accuracy", None, load_verifier, what)
    losses = LossLog(("loss",), config.log_every, config.steps)
    started = time.perf_counter() - state["wall"]
    crops, labels = torch.from_numpy(train_set["crops"]), torch.from_numpy(train_set["labels"])
    while state["step"] < config.steps:
        step = state["step"]
        for group in optimiser.param_groups:
            group["lr"] = config.rate(step)
        rng = np.random.default_rng([config.seed, step])
        batch = torch.from_numpy(rng.choice(len(labels), size=min(config.batch_size, len(labels)), replace=False))
        logits = model(augment(crops[batch], rng, config.all_symmetries))
        loss = F.cross_entropy(logits, labels[batch], label_smoothing=config.label_smoothing)
        optimiser_step(model, optimiser, loss)
        state["step"] = step = step + 1
        state["wall"] = time.perf_counter() - started
        losses.add(run, state, {"loss": loss})
        if step % config.eval_every == 0 or step == config.steps:
            metrics = evaluate(model, val_set)
            state["history"]["val"].append({"step": step, **metrics})
            accuracy, on_detections = metrics["accuracy"], metrics["detection_accuracy"]
            run.log(f"val step {step}: accuracy {accuracy:.3f}, on detections {on_detections:.3f}")
            if metrics["detection_accuracy"] > state["best_accuracy"]:
                state["best_accuracy"] = metrics["detection_accuracy"]
                save_verifier(run.folder / "best.pt", model, {"step": step, "val": metrics})
                run.log(f"best so far: saved best.pt (step {step})")
            curves(
                state["history"],
                run.folder / "curves.png",
                ("loss",),
                {"accuracy": "all crops", "detection_accuracy": "detections' crops"},
                "val accuracy",
                (0, 1),
            )
        if step % config.checkpoint_every == 0 or step == config.steps:
            run.checkpoint(model, optimiser, state)
    summary = {
        "steps": state["step"],
        "best_val_detection_accuracy": state["best_accuracy"],
        "wall_s": round(state["wall"], 1),
    }
    run.log(f"done: {summary}")
    return summary
