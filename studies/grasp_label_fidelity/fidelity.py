"""Label fidelity (issue 9's goals): labels against the benchmark's scores, and against the oracle's grasps.

    python -m studies.grasp_label_fidelity.fidelity --labels DIR --instances 20 --out out/grasp_label_fidelity.json

Per labelled prototype in DIR:

- its best labelled grasp, moved by a random pose, scored again by `grasp_scores` on the posed
  model (as an episode scores a submission): the same value is expected (same function);
- for `--instances` train instances mapped to those prototypes: the prototype's best grasp placed
  on the instance by the scale map and scored on the instance's own model (what sharing costs);
- the oracle's grasp (dense antipodal sampling on the true model, as `agents/oracle.py`): the
  percentile, among the object's label points, of the quality-graspness of the label point
  nearest its grasp point t (the goal: the top decile).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.grasp.labels import cache
from pcrgn.grasp.labels.driver import PROTOTYPES_FILE, object_model
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.labels.sharing import assign, instances_of, load_prototypes
from pcrgn.sim.splits import split_seeds

ORACLE_SEEDS = 48
"""Antipodal sampling's seed points per object for the oracle's grasp."""


def _best(labels, grid: GraspGrid, scale=(1.0, 1.0, 1.0)) -> tuple[GraspSet, float]:
    i, v, a, d = np.unravel_index(int(np.argmax(labels.score)), labels.score.shape)
    point = labels.points[i : i + 1] / np.asarray(scale)
    return grid.grasps(point, [v], [a], [d], [labels.width[i, v, a, d]]), float(labels.score[i, v, a, d])


def _oracle_percentile(labels, model: ObjectModelPoints, rng, seeds: int, scale=(1.0, 1.0, 1.0)) -> float | None:
    grasps = antipodal_grasps(model.points, model.normals, seeds, rng)
    grasps = grasps[grasps.rotations[:, 2, 0] < 0.5]
    if len(grasps) == 0:
        return None
    scores = grasp_scores(grasps, model).score
    if scores.max() <= 0:
        return None
    best = grasps[int(np.argmax(scores))]
    # the label point nearest its grasp point t, where the grid puts a grasp's point (on the surface)
    _, k = cKDTree(labels.points).query(best.translations[0] * np.asarray(scale))
    q = labels.quality_graspness_raw
    return float(np.mean(q <= q[k]))


def measure(
    directory: Path, instances: int, seed: int = 0, scenes: list[int] | None = None, oracle_seeds: int = ORACLE_SEEDS
) -> dict:
    """The figures above for the prototypes labelled in `directory`, sharing checked on `instances`
    instances of the train split's houses (or of `scenes`)."""
    rng = np.random.default_rng(seed)
    prototypes = load_prototypes(Path(directory) / PROTOTYPES_FILE)
    rows, shared = [], []
    labelled = {}
    for category, protos in prototypes.items():
        for proto in protos:
            path = cache.label_path(directory, category, proto.seed)
            if not path.exists():
                continue
            labels = cache.load(path)
            grid = GraspGrid(LabelSettings.from_json(labels.meta["settings"]))
            labelled[(category, proto.seed)] = (labels, grid)
            model = object_model(category, proto.seed, grid.settings)
            grasp, label_score = _best(labels, grid)
            rotation, position = Rotation.random(random_state=rng).as_matrix(), rng.uniform(-2, 2, 3)
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rotation, position
            posed = ObjectModelPoints.posed(model.points, model.normals, rotation, position)
            again = float(grasp_scores(grasp.transformed(pose), posed).score[0])
            rows.append(
                {
                    "category": category,
                    "seed": proto.seed,
                    "best_label": label_score,
                    "benchmark_posed": again,
                    "oracle_percentile": _oracle_percentile(labels, model, rng, oracle_seeds),
                }
            )
    houses = split_seeds("train") if scenes is None else scenes
    pool = [i for i in instances_of(houses) if (i.category, assign(i, prototypes).prototype) in labelled]
    for k in rng.permutation(len(pool))[:instances]:
        instance = pool[k]
        assignment = assign(instance, prototypes)
        labels, grid = labelled[(instance.category, assignment.prototype)]
        model = object_model(instance.category, instance.seed, grid.settings)
        grasp, label_score = _best(labels, grid, assignment.scale)
        shared.append(
            {
                "category": instance.category,
                "seed": instance.seed,
                "prototype": assignment.prototype,
                "max_scale_error": max(abs(s - 1) for s in assignment.scale),
                "best_label": label_score,
                "benchmark_on_instance": float(grasp_scores(grasp, model).score[0]),
                "oracle_percentile": _oracle_percentile(labels, model, rng, oracle_seeds, assignment.scale),
            }
        )
    agree = [r["best_label"] == np.float32(r["benchmark_posed"]) for r in rows]
    pct = [r["oracle_percentile"] for r in rows + shared if r["oracle_percentile"] is not None]
    return {
        "prototypes": rows,
        "shared": shared,
        "summary": {
            "prototypes": len(rows),
            "posed_best_agrees": int(sum(agree)),
            "shared_mean_abs_difference": float(
                np.mean([abs(r["best_label"] - r["benchmark_on_instance"]) for r in shared])
            )
            if shared
            else None,
            "oracle_in_top_decile": float(np.mean(np.array(pct) >= 0.9)) if pct else None,
            "oracle_median_percentile": float(np.median(pct)) if pct else None,
        },
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labels", type=Path, required=True, help="a label folder (with prototypes.json)")
    parser.add_argument("--instances", type=int, default=20, help="shared-label instances to check")
    parser.add_argument("--oracle-seeds", type=int, default=ORACLE_SEEDS, help="the oracle's sampling seed points")
    parser.add_argument("--scenes", default=None, help="comma-separated houses to draw instances from (default: train)")
    parser.add_argument("--out", type=Path, default=Path("out/grasp_label_fidelity.json"))
    args = parser.parse_args(argv)
    scenes = None if args.scenes is None else [int(s) for s in args.scenes.split(",")]
    result = measure(args.labels, args.instances, scenes=scenes, oracle_seeds=args.oracle_seeds)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(json.dumps(result["summary"], indent=2))


if __name__ == "__main__":
    main()
