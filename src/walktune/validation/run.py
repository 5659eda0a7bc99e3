"""``validate`` and ``collect_runs``: fixed lists of walks (gain sets under drawn perturbations) run on
the executors.

The walks are scheduled by the engine's one loop (``execution.scheduler``), as a study's points
are: any executor (serial, local processes, Ray) runs them, and a walk whose worker died is run
again. Nothing is stored; the results come back in plan order, so they do not depend on the executor.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from walktune.errors import StudyError
from walktune.execution import make_executor
from walktune.execution.base import Executor
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec, worker_context
from walktune.execution.scheduler import Scheduler
from walktune.gains import Gains
from walktune.simulation.perturbations import DEFAULT_SPEC_TEXT, Perturbation, PerturbationSpec, trial_seed
from walktune.simulation.result import EpisodeResult
from walktune.storage import StudyStatus
from walktune.validation.plan import validation_plan
from walktune.validation.summary import Trial, ValidationReport

Walk = tuple[tuple[float, ...], "Perturbation | None"]  # gain values, perturbation


class FixedWalks:
    """A fixed list of walks for the scheduler; ``results[i]`` is walk i's episode once it ran."""

    error_log = None

    def __init__(self, label: str, walks: Sequence[Walk], on_result: Callable[[int, EpisodeResult], None] | None) -> None:
        self.label = label
        self._walks = list(walks)
        self._next = 0
        self._on_result = on_result
        self.results: dict[int, EpisodeResult] = {}
        self.failed = False

    @property
    def finished(self) -> bool:
        return len(self.results) == len(self._walks)

    @property
    def active(self) -> bool:
        return not (self.finished or self.failed)

    def can_ask(self) -> bool:
        return self.active and self._next < len(self._walks)

    def load(self) -> float:
        return self._next / max(1, len(self._walks))

    def next_job(self) -> tuple[int, tuple[float, ...], Perturbation | None]:
        index = self._next
        self._next += 1
        return (index, *self._walks[index])

    def record(self, index: int, outcome: EvaluationOutcome) -> EpisodeResult:
        self.results[index] = outcome.walk
        if self._on_result is not None:
            self._on_result(index, self.results[index])
        return self.results[index]

    def record_lost(self, index: int, outcome: EvaluationOutcome, attempt: int, final: bool) -> None:
        self.failed = self.failed or final

    def drop(self, index: int) -> None:
        pass

    def set_status(self, status: StudyStatus) -> None:
        pass

    def final_status(self, stopped: bool) -> StudyStatus:
        return StudyStatus.FINISHED if self.finished else StudyStatus.INTERRUPTED if stopped else StudyStatus.FAILED


def run_walks(spec: EvaluationSpec, walks: Sequence[Walk], executor: str | Executor = "serial",
              workers: int | None = None, on_result: Callable[[int, EpisodeResult], None] | None = None,
              label: str = "validation") -> list[EpisodeResult]:
    """Every walk's episode, in order, run on ``executor`` (a name or a started executor)."""
    fixed = FixedWalks(label, walks, on_result)
    owned = not isinstance(executor, Executor)
    pool = make_executor(executor, spec, workers) if owned else executor
    try:
        pool.start()
        Scheduler(pool, [fixed]).run()
    finally:
        if owned:
            pool.close()
    if fixed.failed:
        raise StudyError(f"a walk of the {label} lost its worker on every attempt (an infrastructure failure)")
    return [fixed.results[i] for i in range(len(walks))]


def validate(robot: str, gains: Gains, trajectory: str = "curved", duration_s: float | None = None,
             spec: PerturbationSpec | str = DEFAULT_SPEC_TEXT, trials: int = 10, seed: int = 0, *,
             robot_model: str | None = None, per_kind: bool = True, nominal: bool = True,
             executor: str | Executor = "serial", workers: int | None = None, log_signals: bool = False,
             progress: Callable[[Trial, int, int], None] | None = None, rates: str = "default") -> ValidationReport:
    """Run the nominal episode, ``trials`` episodes per kind of ``spec`` (that kind alone) and
    ``trials`` with every kind at once, on ``executor``; the same seeds give the same report on any.

    ``robot`` and ``trajectory`` are names (or profile / trajectory files), as workers load them.
    ``progress(trial, done, total)`` is called after each episode, in completion order. ``rates``: the
    controller's (``default`` or ``robot``); gains outside Table I (``Gains(box="wide")``) are walked as given.
    """
    spec = PerturbationSpec.parse(spec)
    walk_spec, context = walk_spec_and_context(robot, robot_model, trajectory, duration_s, log_signals, rates, gains.box)
    plan = validation_plan(spec, context.robot, context.trajectory, duration_s, trials, seed, per_kind=per_kind,
                           nominal=nominal)
    done: list[int] = []

    def on_result(index: int, result: EpisodeResult) -> None:
        done.append(index)
        if progress is not None:
            group, j, perturbation = plan[index]
            progress(Trial(group, j, perturbation, result), len(done), len(plan))

    vector = tuple(map(float, gains.to_vector()))
    results = run_walks(walk_spec, [(vector, p) for _, _, p in plan], executor, workers, on_result)
    trials_run = tuple(Trial(g, j, p, r) for (g, j, p), r in zip(plan, results))
    return ValidationReport(spec, int(trials), int(seed), context.trajectory.name, walk_spec.duration_s, trials_run)


def walk_spec_and_context(robot: str, robot_model: str | None, trajectory: str, duration_s: float | None,
               log_signals: bool, rates: str = "default", gains_box: str = "paper") -> tuple[EvaluationSpec, Any]:
    """The workers' spec, and this process's context of it (the robot and trajectory perturbations
    are drawn for)."""
    from walktune.planning import load_trajectory

    duration_s = load_trajectory(trajectory).duration_s if duration_s is None else float(duration_s)
    spec = EvaluationSpec(robot=robot, robot_model=robot_model, trajectory=trajectory, duration_s=duration_s,
                          log_signals=log_signals, rates=rates, gains_box=gains_box)
    return spec, worker_context(spec)


@dataclass(frozen=True)
class Run:
    """One walk for a tracking plot: its label, whether it completed, its logged signals."""

    label: str
    success: bool
    walked_time_s: float
    signals: dict[str, np.ndarray] = field(repr=False)


def collect_runs(robot: str, gain_sets: Sequence[tuple[str, Gains]], trajectory: str = "curved",
                 duration_s: float | None = None, spec: Any = None, trials: int = 0, seed: int = 0,
                 nominal: bool = True, *, robot_model: str | None = None,
                 executor: str | Executor = "serial", workers: int | None = None) -> list[Run]:
    """For each (label, gains): the nominal run (if ``nominal``) and ``trials`` runs under
    perturbations drawn from ``spec`` (trial j seeded ``trial_seed(seed, j)``, as ``validate``)."""
    spec = PerturbationSpec.parse(spec)
    walk_spec, context = walk_spec_and_context(robot, robot_model, trajectory, duration_s, True)
    labels: list[str] = []
    walks: list[Walk] = []
    for label, gains in gain_sets:
        vector = tuple(map(float, gains.to_vector()))
        if nominal or spec.is_nominal:
            labels.append(label)
            walks.append((vector, None))
        for j in range(trials if not spec.is_nominal else 0):
            labels.append(f"{label} #{j}")
            walks.append((vector, Perturbation.draw(spec, context.robot, context.trajectory, duration_s, trial_seed(seed, j))))
    results = run_walks(walk_spec, walks, executor, workers, label="tracking runs")
    return [Run(label, r.success, r.walked_time_s, r.signals or {}) for label, r in zip(labels, results)]


__all__ = ["FixedWalks", "Run", "collect_runs", "run_walks", "validate", "walk_spec_and_context"]
