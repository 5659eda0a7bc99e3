"""`walktune` entry point: the app (``cli.app``) with every subcommand registered.

The command modules import ``app`` from ``cli.app``; only this module imports them, so the CLI has no
import circle.
"""

from __future__ import annotations

from walktune.cli import evaluate, tune, campaign, report, validate, render, deploy, dashboard  # noqa: F401, I001 - registers them, in help order
from walktune.cli.app import app


def main() -> None:  # pragma: no cover - console entry
    app()


__all__ = ["app", "main"]

if __name__ == "__main__":  # pragma: no cover - python -m walktune.cli.main
    app()
