"""`walktune export` and `walktune import`: gains to the real stacks' config files, and the robots' gains back."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from walktune.cli._options import GainBoxOption, GainsArgument, resolve_gains
from walktune.cli.app import app, handles_errors

FORMAT_HELP = "Stack: blf-dnn-mpc (ergoCub's dnn-mpc-walking), blf-centroidal-mpc (iCub's centroidal-mpc-walking) or walking-controllers."
VERSION_HELP = ("The BLF version the stack is built with (its keys changed between versions) \\[default: the version "
                "the app pins: blf-dnn-mpc 0.19.0, blf-centroidal-mpc 6cfe29f, walking-controllers 0.19.0].")


def _warn(line: str) -> None:
    typer.echo(f"walktune: warning: {line}", err=True)


@app.command("export")
@handles_errors
def export_command(
    gains_arg: GainsArgument,
    fmt: str = typer.Option(..., "--format", help=FORMAT_HELP),
    out_dir: Path = typer.Option(..., "--out-dir", help="Folder to write the files into, laid out as the robot's config folder."),
    blf_version: Optional[str] = typer.Option(None, "--blf-version", help=VERSION_HELP),
    template: Optional[Path] = typer.Option(
        None, "--template", help="The robot's config folder: write its files whole, with only the gain values replaced "
                                 "(else: files with only the gain keys, to merge)."),
    bounds: GainBoxOption = "paper",
) -> None:
    """Write the gains into the files of a robot stack (their keys, groups and vector layouts); warn for each
    value outside what the real robots run."""
    from walktune.cli._options import check_output_folder
    from walktune.deploy import export_gains
    from walktune.deploy.transfer import stack_format

    label, gains = resolve_gains(gains_arg, bounds)
    stack = stack_format(fmt)
    version = stack.version(blf_version)
    check_output_folder(out_dir, "--out-dir")
    report = export_gains(gains, fmt, out_dir, version, label=label, template=template)
    for line in report.warnings:
        _warn(line)
    if report.not_exported:
        _warn(f"not exported ({fmt} has no key for them): {', '.join(report.not_exported)}")
    for path in report.files:
        typer.echo(str(path))


@app.command("import")
@handles_errors
def import_command(
    paths: list[Path] = typer.Argument(..., metavar="DIR|FILE...", help="The robot's config folder, or its files."),
    fmt: str = typer.Option(..., "--format", help=FORMAT_HELP),
    out: Path = typer.Option(..., "--out", help="The walktune gains file (YAML) to write."),
    blf_version: Optional[str] = typer.Option(None, "--blf-version", help=VERSION_HELP),
    base: str = typer.Option("default", "--base", help="GAINS for what the stack has no key for (walking-controllers: "
                                                       "the 7 MPC weights)."),
) -> None:
    """Read the gains a robot runs into a walktune gains file (wide box: values outside Table I are kept and
    listed; evaluate it with --bounds wide)."""
    from walktune.cli._options import check_output
    from walktune.deploy import gains_file_text, import_gains
    from walktune.deploy.transfer import stack_format, write_file

    stack = stack_format(fmt)
    version = stack.version(blf_version)
    base_label, base_gains = resolve_gains(base, "wide")
    check_output(out, "--out")
    report = import_gains(paths, fmt, version, base_gains)
    for name, why in report.from_base.items():
        _warn(f"{name} from --base {base_label!r}: {why}")
    if report.outside_table_i:
        _warn(f"outside the paper's Table I, kept (use --bounds wide): {', '.join(report.outside_table_i)}")
    for note in report.notes:
        _warn(note)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_file(out, gains_file_text(report, fmt, version, base_label))
    typer.echo(str(out))
