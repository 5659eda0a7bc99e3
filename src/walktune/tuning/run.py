"""``run_study``: one study (created or resumed) driven by the scheduler over one executor.

See ``tuning.study`` for how a study resumes and ``execution.scheduler`` for the loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from walktune.errors import ConfigurationError
from walktune.execution import EXECUTORS, make_executor
from walktune.execution.base import Executor
from walktune.execution.scheduler import DEFAULT_MAX_ATTEMPTS, Scheduler
from walktune.tuning.settings import (
    DEFAULT_ALGORITHM,
    DEFAULT_BUDGET,
    DEFAULT_OBJECTIVE,
    StudySettings,
    walktune_version,
)
from walktune.gains import Gains
from walktune.storage import EvaluationRecord, StudyStatus, StudyStore
from walktune.tuning.studies import create_study, resume_study
from walktune.tuning.study import ReplayDiverged, StudyCore, replay


@dataclass(frozen=True)
class Progress:
    """Where a running study is, for progress displays."""

    done: int
    budget: int
    best: EvaluationRecord | None
    evaluations_per_s: float
    elapsed_s: float


@dataclass(frozen=True)
class StudyResult:
    path: Path
    status: StudyStatus
    done: int
    budget: int
    best: EvaluationRecord | None
    new_evaluations: int
    elapsed_s: float
    lost_attempts: int = 0

    @property
    def best_gains(self) -> Gains | None:
        return None if self.best is None else Gains.from_vector(self.best.gains, "wide")  # within its study's box


def check_executor(executor: str | Executor, workers: int | None) -> None:
    if isinstance(executor, str) and executor not in EXECUTORS:
        raise ConfigurationError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise ConfigurationError(f"workers must be >= 1, got {workers}")


def run_study(
    path: str | Path,
    settings: StudySettings | None = None,
    *,
    resume: bool = False,
    requested: dict[str, Any] | None = None,
    executor: str | Executor = "process",
    workers: int | None = None,
    address: str | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    on_start: Callable[[StudySettings, int], None] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    poll_s: float = 0.25,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> StudyResult:
    """Run (or continue) a study until its budget is spent or ``should_stop()`` turns true.

    Args:
        path: the study's SQLite file.
        settings: the new study's settings (ignored on resume, see ``requested``).
        resume: continue an existing study instead of creating one.
        requested: on resume, settings the caller asked for explicitly; must match the study.
        executor: an executor name (``process``, ``serial``, ``ray``) or an executor instance.
        workers, address: passed to the executor (``None``: all cores / a local Ray).
        on_progress: called after each finished evaluation.
        on_start: called once with the study's settings and the number of evaluations already done.
        should_stop: polled every ``poll_s`` seconds; True ends the run as "interrupted", keeping
            every finished evaluation (running ones are dropped and re-asked on resume).
        max_attempts: evaluations of a point whose worker died, in all (see ``execution.scheduler``).
    """
    check_executor(executor, workers)
    path = Path(path)
    if resume:
        study = resume_study(path, requested)
        resolved = study.settings
    else:
        resolved = (settings or StudySettings()).resolved()
        study = None
    owned = not isinstance(executor, Executor)
    try:
        pool = make_executor(executor, resolved.evaluation_spec(), workers, address) if owned else executor
        try:
            if study is None:
                StudyStore.check_new(path)  # before the workers load a robot (1.9 s and 470 MB for nothing)
                pool.start()  # a setup error (robot, model, trajectory) comes before the file exists
                study = create_study(path, resolved)
            return _drive(study, pool, on_progress, on_start, should_stop, poll_s, max_attempts)
        finally:
            if owned:
                pool.close()
    finally:
        if study is not None:
            study.close()


def _drive(
    study: StudyCore, pool: Executor, on_progress: Callable[[Progress], None] | None,
    on_start: Callable[[StudySettings, int], None] | None, should_stop: Callable[[], bool], poll_s: float,
    max_attempts: int,
) -> StudyResult:
    started = time.perf_counter()
    done_at_start = study.done
    lost_at_start = len(study.store.lost_attempts())
    if on_start is not None:
        on_start(study.settings, study.done)
    if not study.finished:
        pool.start()
    loop_started = time.perf_counter()  # the rate leaves out replay and worker start-up

    def report(study: StudyCore, record: EvaluationRecord) -> None:
        if on_progress is not None:
            elapsed = time.perf_counter() - loop_started
            rate = (study.done - done_at_start) / elapsed if elapsed > 0 else 0.0
            on_progress(Progress(study.done, study.budget, study.best, rate, elapsed))

    stopped = Scheduler(pool, [study], on_record=report, should_stop=should_stop, poll_s=poll_s,
                        max_attempts=max_attempts).run()
    status = study.final_status(stopped)
    lost = len(study.store.lost_attempts()) - lost_at_start
    return StudyResult(study.path, status, study.done, study.budget, study.best, study.done - done_at_start,
                       time.perf_counter() - started, lost)


__all__ = [
    "DEFAULT_ALGORITHM", "DEFAULT_BUDGET", "DEFAULT_OBJECTIVE", "Progress", "ReplayDiverged", "StudyResult",
    "StudySettings", "check_executor", "replay", "run_study", "walktune_version",
]
