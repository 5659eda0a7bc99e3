"""`walktune dashboard PATH`: a live view of a study file or a campaign folder in optuna-dashboard."""

from __future__ import annotations

import errno
from pathlib import Path

import typer

from walktune.cli.app import StopFlag, app, fail, handles_errors

MAX_PORT = 65535


@app.command()
@handles_errors
def dashboard(
    path: Path = typer.Argument(..., metavar="PATH", help="A study file or a campaign folder."),
    port: int = typer.Option(8080, "--port", help="Port on 127.0.0.1 (0: any free port)."),
    interval: float = typer.Option(1.0, "--interval", help="Seconds between two reads of the study files."),
) -> None:
    """Serve the studies' trials to optuna-dashboard on 127.0.0.1, live while a tune or campaign writes.

    Each finished evaluation becomes an optuna trial (gains as parameters, score as value; walked
    time, torque, failure, speed and more as user attributes) in an in-memory optuna storage,
    rebuilt at each start; a campaign's studies are grouped by algorithm. The study files are only
    read. Ctrl-C stops.
    """
    from walktune.reports.dashboard import Mirror, bind, serve

    if not 0 <= port <= MAX_PORT:
        fail(f"--port must be in 0..{MAX_PORT}, got {port}")
    if not 0.05 <= interval <= 3600:
        fail(f"--interval must be in [0.05, 3600] seconds, got {interval:g}")
    if not path.exists():
        fail(f"{str(path)!r} does not exist (give a study file or a campaign folder)")
    try:
        server = bind(port)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            fail(f"port {port} on 127.0.0.1 is in use; choose another with --port")
        raise
    try:
        mirror = Mirror(path, interval_s=interval)
    except BaseException:
        server.server_close()
        raise
    host, bound = server.server_address[:2]
    studies = f"{len(mirror.sources)} {'study' if len(mirror.sources) == 1 else 'studies'}"
    typer.echo(f"dashboard: http://{host}:{bound}/dashboard ({studies}; following every {interval:g} s, "
               "Ctrl-C stops)")
    with StopFlag() as stop:
        serve(mirror, server, stop, lambda exc: typer.echo(f"dashboard: {exc} (retrying)", err=True))
    typer.echo(f"dashboard: stopped ({mirror.count} evaluations mirrored)")


__all__ = ["dashboard"]
