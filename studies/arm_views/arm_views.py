"""Does the learned segmenter take MOMA's arm for an object, and can the object map hold the arm?

The segmenter collector's views of the given scenes (`pcrgn seg collect`'s view sampler, at
640x480, unrandomised as val and test render) are taken twice: by the free hand and by MOMA's arm
(`WorldConfig.robot_kind`), which keeps only the hand views the arm takes. On every view:

- the robot's pixels, from a geom-id pass of the same state (the geoms of the ``robot_*`` and
  ``arm_*`` bodies), and what ground truth labels them (it must be 0, never an object or furniture);
- mask AP / AP50 of the shipped segmenter (`pcrgn seg eval`'s scoring, `AP_POSTPROCESS`), over
  every view of each robot and over the views both robots took;
- the runtime detections (`LearnedSegmenter.detect`, the agent's bar and verifier) whose mask lies
  mostly (> `ON_ROBOT`) on the robot's pixels: false objects on the robot; the same among the
  low-bar AP detections;
- the object map: each scene's views fed through `Perception` with those detections, then every
  map entry's points matched against the robot's back-projected points of the scene's views (an
  entry with more than `ON_ROBOT` of its points within `NEAR_ROBOT` of them is made of the robot),
  with the map's robot-body filter (`pipeline.robot_body_share`) and without it; and how many true
  objects (ground truth's instances of the object categories) that filter would drop.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

from pcrgn.perception.clouds import masked_cloud
from pcrgn.perception.learned.collect import iter_scene_views
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
from pcrgn.perception.learned.runtime import LearnedSegmenter
from pcrgn.perception.pipeline import ROBOT_BODY_RADIUS, ROBOT_BODY_SHARE, Perception, robot_body_share
from pcrgn.sim.assets.objects import CATEGORIES as OBJECTS
from pcrgn.sim.render import OffscreenRenderer
from pcrgn.sim.world import World, WorldConfig

VAL_SEEDS = tuple(range(64, 80))
ROBOTS = ("free-hand", "moma")
ON_ROBOT = 0.5
"""A detection (or map entry) is on the robot when more than this fraction of its mask (points) is."""
NEAR_ROBOT = 0.01
"""A map point within this distance (m) of a back-projected robot point counts as the robot's."""


def robot_geoms(model) -> np.ndarray:
    """(ngeom + 1,) bool: the geoms of the robot's bodies; the last entry (no geom) False."""
    names = [model.body(int(b)).name for b in model.geom_bodyid]
    return np.array([n.startswith(("robot_", "arm_")) for n in names] + [False])


def robot_pixels(renderer: OffscreenRenderer, world, camera: str, geoms: np.ndarray) -> np.ndarray:
    """(H, W) bool: where the robot is in `camera`'s frame of the world's current state."""
    _, _, ids = renderer.render(world.scene.data, world.scene.model.camera(camera).id)
    return geoms[ids]


def run_robot(robot: str, seeds, views: int, weights, segmenters) -> dict:
    runtime, scorer = segmenters
    world = World(WorldConfig(robot_kind=robot))
    records, predictions, entries, annotations = [], [], [], []
    made, of_robot = {"filtered": 0, "unfiltered": 0}, {"filtered": 0, "unfiltered": 0}
    for seed in seeds:
        perception, robot_points, renderer, geoms = Perception(runtime, robot_radius=ROBOT_BODY_RADIUS), [], None, None
        unfiltered = Perception(runtime)
        for view in iter_scene_views(seed, views, False, world, scale=1):
            if renderer is None:  # the house is built by the first view
                k = world.config.head_camera
                renderer = OffscreenRenderer(world.scene.model, k.width, k.height)
                geoms = robot_geoms(world.scene.model)
            camera = view.entry["camera"]
            frame = world.sensors(camera, segmentation=True)  # the state the view was rendered in
            on_robot = robot_pixels(renderer, world, camera, geoms)
            detections = runtime.detect(frame)
            fractions = [float((d.mask & on_robot).sum() / max(d.mask.sum(), 1)) for d in detections]
            scored = scorer.instances(view.image, camera)
            low_bar = [float((m & on_robot).sum() / max(m.sum(), 1)) for m in scored.masks]
            predictions += detections_to_coco(view.entry["id"], scored)
            entries.append(view.entry)
            annotations += view.annotations
            perception.observe(frame, frame.time, detections)
            unfiltered.observe(frame, frame.time, detections)
            truth = [i for i in np.unique(frame.segmentation) if i > 0 and frame.instances[int(i)][0] in OBJECTS]
            clouds = [masked_cloud(frame, frame.segmentation == i) for i in truth]
            dropped = sum(len(c) >= 30 and robot_body_share(frame, c) > ROBOT_BODY_SHARE for c in clouds)
            robot_points.append(masked_cloud(frame, on_robot))
            records.append(
                {
                    "id": view.entry["id"],
                    "scene_seed": seed,
                    "view": view.entry["view"],
                    "camera": camera,
                    "robot_pixels": int(on_robot.sum()),
                    "robot_labels": sorted({int(v) for v in np.unique(frame.segmentation[on_robot])}),
                    "detections": len(detections),
                    "on_robot": [(d.category, round(f, 3)) for d, f in zip(detections, fractions) if f > ON_ROBOT],
                    "low_bar_on_robot": sum(f > ON_ROBOT for f in low_bar),
                    "true_objects_filtered": int(dropped),
                }
            )
        if renderer is not None:
            renderer.close()
        arm = np.concatenate(robot_points) if robot_points else np.zeros((0, 3))
        tree = cKDTree(arm) if len(arm) else None
        for name, fused in (("filtered", perception), ("unfiltered", unfiltered)):
            for obj in fused.map.objects():
                made[name] += 1
                if tree is not None:
                    near = tree.query(obj.points, distance_upper_bound=NEAR_ROBOT)[0] < np.inf
                    of_robot[name] += bool(near.mean() > ON_ROBOT)
    return {
        "records": records,
        "coco": (entries, annotations, predictions),
        "map_entries": made,
        "map_entries_of_robot": of_robot,
    }


def summary(records: list[dict]) -> dict:
    frames = len(records)
    by_camera = {}
    for camera in ("head", "hand"):
        mine = [r for r in records if r["camera"] == camera]
        if mine:
            by_camera[camera] = {
                "frames": len(mine),
                "frames_with_robot": sum(r["robot_pixels"] > 0 for r in mine),
                "mean_robot_fraction": round(float(np.mean([r["robot_pixels"] for r in mine])) / (640 * 480), 4),
            }
    return {
        "frames": frames,
        "cameras": by_camera,
        "robot_labels": sorted({v for r in records for v in r["robot_labels"]}),
        "detections": sum(r["detections"] for r in records),
        "detections_on_robot": sum(len(r["on_robot"]) for r in records),
        "frames_with_detection_on_robot": sum(bool(r["on_robot"]) for r in records),
        "low_bar_detections_on_robot": sum(r["low_bar_on_robot"] for r in records),
        "true_objects_filtered": sum(r["true_objects_filtered"] for r in records),
    }


def ap_of(coco, ids=None) -> dict:
    entries, annotations, predictions = coco
    if ids is not None:
        entries = [e for e in entries if e["id"] in ids]
        annotations = [a for a in annotations if a["image_id"] in ids]
        predictions = [p for p in predictions if p["image_id"] in ids]
    result = mask_ap(entries, annotations, [dict(p) for p in predictions])  # pycocotools adds keys in place
    return {"views": len(entries), "ap": round(result["ap"], 4), "ap50": round(result["ap50"], 4)}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default=",".join(map(str, VAL_SEEDS)), help="Comma-separated scene seeds.")
    parser.add_argument("--views", type=int, default=12, help="Views per scene (the collector's first ones).")
    parser.add_argument("--weights", type=Path, default=None, help="Segmenter weights (default: the shipped one).")
    parser.add_argument("--out", type=Path, default=Path("studies/arm_views/arm_views.json"))
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    torch.set_num_threads(1)
    started = time.perf_counter()
    segmenters = (LearnedSegmenter(args.weights), LearnedSegmenter(args.weights, postprocess=AP_POSTPROCESS))
    runs = {robot: run_robot(robot, seeds, args.views, args.weights, segmenters) for robot in ROBOTS}
    common = {r["id"] for r in runs["moma"]["records"]} & {r["id"] for r in runs["free-hand"]["records"]}
    result = {"seeds": seeds, "views_per_scene": args.views, "on_robot": ON_ROBOT, "near_robot_m": NEAR_ROBOT}
    for robot, run in runs.items():
        result[robot] = {
            **summary(run["records"]),
            "ap_all_views": ap_of(run["coco"]),
            "ap_common_views": ap_of(run["coco"], common),
            "map_entries": run["map_entries"],
            "map_entries_of_robot": run["map_entries_of_robot"],
        }
    result["seconds"] = round(time.perf_counter() - started, 1)
    result["views"] = {robot: run["records"] for robot, run in runs.items()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    shown = {k: v for k, v in result.items() if k != "views"}
    print(json.dumps(shown, indent=1))
    return result


if __name__ == "__main__":
    main()
