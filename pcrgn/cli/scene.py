"""`pcrgn scene`: build and inspect houses."""

from __future__ import annotations

from pathlib import Path

import typer

from pcrgn.cli.errors import writable_file, writable_folder
from pcrgn.cli.options import parse_seeds, robot_option

app = typer.Typer(help="Build and inspect houses.", no_args_is_help=True)


@app.command("show")
def scene_show(
    seed: int = typer.Option(0, help="Scene seed (any non-negative integer)."),
    episode_seed: int = typer.Option(0, help="Episode seed: draws the robot's start pose."),
    out: Path = typer.Option(Path("out/scene"), help="Folder for the pictures."),
    width: int = typer.Option(640, min=16, max=4096, help="Camera image width (px)."),
    height: int = typer.Option(480, min=16, max=4096, help="Camera image height (px)."),
    robot: str = robot_option(),
) -> None:
    """Write a top-down map and the head and hand camera views from the start pose; with
    `--robot moma` also robot.png, the robot with its arm in the house."""
    from pcrgn.viz.scene import show_scene

    writable_folder(out)
    try:
        paths = show_scene(seed, episode_seed, out, width, height, robot)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    for path in paths:
        typer.echo(f"wrote {path}")


@app.command("bench")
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
