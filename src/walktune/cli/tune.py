"""`walktune tune`: run or resume a tuning study, with a progress bar; writes the best gains."""

from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Any, Optional

import typer

from walktune.cli._options import (
    GainBoxOption,
    FidelityOption,
    TaskOption,
    TrialsPerturbOption,
    check_executor,
    check_output,
    check_walk,
    load_task_option,
    parse_bounds,
    parse_perturb,
)
from walktune.cli.app import StopFlag as _StopFlag
from walktune.cli.app import app, handles_errors
from walktune.errors import ConfigurationError
from walktune.files import escape, parse_yaml


def _parse_value(text: str) -> Any:
    """An option's value as YAML 1.2 core (``0x1`` and ``1:40`` stay text), or the text itself."""
    try:
        return parse_yaml(text, "--option", ConfigurationError)
    except ConfigurationError:
        return text


def _parse_options(items: list[str]) -> dict[str, Any]:
    options = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigurationError(f"--option expects KEY=VALUE, got {item!r}")
        options[key.strip()] = _parse_value(value.strip())
    return options


DEFAULT_START = "default"  # a tune improves on the default gains: at the envelope's edge the box centre falls at once
START_SIGMA0 = 0.15  # box widths around a given start (0.3, cma-ipop's own, from the box centre)


def _box_bounds(box: str, bounds: Any, items: list[str]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The search box of ``--bounds wide``: the wide box, with the ``--bound`` items given in it."""
    from walktune.gains import GAIN_NAMES, box_specs

    lower = [s.lower for s in box_specs(box)]
    upper = [s.upper for s in box_specs(box)]
    named = {item.partition("=")[0] for item in items}
    for i, name in enumerate(GAIN_NAMES):
        if bounds is not None and name in named:
            lower[i], upper[i] = bounds[0][i], bounds[1][i]
    return tuple(map(float, lower)), tuple(map(float, upper))


def _start_point(text: str, explicit: dict[str, Any], bounds: Any) -> list[float]:
    """``--start GAINS`` as cma-ipop's first mean: the gains in the study's box, as a point of the unit cube."""
    import numpy as np

    from walktune.gains import LOWER_BOUNDS, UPPER_BOUNDS, resolve_gains

    if explicit.get("algorithm", "cma-ipop") != "cma-ipop":
        raise ConfigurationError(f"--start is for --algo cma-ipop, not {explicit['algorithm']!r}")
    _, gains = resolve_gains(text, explicit.get("gains_box", "paper"))
    lower, upper = (np.asarray(b, dtype=float) for b in (bounds or (LOWER_BOUNDS, UPPER_BOUNDS)))
    unit = (gains.to_vector() - lower) / (upper - lower)
    if not np.all((unit >= 0) & (unit <= 1)):
        raise ConfigurationError(f"--start {text}: the gains lie outside the study's box")
    return [float(u) for u in unit]


def _robust_by_default(task: Any, explicit: dict[str, Any], nominal: bool,
                       preset: str | None) -> tuple[Any, dict[str, Any]]:
    """A new study scores the real robot's error model (``tasks.robust_default``) unless ``--nominal`` (or the
    paper's preset: the paper's experiment is nominal)."""
    from walktune.tasks.robust_default import DEFAULT_FIDELITY, robust_settings, robust_task

    if nominal or (preset == "paper" and "trials" not in explicit):
        if nominal and (explicit.get("trials") or (task is not None and task.trials)):
            raise ConfigurationError("--nominal conflicts with --trials K or a task with perturbation trials")
        return task, explicit
    if task is not None:
        if not task.trials:
            task = robust_task(task)
            explicit = {**explicit, "fidelity": explicit.get("fidelity", DEFAULT_FIDELITY)}
        return task, explicit
    return None, robust_settings(explicit)


def _best_walks(record: Any, walks: int = 1) -> str:
    """How the best walked: one walk's time and end, or of a robust score's ``walks`` draws how many walked to the
    end (a record keeps the mean walk, so the count of a score whose every draw walked comes from the study)."""
    from walktune.simulation.result import fell_of_trials

    counts = None if record.success else fell_of_trials(record.failure_detail)
    if counts is None and record.success and walks > 1:
        return f"{walks}/{walks} draws walked {record.duration_s:g} s (every one)"
    if counts is None:
        end = "complete walk" if record.success else record.failure
        return f"walked {record.walked_time_s:.2f}/{record.duration_s:g} s ({end})"
    fell, trials = counts
    how = f"1 fell: {record.failure}" if fell == 1 else f"{fell} fell, mostly {record.failure}"
    return f"{trials - fell}/{trials} draws walked {record.duration_s:g} s ({how}; mean {record.walked_time_s:.2f} s)"


def _default_study_path(algorithm: str, objective: str, seed: int) -> Path:
    return Path("studies") / f"{algorithm}-{objective}-seed{seed}-{time.strftime('%Y%m%d-%H%M%S')}.sqlite"


@app.command()
@handles_errors
def tune(
    study_argument: Optional[Path] = typer.Argument(None, metavar="[STUDY]", help="Study file (same as --study)."),
    algo: Optional[str] = typer.Option(None, "--algo", help="Optimiser: ga, cmaes, de, es, random, cma-ipop, tpe, zo \\[default: cma-ipop]."),
    objective: Optional[str] = typer.Option(None, help="g1, g2 or success \\[default: the task's objective, g2 without a task]."),
    budget: Optional[int] = typer.Option(None, help="Evaluations in the whole study \\[default: 300]."),
    popsize: Optional[int] = typer.Option(None, help="Population / batch size \\[default: the algorithm's]."),
    workers: Optional[int] = typer.Option(None, help="Parallel workers \\[default: all cores]."),
    executor: str = typer.Option("process", help="process, serial or ray."),
    address: Optional[str] = typer.Option(None, help="Ray cluster address (ray executor; none: a local Ray)."),
    study: Optional[Path] = typer.Option(None, "--study", help="Study file \\[default: studies/<algo>-<objective>-seed<S>-<time>.sqlite]."),
    seed: Optional[int] = typer.Option(None, help="Seed of the optimiser \\[default: 0]."),
    duration: Optional[float] = typer.Option(None, help="Simulated seconds per walk \\[default: 20]."),
    robot: Optional[str] = typer.Option(None, help="Robot profile \\[default: icub]."),
    robot_model: Optional[str] = typer.Option(None, "--robot-model", help="Robot model file overriding the profile's."),
    trajectory: Optional[str] = typer.Option(None, help="Trajectory name \\[default: forward]."),
    bound: list[str] = typer.Option([], "--bound", help="Custom box for one gain, NAME=LOW:HIGH (repeatable)."),
    box: GainBoxOption = "paper",
    start: Optional[str] = typer.Option(None, "--start", help="cma-ipop's first mean: default (the default gains), centre (the box centre), a shipped set or a gains file \\[default: default]."),
    option: list[str] = typer.Option([], "--option", help="Algorithm option KEY=VALUE, e.g. sigma0=0.3 (repeatable)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the study to its full budget."),
    preset: Optional[str] = typer.Option(None, help="paper (pop 100, 30k evaluations, 20 s, GA), laptop (pop 10, 40 evaluations) or default."),
    out: Optional[Path] = typer.Option(None, "--out", help="Best gains file \\[default: <study>.best.yaml]."),
    export: bool = typer.Option(False, "--export", help="Also write <study>.csv and <study>.parquet at the end."),
    trials: Optional[int] = typer.Option(None, "--trials", metavar="K", help="Score each vector on K draws of --trials-perturb (0: the nominal walk) \\[default: 8 draws of the real robot's error model, multi-fidelity]."),
    trials_perturb: TrialsPerturbOption = None,
    nominal: bool = typer.Option(False, "--nominal", help="Score the one nominal (unperturbed) walk instead of the error model's draws."),
    verdict_trials: int = typer.Option(20, "--verdict-trials", help="Held-out draws of the error model the best gains and the defaults walk at the end (0: none)."),
    task: TaskOption = None,
    fidelity: FidelityOption = None,
    problem: str = typer.Option("walk", "--problem", hidden=True, help="synthetic: the cheap test problem."),
    synthetic_cost: float = typer.Option(0.0, "--synthetic-cost", hidden=True, help="Seconds per synthetic walk."),
    rates: Optional[str] = typer.Option(None, "--rates", help="Control rates of every walk: default (100 Hz / 10 Hz) or "
                                                            "robot (the real robot's, from its profile) \\[default: default]."),
) -> None:
    """Tune the 14 gains: run (or --resume) a study, then write the best gains file."""
    from walktune.tuning.presets import preset as check_preset
    from walktune.tuning.presets import study_preset
    from walktune.tuning.settings import apply_task
    from walktune.tuning.run import run_study
    from walktune.tuning.settings import StudySettings

    if study_argument is not None and study is not None and study_argument != study:
        raise ConfigurationError(f"two study files given: {study_argument} and --study {study}")
    path = study_argument or study
    if preset is not None:
        check_preset(preset)

    # Only what was given explicitly; the preset fills what was not.
    explicit: dict[str, Any] = {
        k: v for k, v in {
            "algorithm": algo, "objective": objective, "budget": budget, "popsize": popsize, "seed": seed,
            "duration_s": duration, "robot": robot, "robot_model": robot_model, "trajectory": trajectory,
            "trials": trials, "trials_perturb": trials_perturb, "fidelity": fidelity, "rates": rates,
        }.items() if v is not None
    }
    bounds = parse_bounds(bound)
    if box != "paper":
        bounds = _box_bounds(box, bounds, bound)
        explicit["gains_box"] = box
    if bounds is not None:
        explicit["lower"], explicit["upper"] = bounds
    options = _parse_options(option)
    if start is None and not resume and explicit.get("algorithm", "cma-ipop") == "cma-ipop" and "start" not in options:
        start = DEFAULT_START
    if start is not None and start != "centre":
        options["start"] = _start_point(start, explicit, bounds)
        options.setdefault("sigma0", START_SIGMA0)
    if options:
        explicit["options"] = options
    if trials_perturb is not None:
        parse_perturb(trials_perturb, "--trials-perturb")
    task_spec = load_task_option(task)
    if not resume and problem == "walk":
        task_spec, explicit = _robust_by_default(task_spec, explicit, nominal, preset)
    explicit = apply_task(task_spec, explicit, objective_key=None if resume else "objective")
    explicit = study_preset(preset, explicit)
    if problem != "walk":
        explicit["problem"], explicit["synthetic_cost_s"] = problem, synthetic_cost

    check_executor(executor, workers, address)
    from walktune.validation.verdict import MAX_VERDICT_TRIALS

    if not 0 <= verdict_trials <= MAX_VERDICT_TRIALS:
        raise ConfigurationError(f"--verdict-trials must be in [0, {MAX_VERDICT_TRIALS}], got {verdict_trials}")
    if resume:
        if path is None:
            raise ConfigurationError("--resume needs the study file: walktune tune --resume STUDY")
        settings = None
    else:
        settings = StudySettings(**explicit).resolved()
        for walk in settings.trajectories:
            check_walk(walk, settings.duration_s, settings.robot, settings.robot_model, settings.problem)
        if path is None:
            path = _default_study_path(settings.algorithm, settings.objective, settings.seed)
        check_output(path, "--study")
    check_output(out or Path(str(path) + ".best.yaml"), "--out")
    if export:  # the exports next to the study, checked now too: no link planted there
        for exported in (path.with_suffix(".csv"), path.with_suffix(".parquet")):
            check_output(exported, "--export")

    flag = _StopFlag().install()
    display = _ProgressDisplay()
    try:
        result = run_study(
            path, settings, resume=resume, requested=explicit if resume else None, executor=executor,
            workers=workers, address=address, on_progress=display.update, on_start=display.start,
            should_stop=flag,
        )
    except KeyboardInterrupt:  # a second Ctrl-C: stop at once; finished evaluations are committed
        display.stop()
        typer.echo(f"aborted: every finished evaluation is saved; continue with: walktune tune --resume {path}", err=True)
        raise typer.Exit(code=130) from None
    finally:
        display.stop()
        flag.restore()

    typer.echo(f"study: {result.path} ({result.done}/{result.budget} evaluations, {result.status})")
    from walktune.tuning.fidelity_study import best_walk_count, fidelity_summary

    if result.best is not None:
        b = result.best
        typer.echo(f"best: evaluation {b.eval_id}, score {b.score:.6g}, {_best_walks(b, best_walk_count(result.path, b))}")

    summary = fidelity_summary(result.path)
    if summary is not None:
        typer.echo(summary.line())
    if result.lost_attempts:
        typer.echo(f"{result.lost_attempts} evaluation(s) lost their worker and were run again", err=True)
    if result.status == "failed":
        typer.echo(f"stopped: an evaluation lost its worker on every attempt (recorded as an infrastructure failure, "
                   f"not a fall); check the machine and continue with: walktune tune --resume {result.path}", err=True)
        raise typer.Exit(code=1)
    if result.status == "interrupted":
        typer.echo(f"interrupted: every finished evaluation is saved; continue with: walktune tune --resume {result.path}", err=True)
        raise typer.Exit(code=130 if flag.signal in (None, signal.SIGINT) else 128 + int(flag.signal))
    if result.best_gains is not None:
        gains_path = out or Path(str(result.path) + ".best.yaml")
        result.best_gains.save(gains_path)
        typer.echo(f"best gains written to {gains_path}")
        if verdict_trials and problem == "walk":
            _verdict(result.path, verdict_trials, executor, workers, reuse=resume)
    if export:
        from walktune.storage import export_study

        for written in export_study(result.path):
            typer.echo(f"exported {written}")


def _verdict(path: Path, trials: int, executor: str, workers: int | None, reuse: bool = False) -> None:
    """The held-out verdict (``validation.verdict``): printed, stored in the study, a warning when fragile. Its
    2 x trials walks run on this machine's processes (or serially), not on a Ray cluster. ``reuse`` (a resume):
    the stored verdict, when it judged the same best gains on the same draws."""
    from walktune.validation.verdict import judge_study, reusable_verdict

    verdict = reusable_verdict(path, trials) if reuse else None
    if verdict is None:
        typer.echo(f"held-out verdict: the best and the default gains walk {trials} fresh draws each ...", err=True)
        verdict = judge_study(path, trials=trials, executor="serial" if executor == "serial" else "process",
                              workers=workers)
    if verdict is None:
        return
    typer.echo(verdict.line() + (" (stored: these gains were judged on these draws before)" if verdict.reused else ""))
    warning = verdict.warning()
    if warning:
        typer.echo(warning, err=True)


class _ProgressDisplay:
    """A rich progress bar on stderr: evaluations done, best score and its walked time, rate."""

    def __init__(self) -> None:
        self._progress: Any = None
        self._task: Any = None
        self._plain_every = 0  # without a terminal: one plain line every 5 % of the budget
        self._plain_at = (-1, -1)  # (evaluations, 5 % steps of the walks) of the last plain line

    def start(self, settings: Any, done: int) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        console = Console(stderr=True)
        task = f"task {escape(settings.task['name'])}, " if settings.task else ""  # from a file: escaped
        typer.echo(
            f"{settings.algorithm} on {task}{settings.objective}, {settings.budget} evaluations "
            f"(popsize {settings.popsize}, seed {settings.seed}), {settings.duration_s:g} s walks"
            + (f"; resuming at {done}" if done else ""),
            err=True,
        )
        if settings.algorithm == "tpe" and settings.budget > 1000:
            typer.echo("note: TPE's cost per point grows with the trials (optuna #2172): past ~1000 evaluations "
                       "it slows down; prefer cma-ipop for large budgets", err=True)
        self._progress = Progress(
            TextColumn("[bold]tune"), BarColumn(), MofNCompleteColumn(),
            TextColumn("best {task.fields[best]}"), TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(), TimeRemainingColumn(),
            console=console, disable=not console.is_terminal,
        )
        self._task = self._progress.add_task("tune", total=settings.budget, completed=done, best="-", rate="")
        self._progress.start()
        if not console.is_terminal:
            self._plain_every = max(1, settings.budget // 20)

    def update(self, progress: Any) -> None:
        if self._progress is None:
            return
        best = "-"
        if progress.best is not None:
            b = progress.best
            best = f"{b.score:.4g} (walked {b.walked_time_s:.1f} s{', complete' if b.success else ''})"
        rate = f"{progress.evaluations_per_s:.2f} eval/s"
        self._progress.update(self._task, completed=progress.done, best=best, rate=rate)
        if self._plain_every:
            self._plain_line(progress, best, rate)

    def _plain_line(self, progress: Any, best: str, rate: str) -> None:
        """Every 5 % of the budget; after the last evaluation, every 5 % of the walks (promotions go on)."""
        step = int(progress.work_done * 20)
        if progress.done < progress.budget:
            due = progress.done % self._plain_every == 0 and progress.done != self._plain_at[0]
        else:
            due = progress.done != self._plain_at[0] or step > self._plain_at[1]
        if not due:
            return
        self._plain_at = (progress.done, step)
        promoting = (f", promoting the best to more draws ({progress.work_done:.0%} of the walks)"
                     if progress.done == progress.budget and progress.work_done < 1.0 else "")
        typer.echo(f"{progress.done}/{progress.budget} evaluations{promoting}, best {best}, {rate}", err=True)

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


__all__ = ["tune"]
