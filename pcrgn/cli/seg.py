"""`pcrgn seg`: the learned instance segmenter's data, training, shipping and evaluation."""

from __future__ import annotations

from pathlib import Path

import typer

from pcrgn.cli.errors import writable_file, writable_folder
from pcrgn.cli.options import parse_camera_inputs, parse_camera_size, robot_option, scene_seeds
from pcrgn.cli.words import counted

app = typer.Typer(help="The learned instance segmenter: its data, training and evaluation.", no_args_is_help=True)


@app.command("collect")
def seg_collect(
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    out: Path = typer.Option(..., help="Data set folder (images/, shards/, annotations.json, stats.json); resumed."),
    workers: int = typer.Option(1, min=1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
    randomize: bool = typer.Option(
        None,
        "--randomize/--no-randomize",
        help="Randomise lights and colours (default: on for train seeds 0-63 only).",
    ),
    views: int = typer.Option(None, help="Views per scene (default: 96 for train seeds, 50 for others)."),
    scale: int = typer.Option(2, help="Downsampling of the 640x480 frames: 2 (320x240) or 1 (as rendered)."),
    appearance: str = typer.Option(
        "wide", help="Randomisation of the randomised scenes: wide (every colour alike) or mild (objects less)."
    ),
    robot: str = robot_option("free-hand"),
) -> None:
    """Render the segmenter's COCO data set (images, RLE masks) from the robot's viewpoints (with
    --robot moma, only the hand views the arm takes)."""
    from rich.console import Console
    from rich.table import Table

    from pcrgn.perception.learned.collect import CollectConfig, collect

    scenes = scene_seeds(split, seeds)
    writable_folder(out)
    try:
        config = CollectConfig(views, randomize, scale, appearance, robot)
        stats = collect(scenes, out, config, workers, address)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    table = Table(title=f"{counted(stats['images'], 'image')} from {counted(len(stats['scenes']), 'scene')} in {out}")
    table.add_column("category")
    table.add_column("images", justify="right")
    table.add_column("instances", justify="right")
    for name, count in stats["images_per_category"].items():
        table.add_row(name, str(count), str(stats["instances_per_category"][name]))
    console = Console()
    console.print(table)
    run = stats["run"]
    console.print(
        f"{counted(len(run['collected']), 'scene')} collected in {run['seconds']:.0f} s; "
        f"fewest images of an object category: {stats['min_object_images']}; wrote {out}/annotations.json, stats.json"
    )


@app.command("train")
def seg_train(
    data: Path = typer.Option(..., help="Collected training set (pcrgn seg collect --split train)."),
    val: Path = typer.Option(..., help="Collected validation set (pcrgn seg collect --split val)."),
    out: Path = typer.Option(..., help="Run folder: config, log, checkpoints, best.pt, curves.png; resumed."),
    steps: int = typer.Option(6000, help="Optimiser steps in all (raise it to extend a finished run)."),
    batch_size: int = typer.Option(8, help="Images per step."),
    lr: float = typer.Option(2e-3, help="Peak learning rate (AdamW, warm-up then cosine)."),
    width: int = typer.Option(16, help="Backbone width (first-stage channels)."),
    fpn_channels: int = typer.Option(64, help="FPN, protonet and head channels."),
    input_height: int = typer.Option(240, help="Network input height (px)."),
    input_width: int = typer.Option(320, help="Network input width (px)."),
    eval_every: int = typer.Option(500, help="Steps between validations (mask AP)."),
    checkpoint_every: int = typer.Option(100, help="Steps between checkpoints."),
    threads: int = typer.Option(2, help="Torch CPU threads."),
    seed: int = typer.Option(0, help="Seed of the initial weights and the batches."),
    init: Path = typer.Option(None, help="Start a new run from these weights (e.g. the shipped segmenter)."),
    claimed_anchors: int = typer.Option(
        1, help="Anchors each box claims as positives down to IoU 0.3 (a thin box matches few by 0.5)."
    ),
) -> None:
    """Train the YOLACT-style segmenter; resumable, validated, logged to OUT/log.txt."""
    from pcrgn.perception.learned.loss import LossConfig
    from pcrgn.perception.learned.model import YolactConfig
    from pcrgn.perception.learned.train import TrainConfig, train

    try:
        model = YolactConfig(width=width, fpn_channels=fpn_channels, input_height=input_height, input_width=input_width)
        config = TrainConfig(
            steps=steps,
            batch_size=batch_size,
            lr=lr,
            eval_every=eval_every,
            checkpoint_every=checkpoint_every,
            threads=threads,
            seed=seed,
            model=model,
            loss=LossConfig(claimed_anchors=claimed_anchors),
        )
        summary = train(data, val, out, config, init)
    except (ValueError, FileNotFoundError) as error:
        raise typer.BadParameter(str(error)) from None
    steps = counted(summary["steps"], "step")
    typer.echo(f"best validation mask AP {summary['best_val_ap']:.3f} after {steps}; wrote {out}")


@app.command("export")
def seg_export(
    weights: Path = typer.Option(..., help="Trained weights (a run's best.pt)."),
    val: Path = typer.Option(..., help="Collected views to time the backends on (e.g. the val set)."),
    out: Path = typer.Option(Path("pcrgn/perception/learned/shipped"), help="Folder for segmenter.pt/.onnx/.json."),
    input_size: str = typer.Option(
        None, help="Ship the network at this input, WxH (e.g. 640x480 for one trained on 320x240 windows)."
    ),
    camera_inputs: str = typer.Option(
        None, help="Per camera, one or two network inputs (fine pass, coarse pass): head=640x480+320x240,hand=320x240."
    ),
    int8: bool = typer.Option(
        False, "--int8/--no-int8", help="Also an 8-bit graph, calibrated and scored on the --val views."
    ),
    score_threshold: float = typer.Option(
        None, help="The runtime bar of these weights' detections, chosen on val (default 0.3), recorded with them."
    ),
) -> None:
    """Ship weights: the checked .pt, its ONNX graph(s), and a manifest with the fastest backend that agrees."""
    import sys

    from pcrgn.perception.learned.data import collected_views
    from pcrgn.perception.learned.segmenter_eval import export
    from pcrgn.perception.learned.segmenter_weights import SHIPPED, WeightsError
    from pcrgn.perception.learned.verifier import VERIFIER_FILE, check_pairing

    try:
        views = collected_views(val)
        images = views[0]
        size = None if input_size is None else parse_camera_size(input_size, "--input-size")[::-1]
        sample = images[:: max(len(images) // 20, 1)][:20]
        cameras = None if camera_inputs is None else parse_camera_inputs(camera_inputs)
        command = "pcrgn " + " ".join(sys.argv[1:])
        result = export(weights, out, sample, command, size, cameras, views if int8 else None, score_threshold)
    except (WeightsError, FileNotFoundError, ValueError) as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(
        f"torch {result['torch_ms']} ms, ONNX Runtime {result['onnxruntime_ms']} ms per 640x480 frame "
        f"(outputs agree: {result['agree']})"
    )
    if int8:
        quantized = result["int8"]
        typer.echo(
            f"8-bit graph {result['onnxruntime-int8_ms']} ms a frame; val mask AP {quantized['int8_ap']} against "
            f"{quantized['float_ap']} for the float graph over {quantized['val_views']} views"
        )
    typer.echo(f"default backend: {result['backend']}; wrote {out}")
    beside = out / VERIFIER_FILE
    if beside.is_file():
        try:
            check_pairing(beside, out / SHIPPED.name)
        except WeightsError as error:
            typer.echo(f"warning: {error}")


@app.command("verifier")
def seg_verifier(
    data: Path = typer.Option(..., help="Collected training set (pcrgn seg collect --split train)."),
    val: Path = typer.Option(..., help="Collected validation set (pcrgn seg collect --split val)."),
    out: Path = typer.Option(..., help="Run folder: the harvested crops, config, log, checkpoints, best.pt; resumed."),
    weights: Path = typer.Option(None, help="The segmenter whose detections are harvested (default: the shipped one)."),
    steps: int = typer.Option(3000, help="Optimiser steps in all."),
    width: int = typer.Option(32, help="Channels of the verifier's first convolution."),
    threads: int = typer.Option(2, help="Torch CPU threads."),
    seed: int = typer.Option(0, help="Seed of the initial weights, the batches and the crops' jitter."),
    all_symmetries: bool = typer.Option(
        False, help="Augment with all eight symmetries of the square crop, not only horizontal flips."
    ),
) -> None:
    """Train the second look: harvest crops of the segmenter's detections (once, kept in OUT), then the verifier."""
    import torch

    from pcrgn.perception.learned.crops import harvest
    from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
    from pcrgn.perception.learned.runtime import LearnedSegmenter
    from pcrgn.perception.learned.segmenter_weights import WeightsError
    from pcrgn.perception.learned.verifier import VerifierConfig, VerifierTrainConfig, train_verifier

    try:
        config = VerifierTrainConfig(
            steps=steps, threads=threads, seed=seed, all_symmetries=all_symmetries, model=VerifierConfig(width=width)
        )
        segmenter = None
        for name, folder in (("train", data), ("val", val)):
            crops = out / f"crops_{name}.npz"
            if not crops.is_file():
                torch.set_num_threads(1)  # the crops' resizing, small tensor ops, runs fastest on one
                segmenter = segmenter or LearnedSegmenter(
                    weights, postprocess=AP_POSTPROCESS, verifier=False, fine_window=None
                )  # the fine pass on the whole frame, as the shipped verifier's crops were harvested
                counts = harvest(folder, crops, segmenter, seed=seed)
                harvested = f"{counted(counts['crops'], 'crop')} of {counted(counts['views'], 'view')}"
                typer.echo(f"{name}: {harvested}; wrote {crops}")
        summary = train_verifier(out / "crops_train.npz", out / "crops_val.npz", out, config)
    except (WeightsError, ValueError, FileNotFoundError) as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(
        f"best val accuracy on the detections' crops {summary['best_val_detection_accuracy']:.3f} "
        f"after {counted(summary['steps'], 'step')}; wrote {out}"
    )


@app.command("ship-verifier")
def seg_ship_verifier(
    weights: Path = typer.Option(..., help="Trained verifier (a run's best.pt)."),
    out: Path = typer.Option(Path("pcrgn/perception/learned/shipped"), help="Folder of the segmenter it serves."),
    alpha: float = typer.Option(0.5, help="Weight of the verifier's probability in a detection's fused score."),
    relabel: bool = typer.Option(
        True, "--relabel/--no-relabel", help="Take the verifier's category where it prefers one."
    ),
    prefilter: float = typer.Option(1.0, help="Read detections down to this fraction of the runtime bar."),
    score_threshold: float = typer.Option(
        None, help="The runtime bar of the fused scores, chosen on val (default: the segmenter's own)."
    ),
) -> None:
    """Put a verifier beside a segmenter (OUT/verifier.pt and its manifest) with its fusion, chosen on val."""
    from dataclasses import asdict

    from pcrgn.perception.learned.segmenter_weights import SHIPPED, WeightsError, write_manifest
    from pcrgn.perception.learned.verifier import VERIFIER_FILE, Fusion, load_verifier, save_verifier
    from pcrgn.weights_format import recorded_sha256

    try:
        fusion = Fusion(alpha=alpha, relabel=relabel, prefilter=prefilter, score_threshold=score_threshold)
        model, info = load_verifier(weights)
    except (WeightsError, ValueError) as error:
        raise typer.BadParameter(str(error)) from None
    target = out / VERIFIER_FILE
    save_verifier(target, model, {**info, "fusion": asdict(fusion)})
    command = (
        f"pcrgn seg ship-verifier --weights {weights} --out {out} --alpha {alpha} "
        f"--{'' if relabel else 'no-'}relabel --prefilter {prefilter}"
        + ("" if score_threshold is None else f" --score-threshold {score_threshold}")
    )
    segmenter = out / SHIPPED.name
    served = {"segmenter_sha256": recorded_sha256(segmenter)} if segmenter.is_file() else {}
    write_manifest(target, {"command": command, "fusion": asdict(fusion), **served})
    typer.echo(f"wrote {target} (fusion {asdict(fusion)}" + (f", for {segmenter})" if served else ")"))


@app.command("eval")
def seg_eval(
    split: str = typer.Option(None, help="Render this split's views: train | val | test."),
    seeds: str = typer.Option(None, help="Render these scenes' views (comma-separated seeds)."),
    data: Path = typer.Option(None, help="A collected folder instead of rendering."),
    weights: Path = typer.Option(None, help="Weights file (default: the shipped segmenter)."),
    backend: str = typer.Option("auto", help="auto | torch | onnxruntime | onnxruntime-int8."),
    out: Path = typer.Option(Path("out/seg_eval.json"), help="Results JSON (ap, ap50, ap75, per category, latency)."),
    picture: Path = typer.Option(None, help="PNG of predictions beside ground truth (default: beside --out)."),
    flip: bool = typer.Option(False, "--flip/--no-flip", help="Merge each view's detections with its mirror image's."),
    scale: int = typer.Option(
        None, help="Render views at 640x480 (1) or 320x240 (2); default: the segmenter's input resolution."
    ),
    verifier: bool = typer.Option(
        True, "--verifier/--no-verifier", help="The second look, where a verifier.pt lies beside the weights."
    ),
) -> None:
    """COCO mask AP of the learned segmenter over the object categories, per category, and its latency."""
    import json

    from pcrgn.perception.learned.categories import FRAME_SIZE
    from pcrgn.perception.learned.data import collected_views
    from pcrgn.perception.learned.runtime import LearnedSegmenter
    from pcrgn.perception.learned.segmenter_eval import evaluate_segmenter, rendered_views, save_predictions
    from pcrgn.perception.learned.segmenter_weights import WeightsError

    if data is not None and (split or seeds):
        raise typer.BadParameter("give --data, or one of --split / --seeds, not both")
    scenes = None if data is not None else scene_seeds(split, seeds)
    writable_file(out)
    if picture is not None:
        writable_file(picture, "--picture")
    try:
        checked = LearnedSegmenter(weights, backend=backend, verifier=verifier)  # bad weights fail before rendering
        if scale is None:
            scale = FRAME_SIZE[1] // checked.input_size[1]
        images, entries, annotations = collected_views(data) if data is not None else rendered_views(scenes, scale)
        result = evaluate_segmenter(
            weights, backend, images, entries, annotations, scenes[0] if scenes else None, flip, verifier
        )
    except (WeightsError, ValueError, FileNotFoundError) as error:
        raise typer.BadParameter(str(error)) from None
    result["source"] = {"data": str(data)} if data is not None else {"split": split, "seeds": scenes, "scale": scale}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    picture = picture or out.with_suffix(".png")
    shown = LearnedSegmenter(weights, backend=backend, flip=flip, verifier=verifier)
    save_predictions(picture, shown, images, entries, annotations)
    typer.echo(
        f"mask AP {result['ap']:.3f}  AP50 {result['ap50']:.3f}  AP75 {result['ap75']:.3f} "
        f"over {counted(result['images'], 'view')}{' (with their mirror images)' if flip else ''}; "
        f"latency {result['latency']}; wrote {out}, {picture}"
    )
