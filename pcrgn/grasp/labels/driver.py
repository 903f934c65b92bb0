"""`pcrgn grasp labels`: the prototypes' labels, in parallel on Ray (local by default, a cluster by address).

Each job labels one object model and writes its cache file (`cache.py`); a model whose file is
current is skipped, so a rerun resumes where a killed one stopped and redoes exactly the models
whose metric, settings or geometry changed. Jobs run biggest first, so the last ones are short.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path

from pcrgn.grasp.labels import cache
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.labels.sharing import PER_CATEGORY, choose_prototypes, instances_of, save_prototypes
from pcrgn.parallel import job_progress, run_jobs

PROTOTYPES_FILE = "prototypes.json"


def object_model(category: str, seed: int, settings: LabelSettings):
    """The benchmark's scoring model of (category, seed): its dense points and normals."""
    from pcrgn.geometry.grasp_quality import ObjectModelPoints
    from pcrgn.sim.assets.objects import make_object

    return ObjectModelPoints(*make_object(category, int(seed)).surface_points(settings.model_spacing))


def labels_for(category: str, seed: int, directory: Path, settings: LabelSettings) -> dict:
    """Label (category, seed) unless its cache file is current; a summary of the job."""
    start = time.perf_counter()
    model = object_model(category, seed, settings)
    key = cache.label_key(category, seed, model.points, model.normals, settings)
    path = cache.label_path(directory, category, seed)
    if cache.stored_key(path) == key["key"]:
        return {"category": category, "seed": seed, "cached": True, "seconds": time.perf_counter() - start}
    from pcrgn.grasp.labels.score import label_object

    labels = label_object(model, GraspGrid(settings), meta=key)
    cache.save(path, labels)
    meta = labels.meta
    return {
        "category": category,
        "seed": seed,
        "cached": False,
        "seconds": time.perf_counter() - start,
        "cpu_seconds": meta["cpu_seconds"],
        "label_points": meta["label_points"],
        "grid_grasps": meta["grid_grasps"],
        "scored_grasps": meta["scored_grasps"],
    }


def generate(
    jobs: Iterable[tuple[str, int]],
    directory: Path,
    settings: LabelSettings | None = None,
    workers: int = 1,
    address: str | None = None,
    on_job: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Label every (category, seed) of `jobs` not yet current in `directory`; the job summaries."""
    settings = settings or LabelSettings()
    jobs = list(dict.fromkeys((str(c), int(s)) for c, s in jobs))
    start = time.perf_counter()
    folder = Path(directory).resolve()
    stream = run_jobs(labels_for, [(c, s, folder, settings) for c, s in jobs], workers, address)
    summaries = []
    with job_progress(
        "grasp labels", "{task.fields[cached]} cached, {task.fields[scored]:,} grasps scored"
    ) as progress:
        bar = progress.add_task("models", total=len(jobs), cached=0, scored=0)
        for summary in stream:
            summaries.append(summary)
            if on_job:
                on_job(summary)
            progress.update(
                bar,
                advance=1,
                cached=sum(s["cached"] for s in summaries),
                scored=sum(s.get("scored_grasps", 0) for s in summaries),
            )
    for summary in summaries:
        summary["run_seconds"] = time.perf_counter() - start
    return summaries


def split_jobs(
    scene_seeds: list[int], directory: Path, per_category: int = PER_CATEGORY, categories: list[str] | None = None
) -> list[tuple[str, int]]:
    """The prototypes of the houses of `scene_seeds` (written to DIR/prototypes.json), as jobs,
    largest models first."""
    instances = instances_of(scene_seeds)
    prototypes = choose_prototypes(instances, per_category)
    save_prototypes(
        Path(directory) / PROTOTYPES_FILE,
        prototypes,
        {"scene_seeds": list(scene_seeds), "per_category": per_category, "instances": len(instances)},
    )
    chosen = [p for c, ps in prototypes.items() if not categories or c in categories for p in ps]
    chosen.sort(
        key=lambda p: -(p.extents[0] * p.extents[1] + p.extents[1] * p.extents[2] + p.extents[0] * p.extents[2])
    )
    return [(p.category, p.seed) for p in chosen]
