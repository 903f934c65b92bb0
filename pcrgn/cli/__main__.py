"""`python -m pcrgn.cli`: the same as the `pcrgn` command."""

from pcrgn.cli import app

app()
