"""Options shared by the commands, spelled once, and the checks every command makes before work.

One gains argument on every command: ``GAINS`` is ``default`` (the hand-picked set),
``random:SEED`` (uniform in the Table I box) or a YAML/JSON gains file. Checks of user paths,
durations and counts live here so that each command refuses bad input before it simulates or
writes anything.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from walktune.errors import ConfigurationError
from walktune.gains import MAX_SEED, resolve_gains  # noqa: F401 - the GAINS argument of every command

GAINS_HELP = ("Gains: 'default', 'random:SEED' (uniform in the Table I box), a shipped tuned set "
              "(e.g. 'icub-walk-0.3', see the README) or a YAML/JSON gains file.")
MAX_WORKERS = 256

GainsArgument = Annotated[str, typer.Argument(metavar="GAINS", help=GAINS_HELP)]
RobotOption = Annotated[str, typer.Option("--robot", help="Robot profile name (icub, ergocub) or profile YAML.")]
RobotModelOption = Annotated[Optional[str], typer.Option(
    "--robot-model", help="Model of a robot walktune does not ship (ergoCub: its URDF or folder; "
                          "or set WALKTUNE_ERGOCUB_MODEL).")]
TrajectoryOption = Annotated[str, typer.Option("--trajectory", help="Trajectory name or YAML file.")]
DurationOption = Annotated[Optional[float], typer.Option(
    "--duration", help="Simulated seconds (default: the trajectory's, 20 s).")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]
GainBoxOption = Annotated[str, typer.Option(
    "--bounds", help="Box the gains must lie in: paper (Table I) or wide (also every value the real robots run, "
                     "for gains from `walktune import`; docs/deploy.md).")]
RatesOption = Annotated[str, typer.Option(
    "--rates", help="Control rates: default (100 Hz whole-body loop, 10 Hz MPC, the paper's) or robot (the real "
                    "robot's, from its profile: iCub 500/10 Hz, ergoCub 500/20 Hz).")]
BoundOption = Annotated[list[str], typer.Option("--bound", help="Custom box for one gain, NAME=LOW:HIGH (repeatable).")]
TrialsOption = Annotated[Optional[int], typer.Option(
    "--trials", metavar="K", help="Score each vector on K draws of --trials-perturb (the robust objective) "
                                  "\\[default: 0, the nominal walk].")]
TaskOption = Annotated[Optional[str], typer.Option(
    "--task", help="Task: paper, fast, robust, fast-robust or a task YAML file (trajectories, perturbations, "
                   "trials, objective). A --trajectory/--duration/--trials/--trials-perturb that differs is an error.")]
TrialsPerturbOption = Annotated[Optional[str], typer.Option(
    "--trials-perturb", help="Perturbation sizes the --trials K draws come from, as in validate --perturb "
                             "\\[default: real, the real robot's error model].")]
FidelityOption = Annotated[Optional[str], typer.Option(
    "--fidelity", help="full, or asha[:eta=E,min=M,rotate=R,end=N]: walk the --trials K draws rung by rung, "
                       "promoting the best 1/eta of each rung (asynchronous successive halving); rotate=1 turns each "
                       "vector's trial order with its generation; end=1 promotes only after the last ask "
                       "\\[default: full; a robust tune without --trials: "
                       "asha:eta=4,min=1,rotate=1,end=1].")]


def load_task_option(task: str | None) -> Any:
    """The ``--task`` option's Task (None without one); a bad task is a one-line error."""
    if task is None:
        return None
    from walktune.tasks import load_task

    return load_task(task)


def parse_bounds(items: list[str]) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    """--bound NAME=LOW:HIGH items -> (lower, upper) of the whole box, or None without items."""
    if not items:
        return None
    from walktune.gains import GAIN_NAMES, LOWER_BOUNDS, UPPER_BOUNDS

    lower, upper = LOWER_BOUNDS.copy(), UPPER_BOUNDS.copy()
    for item in items:
        name, sep, rng = item.partition("=")
        low_text, sep2, high_text = rng.partition(":")
        if not (sep and sep2):
            raise ConfigurationError(f"--bound expects NAME=LOW:HIGH, got {item!r}")
        if name not in GAIN_NAMES:
            raise ConfigurationError(f"--bound: unknown gain {name!r}; valid names: {', '.join(GAIN_NAMES)}")
        try:
            low, high = float(low_text), float(high_text)
        except ValueError:
            raise ConfigurationError(f"--bound {item!r}: LOW and HIGH must be numbers") from None
        index = GAIN_NAMES.index(name)
        lower[index], upper[index] = low, high
    return tuple(map(float, lower)), tuple(map(float, upper))


def check_count(name: str, value: int | None, low: int, high: int | None = None) -> None:
    """A count option (trials, workers, seed...) within [low, high]."""
    if value is None:
        return
    if value < low or (high is not None and value > high):
        bounds = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ConfigurationError(f"{name} must be {bounds}, got {value}")


def check_workers(workers: int | None) -> None:
    check_count("--workers", workers, 1, MAX_WORKERS)


def check_seed(seed: int | None) -> None:
    check_count("--seed", seed, 0, MAX_SEED)


def check_duration(duration: float | None, trajectory: Any, scored: bool = True) -> float:
    """The walk's duration in s (``None``: the trajectory's); see ``walk_duration_s``."""
    from walktune.planning.trajectory import walk_duration_s

    return walk_duration_s(trajectory, duration, scored=scored)


def check_robot(robot: str, robot_model: str | None) -> None:
    """The profile exists and its model can be found, without building it (milliseconds)."""
    from walktune.robot import check_robot_source

    check_robot_source(robot, robot_model)


def check_output(path: Path | None, what: str) -> None:
    """An output file can be written, checked before any work (an hour-long run then failing to
    save its result loses the result): it is not a folder, and the nearest existing folder above
    it takes a new file (probed with a temporary file, removed at once: permission bits do not
    tell, for root or on a read-only mount)."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir():
        raise ConfigurationError(f"{what} {str(path)!r} is a folder, not a file")
    existing = path.parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigurationError(f"cannot write {what} {str(path)!r}: {str(existing)!r} is not a folder")
    try:
        descriptor, probe = tempfile.mkstemp(prefix=".walktune-probe-", dir=existing)
    except OSError as exc:
        raise ConfigurationError(f"cannot write {what} {str(path)!r}: {exc.strerror or exc}") from None
    os.close(descriptor)
    os.unlink(probe)
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigurationError(f"cannot write {what} {str(path)!r}: permission denied")
    from walktune.files import check_writable_target

    check_writable_target(path, ConfigurationError)  # no link planted where the result will go


def check_output_folder(path: Path | None, what: str) -> None:
    """An output folder exists and is writable, or can be made."""
    if path is None:
        return
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigurationError(f"{what} {str(path)!r} is a file, not a folder")
    check_output(path / "probe", what)


def parse_perturb(text: str, option: str = "--perturb") -> Any:
    """A perturbation spec; an empty one given on the command line is refused (an unset shell
    variable, most likely), where the API reads it as nominal: say 'none' for that."""
    from walktune.simulation.perturbations import PerturbationSpec

    if not text.strip():
        raise ConfigurationError(f"{option} is empty: give KEY=VALUE pairs such as 'mass=0.1,push=40', or 'none'")
    return PerturbationSpec.parse(text)


def check_walk(trajectory: str, duration_s: float | None, robot: str, robot_model: str | None,
               problem: str = "walk") -> None:
    """A study's walk can be simulated: trajectory, duration and robot (before its file is made)."""
    from walktune import load_trajectory

    spec = load_trajectory(trajectory)
    check_duration(duration_s, spec)
    if problem == "walk":
        check_robot(robot, robot_model)


def check_executor(executor: str, workers: int | None, address: str | None) -> None:
    """The executor exists (the engine's own check), its worker count is sane and a Ray address is reachable."""
    from walktune.execution import check_executor as check_executor_name

    check_executor_name(executor, None)
    check_workers(workers)
    if address is not None:
        if executor != "ray":
            raise ConfigurationError(f"--address is for the ray executor, not {executor!r}")
        from walktune.execution.ray_executor import check_address

        check_address(address)
