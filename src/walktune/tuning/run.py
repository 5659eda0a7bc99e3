"""``run_study``: one study (created or resumed) driven over one executor by ``tuning.drive``.

See ``tuning.study`` for how a study resumes and ``tuning.drive`` / ``execution.scheduler`` for the loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from walktune.execution import check_executor, make_executor
from walktune.execution.base import Executor
from walktune.execution.scheduler import DEFAULT_MAX_ATTEMPTS
from walktune.gains import Gains
from walktune.storage import EvaluationRecord, StudyStatus, StudyStore
from walktune.tuning.settings import StudySettings
from walktune.tuning.drive import Tally, Watcher, drive
from walktune.tuning.studies import create_study, resume_study
from walktune.tuning.study import StudyCore


@dataclass(frozen=True)
class Progress:
    """Where a running study is, for progress displays."""

    done: int
    budget: int
    best: EvaluationRecord | None
    evaluations_per_s: float
    elapsed_s: float
    # the share of the study's expected walks done or running: a multi-fidelity study goes on promoting its
    # best vectors to more draws after its last evaluation, so ``done`` alone stops moving there
    work_done: float = 0.0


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
            session = drive([study], pool, _ShowProgress(study, on_progress, on_start), should_stop=should_stop,
                            poll_s=poll_s, max_attempts=max_attempts)
            return StudyResult(study.path, session.status, session.done, study.budget, study.best,
                               session.new_evaluations, session.elapsed_s, session.lost_attempts)
        finally:
            if owned:
                pool.close()
    finally:
        if study is not None:
            study.close()


class _ShowProgress(Watcher):
    """``run_study``'s callbacks: the study's settings at the start, a ``Progress`` after each evaluation."""

    def __init__(self, study: StudyCore, on_progress: Callable[[Progress], None] | None,
                 on_start: Callable[[StudySettings, int], None] | None) -> None:
        self.study, self.on_progress, self.on_start = study, on_progress, on_start

    def starting(self, done: int) -> None:
        if self.on_start is not None:
            self.on_start(self.study.settings, done)

    def recorded(self, study: StudyCore, record: EvaluationRecord, tally: Tally) -> None:
        if self.on_progress is not None:
            self.on_progress(Progress(tally.done, tally.total, study.best, tally.evaluations_per_s, tally.elapsed_s,
                                      min(study.load(), 1.0)))


__all__ = ["Progress", "StudyResult", "run_study"]
