"""The segmenter's weights on disk: one format, checked on load, with a way back when it is wrong.

A weights file is a torch pickle of {format, config, categories, state_dict, info}. The shipped
file `pcrgn/perception/learned/shipped/segmenter.pt` (and its ONNX graph) has a manifest beside
it, `<name>.json`, with its size and SHA-256, so a truncated or replaced file is caught before
torch or ONNX Runtime reads it.
"""

from __future__ import annotations

from pathlib import Path

from pcrgn.perception.learned.categories import SEG_CATEGORIES
from pcrgn.perception.learned.model import Yolact, YolactConfig
from pcrgn.weights_format import WeightsError, load_payload, load_state, manifest_path, save_payload, write_manifest
from pcrgn.weights_format import check_manifest as _check_manifest

FORMAT = "pcrgn-yolact-v1"
SHIPPED = Path(__file__).parent / "shipped" / "segmenter.pt"
REBUILD = "see BENCHMARKS.md, 'Learned segmenter', for the commands that rebuild it (collect, train, export)"

__all__ = [
    "SHIPPED",
    "WeightsError",
    "check_manifest",
    "load_weights",
    "manifest_path",
    "save_weights",
    "write_manifest",
]


def save_weights(path: Path, model: Yolact, info: dict | None = None) -> None:
    """Write `model`'s weights and shape in the checked format."""
    payload = {
        "format": FORMAT,
        "config": model.config.to_dict(),
        "categories": list(SEG_CATEGORIES),
        "state_dict": model.state_dict(),
        "info": info or {},
    }
    save_payload(path, payload)


def check_manifest(path: Path) -> dict:
    """The manifest beside `path` ({} when there is none); WeightsError when the file does not match it."""
    return _check_manifest(path, "segmenter", REBUILD)


def load_weights(path: Path | None = None) -> tuple[Yolact, dict]:
    """The model (in eval mode) and its info from `path` (default: the shipped weights)."""
    path = Path(path) if path is not None else SHIPPED
    payload = load_payload(path, FORMAT, "segmenter", REBUILD)
    if tuple(payload["categories"]) != SEG_CATEGORIES:
        raise WeightsError(f"{path} was trained on another category table; {REBUILD}")
    model = Yolact(YolactConfig.from_dict(payload["config"]))
    load_state(model, payload, path, REBUILD)
    return model.eval(), payload["info"]
