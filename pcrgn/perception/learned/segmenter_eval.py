"""`pcrgn seg eval` and `pcrgn seg export`: mask AP on views, latency per frame, pictures.

Views come from a collected folder or are rendered on the spot by the collector's view sampler
with no randomisation, so the test split is scored exactly as the benchmark renders it.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
import torch

from pcrgn.perception.learned.categories import FRAME_SIZE, NETWORK_SCALE, OBJECT_IDS, SEG_CATEGORIES
from pcrgn.perception.learned.coco import decode_mask
from pcrgn.perception.learned.evaluate import detections_to_coco, mask_ap
from pcrgn.perception.learned.model import Yolact
from pcrgn.perception.learned.postprocess import AP_POSTPROCESS, PostprocessConfig
from pcrgn.perception.learned.quantize import AP_TOLERANCE, calibration_picks, int8_path, quantize
from pcrgn.perception.learned.runtime import LearnedSegmenter, export_onnx, graph_path
from pcrgn.perception.learned.segmenter_weights import (
    SHIPPED,
    load_weights,
    manifest_path,
    save_weights,
    write_manifest,
)
from pcrgn.viz.frames import instance_colours, label_mask


def rendered_views(seeds: list[int], scale: int = NETWORK_SCALE) -> tuple[list[np.ndarray], list[dict], list[dict]]:
    """(images, COCO image entries, annotations) of the seeds' collector views, unrandomised,
    downsampled by `scale`."""
    from pcrgn.perception.learned.collect import scene_views
    from pcrgn.sim.world import World

    world = World()
    images, entries, annotations = [], [], []
    for seed in seeds:
        for view in scene_views(seed, randomize=False, world=world, scale=scale):
            images.append(view.image)
            entries.append(view.entry)
            annotations += view.annotations
    return images, entries, annotations


def score_views(segmenter: LearnedSegmenter, images, entries, annotations) -> dict:
    """COCO mask AP over the object categories (and per category), the network run at its own input."""
    predictions = []
    for image, entry in zip(images, entries):
        predictions += detections_to_coco(entry["id"], segmenter.instances(image, entry["camera"]))
    return mask_ap(entries, annotations, predictions)


def agent_frames(images) -> list[np.ndarray]:
    """Collected images as the agent's 640x480 frames (each pixel repeated), which every segmenter
    takes whatever its input size."""
    factor = FRAME_SIZE[1] // images[0].shape[1]
    return [np.repeat(np.repeat(i, factor, axis=0), factor, axis=1) for i in images]


def frame_latency(segmenter: LearnedSegmenter, images, repeats: int = 1, camera: str = "head") -> float:
    """Median ms of `detect` on `camera` frames at the agent's resolution (the images upsampled to it)."""
    frames = agent_frames(images)
    segmenter.instances(frames[0], camera)  # warm-up
    times = []
    for _ in range(repeats):
        for frame in frames:
            started = time.perf_counter()
            segmenter.instances(frame, camera)
            times.append(time.perf_counter() - started)
    return 1000 * statistics.median(times)


def render_latency(seed: int, frames: int = 10) -> float:
    """Median ms of one 640x480 head frame (RGB, depth, segmentation) from the simulator, for the ratio."""
    from pcrgn.sim.world import World

    world = World()
    world.reset(seed, 0, allow_segmentation=True)
    world.sensors("head", segmentation=True)
    times = []
    for i in range(frames):
        world.look(0.3 * i, 0.45)
        started = time.perf_counter()
        world.sensors("head", segmentation=True)
        times.append(time.perf_counter() - started)
    return 1000 * statistics.median(times)


def backends_agree(a: LearnedSegmenter, b: LearnedSegmenter, images, tolerance: float = 1e-3) -> tuple[bool, float]:
    """Whether two segmenters (torch and ONNX Runtime) give the same raw outputs (the largest
    absolute difference is returned too) and the same detections."""
    worst, same = 0.0, True
    for image in images:
        out_a, out_b = a.outputs(image), b.outputs(image)
        worst = max(worst, max(float((out_a[k] - out_b[k]).abs().max()) for k in out_a))
        found_a, found_b = a.instances(image), b.instances(image)
        same &= np.array_equal(found_a.classes, found_b.classes)
    return same and worst <= tolerance, worst


def export(
    weights: Path,
    out: Path,
    images,
    command: str,
    input_size: tuple[int, int] | None = None,
    camera_inputs: dict[str, list[tuple[int, int]]] | None = None,
    int8_views: tuple[list, list[dict], list[dict]] | None = None,
    score_threshold: float | None = None,
) -> dict:
    """Copy `weights` to `out`/segmenter.pt with its ONNX graph; time torch against ONNX Runtime on
    `images` in one run and record the faster backend (ONNX Runtime only if the outputs agree).
    `input_size` (height, width): ship the network at that input, anchors unchanged in pixels
    (`YolactConfig.at_input`); by default at the input it was trained at. `camera_inputs`: the
    inputs of some cameras, one or two passes each (`LearnedSegmenter(inputs=)`), recorded with
    the weights. `int8_views`: (images, entries, annotations) of val views to calibrate and score
    an 8-bit graph on (`quantize.py`); it becomes the default if its mask AP there is within
    `AP_TOLERANCE` of the float graph's and it is the fastest. `score_threshold`: the runtime bar
    of these weights' detections, recorded with them (`LearnedSegmenter` runs at it; by default
    `PostprocessConfig`'s): weights trained another way can score their detections higher."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model, info = load_weights(weights)
    if input_size is not None and input_size != (model.config.input_height, model.config.input_width):
        trained = model
        model = Yolact(trained.config.at_input(*input_size)).eval()
        model.load_state_dict(trained.state_dict())
        info = {**info, "trained_input": [trained.config.input_height, trained.config.input_width]}
    info = {k: v for k, v in info.items() if k not in ("inputs", "score_threshold")}
    if camera_inputs:
        info["inputs"] = {camera: [list(size) for size in sizes] for camera, sizes in camera_inputs.items()}
    if score_threshold is not None:
        info["score_threshold"] = PostprocessConfig(score_threshold=score_threshold).score_threshold  # checked
    target = out / SHIPPED.name
    graph = target.with_suffix(".onnx")
    for shipped in (target, graph, int8_path(target)):  # the old manifests describe the old files
        manifest_path(shipped).unlink(missing_ok=True)
    int8_path(target).unlink(missing_ok=True)  # an 8-bit graph of other weights must not stay beside these
    save_weights(target, model, info)
    export_onnx(model, graph)
    write_manifest(graph)
    on_torch, on_onnx = (
        LearnedSegmenter(target, backend="torch", verifier=False),
        LearnedSegmenter(target, backend="onnxruntime", verifier=False),
    )
    torch_ms, onnx_ms = frame_latency(on_torch, images), frame_latency(on_onnx, images)
    agree, difference = backends_agree(on_torch, on_onnx, agent_frames(images[:8]))
    timing = {"torch_ms": round(torch_ms, 1), "onnxruntime_ms": round(onnx_ms, 1), "max_output_difference": difference}
    speeds = {"torch": torch_ms, **({"onnxruntime": onnx_ms} if agree else {})}
    extra = {}
    if int8_views is not None:
        extra["int8"] = _export_int8(target, int8_views)
        int8_ms = frame_latency(LearnedSegmenter(target, backend="onnxruntime-int8", verifier=False), images)
        timing["onnxruntime-int8_ms"] = round(int8_ms, 1)
        if agree and extra["int8"]["agree"]:
            speeds["onnxruntime-int8"] = int8_ms
    backend = min(speeds, key=speeds.get)
    write_manifest(target, {"backend": backend, "command": command, "info": info, "latency": timing, **extra})
    return {"backend": backend, "agree": agree, **timing, **extra}


def _export_int8(target: Path, views: tuple[list, list[dict], list[dict]]) -> dict:
    """Write and check the 8-bit graph of the float graph beside `target`: calibrated on a seeded
    sample of `views` at each camera's inputs, then both graphs scored on all of them."""
    images, entries, annotations = views
    on_float = LearnedSegmenter(target, backend="onnxruntime", postprocess=AP_POSTPROCESS, verifier=False)
    picks = calibration_picks(len(images))
    inputs = [
        on_float.network_input(frame, size)
        for i, frame in zip(picks, agent_frames([images[i] for i in picks]))
        for size in on_float.inputs_for(entries[i]["camera"])
    ]
    write_manifest(quantize(target.with_suffix(".onnx"), int8_path(target), inputs))
    on_int8 = LearnedSegmenter(target, backend="onnxruntime-int8", postprocess=AP_POSTPROCESS, verifier=False)
    float_ap = score_views(on_float, images, entries, annotations)["ap"]
    int8_ap = score_views(on_int8, images, entries, annotations)["ap"]
    return {
        "calibration_views": len(picks),
        "val_views": len(images),
        "float_ap": round(float_ap, 4),
        "int8_ap": round(int8_ap, 4),
        "agree": float_ap - int8_ap <= AP_TOLERANCE,
    }


def save_predictions(path: Path, segmenter: LearnedSegmenter, images, entries, annotations, count: int = 4) -> Path:
    """Ground truth beside predictions for `count` views with objects in them, each instance labelled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_image: dict[int, list[dict]] = {}
    for a in annotations:
        by_image.setdefault(a["image_id"], []).append(a)
    with_objects = [
        i
        for i, e in enumerate(entries)
        if sum(a["category_id"] in OBJECT_IDS and not a["iscrowd"] for a in by_image.get(e["id"], [])) >= 2
    ]
    picks = with_objects[:: max(len(with_objects) // count, 1)][:count] or list(range(min(count, len(images))))
    fig, axes = plt.subplots(len(picks), 2, figsize=(10, 3.8 * len(picks)), dpi=100, squeeze=False)
    for row, i in enumerate(picks):
        truth = [
            (SEG_CATEGORIES[a["category_id"] - 1], decode_mask(a["segmentation"]), 1.0)
            for a in by_image.get(entries[i]["id"], [])
        ]
        found = segmenter.instances(images[i], entries[i]["camera"])
        predicted = [(SEG_CATEGORIES[c], m, s) for c, m, s in zip(found.classes, found.masks, found.scores)]
        for ax, (title, items) in zip(axes[row], (("ground truth", truth), ("predicted", predicted))):
            ax.imshow(_overlay(images[i], [m for _, m, _ in items]))
            for name, mask, score in items:
                if mask.sum() >= 12:
                    label_mask(ax, mask, name if title == "ground truth" else f"{name} {score:.2f}", alpha=0.5)
            ax.set_title(f"scene {entries[i].get('scene_seed')}, view {entries[i].get('view')}: {title}")
            ax.axis("off")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _overlay(image: np.ndarray, masks: list[np.ndarray], alpha: float = 0.55) -> np.ndarray:
    """The image with the k-th mask tinted in instance colour k (masks at the image's size)."""
    out = image.astype(float)
    for k, mask in enumerate(masks):
        out[mask] = (1 - alpha) * out[mask] + alpha * instance_colours(k)
    return out.astype(np.uint8)


def evaluate_segmenter(
    weights: Path | None,
    backend: str,
    images,
    entries,
    annotations,
    render_seed: int | None,
    flip: bool = False,
    verifier: bool = True,
) -> dict:
    """Everything `pcrgn seg eval` writes: AP terms, per category, latency of both backends beside the
    renderer's frame time from the same run, and the run's settings (`flip`, `verifier`:
    `LearnedSegmenter`'s)."""
    torch.set_num_threads(1)
    segmenter = LearnedSegmenter(weights, backend=backend, postprocess=AP_POSTPROCESS, flip=flip, verifier=verifier)
    result = score_views(segmenter, images, entries, annotations)
    sample = images[:: max(len(images) // 20, 1)][:20]
    latency = {"frame": f"{FRAME_SIZE[1]}x{FRAME_SIZE[0]}", "threads": 1}
    graphs = ("onnxruntime", "onnxruntime-int8")
    backends = ["torch"] + [name for name in graphs if graph_path(segmenter.weights, name).is_file()]
    timed = {name: LearnedSegmenter(weights, backend=name, flip=flip, verifier=verifier) for name in backends}
    for name, timed_segmenter in timed.items():
        latency[f"{name}_ms"] = round(frame_latency(timed_segmenter, sample), 1)
    if "hand" in segmenter.inputs:  # hand frames run the network at their own inputs
        hand = frame_latency(timed[segmenter.backend], sample, camera="hand")
        latency[f"hand_{segmenter.backend}_ms"] = round(hand, 1)
    if render_seed is not None:
        latency["render_ms"] = round(render_latency(render_seed), 1)
    return {
        **result,
        "images": len(images),
        "object_instances": sum(a["category_id"] in OBJECT_IDS and not a["iscrowd"] for a in annotations),
        "weights": str(segmenter.weights),
        "backend": segmenter.backend,
        "flip": flip,
        "verifier": segmenter.verifier is not None,
        "latency": latency,
    }
