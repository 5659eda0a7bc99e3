"""`walktune report DIR`: the comparison report of a campaign folder (or any folder of study files)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from walktune.cli.app import app, handles_errors


@app.command()
@handles_errors
def report(
    directory: Path = typer.Argument(..., metavar="DIR", help="Campaign folder, or any folder of study files."),
    out_dir: Optional[Path] = typer.Option(None, "--out-dir", help="Report folder \\[default: DIR/report]."),
    task: Optional[str] = typer.Option(None, "--task", help="Only the studies of this task (NAME or task file; "
                                                            "paper also takes studies made before tasks)."),
) -> None:
    """Write Fig. 4 (G1, G2), the mean/std tables, evaluations to a full walk and the tuned-gain spread."""
    from walktune.reports.report import build_report

    name = None
    if task is not None:
        from walktune.cli._options import load_task_option

        name = load_task_option(task).name
    result = build_report(directory, out_dir, name)
    typer.echo(f"report: {result.report} ({len(result.files)} files)")


__all__ = ["report"]
