"""The `pcrgn` command line: thin wrappers, the logic lives in the packages.

One module per command group; this one builds the root `app` from them, in the order `pcrgn --help`
lists them.
"""

from __future__ import annotations

import typer

from pcrgn.cli import grasp, results, run, scene, seg
from pcrgn.cli.errors import OneLineErrors

app = typer.Typer(
    cls=OneLineErrors, help="PCRGN: find-grasp-place household robot and its MuJoCo benchmark.", no_args_is_help=True
)
app.command("demo")(run.demo)
app.command("eval")(run.eval_command)
app.command("serve")(run.serve_command)
app.command("report")(results.report_command)
app.command("view")(results.view_command)
app.add_typer(scene.app, name="scene")
app.add_typer(seg.app, name="seg")
app.add_typer(grasp.app, name="grasp")
