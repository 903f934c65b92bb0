"""The `pcrgn` command line: thin wrappers, the logic lives in the packages."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="PCRGN: find-grasp-place household robot and its MuJoCo benchmark.", no_args_is_help=True)
scene_app = typer.Typer(help="Build and inspect houses.", no_args_is_help=True)
app.add_typer(scene_app, name="scene")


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

    for path in show_scene(seed, episode_seed, out, width, height):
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


if __name__ == "__main__":
    app()
