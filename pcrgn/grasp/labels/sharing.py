"""How object instances share labels: a few labelled prototypes per category, scaled to each instance.

The houses draw every object as `make_object(category, seed)` with its own seed (the 64 train
houses hold 1,491 objects and 1,491 distinct seeds), so no two objects share a model and
per-instance labels would cost 1,491 full grids. The metric is too costly for that (about a
second of CPU per label point, measured in `studies/grasp_label_rate/`), so instances share labels:

- Per category, `per_category` prototypes are chosen among the split's instances: the instances
  sorted by size (mean log extent) and cut into equal groups, the medoid of each group in log
  extents. Prototypes are real instances, so their labels are exact: the benchmark's score of
  their own model, grasp for grasp.
- Every other instance (of any split, or any seed) takes the labels of the prototype nearest in
  log extents, mapped by the per-axis scale between their bounding boxes (both models are
  centred on their bounding box, z up): a point q of the instance is the prototype's point
  `scale * q`. Label transfer maps observed points that way (`transfer.py`).

Why scale and not copy, and why not scale one model per category: within a category the
builders vary the size by +-10% and each proportion by +-4% (a few vary shape too: the banana's
bend, the scissors' opening, the drill's handle angle). The metric is not scale-invariant (an
absolute 0.10 m opening, 1 cm fingers and voxels, a 500-point S_n cap at 1 point per mm^2), so
a label is exact only on its own model; several prototypes per category keep the mapped scale
within a few percent, and the per-axis scale takes up the rest of the size difference. A label
on a non-prototype instance is therefore an approximation of that instance's score; the label
fidelity study (`studies/grasp_label_fidelity/`) measures how good.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PER_CATEGORY = 3
"""Prototypes per category by default."""


@dataclass(frozen=True)
class Instance:
    """One object model the houses produce."""

    category: str
    seed: int
    extents: tuple[float, float, float]
    """Bounding-box size in the object frame (m)."""


@dataclass(frozen=True)
class Assignment:
    """Which prototype labels an instance, and the map from the instance's frame to it."""

    category: str
    seed: int
    prototype: int
    """The prototype's seed (== seed for a prototype)."""
    scale: tuple[float, float, float]
    """Per-axis prototype extents / instance extents: q_prototype = scale * q_instance."""

    @property
    def exact(self) -> bool:
        return self.prototype == self.seed


def instances_of(scene_seeds: Iterable[int]) -> list[Instance]:
    """Every object of the houses of `scene_seeds`, once per (category, seed), in house order."""
    from pcrgn.sim.assets.objects import make_object
    from pcrgn.sim.house import house

    found: dict[tuple[str, int], Instance] = {}
    for scene in scene_seeds:
        for placed in house(int(scene)).objects:
            key = (placed.category, int(placed.seed))
            if key not in found:
                extents = make_object(*key).extents
                found[key] = Instance(placed.category, int(placed.seed), tuple(float(e) for e in extents))
    return list(found.values())


def choose_prototypes(instances: list[Instance], per_category: int = PER_CATEGORY) -> dict[str, list[Instance]]:
    """Per category, `per_category` prototypes: size-ordered equal groups, the medoid of each."""
    if per_category < 1:
        raise ValueError(f"per_category must be at least 1, got {per_category}")
    by_category: dict[str, list[Instance]] = {}
    for instance in instances:
        by_category.setdefault(instance.category, []).append(instance)
    chosen = {}
    for category in sorted(by_category):
        group = sorted(by_category[category], key=lambda i: (float(np.mean(np.log(i.extents))), i.seed))
        picks = []
        for part in np.array_split(np.arange(len(group)), min(per_category, len(group))):
            logs = np.log(np.array([group[k].extents for k in part]))
            cost = np.linalg.norm(logs[:, None, :] - logs[None, :, :], axis=2).sum(axis=1)
            picks.append(group[part[int(np.argmin(cost))]])
        chosen[category] = picks
    return chosen


def assign(instance: Instance, prototypes: dict[str, list[Instance]]) -> Assignment:
    """The prototype nearest `instance` in log extents, and the scale onto it."""
    if instance.category not in prototypes:
        raise ValueError(f"no prototype of category {instance.category!r}; have {', '.join(sorted(prototypes))}")
    options = prototypes[instance.category]
    logs = np.log(np.array([p.extents for p in options]))
    best = options[int(np.argmin(np.linalg.norm(logs - np.log(instance.extents), axis=1)))]
    scale = tuple(float(b / a) for a, b in zip(instance.extents, best.extents))
    return Assignment(instance.category, instance.seed, best.seed, scale)


def save_prototypes(path: Path, prototypes: dict[str, list[Instance]], source: dict) -> None:
    data = {
        "source": source,
        "prototypes": {c: [{"seed": p.seed, "extents": list(p.extents)} for p in ps] for c, ps in prototypes.items()},
    }
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(data, indent=1))


def load_prototypes(path: Path) -> dict[str, list[Instance]]:
    data = json.loads(Path(path).read_text())["prototypes"]
    return {c: [Instance(c, int(p["seed"]), tuple(p["extents"])) for p in ps] for c, ps in data.items()}
