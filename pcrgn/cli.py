"""The `pcrgn` command line: thin wrappers, the logic lives in the packages."""

from __future__ import annotations

from pathlib import Path

import typer

from pcrgn.cli_errors import OneLineErrors, bad, parse_seeds, writable_file, writable_folder

app = typer.Typer(
    cls=OneLineErrors, help="PCRGN: find-grasp-place household robot and its MuJoCo benchmark.", no_args_is_help=True
)
scene_app = typer.Typer(help="Build and inspect houses.", no_args_is_help=True)
app.add_typer(scene_app, name="scene")
seg_app = typer.Typer(help="The learned instance segmenter: its data, training and evaluation.", no_args_is_help=True)
app.add_typer(seg_app, name="seg")


@app.command("demo")
def demo(
    seed: int = typer.Option(80, help="Scene seed (default: the first test scene)."),
    episode_seed: int = typer.Option(0, help="Episode seed."),
    out: Path = typer.Option(Path("out/demo"), help="Folder for the pictures and the animation."),
    clock: str = typer.Option("sim", help="sim (reproducible) | realtime."),
) -> None:
    """Run one full PCRGN episode (easy track) and write what it saw and did."""
    from pcrgn.demo import run_demo

    writable_folder(out)
    try:
        result = run_demo(out, seed, episode_seed, clock=clock)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(result["instruction"])
    typer.echo(
        f"search {result['search']:.1f} + grasp {result['grasp']:.1f} + place {result['place']:.1f} "
        f"= {result['total']:.1f} ({result['state']}{': ' + result['failure'] if result['failure'] else ''})"
    )
    typer.echo(f"wrote {out}/map.png, head_view.png, hand_view.png, grasps.png, episode.gif")


@scene_app.command("show")
def scene_show(
    seed: int = typer.Option(0, help="Scene seed (any non-negative integer)."),
    episode_seed: int = typer.Option(0, help="Episode seed: draws the robot's start pose."),
    out: Path = typer.Option(Path("out/scene"), help="Folder for the pictures."),
    width: int = typer.Option(640, min=16, max=4096, help="Camera image width (px)."),
    height: int = typer.Option(480, min=16, max=4096, help="Camera image height (px)."),
) -> None:
    """Write a top-down map and the head and hand camera views from the start pose."""
    from pcrgn.viz.scene import show_scene

    writable_folder(out)
    try:
        paths = show_scene(seed, episode_seed, out, width, height)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    for path in paths:
        typer.echo(f"wrote {path}")


@scene_app.command("bench")
def scene_bench(
    seeds: str = typer.Option("0,1,2,3,4", help="Comma-separated scene seeds to time."),
    repeats: int = typer.Option(20, min=1, help="Repeats per frame timing (the median is kept)."),
    out: Path = typer.Option(Path("out/bench_sim.json"), help="Where to write the timings (JSON)."),
) -> None:
    """Time house generation, build and settle, frames and physics; print a table and save them."""
    import json

    from rich.console import Console

    from pcrgn.sim.benchmark import benchmark_simulator, timings_table

    writable_file(out)
    result = benchmark_simulator(parse_seeds(seeds), repeats)
    out.write_text(json.dumps(result, indent=2))
    Console().print(timings_table(result))
    typer.echo(f"wrote {out}")


def _pairs(split: str | None, seeds: str | None, episodes: int) -> list[tuple[int, int]]:
    """Every (scene seed, episode seed) of the run."""
    return [(scene, episode) for scene in _scene_seeds(split, seeds) for episode in range(episodes)]


@app.command("eval")
def eval_command(
    agent: str = typer.Option(
        ..., help="oracle | baseline | pcrgn, an installed plug-in's name (pcrgn.agents), or module:Class."
    ),
    track: str = typer.Option("easy", help="easy | normal | grasp | search."),
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    episodes: int = typer.Option(1, min=1, help="Episodes per scene (episode seeds 0..N-1)."),
    clock: str = typer.Option("realtime", help="realtime (sim + agent compute) | sim (reproducible)."),
    rules: str = typer.Option("mrgnc", help="mrgnc | physical."),
    segmentation: bool = typer.Option(
        None,
        "--segmentation/--no-segmentation",
        help="Allow ground-truth segmentation (default: the track's MRGNC channel).",
    ),
    segmenter: str = typer.Option(
        None, help="ground-truth | learned (agents with a choice; default: ground truth where the track allows it)."
    ),
    detector: str = typer.Option(
        None,
        help="Grasp detector: analytic | learned | learned+rerank | analytic+learned | contact-graspnet | "
        "contact-graspnet+widths (an optional extra), or NAME@WEIGHTS for other weights than the shipped ones "
        "(pcrgn, default analytic+learned; baseline, default its top-down grasps).",
    ),
    workers: int = typer.Option(1, min=1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
    out: Path = typer.Option(Path("out/results.json"), help="Results JSON (resumed when it exists)."),
) -> None:
    """Evaluate an agent on a track; results are saved after every episode."""
    from rich.console import Console
    from rich.table import Table

    from pcrgn.bench import results
    from pcrgn.runner.evaluate import evaluate
    from pcrgn.runner.report import COLUMNS, summary_rows
    from pcrgn.runner.run import EvalConfig

    pairs = _pairs(split, seeds, episodes)
    writable_file(out)
    try:
        config = EvalConfig(agent, track, rules, clock, segmentation, segmenter, detector)
        from pcrgn.agents import SEGMENTER_AGENTS, make_agent
        from pcrgn.perception.registry import shared_segmenter

        make_agent(agent, segmenter, detector)  # missing or damaged detector weights fail here
        if agent in SEGMENTER_AGENTS and (segmenter or ("learned" if not config.segmentation_allowed else None)):
            shared_segmenter(segmenter or "learned")  # missing or damaged weights fail here, before any episode
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    try:
        results.load(out, config.header())  # another run's file or a non-results file fails before any episode
    except ValueError as error:
        raise bad("--out", str(error)) from None
    try:
        result = evaluate(config, pairs, out, workers, address)
    except KeyboardInterrupt:
        saved = len(results.load(out, config.header()))
        typer.echo(f"Interrupted: {saved} episodes saved in {out}; run the same command again to resume.", err=True)
        raise typer.Exit(130) from None
    table = Table(title=f"{agent} on {track} ({out})")
    for name in ("scene", "episode", "total", "search", "grasp", "place", "state", "failure"):
        table.add_column(name)
    for e in sorted(result["episodes"], key=lambda e: (e["scene_seed"], e["episode_seed"])):
        table.add_row(
            str(e["scene_seed"]),
            str(e["episode_seed"]),
            f"{e['total']:.1f}",
            f"{e['search']:.1f}",
            f"{e['grasp']:.1f}",
            f"{e['place']:.1f}",
            e["state"],
            (e["failure"] or "")[:60],
        )
    summary = Table()
    for name in COLUMNS:
        summary.add_column(name)
    for row in summary_rows([result]):
        summary.add_row(*row)
    console = Console(width=max(Console().width, 140))
    console.print(table)
    console.print(summary)


@app.command("serve")
def serve_command(
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    episodes: int = typer.Option(1, min=1, help="Episodes per scene (episode seeds 0..N-1)."),
    track: str = typer.Option("easy", help="easy | normal | grasp | search."),
    clock: str = typer.Option("realtime", help="realtime (sim + client time) | sim (reproducible)."),
    rules: str = typer.Option("mrgnc", help="mrgnc | physical."),
    segmentation: bool = typer.Option(
        None, "--segmentation/--no-segmentation", help="Allow ground-truth segmentation (default: the track's)."
    ),
    host: str = typer.Option("127.0.0.1", help="Address to listen on (the default accepts this machine only)."),
    port: int = typer.Option(8080, min=0, max=65535, help="TCP port (0: any free port)."),
    timeout: float = typer.Option(120.0, min=1.0, help="Seconds a client may stay silent before its episode fails."),
    out: Path = typer.Option(Path("out/served.json"), help="Results JSON (resumed when it exists)."),
) -> None:
    """Serve the challenge's socket API (docs/mrgnc_socket.md): the episodes in order, one per client
    connection, each scored and saved as `pcrgn eval` saves it."""
    from pcrgn.bench import results
    from pcrgn.mrgnc.server import AGENT_NAME, listen, serve
    from pcrgn.runner.run import EvalConfig

    pairs = _pairs(split, seeds, episodes)
    writable_file(out)
    try:
        config = EvalConfig(AGENT_NAME, track, rules, clock, segmentation)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    try:
        done = len(results.load(out, config.header()))
    except ValueError as error:
        raise bad("--out", str(error)) from None
    try:
        listener = listen(host, port)
    except OSError as error:
        raise bad("--port", f"cannot listen on {host}:{port} ({error.strerror or error})") from None

    def report(episode: dict) -> None:
        failure = f": {episode['failure']}" if episode["failure"] else ""
        typer.echo(
            f"scene {episode['scene_seed']} episode {episode['episode_seed']}: total {episode['total']:.1f} "
            f"({episode['state']}{failure}); saved in {out}"
        )

    address = listener.getsockname()
    typer.echo(f"serving {len(pairs) - done} episodes on {address[0]}:{address[1]}, one per connection (Ctrl-C stops)")
    with listener:
        try:
            result = serve(listener, config, pairs, out, timeout, on_episode=report)
        except KeyboardInterrupt:
            saved = len(results.load(out, config.header()))
            typer.echo(f"Interrupted: {saved} episodes saved in {out}; run the same command again to resume.", err=True)
            raise typer.Exit(130) from None
    aggregate = result["aggregate"]
    typer.echo(f"mean total {aggregate['mean']:.1f} ± {aggregate['ci95']:.1f} over {aggregate['n']} episodes ({out})")


REPLAYS_HELP = "Episodes per results file re-simulated for the replay's camera frames and grasps (0: none)."


@app.command("report")
def report_command(
    results_files: list[Path] = typer.Argument(..., help="One or more results JSON files."),
    out: Path = typer.Option(Path("out/report"), help="Folder for the report."),
    trajectories: bool = typer.Option(True, help="Draw every episode's trajectory."),
    replays: int = typer.Option(1, min=0, help=REPLAYS_HELP),
) -> None:
    """Compare results files: a table, score distributions, time-to-find, trajectories, and the
    replay page (OUT/index.html)."""
    from pcrgn.runner.report import markdown_table, write_report

    files = _read_results(results_files)
    path = write_report(results_files, writable_folder(out), trajectories, replays)
    typer.echo(markdown_table(files))
    typer.echo(f"wrote {path} and {out / 'index.html'}")


@app.command("view")
def view_command(
    results_files: list[Path] = typer.Argument(..., help="One or more results JSON files."),
    out: Path = typer.Option(Path("out/view"), help="Folder the replay page is written to."),
    replays: int = typer.Option(1, min=0, help=REPLAYS_HELP),
    port: int = typer.Option(8000, min=0, max=65535, help="Port on 127.0.0.1 (0: any free port)."),
) -> None:
    """Write the replay page of these results and serve it on localhost until Ctrl-C."""
    from pcrgn.runner.report import write_report
    from pcrgn.viz.replay import local_server

    _read_results(results_files)
    write_report(results_files, writable_folder(out), trajectories=False, replays=replays)
    try:
        server = local_server(out, port)
    except OSError as error:
        raise bad("--port", f"cannot serve on 127.0.0.1:{port} ({error.strerror or error})") from None
    typer.echo(f"serving {out / 'index.html'} at http://127.0.0.1:{server.server_address[1]}/ (Ctrl-C stops)")
    with server:
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            typer.echo("stopped")


def _read_results(paths: list[Path]) -> list[dict]:
    """Every results file, validated; one line and exit code 2 for the first that is not one."""
    from pcrgn.bench import results

    try:
        return [results.read(path) for path in paths]
    except ValueError as error:
        raise bad("RESULTS_FILES", str(error)) from None


def _camera_size(text: str, option: str = "--camera") -> tuple[int, int]:
    """WxH with both sides in 16..4096 px; BadParameter otherwise."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise bad(option, f"{text!r} is not a size WxH such as 640x480") from None
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise bad(option, f"{text} is outside 16x16..4096x4096")
    return width, height


def _camera_inputs(text: str) -> dict[str, list[tuple[int, int]]]:
    """CAMERA=WxH[+WxH],... as {camera: [(height, width), ...]}; BadParameter otherwise."""
    inputs = {}
    for item in text.split(","):
        camera, _, sizes = item.partition("=")
        if camera.strip() not in ("head", "hand") or not sizes:
            raise bad("--camera-inputs", f"{item!r} is not CAMERA=WxH[+WxH] with CAMERA head or hand")
        inputs[camera.strip()] = [_camera_size(size, "--camera-inputs")[::-1] for size in sizes.split("+")]
    return inputs


def _scene_seeds(split: str | None, seeds: str | None) -> list[int]:
    """The scene seeds of exactly one of --split or --seeds; BadParameter otherwise."""
    from pcrgn.sim.splits import split_seeds

    if (split is None) == (seeds is None):
        raise typer.BadParameter("give exactly one of --split or --seeds")
    if seeds is not None:
        return parse_seeds(seeds)
    try:
        return split_seeds(split)
    except ValueError as error:
        raise bad("--split", str(error)) from None


@seg_app.command("collect")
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
) -> None:
    """Render the segmenter's COCO data set (images, RLE masks) from the robot's viewpoints."""
    from rich.console import Console
    from rich.table import Table

    from pcrgn.perception.learned.collect import CollectConfig, collect

    scenes = _scene_seeds(split, seeds)
    writable_folder(out)
    try:
        config = CollectConfig(views, randomize, scale, appearance)
        stats = collect(scenes, out, config, workers, address)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    table = Table(title=f"{stats['images']} images from {len(stats['scenes'])} scenes in {out}")
    table.add_column("category")
    table.add_column("images", justify="right")
    table.add_column("instances", justify="right")
    for name, count in stats["images_per_category"].items():
        table.add_row(name, str(count), str(stats["instances_per_category"][name]))
    console = Console()
    console.print(table)
    run = stats["run"]
    console.print(
        f"{len(run['collected'])} scenes collected in {run['seconds']:.0f} s; "
        f"fewest images of an object category: {stats['min_object_images']}; wrote {out}/annotations.json, stats.json"
    )


@seg_app.command("train")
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
    typer.echo(f"best validation mask AP {summary['best_val_ap']:.3f} after {summary['steps']} steps; wrote {out}")


@seg_app.command("export")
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

    from pcrgn.perception.learned.report import collected_views, export
    from pcrgn.perception.learned.verifier import VERIFIER_FILE, check_pairing
    from pcrgn.perception.learned.weights import SHIPPED, WeightsError

    try:
        views = collected_views(val)
        images = views[0]
        size = None if input_size is None else _camera_size(input_size, "--input-size")[::-1]
        sample = images[:: max(len(images) // 20, 1)][:20]
        cameras = None if camera_inputs is None else _camera_inputs(camera_inputs)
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


@seg_app.command("verifier")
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
    from pcrgn.perception.learned.verifier import VerifierConfig, VerifierTrainConfig, train_verifier
    from pcrgn.perception.learned.weights import WeightsError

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
                typer.echo(f"{name}: {counts['crops']} crops of {counts['views']} views; wrote {crops}")
        summary = train_verifier(out / "crops_train.npz", out / "crops_val.npz", out, config)
    except (WeightsError, ValueError, FileNotFoundError) as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(
        f"best val accuracy on the detections' crops {summary['best_val_detection_accuracy']:.3f} "
        f"after {summary['steps']} steps; wrote {out}"
    )


@seg_app.command("ship-verifier")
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

    from pcrgn.perception.learned.verifier import VERIFIER_FILE, Fusion, load_verifier, save_verifier
    from pcrgn.perception.learned.weights import SHIPPED, WeightsError, write_manifest
    from pcrgn.weights import recorded_sha256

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


@seg_app.command("eval")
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
    from pcrgn.perception.learned.report import collected_views, evaluate_segmenter, rendered_views, save_predictions
    from pcrgn.perception.learned.runtime import LearnedSegmenter
    from pcrgn.perception.learned.weights import WeightsError

    if data is not None and (split or seeds):
        raise typer.BadParameter("give --data, or one of --split / --seeds, not both")
    scenes = None if data is not None else _scene_seeds(split, seeds)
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
        f"over {result['images']} views{' (with their mirror images)' if flip else ''}; "
        f"latency {result['latency']}; wrote {out}, {picture}"
    )


grasp_app = typer.Typer(help="Grasp labels and the grasp dataset (GraspNet layout).", no_args_is_help=True)
app.add_typer(grasp_app, name="grasp")


@grasp_app.command("labels")
def grasp_labels(
    split: str = typer.Option(None, help="Houses whose objects get prototypes: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    out: Path = typer.Option(..., help="Label folder (a dataset's DIR/grasp_label); current files are kept."),
    per_category: int = typer.Option(3, help="Prototypes per category (every instance maps to its nearest)."),
    categories: str = typer.Option(None, help="Comma-separated categories (default: all)."),
    max_points: int = typer.Option(None, help="Most label points per model (default: the settings' 160)."),
    workers: int = typer.Option(1, min=1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
) -> None:
    """Label the prototypes' grasp grids with the benchmark's metric (cached by model and metric version)."""
    from pcrgn.grasp.labels.driver import generate, split_jobs
    from pcrgn.grasp.labels.grid import LabelSettings

    scenes = _scene_seeds(split, seeds)
    writable_folder(out)
    try:
        settings = LabelSettings() if max_points is None else LabelSettings(max_points=max_points)
        wanted = [c.strip() for c in categories.split(",")] if categories else None
        jobs = split_jobs(scenes, out, per_category, wanted)
        summaries = generate(jobs, out, settings, workers, address)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    made = [s for s in summaries if not s["cached"]]
    points = sum(s["label_points"] for s in made)
    cpu = sum(s["cpu_seconds"] for s in made)
    typer.echo(
        f"{len(made)} models labelled ({points} label points, {cpu:.0f} CPU-s), "
        f"{len(summaries) - len(made)} already current; wrote {out}"
    )


@grasp_app.command("collect")
def grasp_collect(
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    out: Path = typer.Option(..., help="Data set folder (GraspNet layout, docs/grasp_dataset.md); resumed."),
    pieces: int = typer.Option(4, help="Pieces (approaches) per target object."),
    categories: str = typer.Option(None, help="Comma-separated target categories (default: all)."),
    objects_per_scene: int = typer.Option(None, help="At most this many targets per house (default: all)."),
    min_per_category: int = typer.Option(
        None, help="Collect a category only in the first houses that plan this many of its pieces (default: all)."
    ),
    camera: str = typer.Option("640x480", help="Camera size WxH."),
    workers: int = typer.Option(1, min=1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
) -> None:
    """Drive to every target as PCRGN does, capture its views and write labelled pieces."""
    from pcrgn.grasp.dataset.collect import CollectConfig, collect

    scenes = _scene_seeds(split, seeds)
    writable_folder(out)
    width, height = _camera_size(camera)
    try:
        wanted = tuple(c.strip() for c in categories.split(",")) if categories else None
        config = CollectConfig(
            pieces, wanted, objects_per_scene, (width, height), min_pieces_per_category=min_per_category
        )
        stats = collect(scenes, out, config, workers, address)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(
        f"{stats['pieces']} pieces in {out} (fewest per category: {stats['min_pieces_per_category']}); "
        f"this run: {sum(s['pieces'] for s in stats['run']['scenes'])} new in {stats['run']['seconds']:.0f} s; "
        f"load time {stats['load_seconds']}"
    )


@grasp_app.command("show")
def grasp_show(
    data: Path = typer.Argument(..., help="A collected data set folder."),
    out: Path = typer.Option(Path("out/grasp_piece.png"), help="PNG to write."),
    piece: Path = typer.Option(None, help="A piece folder (default: the data set's first piece)."),
    grasps: int = typer.Option(30, help="Labelled grasps to draw."),
) -> None:
    """Draw a piece: its cloud coloured by quality-graspness, labelled grasps red (high) to blue (low)."""
    from pcrgn.grasp.dataset.layout import list_pieces
    from pcrgn.grasp.dataset.show import save_piece_view

    pieces = list_pieces(data)
    if piece is None and not pieces:
        raise typer.BadParameter(f"{data} holds no finished piece")
    path = save_piece_view(data, piece or pieces[0], out, grasps)
    typer.echo(f"wrote {path}")


@grasp_app.command("train")
def grasp_train(
    data: Path = typer.Option(..., help="Grasp data set holding train and val pieces (pcrgn grasp collect)."),
    out: Path = typer.Option(..., help="Run folder: config, log, checkpoints, best.pt, curves.png; resumed."),
    steps: int = typer.Option(6000, help="Optimiser steps in all (raise it to extend a finished run)."),
    batch_size: int = typer.Option(4, help="Pieces per step."),
    lr: float = typer.Option(1e-3, help="Peak learning rate (AdamW, warm-up then cosine)."),
    label: str = typer.Option("quality", help="Graspness targets: quality (eq. 3) | plain (GSNet's)."),
    head_share: float = typer.Option(0.25, help="Share of samples showing the head view alone."),
    network_input: str = typer.Option(
        "target", "--input", help="target (FPS of the segmented target, the paper's) | scene (GSNet's, the ablation)."
    ),
    eval_every: int = typer.Option(500, help="Steps between validations."),
    val_limit: int = typer.Option(100, help="Val pieces scored at each validation."),
    threads: int = typer.Option(1, help="Torch CPU threads."),
    seed: int = typer.Option(0, help="Seed of the initial weights and the batches."),
    init: Path = typer.Option(None, help="Start a new run from these weights (e.g. the shipped detector)."),
) -> None:
    """Train the GSNet-style grasp network; resumable, validated, logged to OUT/log.txt."""
    from pcrgn.grasp.learned.data import GraspPieces
    from pcrgn.grasp.learned.model import GraspNetConfig
    from pcrgn.grasp.learned.train import GraspTrainConfig, train

    try:
        grid = GraspPieces(data, split="train").network_grid()
        config = GraspTrainConfig(
            steps=steps,
            batch_size=batch_size,
            lr=lr,
            eval_every=eval_every,
            val_limit=val_limit,
            threads=threads,
            seed=seed,
            head_share=head_share,
            label=label,
            model=GraspNetConfig(**grid, input=network_input),
        )
        summary = train(data, out, config, init)
    except (ValueError, FileNotFoundError) as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(f"best validation top-1 label score {summary['best_val_top1']:.2f} after {summary['steps']} steps")


@grasp_app.command("export")
def grasp_export(
    weights: Path = typer.Option(..., help="Trained weights (a run's best.pt)."),
    command: str = typer.Option(
        "bash scripts/train_grasp_detector.sh", help="The command that made them, for the manifest."
    ),
) -> None:
    """Ship trained grasp network weights in the package, with their checked manifest."""
    import json

    from pcrgn.grasp.learned.weights import ship

    run = weights.parent
    extra = {"command": command}
    for name in ("config.json", "history.json"):
        if (run / name).is_file():
            extra[name.removesuffix(".json")] = json.loads((run / name).read_text())
    try:
        target = ship(weights, extra)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(f"wrote {target} and its manifest")


@grasp_app.command("eval")
def grasp_eval(
    data: Path = typer.Option(..., help="Grasp data set folder (pcrgn grasp collect)."),
    split: str = typer.Option(None, help="Houses whose pieces are scored: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    detectors: str = typer.Option(
        "analytic,learned", help="Comma-separated registered detectors; times are ratios to the first."
    ),
    weights: Path = typer.Option(None, help="Grasp network weights for the learned detectors (default: shipped)."),
    limit: int = typer.Option(100, min=1, help="Pieces scored (the first ones of those houses)."),
    out: Path = typer.Option(Path("out/grasp_eval.json"), help="JSON with every piece's scores and the summary."),
    picture: Path = typer.Option(None, help="PNG: each detector's grasps on the most cluttered pieces (Figure 4)."),
) -> None:
    """Score detectors on pieces as an episode scores a submission (MRGNC), hand views and head view alone."""
    import json

    from rich.progress import Progress

    from pcrgn.grasp.learned.report import evaluate_detectors
    from pcrgn.grasp.registry import make_detector

    names = [n.strip() for n in detectors.split(",") if n.strip()]
    scenes = _scene_seeds(split, seeds)
    writable_file(out)
    if picture is not None:
        writable_file(picture, "--picture")
    try:
        chosen = {n: make_detector(n, weights) for n in names}
        with Progress() as bar:
            task = bar.add_task("grasp eval", total=limit)
            result = evaluate_detectors(
                data, chosen, scenes, limit, lambda done, total: bar.update(task, completed=done, total=total)
            )
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps({"command": "pcrgn grasp eval", "weights": str(weights) if weights else None, **result}, indent=1)
    )
    for group, summary in (("all", result["summary"]), ("cluttered", result["cluttered"]["summary"])):
        for key, cell in summary.items():
            typer.echo(
                f"{group:9s} {key:40s} mean score {cell['mean_score']:5.1f}  zero {cell['zero_share']:4.0%}  "
                f"median {cell['median_seconds'] * 1000:7.1f} ms"
            )
    typer.echo(f"{result['cluttered']['pieces']} of {result['pieces']} pieces cluttered; wrote {out}")
    if picture is not None:
        from pcrgn.grasp.learned.report import save_detector_picture

        typer.echo(f"wrote {save_detector_picture(data, chosen, result, picture)}")


if __name__ == "__main__":
    app()
