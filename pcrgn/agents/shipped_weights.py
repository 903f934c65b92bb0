"""The weights files an agent runs with, as its provenance records them (`Agent.provenance`): the
first 16 hex digits of each file's SHA-256, read from the manifest beside it (None without one)."""

from __future__ import annotations

from pathlib import Path

from pcrgn.grasp.registry import WITHOUT_WEIGHTS, parse_detector

DIGEST_DIGITS = 16


def _digest(manifest: dict) -> str | None:
    return manifest["sha256"][:DIGEST_DIGITS] if manifest else None


def _file_digest(path: Path) -> str | None:
    from pcrgn.weights_format import read_manifest

    return _digest(read_manifest(path))


def segmenter_weights() -> dict[str, str | None]:
    """The shipped segmenter's digest and its default backend (float or 8-bit graphs detect a
    little differently), and the verifier's digest where one is shipped beside it (`verifier.py`)."""
    from pcrgn.perception.learned.segmenter_weights import SHIPPED
    from pcrgn.perception.learned.verifier import SHIPPED_VERIFIER
    from pcrgn.weights_format import read_manifest

    manifest = read_manifest(SHIPPED)
    found = {"segmenter": _digest(manifest), "segmenter_backend": manifest.get("backend")}
    if SHIPPED_VERIFIER.is_file():
        found["segmenter_verifier"] = _file_digest(SHIPPED_VERIFIER)
    return found


def grasp_detector_weights(spec: str | None = None) -> dict[str, str | None]:
    """The grasp network's digest for the detector `spec` (a registered name or NAME@WEIGHTS;
    None: the shipped network); {} for a detector that takes no weights file."""
    from pcrgn.grasp.learned.grasp_weights import SHIPPED

    name, weights = parse_detector(spec) if spec is not None else (None, None)
    if name in WITHOUT_WEIGHTS:
        return {}
    return {"grasp_detector": _file_digest(weights or SHIPPED)}
