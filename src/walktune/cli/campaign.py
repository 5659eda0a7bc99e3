"""`walktune campaign`: every (algorithm, objective, run) as a study, all over one executor, resumable."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import Any, Optional

import typer

from walktune.cli._options import (
    BoundOption,
    FidelityOption,
    RobotModelOption,
    TaskOption,
    TrialsOption,
    TrialsPerturbOption,
    check_executor,
    check_output_folder,
    check_walk,
    load_task_option,
    parse_bounds,
)
from walktune.cli.app import StopFlag as _StopFlag
from walktune.cli.app import app, handles_errors
from walktune.errors import ConfigurationError


def _split(text: Optional[str], name: str) -> Optional[tuple[str, ...]]:
    if text is None:
        return None
    values = tuple(v.strip() for v in text.split(","))
    if not values or any(not v for v in values):
        raise ConfigurationError(f"--{name} expects a comma-separated list, got {text!r}")
    return values


@app.command()
@handles_errors
def campaign(
    out_dir: Path = typer.Option(..., "--out-dir", help="Campaign folder (campaign.json and studies/)."),
    algos: Optional[str] = typer.Option(None, "--algos", help="Comma-separated optimisers \\[default: ga,cmaes,de,es,random]."),
    objectives: Optional[str] = typer.Option(None, "--objectives", help="Comma-separated objectives \\[default: g1,g2]."),
    runs: Optional[int] = typer.Option(None, help="Independent runs per algorithm and objective \\[preset]."),
    budget: Optional[int] = typer.Option(None, help="Evaluations per run \\[preset]."),
    popsize: Optional[int] = typer.Option(None, help="Population of every algorithm \\[preset]."),
    seed: Optional[int] = typer.Option(None, help="Campaign seed; each run's seed is derived from it \\[default: 0]."),
    executor: str = typer.Option("process", help="process, serial or ray."),
    workers: Optional[int] = typer.Option(None, help="Parallel workers \\[default: all cores]."),
    address: Optional[str] = typer.Option(None, help="Ray cluster address (ray executor; none: a local Ray)."),
    duration: Optional[float] = typer.Option(None, help="Simulated seconds per walk \\[preset: 20]."),
    robot: Optional[str] = typer.Option(None, help="Robot profile \\[default: icub]."),
    robot_model: RobotModelOption = None,
    trajectory: Optional[str] = typer.Option(None, help="Trajectory name \\[default: forward]."),
    bound: BoundOption = [],  # noqa: B006 - typer's list default
    trials: TrialsOption = None,
    trials_perturb: TrialsPerturbOption = None,
    task: TaskOption = None,
    fidelity: FidelityOption = None,
    preset: Optional[str] = typer.Option(None, help="paper (10 runs x 30000 evaluations, pop 100) or laptop (5 x 40, pop 10) \\[default: laptop]."),
    resume: bool = typer.Option(False, "--resume", help="Continue the campaign in --out-dir to its full budgets."),
    verdict_trials: int = typer.Option(20, "--verdict-trials", help="Held-out draws of the error model each run's best gains (and the defaults, once) walk at the end (0: none)."),
    problem: str = typer.Option("walk", "--problem", hidden=True, help="synthetic: the cheap test problem."),
    synthetic_cost: float = typer.Option(0.0, "--synthetic-cost", hidden=True, help="Seconds per synthetic walk."),
) -> None:
    """Run the comparison: every algorithm x objective x run as a study, all scheduled over one executor."""
    from walktune.tuning.campaign import run_campaign
    from walktune.tuning.campaign_settings import CampaignSettings
    from walktune.tuning.settings import apply_task

    explicit: dict[str, Any] = {
        k: v for k, v in {
            "algorithms": _split(algos, "algos"), "objectives": _split(objectives, "objectives"), "runs": runs,
            "budget": budget, "popsize": popsize, "seed": seed, "duration_s": duration, "robot": robot,
            "robot_model": robot_model, "trajectory": trajectory, "trials": trials, "trials_perturb": trials_perturb,
            "fidelity": fidelity,
        }.items() if v is not None
    }
    bounds = parse_bounds(bound)
    if bounds is not None:
        explicit["lower"], explicit["upper"] = bounds
    if problem != "walk":
        explicit["problem"], explicit["synthetic_cost_s"] = problem, synthetic_cost
    explicit = apply_task(load_task_option(task), explicit, objective_key=None if resume else "objectives")
    if resume:
        settings = None
        requested = dict(explicit)
        if preset is not None:
            requested["preset"] = preset
    else:
        settings = CampaignSettings.from_preset(preset, **explicit)
        walk = settings.study  # what every study of the campaign walks
        for trajectory in walk.trajectories:
            check_walk(trajectory, walk.duration_s, walk.robot, walk.robot_model, walk.problem)
        requested = None
    check_executor(executor, workers, address)
    from walktune.validation.verdict import MAX_VERDICT_TRIALS

    if not 0 <= verdict_trials <= MAX_VERDICT_TRIALS:
        raise ConfigurationError(f"--verdict-trials must be in [0, {MAX_VERDICT_TRIALS}], got {verdict_trials}")
    check_output_folder(out_dir, "--out-dir")

    flag = _StopFlag().install()
    display = _CampaignDisplay()
    try:
        result = run_campaign(
            out_dir, settings, resume=resume, requested=requested, executor=executor, workers=workers,
            address=address, on_progress=display.update, on_start=display.start, should_stop=flag,
        )
    finally:
        display.stop()
        flag.restore()

    walked = sum(s.best_success for s in result.studies)
    typer.echo(
        f"campaign: {result.directory} ({result.done}/{result.total} evaluations, {result.status}; "
        f"{result.new_evaluations} in {result.elapsed_s:.0f} s this session; {walked}/{len(result.studies)} runs "
        f"found a full walk)"
    )
    if result.status == "failed":
        typer.echo("stopped: an evaluation lost its worker on every attempt (recorded as an infrastructure failure, "
                   f"not a fall); check the machine and continue with: walktune campaign --resume --out-dir {out_dir}", err=True)
        raise typer.Exit(code=1)
    if result.status == "interrupted":
        typer.echo(f"interrupted: every finished evaluation is saved; continue with: walktune campaign --resume --out-dir {out_dir}",
                   err=True)
        raise typer.Exit(code=130 if flag.signal in (None, signal.SIGINT) else 128 + int(flag.signal))
    if verdict_trials and problem == "walk":
        _verdicts(result, verdict_trials, executor, workers, reuse=resume)
    typer.echo(f"report: walktune report {out_dir}")


def _verdicts(result: Any, trials: int, executor: str, workers: Optional[int], reuse: bool = False) -> None:
    """Each finished run's held-out verdict (``validation.verdict``), stored in its study; the defaults walk once.
    ``reuse`` (a resume): a run's stored verdict of the same best gains on the same draws is not walked again."""
    from walktune.validation.verdict import judge_study, reusable_verdict

    cache: dict = {}
    fragile = 0
    judged = 0
    typer.echo(f"held-out verdicts: each run's best gains walk {trials} fresh draws of the error model ...", err=True)
    for study in result.studies:
        if study.best_score is None:
            continue
        path = result.directory / study.entry.path
        verdict = (reusable_verdict(path, trials) if reuse else None) or judge_study(
            path, trials=trials, executor="serial" if executor == "serial" else "process", workers=workers,
            defaults_cache=cache)
        if verdict is None:
            continue
        judged += 1
        fragile += not verdict.robust
        typer.echo(f"{study.entry.path}: {verdict.line()}" + (" (stored)" if verdict.reused else ""))
    if fragile:
        typer.echo(f"warning: {fragile} of {judged} runs' best gains are not robust (under 80 % of the held-out "
                   "draws walked): do not take them to a robot as they are", err=True)


class _CampaignDisplay:
    """A rich progress bar on a terminal; otherwise one line a minute (for logs)."""

    def __init__(self, every_s: float = 60.0) -> None:
        self._progress: Any = None
        self._task: Any = None
        self._every_s = every_s
        self._last = 0.0
        self._terminal = False

    def start(self, settings: Any, done: int) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        console = Console(stderr=True)
        self._terminal = console.is_terminal
        typer.echo(
            f"campaign: {', '.join(settings.algorithms)} on {', '.join(settings.objectives)}, {settings.runs} runs x "
            f"{settings.budget} evaluations (popsize {settings.popsize}, {settings.duration_s:g} s walks, "
            f"preset {settings.preset or 'none'}): {settings.total_budget} evaluations"
            + (f"; resuming at {done}" if done else ""),
            err=True,
        )
        self._progress = Progress(
            TextColumn("[bold]campaign"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[info]}"),
            TimeElapsedColumn(), TimeRemainingColumn(), console=console, disable=not self._terminal,
        )
        self._task = self._progress.add_task("campaign", total=settings.total_budget, completed=done, info="")
        self._progress.start()
        self._last = time.monotonic()

    def update(self, p: Any) -> None:
        if self._progress is None:
            return
        info = (f"{p.studies_finished}/{p.n_studies} runs done, {p.studies_walked} walked, "
                f"{p.evaluations_per_s:.2f} eval/s")
        self._progress.update(self._task, completed=p.done, info=info)
        now = time.monotonic()
        if not self._terminal and (now - self._last >= self._every_s or p.done == p.total):
            self._last = now
            left = (p.total - p.done) / p.evaluations_per_s if p.evaluations_per_s > 0 else float("nan")
            sys.stderr.write(f"[{time.strftime('%H:%M:%S')}] {p.done}/{p.total} evaluations, {info}, "
                             f"{p.elapsed_s / 60:.1f} min elapsed, ~{left / 60:.0f} min left\n")
            sys.stderr.flush()

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


__all__ = ["campaign"]
