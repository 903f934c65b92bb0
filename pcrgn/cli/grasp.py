"""`pcrgn grasp`: grasp labels, the grasp data set, and the grasp network's training and evaluation."""

from __future__ import annotations

from pathlib import Path

import typer

from pcrgn.cli.errors import writable_file, writable_folder
from pcrgn.cli.options import parse_camera_size, robot_option, scene_seeds
from pcrgn.cli.words import counted

app = typer.Typer(help="Grasp labels and the grasp dataset (GraspNet layout).", no_args_is_help=True)


@app.command("labels")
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

    scenes = scene_seeds(split, seeds)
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
        f"{counted(len(made), 'model')} labelled ({counted(points, 'label point')}, {cpu:.0f} CPU-s), "
        f"{len(summaries) - len(made)} already current; wrote {out}"
    )


@app.command("collect")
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
    robot: str = robot_option("free-hand"),
) -> None:
    """Drive to every target as PCRGN does, capture its views and write labelled pieces (with
    --robot moma, only the hand views the arm takes)."""
    from pcrgn.grasp.dataset.collect import CollectConfig, collect

    scenes = scene_seeds(split, seeds)
    writable_folder(out)
    width, height = parse_camera_size(camera)
    try:
        wanted = tuple(c.strip() for c in categories.split(",")) if categories else None
        config = CollectConfig(
            pieces, wanted, objects_per_scene, (width, height), min_pieces_per_category=min_per_category, robot=robot
        )
        stats = collect(scenes, out, config, workers, address)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(
        f"{counted(stats['pieces'], 'piece')} in {out} (fewest per category: {stats['min_pieces_per_category']}); "
        f"this run: {sum(s['pieces'] for s in stats['run']['scenes'])} new in {stats['run']['seconds']:.0f} s; "
        f"load time {stats['load_seconds']}"
    )


@app.command("show")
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


@app.command("train")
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
    steps = counted(summary["steps"], "step")
    typer.echo(f"best validation top-1 label score {summary['best_val_top1']:.2f} after {steps}")


@app.command("export")
def grasp_export(
    weights: Path = typer.Option(..., help="Trained weights (a run's best.pt)."),
    command: str = typer.Option(
        "bash scripts/train_grasp_detector.sh", help="The command that made them, for the manifest."
    ),
) -> None:
    """Ship trained grasp network weights in the package, with their checked manifest."""
    import json

    from pcrgn.grasp.learned.grasp_weights import ship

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


@app.command("eval")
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

    from pcrgn.grasp.learned.detector_eval import evaluate_detectors
    from pcrgn.grasp.registry import make_detector

    names = [n.strip() for n in detectors.split(",") if n.strip()]
    scenes = scene_seeds(split, seeds)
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
    typer.echo(f"{result['cluttered']['pieces']} of {counted(result['pieces'], 'piece')} cluttered; wrote {out}")
    if picture is not None:
        from pcrgn.grasp.learned.detector_eval import save_detector_picture

        typer.echo(f"wrote {save_detector_picture(data, chosen, result, picture)}")
