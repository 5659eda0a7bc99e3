"""A ``Study``: one study file open for writing, its optimiser brought up to date, asked and told.

Create it (``Study.create``) or continue it (``Study.resume``): resume replays the stored history
into a fresh optimiser built with the same settings and seed. For each stored ask (in eval-id
order) the scores told before it are told again, in their original order, then ``ask`` must
regenerate the same point (checked); points asked but never finished come back first from
``next_candidate`` and are evaluated again under their original ids. So a resumed study ends with
exactly ``budget`` evaluations, none repeated, and - for a deterministic interleaving (generational
optimisers, or the serial executor) - the same points as an uninterrupted run. The optimiser's state
is never read from the file: a study file may come from someone else, and replay needs only data.

A study scores every outcome's walk (``EvaluationOutcome.episode``, as the worker built it) with
its own objective and stores that walk's figures as they are (``EvaluationRecord.of_walk``), so one
executor serves studies of any objective.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError, StudyError, WalktuneError
from walktune.execution.evaluation import EvaluationOutcome
from walktune.tuning.settings import StudySettings, walktune_version
from walktune.gains import Gains
from walktune.objectives import get_objective
from walktune.optimisers import Candidate, Optimiser, make_optimiser
from walktune.storage import EvaluationRecord, LostAttempt, StudyStatus, StudyStore, TrialRecord
from walktune.storage.records import best_of


class ReplayDiverged(StudyError):
    """Replaying a study's history did not regenerate one of its stored points."""


def replay(optimiser: Optimiser, store: StudyStore, records: list[EvaluationRecord] | None = None) -> list[Candidate]:
    """Bring a fresh optimiser up to the store's history (``records``: the store's, if already read);
    returns the asked-but-unfinished candidates."""
    told = [(r.eval_id, r.score) for r in (store.records() if records is None else records)]
    next_tell = 0

    def tell_next() -> None:
        nonlocal next_tell
        eval_id, score = told[next_tell]
        candidate = optimiser.pending.get(eval_id)
        if candidate is None:
            raise StudyError(f"study {str(store.path)!r} is inconsistent: evaluation {eval_id} was told before it was asked")
        optimiser.tell(candidate, score)
        next_tell += 1

    for ask in store.asks():
        while next_tell < min(ask.tells_before, len(told)):
            tell_next()
        limit = optimiser.ask_limit()
        if limit == 0:
            raise ReplayDiverged(f"cannot resume {str(store.path)!r}: its history asks evaluation {ask.eval_id} "
                                 "before the optimiser could ask it (the file was edited)")
        (candidate,) = optimiser.ask(1)
        if candidate.id != ask.eval_id or not np.allclose(candidate.unit_vector, ask.unit_vector, rtol=0, atol=1e-12):
            raise ReplayDiverged(
                f"cannot resume {str(store.path)!r}: replaying its history does not reproduce evaluation "
                f"{ask.eval_id}: the file was edited, or written with other library versions (its evaluations "
                f"stay readable: walktune report, export)"
            )
    while next_tell < len(told):
        tell_next()
    return sorted(optimiser.pending.values(), key=lambda c: c.id)


def open_stored(path: str | Path, requested: dict[str, Any] | None = None) -> tuple[StudyStore, StudySettings]:
    """A study file opened for writing and its stored settings; each ``requested`` setting must match
    the stored one (StudyError, the file closed again)."""
    store = StudyStore.open(Path(path))
    try:
        settings = stored_settings(store)
        mismatches = settings.mismatches(requested or {})
        if mismatches:
            raise StudyError(f"cannot resume {str(path)!r} with different settings: {'; '.join(mismatches)}")
        if settings.problem == "walk":  # a trajectory the file names is read now, not first in a worker
            from walktune.planning import load_trajectory

            for name in settings.trajectories:
                try:
                    load_trajectory(name)
                except WalktuneError as exc:
                    raise StudyError(f"study {str(path)!r} names an unusable trajectory: {exc}") from None
    except BaseException:
        store.close()
        raise
    return store, settings


class Study:
    """One study open for writing (it holds the file's lease until ``close``)."""

    def __init__(self, store: StudyStore, settings: StudySettings, label: str = "") -> None:
        self.store = store
        self.settings = settings
        self.label = label or store.path.name
        self.optimiser = make_optimiser(settings.optimiser_settings())
        self.objective = get_objective(settings.objective)
        records = store.records()  # read (and checked) once
        store.check(records)  # every stored value, and each evaluation is its ask's point
        self._rerun = list(reversed(replay(self.optimiser, store, records)))  # pop() takes the lowest id first
        self._space = settings.search_space()
        self._gains: dict[int, Gains] = {}
        self.done = len(records)
        self.best = best_of(records)
        self.walked = any(r.success for r in records)
        self.failed = False
        self.error_log: Path | None = store.path.with_suffix(store.path.suffix + ".error.log")

    # --- opening -----------------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | Path, settings: StudySettings, label: str = "") -> Study:
        resolved = settings.resolved()
        store = StudyStore.create(Path(path), resolved.to_dict(), walktune_version())
        return cls.from_store(store, resolved, label)

    @classmethod
    def resume(cls, path: str | Path, requested: dict[str, Any] | None = None, label: str = "") -> Study:
        """Continue a study; each ``requested`` setting must match the stored one (StudyError)."""
        store, settings = open_stored(path, requested)
        return cls.from_store(store, settings, label)

    @classmethod
    def from_store(cls, store: StudyStore, settings: StudySettings, label: str) -> Study:
        """This kind of study over an open store (closed again if the replay fails)."""
        try:
            return cls(store, settings, label)
        except (RuntimeError, ValueError) as exc:  # an edited history the optimiser refuses
            store.close()
            if isinstance(exc, StudyError):
                raise
            raise StudyError(f"cannot resume {str(store.path)!r}: replaying its history failed ({exc})") from None
        except BaseException:
            store.close()
            raise

    # --- scheduling --------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        return self.store.path

    @property
    def budget(self) -> int:
        return self.settings.budget

    @property
    def finished(self) -> bool:
        return self.done >= self.budget

    @property
    def active(self) -> bool:
        return not (self.finished or self.failed)

    def load(self) -> float:
        """How far through its budget the study is, counting running evaluations."""
        return (self.done + len(self._gains)) / self.budget

    def can_ask(self) -> bool:
        if not self.active:
            return False
        if self._rerun:
            return True
        if self.optimiser.n_asked >= self.budget:
            return False
        limit = self.optimiser.ask_limit()
        return limit is None or limit > 0

    def next_job(self) -> tuple[Candidate, tuple[float, ...], None]:
        """The next point to evaluate (a pending one first), its ask committed before it runs:
        (candidate, its 14 gain values, no perturbation)."""
        if self._rerun:
            candidate = self._rerun.pop()
        else:
            (candidate,) = self.optimiser.ask(1)
            self.store.record_asks([(candidate.id, candidate.generation, self.optimiser.n_told, candidate.unit_vector)])
        gains = self._space.to_gains(candidate.unit_vector)
        self._gains[candidate.id] = gains
        return candidate, tuple(map(float, gains.to_vector())), None

    # --- recording ---------------------------------------------------------------------------
    def record(self, candidate: Candidate, outcome: EvaluationOutcome) -> EvaluationRecord:
        """Score the walk with the study's objective, commit it, then tell the optimiser."""
        walk = outcome.walk
        score = float(self.objective(walk))
        gains = self._gains.pop(candidate.id)
        record = EvaluationRecord.of_walk(
            walk, eval_id=candidate.id, tell_index=self.optimiser.n_told, generation=candidate.generation,
            score=score, worker=outcome.worker, wall_time_s=outcome.wall_time_s, started_at=outcome.started_at,
            finished_at=outcome.finished_at, unit_vector=candidate.unit_vector, gains=gains.to_vector(),
        )
        self.store.add_evaluation(record, trial_records(candidate.id, outcome))
        self.optimiser.tell(candidate, score)
        self.done += 1
        self.walked = self.walked or record.success
        if self.best is None or score > self.best.score:
            self.best = record
        return record

    def record_lost(self, candidate: Candidate, outcome: EvaluationOutcome, attempt: int, final: bool) -> None:
        """Keep a lost attempt (worker died) as an infrastructure failure; the optimiser is not told.

        After the ``final`` one the study stops asking: its point is evaluated again on resume.
        """
        self.store.add_lost_attempt(LostAttempt(candidate.id, attempt, outcome.worker, outcome.detail,
                                                outcome.finished_at, final))
        if final:
            self.failed = True
            self._gains.pop(candidate.id, None)

    def drop(self, candidate: Candidate) -> None:
        """Forget a running evaluation (asked again on resume)."""
        self._gains.pop(candidate.id, None)

    def set_status(self, status: StudyStatus) -> None:
        self.store.set_status(status)

    def final_status(self, stopped: bool) -> StudyStatus:
        if self.finished:
            return StudyStatus.FINISHED
        return StudyStatus.FAILED if self.failed else StudyStatus.INTERRUPTED if stopped else StudyStatus.FAILED

    def close(self) -> None:
        self.store.close()


def trial_records(eval_id: int, outcome: EvaluationOutcome) -> list[TrialRecord]:
    """The rows of an outcome's trials (one row for a single walk), numbered as the task's trials."""
    return [TrialRecord.of_walk(eval_id, i, t) for i, t in enumerate(outcome.walk.trial_results, start=outcome.first_trial)]


def stored_settings(store: StudyStore) -> StudySettings:
    """The settings stored in a study file, checked like new ones (StudyError if unusable)."""
    try:
        return StudySettings.from_dict(store.settings()).resolved()
    except (ConfigurationError, KeyError, TypeError, ValueError) as exc:
        raise StudyError(f"study {str(store.path)!r} has unusable settings: {exc}") from None


__all__ = ["ReplayDiverged", "Study", "replay", "stored_settings", "trial_records"]
