"""Trained weights on disk, one checked format for every model the project ships.

A weights file is a torch pickle of {format, config, state_dict, info, ...}, written atomically.
A shipped file has a manifest beside it, `<name>.json`, with its size and SHA-256, so a
truncated or replaced file is caught before torch reads it. Every failure is a `WeightsError`
whose message names the file and says how to rebuild it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import torch


class WeightsError(ValueError):
    """A weights file that is missing, damaged or of another model; the message names the file and the fix."""


def save_payload(path: Path, payload: dict) -> None:
    """Write `payload` to `path` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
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
    digest = {"file": path.name, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    manifest.write_text(json.dumps({**digest, **(extra or {})}, indent=2) + "\n")
    return manifest


def read_manifest(path: Path) -> dict:
    """The manifest beside `path` as written ({} when there is none), the file not checked against it."""
    manifest = manifest_path(path)
    return json.loads(manifest.read_text()) if manifest.is_file() else {}


def recorded_sha256(path: Path) -> str:
    """The SHA-256 of `path`: its manifest's (loading checks the file against it), else the file's own."""
    return read_manifest(path).get("sha256") or hashlib.sha256(Path(path).read_bytes()).hexdigest()


def check_manifest(path: Path, what: str, rebuild: str) -> dict:
    """The manifest beside `path` ({} when there is none); WeightsError when the file does not match it."""
    manifest = manifest_path(path)
    if not manifest.is_file():
        return {}
    expected = json.loads(manifest.read_text())
    data = Path(path).read_bytes()
    if len(data) != expected["bytes"] or hashlib.sha256(data).hexdigest() != expected["sha256"]:
        raise WeightsError(
            f"{what} file {path} does not match {manifest.name} ({len(data)} bytes, expected "
            f"{expected['bytes']}): the file is truncated or replaced; {rebuild}"
        )
    return expected


def load_payload(path: Path, format_: str, what: str, rebuild: str) -> dict:
    """The checked payload of a weights file of format `format_` (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"{what} weights not found: {path}; {rebuild}")
    check_manifest(path, what, rebuild)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many kinds on a damaged pickle
        raise WeightsError(f"{what} weights {path} cannot be read ({type(error).__name__}); {rebuild}") from None
    if not isinstance(payload, dict) or payload.get("format") != format_:
        raise WeightsError(f"{path} is not a PCRGN {what} weights file (format {format_}); {rebuild}")
    return payload


def load_state(model: torch.nn.Module, payload: dict, path: Path, rebuild: str) -> None:
    """Load the payload's state dict into `model`; WeightsError when it does not fit."""
    try:
        model.load_state_dict(payload["state_dict"])
    except RuntimeError as error:
        raise WeightsError(f"{path}: its weights do not fit the model it describes ({error}); {rebuild}") from None
