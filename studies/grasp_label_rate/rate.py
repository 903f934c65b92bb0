"""The labeller's rate beside the benchmark scorer's, on a small sample, and the split's projected label time.

`python -m studies.grasp_label_rate.rate --points 2 --out out/grasp_label_rate.json` labels `--points` label points of
one prototype per category (so every category's shapes weigh in), and in the same run scores a
random sample of the same grid grasps with `grasp_scores`, the benchmark's scorer. Rates are per
CPU-second of this process (`time.process_time`), so a loaded machine slows the run but not the
figures. The projection multiplies each prototype's label point count by its category's
measured CPU per label point, and divides by the workers.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from pcrgn.geometry.grasp_quality import grasp_scores
from pcrgn.geometry.pointcloud import voxel_downsample
from pcrgn.grasp.labels.cull import CullPoints, candidates_at, grid_widths
from pcrgn.grasp.labels.driver import object_model
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.labels.score import label_object
from pcrgn.grasp.labels.sharing import PER_CATEGORY, choose_prototypes, instances_of
from pcrgn.sim.splits import split_seeds


def scorer_rate(model, grid: GraspGrid, count: int, rng: np.random.Generator) -> dict:
    """CPU rate of `grasp_scores` on `count` random grid grasps (widths as the labeller sets them)."""
    s = grid.settings
    points = model.points[grid.label_points(model.points)]
    cull = CullPoints(model.collision_points(s.gripper.voxel_size), voxel_downsample(model.points, s.width_voxel))
    owner = rng.choice(len(points), size=min(4, len(points)), replace=False)[
        rng.integers(min(4, len(points)), size=count)
    ]
    view, angle, depth = (rng.integers(n, size=count) for n in s.shape)
    width = np.empty(count)
    for i in np.unique(owner):
        sel = owner == i
        slab_y = candidates_at(grid, points[i], cull).slab_y[view[sel], angle[sel], depth[sel]]
        width[sel] = grid_widths(grid, points[i], cull, view[sel], angle[sel], depth[sel], slab_y)
    grasps = grid.grasps(points[owner], view, angle, depth, width)
    start = time.process_time()
    grasp_scores(grasps, model, s.gripper, s.line_radius)
    cpu = time.process_time() - start
    return {"grasps": count, "cpu_seconds": cpu, "grasps_per_second": count / cpu}


def measure(
    points_per_model: int,
    scorer_grasps: int,
    split: str,
    per_category: int,
    workers: int,
    scenes: list[int] | None = None,
    categories: set[str] | None = None,
) -> dict:
    """The labeller's and the scorer's rates on `split`'s instances (or those of `scenes`, of
    `categories` only if given), and the projected label time."""
    settings = LabelSettings()
    grid = GraspGrid(settings)
    t = time.process_time()
    instances = instances_of(split_seeds(split) if scenes is None else scenes)
    if categories is not None:
        instances = [i for i in instances if i.category in categories]
    prototypes = choose_prototypes(instances, per_category)
    setup = time.process_time() - t
    sample = LabelSettings(min_points=points_per_model, max_points=points_per_model)
    rng = np.random.default_rng(0)
    per_category_rows = {}
    for category, protos in prototypes.items():
        model = object_model(category, protos[0].seed, settings)
        labels = label_object(model, GraspGrid(sample))
        m = labels.meta
        per_category_rows[category] = {
            "seed": protos[0].seed,
            "label_points": m["label_points"],
            "grid_grasps": m["grid_grasps"],
            "scored_grasps": m["scored_grasps"],
            "cpu_seconds": m["cpu_seconds"],
            "cpu_per_point": m["cpu_seconds"] / m["label_points"],
            "timings": m["timings"],
            "scorer": scorer_rate(model, grid, scorer_grasps, rng),
        }
    grid_total = sum(r["grid_grasps"] for r in per_category_rows.values())
    cpu_total = sum(r["cpu_seconds"] for r in per_category_rows.values())
    scored_total = sum(r["scored_grasps"] for r in per_category_rows.values())
    scorer_cpu = sum(r["scorer"]["cpu_seconds"] for r in per_category_rows.values())
    scorer_n = sum(r["scorer"]["grasps"] for r in per_category_rows.values())

    def projection(models) -> dict:
        cpu, points = 0.0, 0
        for category, seed in models:
            n = len(grid.label_points(object_model(category, seed, settings).points))
            points += n
            cpu += n * per_category_rows[category]["cpu_per_point"] + 0.2  # + building the model
        return {"models": len(models), "label_points": points, "cpu_seconds": cpu, "hours": cpu / workers / 3600}

    t = time.process_time()
    proto_models = [(p.category, p.seed) for ps in prototypes.values() for p in ps]
    result = {
        "command": "python -m studies.grasp_label_rate.rate"
        f" --points {points_per_model} --scorer-grasps {scorer_grasps}",
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "settings": settings.to_json(),
        "sample": {"points_per_model": points_per_model, "models": len(per_category_rows)},
        "labeller": {
            "grid_grasps": grid_total,
            "cpu_seconds": cpu_total,
            "grid_grasps_per_second": grid_total / cpu_total,
            "scored_grasps": scored_total,
            "scored_fraction": scored_total / grid_total,
        },
        "benchmark_scorer": {"grasps": scorer_n, "cpu_seconds": scorer_cpu, "grasps_per_second": scorer_n / scorer_cpu},
        "per_category": per_category_rows,
        "split": split,
        **({} if scenes is None else {"scenes": scenes}),
        **({} if categories is None else {"categories": sorted(categories)}),
        "workers": workers,
        "instances": len(instances),
        "setup_cpu_seconds": setup,
        "projection_prototypes": {"per_category": per_category, **projection(proto_models)},
    }
    result["projection_prototypes"]["count_cpu_seconds"] = time.process_time() - t
    every = [(i.category, i.seed) for i in instances]
    cpu_every = sum(
        per_category_rows[c]["cpu_per_point"] * settings.max_points + 0.2 for c, _ in every
    )  # upper bound: every instance at the point cap
    result["projection_every_instance_upper_bound"] = {"models": len(every), "hours": cpu_every / workers / 3600}
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=2, help="label points per sampled model")
    parser.add_argument("--scorer-grasps", type=int, default=600, help="grid grasps per model for the scorer's rate")
    parser.add_argument("--split", default="train")
    parser.add_argument("--scenes", default=None, help="comma-separated scene seeds instead of the split's")
    parser.add_argument("--categories", default=None, help="comma-separated categories only (default: all)")
    parser.add_argument("--per-category", type=int, default=PER_CATEGORY)
    parser.add_argument("--workers", type=int, default=2, help="parallel workers the projection assumes")
    parser.add_argument("--out", type=Path, default=Path("out/grasp_label_rate.json"))
    args = parser.parse_args(argv)
    scenes = None if args.scenes is None else [int(s) for s in args.scenes.split(",")]
    categories = None if args.categories is None else set(args.categories.split(","))
    result = measure(args.points, args.scorer_grasps, args.split, args.per_category, args.workers, scenes, categories)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    lab, ref = result["labeller"], result["benchmark_scorer"]
    proj = result["projection_prototypes"]
    print(
        f"labeller {lab['grid_grasps_per_second']:,.0f} grid grasps/CPU-s ({lab['scored_fraction']:.1%} scored); "
        f"benchmark scorer {ref['grasps_per_second']:,.0f} grasps/CPU-s; "
        f"{proj['models']} prototypes, {proj['label_points']} label points: {proj['hours']:.2f} h on "
        f"{result['workers']} workers; wrote {args.out}"
    )


if __name__ == "__main__":
    main()
