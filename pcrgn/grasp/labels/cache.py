"""The on-disk label cache: one file per object model, keyed by the model and the metric's version.

A label file is reused only when its key matches, and the key hashes everything labels depend
on: the model's identity (category, seed and a hash of the dense points and normals the
benchmark scores on), the metric's version (the source of `pcrgn/geometry/grasp_quality.py` and
of the geometry it calls, `pointcloud.py` and `grasps.py`), the labeller's own source (the
modules of this package that make labels) and the `LabelSettings`. Any edit to the metric, even
of its edge handling, changes the key, so stale labels are never read: the next labelling run
makes the model's labels again and writes them over the stale file.

Layout: ``DIR/<category>_<seed>.npz`` (the arrays of `ObjectLabels`, compressed, and a JSON
``meta`` with the key and what it hashes). Written to a temporary name and renamed, so a killed
run never leaves a half file under the final name.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

import pcrgn.geometry.grasp_quality as grasp_quality
import pcrgn.geometry.grasps as grasps_module
import pcrgn.geometry.pointcloud as pointcloud
from pcrgn.grasp.labels import cull, grid, score
from pcrgn.grasp.labels.grid import LabelSettings
from pcrgn.grasp.labels.score import ObjectLabels

FORMAT = 1
_METRIC_MODULES = (grasp_quality, pointcloud, grasps_module)
_LABELLER_MODULES = (grid, cull, score)
_ARRAYS = ("points", "normals", "score", "width", "collision", "s_fc", "s_n")


def _source_hash(modules) -> str:
    digest = hashlib.sha256()
    for module in modules:
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()


def metric_version() -> str:
    """sha256 of the metric's source (grasp_quality.py and the geometry it calls), read now."""
    return _source_hash(_METRIC_MODULES)


def labeller_version() -> str:
    """sha256 of the source of the modules that make labels (grid, cull, score)."""
    return _source_hash(_LABELLER_MODULES)


def model_hash(points: np.ndarray, normals: np.ndarray) -> str:
    """sha256 of the dense model's points and normals (float64, C order)."""
    digest = hashlib.sha256()
    for array in (points, normals):
        digest.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
    return digest.hexdigest()


def label_key(category: str, seed: int, points: np.ndarray, normals: np.ndarray, settings: LabelSettings) -> dict:
    """What the labels of model (category, seed) depend on, and its hash under "key"."""
    parts = {
        "format": FORMAT,
        "category": category,
        "seed": int(seed),
        "model": model_hash(points, normals),
        "metric": metric_version(),
        "labeller": labeller_version(),
        "settings": settings.to_json(),
    }
    parts["key"] = hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()
    return parts


def label_path(directory: Path, category: str, seed: int) -> Path:
    return Path(directory) / f"{category}_{int(seed)}.npz"


def save(path: Path, labels: ObjectLabels) -> None:
    """Write `labels` atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    arrays = {name: getattr(labels, name) for name in _ARRAYS}
    np.savez_compressed(tmp, meta=np.array(json.dumps(labels.meta, sort_keys=True)), **arrays)
    os.replace(tmp, path)


def load(path: Path) -> ObjectLabels:
    """The labels stored at `path` (no key check: see `load_if_current`)."""
    with np.load(Path(path), allow_pickle=False) as data:
        arrays = {name: data[name] for name in _ARRAYS}
        meta = json.loads(str(data["meta"]))
    return ObjectLabels(meta=meta, **arrays)


def stored_meta(path: Path) -> dict | None:
    """A label file's meta without its arrays, None when there is no readable file."""
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            return json.loads(str(data["meta"]))
    except (OSError, ValueError, KeyError):
        return None


def stored_key(path: Path) -> str | None:
    """The key a label file was made under, None when there is no readable file."""
    meta = stored_meta(path)
    return None if meta is None else meta.get("key")


def load_if_current(path: Path, key: str) -> ObjectLabels | None:
    """The labels at `path` if they were made under `key`, else None (stale or missing)."""
    if stored_key(path) != key:
        return None
    return load(path)
