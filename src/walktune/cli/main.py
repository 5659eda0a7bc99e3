"""`walktune` entry point: one typer app; each subcommand lives in its own module.

Every WalktuneError (bad input, unusable model, unreadable study) becomes one line on stderr and
exit code 2; `--debug` (or WALKTUNE_DEBUG=1) shows the traceback instead.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from functools import wraps
from typing import Any, TypeVar

import typer

from walktune.errors import WalktuneError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Tune every gain of a humanoid walking controller with gradient-free optimisers in MuJoCo.",
)

F = TypeVar("F", bound=Callable[..., Any])


@app.callback(invoke_without_command=True)
def _root(
    context: typer.Context,
    version: bool = typer.Option(False, "--version", help="Print the version and exit."),
) -> None:
    """Keeps `walktune` a command group even while only one subcommand is installed."""
    if version:
        from walktune import __version__

        typer.echo(__version__)
        raise typer.Exit()
    if context.invoked_subcommand is None:
        typer.echo(context.get_help())
        raise typer.Exit(code=2)


def fail(message: str) -> None:
    """Print one line and exit 2 (bad input)."""
    typer.echo(f"walktune: error: {message}", err=True)
    raise typer.Exit(code=2)


def handles_errors(func: F) -> F:
    """Turn WalktuneError into a one-line message and exit 2, unless debugging."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except WalktuneError as exc:
            if os.environ.get("WALKTUNE_DEBUG"):
                raise
            fail(str(exc))

    return wrapper  # type: ignore[return-value]


class StopFlag:
    """Signal handler for long runs (tune, campaign): the first SIGINT/SIGTERM asks the loop to stop
    after its current write; a second one aborts at once."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self) -> bool:
        return self.signal is not None

    def handle(self, signum: int, frame: Any) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum


def _register() -> None:
    # Imported here so each command module can import `app` from this module.
    from walktune.cli import evaluate  # noqa: F401

    for optional in ("tune", "campaign", "report", "validate", "render"):
        try:
            __import__(f"walktune.cli.{optional}")
        except ModuleNotFoundError as exc:
            if exc.name != f"walktune.cli.{optional}":
                raise


_register()


def main() -> None:  # pragma: no cover - console entry
    app()

