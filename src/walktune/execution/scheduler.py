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

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from walktune.errors import StudyError
from walktune.execution.base import Executor, Job
from walktune.execution.evaluation import EvaluationOutcome
from walktune.execution.study import Study
from walktune.gains import Gains
from walktune.optimisers import Candidate
from walktune.storage import EvaluationRecord, StudyStatus

DEFAULT_MAX_ATTEMPTS = 3


@dataclass(frozen=True)
class _Running:
    study: Study
    candidate: Candidate
    gains: Gains
    attempt: int


class EvaluationRaised(StudyError):
    """An evaluation raised an unexpected exception (its traceback is in the study's error log)."""


class Scheduler:
    """Runs ``studies`` over a started ``executor`` until each is finished or failed, or a stop.

    Args:
        on_record: called after each committed evaluation, with its study.
        should_stop: polled every ``poll_s`` s; True ends the run (finished evaluations are kept,
            running ones are asked again on resume).
        max_attempts: evaluations of a point whose worker died, in all, before its study fails.
    """

    def __init__(
        self, executor: Executor, studies: Sequence[Study], *,
        on_record: Callable[[Study, EvaluationRecord], None] | None = None,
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
            self._close_all(stopped=True)
            raise
        except BaseException:
            self._close_all(stopped=False)
            raise
        self._close_all(stopped=stopped)
        return stopped

    def _close_all(self, stopped: bool) -> None:
        for running in self._running.values():
            running.study.drop(running.candidate)
        self._running.clear()
        for study in self.studies:
            study.set_status(study.final_status(stopped))

    def _fill(self) -> None:
        capacity = max(1, self.executor.n_workers)
        while self.executor.n_pending < capacity:
            suppliers = [s for s in self.studies if s.can_ask()]
            if not suppliers:
                return
            study = min(suppliers, key=lambda s: (s.load(), self.studies.index(s)))
            candidate, gains = study.next_candidate()
            self._submit(_Running(study, candidate, gains, 1))

    def _submit(self, running: _Running) -> None:
        self._running[self._next_job] = running
        self.executor.submit([Job(self._next_job, tuple(map(float, running.gains.to_vector())))])
        self._next_job += 1

    def _handle(self, outcome: EvaluationOutcome) -> None:
        running = self._running.pop(outcome.eval_id)
        study = running.study
        if outcome.error is not None:
            raise _raised(study, running.candidate.id, outcome)
        if outcome.is_lost:
            final = running.attempt >= self.max_attempts
            study.record_lost(running.candidate, outcome, running.attempt, final)
            if not final and study.active:
                self._submit(_Running(study, running.candidate, running.gains, running.attempt + 1))
            return
        if not study.active:  # its study failed meanwhile: asked again on resume
            study.drop(running.candidate)
            return
        record = study.record(running.candidate, outcome)
        if self.on_record is not None:
            self.on_record(study, record)


def _raised(study: Study, eval_id: int, outcome: EvaluationOutcome) -> EvaluationRaised:
    log = study.path.with_suffix(study.path.suffix + ".error.log")
    log.write_text(f"evaluation {eval_id} in worker {outcome.worker}:\n{outcome.error}")
    last = (outcome.error or "").strip().splitlines()[-1:] or ["unknown error"]
    return EvaluationRaised(
        f"evaluation {eval_id} of {study.label} raised {last[0]} (traceback in {log}); the finished evaluations "
        f"are saved: fix the cause and resume"
    )


__all__ = ["DEFAULT_MAX_ATTEMPTS", "EvaluationRaised", "Scheduler"]
