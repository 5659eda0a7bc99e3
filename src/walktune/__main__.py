"""`python -m walktune` is the `walktune` command."""

from walktune.cli.main import app

app(prog_name="walktune")
