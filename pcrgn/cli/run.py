"""The commands that run episodes: `pcrgn demo`, `pcrgn eval` and `pcrgn serve`."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from pcrgn.bench.rules import CLOCKS, RULES, TRACKS
from pcrgn.cli.errors import bad, writable_file, writable_folder
from pcrgn.cli.options import AGENT_OPTION_HELP, agent_options, checked, episode_pairs, one_of, robot_option
from pcrgn.cli.words import counted
from pcrgn.grasp.registry import check_detector
from pcrgn.perception.registry import check_segmenter

if TYPE_CHECKING:
    from pcrgn.agents.base import Agent
    from pcrgn.runner.run import EvalConfig


def demo(
    seed: int = typer.Option(80, help="Scene seed (default: the first test scene)."),
    episode_seed: int = typer.Option(0, help="Episode seed."),
    out: Path = typer.Option(Path("out/demo"), help="Folder for the pictures and the animation."),
    clock: str = typer.Option("sim", callback=one_of(CLOCKS), help="sim (reproducible) | realtime."),
    agent_option: list[str] = typer.Option(None, "--agent-option", help=AGENT_OPTION_HELP),
    robot: str = robot_option(),
) -> None:
    """Run one full PCRGN episode (easy track) and write what it saw and did."""
    from pcrgn.demo import run_demo

    options = agent_options("pcrgn", agent_option)
    writable_folder(out)
    try:
        result = run_demo(out, seed, episode_seed, clock=clock, agent_options=options, robot=robot)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    typer.echo(result["instruction"])
    typer.echo(
        f"search {result['search']:.1f} + grasp {result['grasp']:.1f} + place {result['place']:.1f} "
        f"= {result['total']:.1f} ({result['state']}{': ' + result['failure'] if result['failure'] else ''})"
    )
    robot_picture = ", robot.png" if robot == "moma" else ""
    typer.echo(f"wrote {out}/map.png, head_view.png, hand_view.png, grasps.png, episode.gif{robot_picture}")


def eval_command(
    agent: str = typer.Option(
        ..., help="oracle | baseline | pcrgn, an installed plug-in's name (pcrgn.agents), or module:Class."
    ),
    track: str = typer.Option("easy", callback=one_of(TRACKS), help="easy | normal | grasp | search."),
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    episodes: int = typer.Option(1, min=1, help="Episodes per scene (episode seeds 0..N-1)."),
    clock: str = typer.Option(
        "realtime", callback=one_of(CLOCKS), help="realtime (sim + agent compute) | sim (reproducible)."
    ),
    rules: str = typer.Option("mrgnc", callback=one_of(RULES), help="mrgnc | physical."),
    segmentation: bool = typer.Option(
        None,
        "--segmentation/--no-segmentation",
        help="Allow ground-truth segmentation (default: the track's MRGNC channel).",
    ),
    segmenter: str = typer.Option(
        None,
        callback=checked(check_segmenter),
        help="ground-truth | learned (agents with a choice; default: ground truth where the track allows it).",
    ),
    detector: str = typer.Option(
        None,
        callback=checked(check_detector),
        help="Grasp detector: analytic | learned | learned+rerank | analytic+learned | contact-graspnet | "
        "contact-graspnet+widths (an optional extra), or NAME@WEIGHTS for other weights than the shipped ones "
        "(pcrgn, default analytic+learned; baseline, default its top-down grasps).",
    ),
    agent_option: list[str] = typer.Option(None, "--agent-option", help=AGENT_OPTION_HELP),
    robot: str = robot_option(),
    workers: int = typer.Option(1, min=1, help="Parallel workers (Ray); 1 runs in this process."),
    address: str = typer.Option(None, help="Ray cluster address to join instead of a local Ray."),
    out: Path = typer.Option(Path("out/results.json"), help="Results JSON (resumed when it exists)."),
    fresh: bool = typer.Option(
        False, "--fresh", help="Start over: replace the results in --out instead of resuming them."
    ),
) -> None:
    """Evaluate an agent on a track; results are saved after every episode."""
    from pcrgn.runner.evaluate import evaluate
    from pcrgn.runner.run import EvalConfig

    pairs = episode_pairs(split, seeds, episodes)
    options = agent_options(agent, agent_option)
    try:
        config = EvalConfig(agent, track, rules, clock, segmentation, segmenter, detector, options, robot)
        header = config.header(_check_agent(config).provenance())
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    writable_file(out)  # after the agent's checks, so that a run refused for its agent leaves no folder
    _say_what_out_holds(out, header, pairs, fresh)
    try:
        result = evaluate(config, pairs, out, workers, address, fresh=fresh, header=header)
    except KeyboardInterrupt:
        raise _interrupted(out, header, "without --fresh " if fresh else "") from None
    _print_tables(result, f"{agent} on {track} ({out})")


def _check_agent(config: EvalConfig) -> Agent:
    """Build the agent and load the segmenter it will use: missing or damaged weights fail here
    (ValueError), before any episode. Returns the agent."""
    from pcrgn.agents import accepts
    from pcrgn.perception.registry import shared_segmenter

    agent = config.build_agent()
    learned = "learned" if not config.segmentation_allowed else None
    if accepts(config.agent, "segmenter") and (config.segmenter or learned):
        shared_segmenter(config.segmenter or learned)
    return agent


def _say_what_out_holds(out: Path, header: dict, pairs: list[tuple[int, int]], fresh: bool = False) -> int:
    """Say what a run starting on `out` replaces (`fresh`) or reuses; returns how many episodes are left to run.
    A file that is not a results file, or another run's when resuming, fails here (BadParameter on --out)."""
    from pcrgn.bench import results

    try:
        if fresh:
            if out.exists():
                replaced = results.read(out)["episodes"]
                typer.echo(f"--fresh: replacing {out} ({counted(len(replaced), 'episode')})")
            return len(pairs)
        left = len(results.pending(results.load(out, header), pairs))
    except ValueError as error:
        raise bad("--out", str(error)) from None
    if left < len(pairs):
        then = f"running the {counted(left, 'episode')} left" if left else "nothing to run"
        typer.echo(f"{len(pairs) - left} of {counted(len(pairs), 'episode')} already in {out}; {then}")
    return left


def _interrupted(out: Path, header: dict, how: str = "") -> typer.Exit:
    """Say what Ctrl-C left saved in `out` and how to resume (`how`: what to change in the command)."""
    from pcrgn.bench import results

    saved = counted(len(results.load(out, header)), "episode")
    typer.echo(f"Interrupted: {saved} saved in {out}; run the same command again {how}to resume.", err=True)
    return typer.Exit(130)


def _print_tables(result: dict, title: str) -> None:
    """Every episode's scores, and the run's summary row, as terminal tables (long failure reasons
    wrap at word boundaries)."""
    from rich.console import Console
    from rich.table import Table

    from pcrgn.runner.results_report import COLUMNS, summary_rows

    table = Table(title=title)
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
            e["failure"] or "",
        )
    summary = Table()
    for name in COLUMNS:
        summary.add_column(name)
    for row in summary_rows([result]):
        summary.add_row(*row)
    console = Console(width=max(Console().width, 140))
    console.print(table)
    console.print(summary)


def serve_command(
    split: str = typer.Option(None, help="Scene split: train | val | test."),
    seeds: str = typer.Option(None, help="Comma-separated scene seeds (instead of --split)."),
    episodes: int = typer.Option(1, min=1, help="Episodes per scene (episode seeds 0..N-1)."),
    track: str = typer.Option("easy", callback=one_of(TRACKS), help="easy | normal | grasp | search."),
    clock: str = typer.Option(
        "realtime", callback=one_of(CLOCKS), help="realtime (sim + client time) | sim (reproducible)."
    ),
    rules: str = typer.Option("mrgnc", callback=one_of(RULES), help="mrgnc | physical."),
    segmentation: bool = typer.Option(
        None, "--segmentation/--no-segmentation", help="Allow ground-truth segmentation (default: the track's)."
    ),
    robot: str = robot_option(),
    host: str = typer.Option("127.0.0.1", help="Address to listen on (the default accepts this machine only)."),
    port: int = typer.Option(8080, min=0, max=65535, help="TCP port (0: any free port)."),
    timeout: float = typer.Option(120.0, min=1.0, help="Seconds a client may stay silent before its episode fails."),
    out: Path = typer.Option(Path("out/served.json"), help="Results JSON (resumed when it exists)."),
) -> None:
    """Serve the challenge's socket API (docs/mrgnc_socket.md): the episodes in order, one per client
    connection, each scored and saved as `pcrgn eval` saves it."""
    from pcrgn.mrgnc.server import AGENT_NAME, listen, serve, served_header
    from pcrgn.runner.run import EvalConfig

    pairs = episode_pairs(split, seeds, episodes)
    writable_file(out)
    config = EvalConfig(AGENT_NAME, track, rules, clock, segmentation, robot=robot)  # choices checked as options
    left = _say_what_out_holds(out, served_header(config), pairs)
    if not left:
        return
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
    typer.echo(f"serving {counted(left, 'episode')} on {address[0]}:{address[1]}, one per connection (Ctrl-C stops)")
    with listener:
        try:
            result = serve(listener, config, pairs, out, timeout, on_episode=report)
        except KeyboardInterrupt:
            raise _interrupted(out, served_header(config)) from None
    aggregate = result["aggregate"]
    over = counted(aggregate["n"], "episode")
    typer.echo(f"mean total {aggregate['mean']:.1f} ± {aggregate['ci95']:.1f} over {over} ({out})")
