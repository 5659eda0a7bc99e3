"""The one study loop: drive any number of studies over one executor, asynchronously.

Whenever a worker is free, the study least far through its budget (evaluations done or running /
budget) that can be asked a point supplies the next job, so a generational study waiting for the
last members of its generation never idles a core while others have work. ``tune`` drives one
study, ``campaign`` many; both record exactly what this loop records.

Lost work is retried: an evaluation whose worker process or Ray actor died is submitted again, up
to ``max_attempts`` in all; each loss is stored as an infrastructure failure (never told to the
optimiser as a fall). After the last allowed attempt its study stops asking (status ``failed``, the
other studies go on); on resume the point is evaluated again under its id, so the study still ends
with exactly its budget and no repeated point.
"""

from __future__ import annotations

import os
import sqlite3
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from walktune.errors import StudyError, WalktuneError
from walktune.execution.base import Executor, WorkersLost
from walktune.execution.evaluation import EvaluationOutcome, Job
from walktune.files import write_file
from walktune.storage import StudyStatus

DEFAULT_MAX_ATTEMPTS = 3


class Schedulable(Protocol):
    """What the scheduler drives: a ``Study``, or a fixed list of walks (``validation``).

    ``next_job()`` gives (ticket, gain values, perturbation or None); the ticket comes back in
    ``record``, ``record_lost`` and ``drop``.
    """

    label: str
    error_log: Path | None

    @property
    def active(self) -> bool: ...
    @property
    def finished(self) -> bool: ...
    def can_ask(self) -> bool: ...
    def load(self) -> float: ...
    def next_job(self) -> tuple[Any, tuple[float, ...], Any]: ...
    def record(self, ticket: Any, outcome: EvaluationOutcome) -> Any: ...
    def record_lost(self, ticket: Any, outcome: EvaluationOutcome, attempt: int, final: bool) -> None: ...
    def drop(self, ticket: Any) -> None: ...
    def set_status(self, status: StudyStatus) -> None: ...
    def final_status(self, stopped: bool) -> StudyStatus: ...


@dataclass(frozen=True)
class _Running:
    study: Schedulable
    ticket: Any
    gains: tuple[float, ...]
    perturbation: Any
    attempt: int


class EvaluationRaised(StudyError):
    """An evaluation raised an unexpected exception (its traceback is in the study's error log)."""


class Scheduler:
    """Runs ``studies`` over a started ``executor`` until each is finished or failed, or a stop.

    Args:
        on_record: called after each recorded evaluation, with its study and what it recorded.
        should_stop: polled every ``poll_s`` s; True ends the run (finished evaluations are kept,
            running ones are asked again on resume).
        max_attempts: evaluations of a point whose worker died, in all, before its study fails.
    """

    def __init__(
        self, executor: Executor, studies: Sequence[Schedulable], *,
        on_record: Callable[[Any, Any], None] | None = None,
        should_stop: Callable[[], bool] = lambda: False,
        poll_s: float = 0.25, max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    ) -> None:
        self.executor = executor
        self.studies = list(studies)
        self.on_record = on_record
        self.should_stop = should_stop
        self.poll_s = poll_s
        self.max_attempts = max_attempts
        self._running: dict[int, _Running] = {}  # job id -> what runs
        self._next_job = 0

    def run(self) -> bool:
        """Drive the studies; True if it ended by ``should_stop``. Every study gets its status."""
        stopped = False
        for study in self.studies:
            study.set_status(StudyStatus.FINISHED if study.finished else StudyStatus.RUNNING)
        try:
            while any(s.active for s in self.studies):
                if self.should_stop():
                    stopped = True
                    break
                self._fill()
                if self.executor.n_pending == 0:
                    stuck = ", ".join(s.label for s in self.studies if s.active)
                    raise RuntimeError(f"nothing to evaluate while studies {stuck} have evaluations left")
                for outcome in self.executor.wait(timeout=self.poll_s):
                    self._handle(outcome)
        except KeyboardInterrupt:
            self._close_all(stopped=True, best_effort=True)
            raise
        except BaseException as exc:  # a full disk or lost workers end the run as interrupted (resumable), not failed
            self._close_all(stopped=isinstance(exc, (OSError, sqlite3.OperationalError, WorkersLost)), best_effort=True)
            raise
        self._close_all(stopped=stopped)
        return stopped

    def _close_all(self, stopped: bool, best_effort: bool = False) -> None:
        for running in self._running.values():
            running.study.drop(running.ticket)
        self._running.clear()
        for study in self.studies:
            try:
                study.set_status(study.final_status(stopped))
            except (OSError, sqlite3.Error):  # the disk is full: readers see the writer gone, so interrupted
                if not best_effort:
                    raise

    def _fill(self) -> None:
        capacity = max(1, self.executor.n_workers)
        while self.executor.n_pending < capacity:
            suppliers = [s for s in self.studies if s.can_ask()]
            if not suppliers:
                return
            study = min(suppliers, key=lambda s: (s.load(), self.studies.index(s)))
            ticket, gains, perturbation = study.next_job()
            self._submit(_Running(study, ticket, gains, perturbation, 1))

    def _submit(self, running: _Running) -> None:
        self._running[self._next_job] = running
        self.executor.submit([Job(self._next_job, running.gains, running.perturbation)])
        self._next_job += 1

    def _handle(self, outcome: EvaluationOutcome) -> None:
        running = self._running.pop(outcome.eval_id)
        study = running.study
        if outcome.error is not None:
            raise _raised(study, running.ticket, outcome)
        if outcome.is_lost:
            final = running.attempt >= self.max_attempts
            study.record_lost(running.ticket, outcome, running.attempt, final)
            if not final and study.active:
                self._submit(_Running(study, running.ticket, running.gains, running.perturbation, running.attempt + 1))
            return
        if not study.active:  # its study failed meanwhile: asked again on resume
            study.drop(running.ticket)
            return
        record = study.record(running.ticket, outcome)
        if self.on_record is not None:
            self.on_record(study, record)


def _raised(study: Schedulable, ticket: Any, outcome: EvaluationOutcome) -> EvaluationRaised:
    last = (outcome.error or "").strip().splitlines()[-1:] or ["unknown error"]
    what = f"evaluation {getattr(ticket, 'id', ticket)} of {study.label}"  # a Candidate's id, or a walk's index
    log = study.error_log or Path(tempfile.gettempdir()) / f"walktune-{os.getpid()}.error.log"
    try:  # next to the study, through no link (files.write_file); /tmp is shared with every user
        write_file(log, f"{what}, worker {outcome.worker}:\n{outcome.error}")
    except WalktuneError:
        log = Path("(not written)")
    saved = "; the finished evaluations are saved: fix the cause and resume" if study.error_log else ""
    return EvaluationRaised(f"{what} raised {last[0]} (traceback in {log}){saved}")


__all__ = ["DEFAULT_MAX_ATTEMPTS", "EvaluationRaised", "Schedulable", "Scheduler"]
