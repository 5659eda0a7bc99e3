"""`python -m walktune` is the `walktune` command."""

from walktune.cli.entry import main

main()
