"""`python -m walktune` is the `walktune` command."""

from walktune.cli import main

main()
