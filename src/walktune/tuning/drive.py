"""The one driver of ``tune`` and ``campaign``: open studies run over one executor for one session.

``run_study`` drives one study, ``run_campaign`` every study of a campaign; both hand their open
studies to ``drive``, which counts where they start, starts the workers only if work is left, runs the
one ``execution.scheduler`` loop, and gives the session's verdict. What differs between the two is
what they show and keep on the way (a progress record, the campaign's session in its manifest); that
is a ``Watcher``. The rest - resume (each study's own replay), leases (held by whoever opened the
studies), the exact budget (the scheduler asks no more than each study's budget) - is not here.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from walktune.execution.base import Executor
from walktune.execution.scheduler import DEFAULT_MAX_ATTEMPTS, Scheduler
from walktune.storage import EvaluationRecord, StudyStatus
from walktune.tuning.study import StudyCore


@dataclass(frozen=True)
class Tally:
    """Where a session stands after one recorded evaluation (what progress displays read)."""

    done: int
    total: int
    new_evaluations: int
    elapsed_s: float  # since the workers were up: the rate leaves out replay and worker start-up

    @property
    def evaluations_per_s(self) -> float:
        return self.new_evaluations / self.elapsed_s if self.elapsed_s > 0 else 0.0


@dataclass(frozen=True)
class Session:
    """What one session of ``drive`` did."""

    status: StudyStatus
    stopped: bool
    done: int
    total: int
    new_evaluations: int
    elapsed_s: float
    lost_attempts: int


class Watcher:
    """What a caller shows and keeps while ``drive`` runs; every hook does nothing by default."""

    def starting(self, done: int) -> None:
        """Before the workers start (``done``: evaluations already stored)."""

    def running(self, pool: Executor, done: int, total: int) -> None:
        """After the workers started (not started when nothing is left: ``done == total``)."""

    def recorded(self, study: StudyCore, record: EvaluationRecord, tally: Tally) -> None:
        """After each recorded evaluation."""

    def aborted(self, done: int) -> None:
        """The loop raised (the exception goes on to the caller after this)."""

    def ended(self, status: StudyStatus, done: int) -> None:
        """The loop ended; ``status`` is the session's verdict."""


def verdict(studies: Sequence[StudyCore], stopped: bool) -> StudyStatus:
    """Finished if every study is; interrupted (resumable) if stopped while a study could still go on;
    else failed (a study lost its point's worker too often, or the loop ended with work left)."""
    if all(s.finished for s in studies):
        return StudyStatus.FINISHED
    if stopped and any(not (s.finished or s.failed) for s in studies):
        return StudyStatus.INTERRUPTED
    return StudyStatus.FAILED


def drive(
    studies: Sequence[StudyCore], pool: Executor, watcher: Watcher | None = None, *,
    should_stop: Callable[[], bool] = lambda: False, poll_s: float = 0.25, max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Session:
    """Run open ``studies`` over ``pool`` until every one is finished or failed, or ``should_stop()``."""
    watcher = watcher or Watcher()
    started = time.perf_counter()
    total = sum(s.budget for s in studies)
    done_at_start = _done(studies)
    lost_at_start = _lost(studies)
    watcher.starting(done_at_start)
    if done_at_start < total:
        pool.start()
    watcher.running(pool, done_at_start, total)
    loop_started = time.perf_counter()

    def recorded(study: StudyCore, record: EvaluationRecord) -> None:
        done = _done(studies)
        watcher.recorded(study, record, Tally(done, total, done - done_at_start, time.perf_counter() - loop_started))

    scheduler = Scheduler(pool, studies, on_record=recorded, should_stop=should_stop, poll_s=poll_s,
                          max_attempts=max_attempts)
    try:
        stopped = scheduler.run()
    except BaseException:
        watcher.aborted(_done(studies))
        raise
    status, done = verdict(studies, stopped), _done(studies)
    watcher.ended(status, done)
    return Session(status, stopped, done, total, done - done_at_start, time.perf_counter() - started,
                   _lost(studies) - lost_at_start)


def _done(studies: Sequence[StudyCore]) -> int:
    return sum(s.done for s in studies)


def _lost(studies: Sequence[StudyCore]) -> int:
    return sum(len(s.store.lost_attempts()) for s in studies)


__all__ = ["Session", "Tally", "Watcher", "drive", "verdict"]
