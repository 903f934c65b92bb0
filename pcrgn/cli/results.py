"""The commands that read results files: `pcrgn report` and `pcrgn view`."""

from __future__ import annotations

from pathlib import Path

import typer

from pcrgn.cli.errors import bad, writable_folder

REPLAYS_HELP = "Episodes per results file re-simulated for the replay's camera frames and grasps (0: none)."


def report_command(
    results_files: list[Path] = typer.Argument(..., help="One or more results JSON files."),
    out: Path = typer.Option(Path("out/report"), help="Folder for the report."),
    trajectories: bool = typer.Option(True, help="Draw every episode's trajectory."),
    replays: int = typer.Option(1, min=0, help=REPLAYS_HELP),
) -> None:
    """Compare results files: a table, score distributions, time-to-find, trajectories, and the
    replay page (OUT/index.html)."""
    from pcrgn.runner.results_report import markdown_table, write_report

    files = _read_results(results_files)
    report = write_report(results_files, writable_folder(out), trajectories, replays)
    typer.echo(markdown_table(files))
    _echo_notes(report.notes)
    typer.echo(f"wrote {report.readme} and {out / 'index.html'}")


def view_command(
    results_files: list[Path] = typer.Argument(..., help="One or more results JSON files."),
    out: Path = typer.Option(Path("out/view"), help="Folder the replay page is written to."),
    replays: int = typer.Option(1, min=0, help=REPLAYS_HELP),
    port: int = typer.Option(8000, min=0, max=65535, help="Port on 127.0.0.1 (0: any free port)."),
) -> None:
    """Write the replay page of these results and serve it on localhost until Ctrl-C."""
    from pcrgn.runner.results_report import write_report
    from pcrgn.viz.replay import local_server

    _read_results(results_files)
    _echo_notes(write_report(results_files, writable_folder(out), trajectories=False, replays=replays).notes)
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


def _echo_notes(notes: list[str]) -> None:
    """A report's notes, a line each, on stderr: what the page lacks and why."""
    for note in notes:
        typer.echo(note, err=True)
