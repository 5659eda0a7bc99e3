"""The `walktune` typer app and its error handling; each subcommand lives in its own module (``cli.main`` imports them all).

Every error that bad input causes (a WalktuneError, a usage error of an option, an unreadable or
unwritable path) becomes one line on stderr and exit code 2, before any work starts; anything
else is a bug, reported in one line with exit code 1. ``--debug`` anywhere on the command line
(or WALKTUNE_DEBUG=1) shows the traceback instead.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from functools import wraps
from typing import Any, NoReturn, TypeVar

import typer
from typer.core import TyperGroup

from walktune.errors import WalktuneError
from walktune.files import escape

DEBUG_ENV = "WALKTUNE_DEBUG"
USAGE_EXIT = 2
BUG_EXIT = 1
# Options renamed for one name per concept (``--trials K`` everywhere; ``--out`` a file, ``--out-dir`` a
# folder), by command: the old spelling is a usage error that names the new one.
_TRIALS_RENAMED = {"--robust": "--trials", "--robust-perturb": "--trials-perturb"}
RENAMED_OPTIONS = {"tune": _TRIALS_RENAMED, "campaign": {**_TRIALS_RENAMED, "--out": "--out-dir"},
                   "report": {"--out": "--out-dir"}, "export": {"--out": "--out-dir"}}


def debugging() -> bool:
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def one_line(message: str) -> str:
    """Bad-input messages are one line whatever they quote (a YAML error spans several)."""
    return " ".join(str(message).split())


def fail(message: str) -> NoReturn:
    """Print one line and exit 2 (bad input); control characters from a file are escaped."""
    typer.echo(f"walktune: error: {escape(one_line(message))}", err=True)
    raise typer.Exit(code=USAGE_EXIT)


class _WalktuneGroup(TyperGroup):
    """The command group, with click's multi-line usage errors turned into walktune's one line."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,  # type: ignore[override]
             complete_var: str | None = None, standalone_mode: bool = True, **extra: Any) -> Any:
        argv = list(sys.argv[1:] if args is None else args)
        end = argv.index("--") if "--" in argv else len(argv)
        debug = "--debug" in argv[:end]
        if debug:  # accepted anywhere before "--", not only before the subcommand
            argv = [a for a in argv[:end] if a != "--debug"] + argv[end:]
        saved = os.environ.get(DEBUG_ENV)
        if debug:
            os.environ[DEBUG_ENV] = "1"
        try:
            with warnings.catch_warnings():  # a library's warning (cmaes, numpy) is no line of ours; --debug shows them
                if not debugging():
                    warnings.simplefilter("ignore")
                code = self._run(argv, prog_name or "walktune", complete_var, **extra)
        finally:
            if debug:
                os.environ.pop(DEBUG_ENV) if saved is None else os.environ.__setitem__(DEBUG_ENV, saved)
        if standalone_mode:
            sys.exit(code)
        return code

    def _run(self, argv: list[str], prog_name: str, complete_var: str | None, **extra: Any) -> int:
        try:
            code = super().main(argv, prog_name, complete_var, standalone_mode=False, **extra)
            return code if isinstance(code, int) else 0
        except typer.TyperException as exc:  # a usage error: unknown option, a value of the wrong type
            if debugging():
                raise
            message = _renamed_option(exc) or exc.format_message()
            typer.echo(f"walktune: error: {escape(one_line(message))}", err=True)
            return USAGE_EXIT
        except typer.Abort:
            typer.echo("walktune: interrupted", err=True)
            return 130
        except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback under --debug
            if debugging():
                raise
            typer.echo(f"walktune: internal error: {type(exc).__name__}: {escape(one_line(str(exc))[:300])} "
                       "(a bug: rerun with --debug for the traceback)", err=True)
            return BUG_EXIT


def _renamed_option(exc: Exception) -> str | None:
    """'--robust is now --trials': an unknown option that ``RENAMED_OPTIONS`` lists for its command."""
    old, context = getattr(exc, "option_name", None), getattr(exc, "ctx", None)
    if not isinstance(old, str) or context is None:
        return None
    new = RENAMED_OPTIONS.get(str(context.command.name), {}).get(old)
    return None if new is None else f"{old} is now {new}"


app = typer.Typer(
    cls=_WalktuneGroup,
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
    debug: bool = typer.Option(False, "--debug", help="Show the traceback of an error (anywhere on the line)."),
) -> None:
    """Keeps `walktune` a command group even while only one subcommand is installed."""
    if version:
        from walktune import __version__

        typer.echo(__version__)
        raise typer.Exit()
    if context.invoked_subcommand is None:
        typer.echo(context.get_help())
        raise typer.Exit(code=USAGE_EXIT)


def handles_errors(func: F) -> F:
    """Turn bad input into a one-line message and exit 2, unless debugging.

    Bad input is a WalktuneError, or an OSError on a path the user named (unreadable,
    unwritable), or an SQLite error of a file given as a study (corrupt, not a database).
    """

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except WalktuneError as exc:
            if debugging():
                raise
            fail(str(exc))
        except OSError as exc:
            if debugging() or exc.filename is None:
                raise
            fail(f"{exc.filename}: {exc.strerror or exc}")
        except sqlite3.DatabaseError as exc:
            if debugging():
                raise
            hint = ("; every finished evaluation is saved: free some space and resume it"
                    if "disk" in str(exc) or "full" in str(exc) else "")
            fail(f"the study file cannot be used: {exc}{hint}")

    return wrapper  # type: ignore[return-value]


class StopFlag:
    """Signal handler for long runs (tune, campaign).

    The first SIGINT/SIGTERM asks the loop to stop after its current write; a second one aborts
    at once. Whatever the run is computing (an optimiser stuck in a huge numpy call does not let
    Python handlers run), ``grace_s`` seconds after the first signal the process exits with
    128 + the signal: every finished evaluation is already committed to the study file.
    """

    def __init__(self, grace_s: float = 10.0) -> None:
        self.signal: int | None = None
        self.grace_s = grace_s
        self._timer: threading.Timer | None = None
        self._previous: dict[int, Any] = {}

    def __call__(self) -> bool:
        return self.signal is not None

    def handle(self, signum: int, frame: Any) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum
        self._timer = threading.Timer(self.grace_s, self._exit_now, args=(signum,))
        self._timer.daemon = True
        self._timer.start()

    def _exit_now(self, signum: int) -> None:
        sys.stderr.write(f"walktune: still busy {self.grace_s:g} s after {signal.Signals(signum).name}; "
                         "exiting now (every finished evaluation is saved)\n")
        sys.stderr.flush()
        import multiprocessing

        for child in multiprocessing.active_children():  # local workers; they would exit at EOF anyway
            child.terminate()
        os._exit(128 + signum)

    def install(self) -> StopFlag:
        self._previous = {s: signal.signal(s, self.handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def restore(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def __enter__(self) -> StopFlag:
        return self.install()

    def __exit__(self, *exc: Any) -> None:
        self.restore()
