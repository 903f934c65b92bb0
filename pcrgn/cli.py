"""The `pcrgn` command line: thin wrappers, the logic lives in the packages."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="PCRGN: find-grasp-place household robot and its MuJoCo benchmark.", no_args_is_help=True)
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
    width: int = typer.Option(640, help="Camera image width (px)."),
    height: int = typer.Option(480, help="Camera image height (px)."),
) -> None:
    """Write a top-down map and the head and hand camera views from the start pose."""
    from pcrgn.sim.show import show_scene

    try:
        paths = show_scene(seed, episode_seed, out, width, height)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    for path in paths:
        typer.echo(f"wrote {path}")


@scene_app.command("bench")
def scene_bench(
    seeds: str = typer.Option("0,1,2,3,4", help="Comma-separated scene seeds to time."),
    repeats: int = typer.Option(20, help="Repeats per frame timing (the median is kept)."),
    out: Path = typer.Option(Path("out/bench_sim.json"), help="Where to write the timings (JSON)."),
) -> None:
    """Time house generation, build and settle, frames and physics; print and save them."""
    import json

    from pcrgn.sim.benchmark import benchmark_simulator

    result = benchmark_simulator([int(s) for s in seeds.split(",")], repeats)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    typer.echo(json.dumps(result, indent=2))


def _pairs(split: str | None, seeds: str | None, episodes: int) -> list[tuple[int, int]]:
    from pcrgn.sim.house.generate import validate_seed
    from pcrgn.sim.splits import split_seeds

    if (split is None) == (seeds is None):
        raise typer.BadParameter("give exactly one of --split or --seeds")
    try:
        scenes = split_seeds(split) if split else [validate_seed(int(s)) for s in seeds.split(",") if s.strip()]
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    if episodes < 1:
        raise typer.BadParameter("--episodes must be at least 1")
    return [(scene, episode) for scene in scenes for episode in range(episodes)]


@app.command("eval")
def eval_command(
    agent: str = typer.Option(..., help="Agent name: oracle, baseline, ..."),
    track: str = typer.Option("easy", help="easy | normal | grasp | search."),
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    episodes: int = typer.Option(1, help="Episodes per scene (episode seeds 0..N-1)."),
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
    workers: int = typer.Option(1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
    out: Path = typer.Option(Path("out/results.json"), help="Results JSON (resumed when it exists)."),
) -> None:
    """Evaluate an agent on a track; results are saved after every episode."""
    from rich.console import Console
    from rich.table import Table

    from pcrgn.bench.evaluate import evaluate
    from pcrgn.bench.report import COLUMNS, summary_rows
    from pcrgn.bench.run import EvalConfig

    try:
        config = EvalConfig(agent, track, rules, clock, segmentation, segmenter)
        from pcrgn.agents import SEGMENTER_AGENTS, make_agent
        from pcrgn.perception.registry import shared_segmenter

        make_agent(agent, segmenter)
        if agent in SEGMENTER_AGENTS and (segmenter or ("learned" if not config.segmentation_allowed else None)):
            shared_segmenter(segmenter or "learned")  # missing or damaged weights fail here, before any episode
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    result = evaluate(config, _pairs(split, seeds, episodes), out, workers, address)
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


@app.command("report")
def report_command(
    results_files: list[Path] = typer.Argument(..., help="One or more results JSON files."),
    out: Path = typer.Option(Path("out/report"), help="Folder for the report."),
    trajectories: bool = typer.Option(True, help="Draw every episode's trajectory."),
) -> None:
    """Compare results files: a table, score distributions, time-to-find, trajectories."""
    from pcrgn.bench.report import markdown_table, write_report

    try:
        path = write_report(results_files, out, trajectories)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(markdown_table([__import__("json").loads(p.read_text()) for p in results_files]))
    typer.echo(f"wrote {path}")


def _scene_seeds(split: str | None, seeds: str | None) -> list[int]:
    """The scene seeds of exactly one of --split or --seeds; BadParameter otherwise."""
    from pcrgn.sim.house.generate import validate_seed
    from pcrgn.sim.splits import split_seeds

    if (split is None) == (seeds is None):
        raise typer.BadParameter("give exactly one of --split or --seeds")
    try:
        if split:
            return split_seeds(split)
        scenes = [validate_seed(int(s)) for s in seeds.split(",") if s.strip()]
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    if not scenes:
        raise typer.BadParameter("--seeds lists no seed")
    return scenes


@seg_app.command("collect")
def seg_collect(
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    out: Path = typer.Option(..., help="Data set folder (images/, shards/, annotations.json, stats.json); resumed."),
    workers: int = typer.Option(1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
    randomize: bool = typer.Option(
        None,
        "--randomize/--no-randomize",
        help="Randomise lights and colours (default: on for train seeds 0-63 only).",
    ),
    views: int = typer.Option(None, help="Views per scene (default: 96 for train seeds, 50 for others)."),
) -> None:
    """Render the segmenter's COCO data set (images, RLE masks) from the robot's viewpoints."""
    from rich.console import Console
    from rich.table import Table

    from pcrgn.perception.learned.collect import CollectConfig, collect

    scenes = _scene_seeds(split, seeds)
    try:
        config = CollectConfig(views, randomize)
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
) -> None:
    """Train the YOLACT-style segmenter; resumable, validated, logged to OUT/log.txt."""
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
) -> None:
    """Ship weights: the checked .pt, its ONNX graph, and a manifest with the faster backend."""
    import sys

    from pcrgn.perception.learned.report import collected_views, export
    from pcrgn.perception.learned.weights import WeightsError

    try:
        images, _, _ = collected_views(val)
        result = export(weights, out, images[:: max(len(images) // 20, 1)][:20], "pcrgn " + " ".join(sys.argv[1:]))
    except (WeightsError, FileNotFoundError) as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(
        f"torch {result['torch_ms']} ms, ONNX Runtime {result['onnxruntime_ms']} ms per 640x480 frame "
        f"(outputs agree: {result['agree']}); default backend: {result['backend']}; wrote {out}"
    )


@seg_app.command("eval")
def seg_eval(
    split: str = typer.Option(None, help="Render this split's views: train | val | test."),
    seeds: str = typer.Option(None, help="Render these scenes' views (comma-separated seeds)."),
    data: Path = typer.Option(None, help="A collected folder instead of rendering."),
    weights: Path = typer.Option(None, help="Weights file (default: the shipped segmenter)."),
    backend: str = typer.Option("auto", help="auto | torch | onnxruntime."),
    out: Path = typer.Option(Path("out/seg_eval.json"), help="Results JSON (ap, ap50, ap75, per category, latency)."),
    picture: Path = typer.Option(None, help="PNG of predictions beside ground truth (default: beside --out)."),
) -> None:
    """COCO mask AP of the learned segmenter over the object categories, per category, and its latency."""
    import json

    from pcrgn.perception.learned.report import collected_views, evaluate_segmenter, rendered_views, save_predictions
    from pcrgn.perception.learned.runtime import LearnedSegmenter
    from pcrgn.perception.learned.weights import WeightsError

    if data is not None and (split or seeds):
        raise typer.BadParameter("give --data, or one of --split / --seeds, not both")
    scenes = None if data is not None else _scene_seeds(split, seeds)
    try:
        LearnedSegmenter(weights, backend=backend)  # a bad weights file fails before any rendering
        images, entries, annotations = collected_views(data) if data is not None else rendered_views(scenes)
        result = evaluate_segmenter(weights, backend, images, entries, annotations, scenes[0] if scenes else None)
    except (WeightsError, ValueError, FileNotFoundError) as error:
        raise typer.BadParameter(str(error)) from None
    result["source"] = {"data": str(data)} if data is not None else {"split": split, "seeds": scenes}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    picture = picture or out.with_suffix(".png")
    save_predictions(picture, LearnedSegmenter(weights, backend=backend), images, entries, annotations)
    typer.echo(
        f"mask AP {result['ap']:.3f}  AP50 {result['ap50']:.3f}  AP75 {result['ap75']:.3f} "
        f"over {result['images']} views; latency {result['latency']}; wrote {out}, {picture}"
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
    workers: int = typer.Option(1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
) -> None:
    """Label the prototypes' grasp grids with the benchmark's metric (cached by model and metric version)."""
    from pcrgn.grasp.labels.driver import generate, split_jobs
    from pcrgn.grasp.labels.grid import LabelSettings

    scenes = _scene_seeds(split, seeds)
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
    camera: str = typer.Option("640x480", help="Camera size WxH."),
    workers: int = typer.Option(1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
) -> None:
    """Drive to every target as PCRGN does, capture its views and write labelled pieces."""
    from pcrgn.grasp.dataset.collect import CollectConfig, collect

    scenes = _scene_seeds(split, seeds)
    try:
        width, height = (int(v) for v in camera.lower().split("x"))
        wanted = tuple(c.strip() for c in categories.split(",")) if categories else None
        config = CollectConfig(pieces, wanted, objects_per_scene, (width, height))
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


if __name__ == "__main__":
    app()
