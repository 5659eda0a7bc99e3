"""`walktune validate` and `walktune plot-tracking`: gains on a held-out walk under random errors.

validate GAINS runs the nominal episode, N trials per kind of perturbation (that kind alone) and
N trials with every kind at once (the headline success rate); trial j of every group uses the
same seed, so the per-kind rates attribute the combined one. See walktune.simulation.perturbations.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Optional

import typer

from walktune.cli._options import (
    DurationOption,
    GainBoxOption,
    GainsArgument,
    JsonOption,
    RatesOption,
    RobotModelOption,
    RobotOption,
    TaskOption,
    TrajectoryOption,
    check_count,
    check_duration,
    check_output,
    check_robot,
    check_seed,
    check_workers,
    load_task_option,
    parse_perturb,
    resolve_gains,
)
from walktune.cli.app import app, fail, handles_errors
from walktune.errors import ConfigurationError

def parse_zoom(text: str) -> tuple[float, float]:
    try:
        start, stop = (float(v) for v in text.split(","))
    except ValueError:
        fail(f"--zoom must be START,END in seconds, e.g. 6,11; got {text!r}")
    if not (0 <= start < stop < math.inf):
        fail(f"--zoom must have 0 <= START < END, got {text!r}")
    return start, stop


def _max_trials() -> int:
    """validation.plan's bound, imported when a command runs: it brings the robot, the planner and its
    numba kernels, which every other command (a report, a refused file) must not load."""
    from walktune.validation.plan import MAX_VALIDATION_TRIALS

    return MAX_VALIDATION_TRIALS


def _check_counts(trials: int, seed: int, workers: int) -> None:
    check_count("--trials", trials, 1, _max_trials())
    check_seed(seed)
    check_workers(workers)


def _plot(runs: list, path: Path, zoom: tuple[float, float], title: str, include_falls: bool,
          notes: dict[str, Any]) -> tuple[list[Path], Any]:
    from walktune.reports.tracking import compute_tracking, plot_tracking

    chosen = [r for r in runs if include_falls or r.success]
    if not chosen:
        fail("no complete run to plot (every run fell); use --include-falls to plot them anyway")
    data = compute_tracking([r.signals for r in chosen], [r.label for r in chosen], zoom, title, notes)
    return plot_tracking(data, path), data


def _task_defaults(task: Any, trajectory: str | None, perturb: str | None, trials: int | None,
                   duration: float | None) -> tuple[str, str, int, float | None]:
    """validate's walk: the explicit options, else the task's, else validate's defaults."""
    if task is None:
        return ("curved" if trajectory is None else trajectory,
                "mass=0.1,friction=0.3,latency=0.01,noise=0.01,push=40" if perturb is None else perturb,
                10 if trials is None else trials, duration)
    if len(task.trajectories) != 1:
        fail(f"task {task.name!r} has {len(task.trajectories)} trajectories; validate walks one: "
             "give --trajectory T and --perturb SPEC instead of --task")
    fixed = {"--trajectory": (trajectory, task.trajectories[0]), "--trials": (trials, max(task.trials, 1)),
             "--duration": (duration, task.duration_s),
             "--perturb": (None if perturb is None else str(parse_perturb(perturb)), task.perturb)}
    for option, (given, value) in fixed.items():
        if given is not None and given != value:
            fail(f"{option} {given} conflicts with task {task.name!r} (it has {value}): drop {option} or write a task file")
    return task.trajectories[0], task.perturb, max(task.trials, 1), task.duration_s


@app.command()
@handles_errors
def validate(
    gains_arg: GainsArgument,
    trajectory: Optional[str] = typer.Option(None, "--trajectory", help="Trajectory name or YAML file \\[default: curved, or the task's]."),
    perturb: Optional[str] = typer.Option(None, "--perturb",
                                help="Sizes: mass (relative), friction (relative), latency (s), noise (m), push (N); 'none' for nominal only "
                                     "\\[default: mass=0.1,friction=0.3,latency=0.01,noise=0.01,push=40, or the task's]."),
    trials: Optional[int] = typer.Option(None, "--trials", help="Trials per kind of perturbation, and again with all kinds combined \\[default: 10, or the task's K]."),
    task: TaskOption = None,
    seed: int = typer.Option(0, "--seed", help="Seed of the random perturbations."),
    robot: RobotOption = "icub",
    robot_model: RobotModelOption = None,
    duration: DurationOption = None,
    combined_only: bool = typer.Option(False, "--combined-only", help="Skip the per-kind trials."),
    workers: int = typer.Option(1, "--workers", help="Parallel episode processes."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="Also write a Fig.-5 tracking plot (PNG + SVG) of the complete runs."),
    zoom: str = typer.Option("6,11", "--zoom", help="Zoomed window of the plot, START,END s."),
    as_json: JsonOption = False,
    bounds: GainBoxOption = "paper",
    rates: RatesOption = "default",
) -> None:
    """Success rate overall and per kind of perturbation, walked time and torque.

    With --task: the task's trajectory, duration, perturbation sizes and K trials, drawn from the
    validation stream (never the draws the task tunes on); a differing explicit option is an error."""
    from walktune import load_robot, load_trajectory
    from walktune.validation import validate as run_validation

    trajectory, perturb, trials, duration = _task_defaults(load_task_option(task), trajectory, perturb, trials, duration)
    _check_counts(trials, seed, workers)
    spec = parse_perturb(perturb)
    zoom_s = parse_zoom(zoom)
    label, gains = resolve_gains(gains_arg, bounds)
    if rates not in ("default", "robot"):
        raise ConfigurationError(f"--rates must be default or robot, got {rates!r}")
    traj = load_trajectory(trajectory)
    duration = check_duration(duration, traj)
    check_robot(robot, robot_model)
    check_output(plot, "--plot")
    model = load_robot(robot, robot_model)  # bad input fails here, before any worker starts

    progress = None
    if not as_json:
        from rich.console import Console

        err = Console(stderr=True)

        def progress(trial, done, total):  # noqa: ANN001, ANN202
            r = trial.result
            state = "ok" if r.success else f"fell at {r.walked_time_s:.2f} s ({r.failure.value})"
            err.print(f"[{done}/{total}] {trial.group} #{trial.index}: {state}", highlight=False)

    report = run_validation(robot, gains, trajectory, duration, spec, trials, seed, robot_model=robot_model,
                            per_kind=not combined_only, executor="serial" if workers == 1 else "process",
                            workers=workers, log_signals=plot is not None, progress=progress, rates=rates)
    summary: dict[str, Any] = {"gains": label, "robot": model.name} | report.to_dict()
    if plot is not None:
        from walktune.validation import Run

        runs = [Run(f"{t.group} #{t.index}", t.result.success, t.result.walked_time_s, t.result.signals or {})
                for t in report.trials]
        written, data = _plot(runs, plot, zoom_s, f"{label} gains, {traj.name}, {spec}", False,
                              {"perturbation": str(spec)})
        summary["plot"] = {"files": [str(p) for p in written], "runs": data.n_runs}
    if as_json:
        typer.echo(json.dumps(summary))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"walktune validate: {label} gains, {model.name}, {traj.name}, {report.duration_s:g} s, "
                        f"perturbation {spec}, seed {seed}")
    for column in ("group", "trials", "success", "95 % CI", "walked mean [s]", "walked min [s]", "torque [N m]",
                   "failures"):
        table.add_column(column, justify="left" if column in ("group", "failures") else "right")
    rows = summary["groups"] | {"overall (perturbed)": summary["overall"]}
    for name, g in rows.items():
        low, high = g["success_rate_ci95"]
        failures = ", ".join(f"{k} {v}" for k, v in g["failures"].items()) or "-"
        table.add_row(name, str(g["trials"]), f"{100 * g['success_rate']:.0f} %", f"{100 * low:.0f}-{100 * high:.0f} %",
                      f"{g['walked_time_mean_s']:.2f}", f"{g['walked_time_min_s']:.2f}",
                      f"{g['mean_torque_norm_Nm']:.2f} ± {g['mean_torque_norm_std_Nm']:.2f}", failures)
    console = Console()
    console.print(table)
    console.print(f"success rate (combined): {100 * summary['success_rate']:.0f} %")
    if plot is not None:
        console.print(f"tracking plot of {summary['plot']['runs']} complete runs: {', '.join(summary['plot']['files'])}")


@app.command("plot-tracking")
@handles_errors
def plot_tracking_command(
    gains_args: list[str] = typer.Argument(..., metavar="GAINS...", help="One or more GAINS: 'default', 'random:SEED' or a gains file."),
    out: Path = typer.Option(Path("docs/validation/tracking.png"), "--out", help="Figure path; PNG and SVG are written."),
    trajectory: TrajectoryOption = "curved",
    perturb: str = typer.Option("none", "--perturb", help="Also run --trials perturbed episodes per gain set (spec as in validate)."),
    trials: int = typer.Option(0, "--trials", help="Perturbed runs per gain set (with --perturb)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the perturbations."),
    robot: RobotOption = "icub",
    robot_model: RobotModelOption = None,
    duration: DurationOption = None,
    zoom: str = typer.Option("6,11", "--zoom", help="Zoomed window, START,END s."),
    include_falls: bool = typer.Option(False, "--include-falls", help="Also average runs that fell (they stop counting when they fall)."),
    title: Optional[str] = typer.Option(None, "--title", help="Figure title (default: the gain sets and trajectory)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object (files, runs, tracking errors)."),
) -> None:
    """Fig.-5 tracking plot: CoM, ZMP, angular momentum (reference and measured) and foot forces,
    mean +/- std over the gain sets (and their perturbed runs), full run and zoom."""
    from walktune import load_robot, load_trajectory
    from walktune.validation import collect_runs

    check_count("--trials", trials, 0, _max_trials())
    check_seed(seed)
    spec = parse_perturb(perturb)
    if trials and spec.is_nominal:
        fail("--trials needs --perturb SPEC")
    zoom_s = parse_zoom(zoom)
    gain_sets = [resolve_gains(g) for g in gains_args]
    traj = load_trajectory(trajectory)
    duration = check_duration(duration, traj, scored=False)
    check_robot(robot, robot_model)
    check_output(out, "--out")
    load_robot(robot, robot_model)  # bad input fails here, before any walk
    runs = collect_runs(robot, gain_sets, trajectory, duration, spec if trials else None, trials, seed,
                        robot_model=robot_model)
    title = title or (f"{len(gain_sets)} gain set{'s' if len(gain_sets) > 1 else ''}, {traj.name}"
                      + (f", {spec}" if trials else ""))
    written, data = _plot(runs, out, zoom_s, title, include_falls, {})
    used = data.n_runs
    summary = {
        "files": [str(p) for p in written],
        "runs": used,
        "runs_total": len(runs),
        "fell": [r.label for r in runs if not r.success],
        "tracking": data.summary(),
    }
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(f"{used} of {len(runs)} runs plotted: {', '.join(summary['files'])}")
    if summary["fell"]:
        typer.echo(f"fell (not plotted): {', '.join(summary['fell'])}" if not include_falls else
                   f"fell (plotted until the fall): {', '.join(summary['fell'])}")
