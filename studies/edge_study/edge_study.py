"""How much does clustering cut the centroid error that mask edge bleed causes? (paper, 4.1)

What it measures: for every graspable object seen with at least `min_pixels` pixels in a head
frame, its exact ground-truth mask is dilated by k pixels (8-connected, a 3x3 square per step:
a k-pixel band of bleed all round), back-projected, and its centroid compared, with and without
`dominant_cluster`, against (a) the exact mask's cloud centroid (the bleed error alone) and (b)
the object's true centre (what navigation uses; adds the visible-surface bias). With a
`segmenter`, its own masks are a further row ("learned"): for each object, the detection of its
category that overlaps the exact mask best (IoU >= 0.5; the rest count as missed). What is
randomised: per view, an object to face and a reachable base pose 1-3.5 m from it (2-D),
head tilted onto it. Deterministic from the scene seeds and `seed`. Train scenes by default.

    python -m studies.edge_study.edge_study --scenes 0,1,2,3,4,5,6,7 --out out/edge_study.json
    python -m studies.edge_study.edge_study --scenes 64,65,66,67,68,69,70,71 --learned --out out/edge_learned.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_dilation

from pcrgn.geometry.camera import Intrinsics
from pcrgn.perception.clouds import masked_cloud
from pcrgn.perception.clustering import dominant_cluster
from pcrgn.perception.pipeline import pixel_spacing
from pcrgn.perception.registry import shared_segmenter
from pcrgn.perception.segmenter import Segmenter
from pcrgn.sim.navigation import cell_centres, facing
from pcrgn.sim.planner import path_distances
from pcrgn.sim.splits import split_seeds
from pcrgn.sim.world import World, WorldConfig

RANGE = (1.0, 3.5)
"""2-D distance from the base to the faced object (m)."""
SMALL_PIXELS = 400
"""Masks under this many pixels (640x480) count as small objects: the paper's worry."""
METHODS = ("raw", "clustered")
REFERENCES = ("vs_exact", "vs_true")
EIGHT = np.ones((3, 3), dtype=bool)


def centroid_error_study(
    scene_seeds: list[int],
    dilations: tuple[int, ...] = (0, 1, 2, 3),
    views_per_scene: int = 6,
    seed: int = 0,
    max_depth: float = 4.0,
    min_pixels: int = 50,
    world: World | None = None,
    segmenter: Segmenter | None = None,
) -> dict:
    """Centroid errors (m) per reference, subset ("all", "small"), dilation and method.

    Returns {"config": ..., "count": {subset: n}, "errors": {reference: {subset: {dilation:
    {method: {"mean", "median", "p90"}}}}}}. `world` (640x480 by default) may be passed in.
    With `segmenter`, the rows gain "learned" (its masks), and "detected" counts its matches.
    """
    world = world or World(WorldConfig(head_camera=Intrinsics.default(640, 480)))
    samples: list[dict] = []
    for scene in scene_seeds:
        world.reset(scene, 0, allow_segmentation=True)
        rng = np.random.default_rng([seed, scene])
        for frame in _views(world, views_per_scene, rng):
            samples.extend(_measure(world, frame, dilations, max_depth, min_pixels, segmenter))
    subsets = {"all": samples, "small": [s for s in samples if s["pixels"] < SMALL_PIXELS]}
    rows = [*dilations, *(["learned"] if segmenter is not None else [])]
    errors = {
        ref: {
            name: {
                str(k): {m: _stats([s[(ref, k, m)] for s in subset if (ref, k, m) in s]) for m in METHODS} for k in rows
            }
            for name, subset in subsets.items()
        }
        for ref in REFERENCES
    }
    config = {
        "scene_seeds": list(scene_seeds),
        "dilations": list(dilations),
        "views_per_scene": views_per_scene,
        "seed": seed,
        "max_depth": max_depth,
        "min_pixels": min_pixels,
        "dilation": "8-connected (3x3) per pixel",
        "image": [world.config.head_camera.width, world.config.head_camera.height],
        "units": "m",
    }
    result = {"config": config, "count": {name: len(subset) for name, subset in subsets.items()}, "errors": errors}
    if segmenter is not None:
        config["segmenter"] = segmenter.name
        result["detected"] = {
            name: sum(("vs_exact", "learned", "raw") in s for s in subset) for name, subset in subsets.items()
        }
    return result


def _views(world: World, count: int, rng: np.random.Generator):
    """Head frames from random reachable poses facing random objects."""
    costmap = world.cost_map()
    reachable = np.isfinite(path_distances(costmap, world.base[:2])) & ~costmap.inflated
    xs, ys = cell_centres(costmap)
    robot = world.config.robot
    for _ in range(count):
        for _attempt in range(20):
            target = world.object_position(int(rng.integers(len(world.house.objects))))
            distance = np.hypot(xs - target[0], ys - target[1])
            rows, cols = np.nonzero(reachable & (distance >= RANGE[0]) & (distance <= RANGE[1]))
            if len(rows):
                break
        else:
            continue
        k = int(rng.integers(len(rows)))
        x, y = (float(v) for v in costmap.cell_to_world(rows[k], cols[k]))
        world.move_to(x, y, facing((x, y), target))
        tilt = float(np.arctan2(robot.head_height - target[2], distance[rows[k], cols[k]]))
        world.look(0.0, float(np.clip(tilt, *robot.tilt_range)))
        yield world.sensors("head", segmentation=True)


def _measure(world: World, frame, dilations, max_depth: float, min_pixels: int, segmenter=None) -> list[dict]:
    """One sample per graspable object in view: its errors per (reference, dilation or "learned", method)."""
    results = []
    detections = segmenter.detect(frame) if segmenter is not None else []
    for index in range(len(world.house.objects)):
        exact = frame.segmentation == world.house.object_instance_id(index)
        reference = masked_cloud(frame, exact, max_depth)
        if exact.sum() < min_pixels or len(reference) < min_pixels:
            continue
        centres = {"vs_exact": reference.mean(axis=0), "vs_true": world.object_position(index)}
        sample: dict = {"pixels": int(exact.sum())}
        masks = {k: binary_dilation(exact, EIGHT, iterations=k) if k else exact for k in dilations}
        learned = _best_match(exact, world.house.objects[index].category, detections)
        if learned is not None:
            masks["learned"] = learned
        for k, mask in masks.items():
            cloud = masked_cloud(frame, mask, max_depth)
            clouds = {
                "raw": cloud,
                "clustered": cloud[dominant_cluster(cloud, spacing=pixel_spacing(frame, mask, max_depth))],
            }
            for method, points in clouds.items():
                for ref, centre in centres.items():
                    sample[(ref, k, method)] = float(np.linalg.norm(points.mean(axis=0) - centre))
        results.append(sample)
    return results


def _best_match(exact: np.ndarray, category: str, detections) -> np.ndarray | None:
    """The mask of `category` that overlaps `exact` best, if its IoU is at least 0.5."""
    best, best_iou = None, 0.5
    for d in detections:
        if d.category == category:
            iou = np.logical_and(d.mask, exact).sum() / max(np.logical_or(d.mask, exact).sum(), 1)
            if iou >= best_iou:
                best, best_iou = d.mask, iou
    return best


def _stats(values: list[float]) -> dict[str, float]:
    if not values:
        return {"mean": float("nan"), "median": float("nan"), "p90": float("nan")}
    array = np.asarray(values)
    return {"mean": float(array.mean()), "median": float(np.median(array)), "p90": float(np.percentile(array, 90))}


def markdown(result: dict) -> str:
    """The study as markdown tables, errors in mm."""
    lines = []
    for subset, n in result["count"].items():
        detected = f", {result['detected'][subset]} found by the segmenter" if "detected" in result else ""
        lines += [
            f"\n**{subset} objects (n = {n}{detected})**, centroid error in mm (mean / median / p90)\n",
            "| reference | dilation (px) | raw | clustered |",
            "|---|---|---|---|",
        ]
        for ref in REFERENCES:
            for k, methods in result["errors"][ref][subset].items():
                cells = [" / ".join(f"{1000 * methods[m][s]:.1f}" for s in ("mean", "median", "p90")) for m in METHODS]
                lines.append(f"| {ref} | {k} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Run the study from the command line, print the tables, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default="0,1,2,3,4,5,6,7", help="comma-separated scene seeds (train split)")
    parser.add_argument("--dilations", default="0,1,2,3")
    parser.add_argument("--views", type=int, default=6, help="views per scene")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--learned", action="store_true", help="add the shipped learned segmenter's masks")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    scenes = [int(s) for s in args.scenes.split(",")]
    allowed = set(split_seeds("train")) | set(split_seeds("val"))
    if not set(scenes) <= allowed:
        parser.error(f"scenes {sorted(set(scenes) - allowed)} are not in the train or val split (0..79)")
    segmenter = shared_segmenter("learned") if args.learned else None
    dilations = tuple(int(k) for k in args.dilations.split(","))
    result = centroid_error_study(scenes, dilations, args.views, args.seed, segmenter=segmenter)
    print(markdown(result))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
