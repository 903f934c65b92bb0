"""The segmenter's weights on disk: one format, checked on load, with a way back when it is wrong.

A weights file is a torch pickle of {format, config, categories, state_dict, info}. The shipped
file `pcrgn/perception/learned/shipped/segmenter.pt` (and its ONNX graph) has a manifest beside
it, `<name>.json`, with its size and SHA-256, so a truncated or replaced file is caught before
torch or ONNX Runtime reads it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import torch

from pcrgn.perception.learned.categories import SEG_CATEGORIES
from pcrgn.perception.learned.model import Yolact, YolactConfig

FORMAT = "pcrgn-yolact-v1"
SHIPPED = Path(__file__).parent / "shipped" / "segmenter.pt"
REBUILD = "see BENCHMARKS.md, 'Learned segmenter', for the commands that rebuild it (collect, train, export)"


class WeightsError(ValueError):
    """A weights file that is missing, damaged or of another model; the message names the file and the fix."""


def save_weights(path: Path, model: Yolact, info: dict | None = None) -> None:
    """Write `model`'s weights and shape in the checked format."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "config": model.config.to_dict(),
        "categories": list(SEG_CATEGORIES),
        "state_dict": model.state_dict(),
        "info": info or {},
    }
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(payload, tmp)
    tmp.replace(path)


def manifest_path(path: Path) -> Path:
    """Where the manifest of a shipped file lives: beside it, `<name>.json`."""
    return Path(path).with_name(Path(path).name + ".json")


def write_manifest(path: Path, extra: dict | None = None) -> Path:
    """A JSON manifest beside `path` with its size and SHA-256 (and `extra`, e.g. the command)."""
    path = Path(path)
    manifest = manifest_path(path)
    data = path.read_bytes()
    manifest.write_text(
        json.dumps(
            {"file": path.name, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest(), **(extra or {})},
            indent=2,
        )
        + "\n"
    )
    return manifest


def check_manifest(path: Path) -> dict:
    """The manifest beside `path` ({} when there is none); WeightsError when the file does not match it."""
    manifest = manifest_path(path)
    if not manifest.is_file():
        return {}
    expected = json.loads(manifest.read_text())
    data = Path(path).read_bytes()
    if len(data) != expected["bytes"] or hashlib.sha256(data).hexdigest() != expected["sha256"]:
        raise WeightsError(
            f"segmenter file {path} does not match {manifest.name} ({len(data)} bytes, expected "
            f"{expected['bytes']}): the file is truncated or replaced; {REBUILD}"
        )
    return expected


def load_weights(path: Path | None = None) -> tuple[Yolact, dict]:
    """The model (in eval mode) and its info from `path` (default: the shipped weights)."""
    path = Path(path) if path is not None else SHIPPED
    if not path.is_file():
        raise WeightsError(f"segmenter weights not found: {path}; {REBUILD}")
    check_manifest(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many kinds on a damaged pickle
        raise WeightsError(f"segmenter weights {path} cannot be read ({type(error).__name__}); {REBUILD}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise WeightsError(f"{path} is not a PCRGN segmenter weights file (format {FORMAT}); {REBUILD}")
    if tuple(payload["categories"]) != SEG_CATEGORIES:
        raise WeightsError(f"{path} was trained on another category table; {REBUILD}")
    model = Yolact(YolactConfig.from_dict(payload["config"]))
    try:
        model.load_state_dict(payload["state_dict"])
    except RuntimeError as error:
        raise WeightsError(f"{path}: its weights do not fit the model it describes ({error}); {REBUILD}") from None
    return model.eval(), payload["info"]
