"""A ``Study``: one study file open for writing, its optimiser brought up to date, asked and told.

``StudyCore`` is what every kind of study shares (the file, the optimiser and its replay, the
commit of a scored walk); ``Study`` walks every trial of a point at once (full fidelity), and its
sibling ``FidelityStudy`` (``tuning.fidelity_study``) walks them rung by rung. ``tuning.studies``
picks the kind.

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

import abc
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError, StudyError, WalktuneError
from walktune.execution.evaluation import EvaluationOutcome
from walktune.gains import Gains
from walktune.objectives import get_objective
from walktune.optimisers import Candidate, Optimiser, make_optimiser
from walktune.simulation.result import EpisodeResult
from walktune.storage import EvaluationRecord, LostAttempt, StudyStatus, StudyStore, TrialRecord
from walktune.storage.records import best_of
from walktune.tuning.settings import StudySettings, walktune_version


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


class StudyCore(abc.ABC):
    """One study open for writing (it holds the file's lease until ``close``): what every kind shares.

    A kind is a ``Schedulable`` (``execution.scheduler``): it implements ``can_ask``, ``load``,
    ``next_job``, ``record``, ``record_lost`` and ``drop`` over its own tickets, and commits each
    scored walk with ``commit``.
    """

    def __init__(self, store: StudyStore, settings: StudySettings, label: str = "") -> None:
        self.store = store
        self.settings = settings
        self.label = label or store.path.name
        self.optimiser = make_optimiser(settings.optimiser_settings())
        self.objective = get_objective(settings.objective)
        self.records = store.records()  # read (and checked) once
        store.check(self.records)  # every stored value, and each evaluation is its ask's point
        self.pending = replay(self.optimiser, store, self.records)  # asked, never finished (lowest id first)
        self._space = settings.search_space()
        self.done = len(self.records)
        self.best = best_of(self.records)
        self.walked = any(r.success for r in self.records)
        self.failed = False
        self.error_log: Path | None = store.path.with_suffix(store.path.suffix + ".error.log")

    # --- opening -----------------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | Path, settings: StudySettings, label: str = "") -> StudyCore:
        resolved = settings.resolved()
        store = StudyStore.create(Path(path), resolved.to_dict(), walktune_version())
        return cls.from_store(store, resolved, label)

    @classmethod
    def resume(cls, path: str | Path, requested: dict[str, Any] | None = None, label: str = "") -> StudyCore:
        """Continue a study; each ``requested`` setting must match the stored one (StudyError)."""
        store, settings = open_stored(path, requested)
        return cls.from_store(store, settings, label)

    @classmethod
    def from_store(cls, store: StudyStore, settings: StudySettings, label: str) -> StudyCore:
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

    # --- recording, shared -------------------------------------------------------------------
    def commit(self, candidate: Candidate, walk: EpisodeResult, trials: list[TrialRecord], *, worker: str,
               wall_time_s: float, started_at: float, finished_at: float) -> EvaluationRecord:
        """Score ``walk`` (the point's walk, as the worker built it or its trials combine), commit it with its
        trial rows in one transaction, then tell the optimiser."""
        score = float(self.objective(walk))
        record = EvaluationRecord.of_walk(
            walk, eval_id=candidate.id, tell_index=self.optimiser.n_told, generation=candidate.generation,
            score=score, worker=worker, wall_time_s=wall_time_s, started_at=started_at, finished_at=finished_at,
            unit_vector=candidate.unit_vector, gains=self._space.to_gains(candidate.unit_vector).to_vector(),
        )
        self.store.add_evaluation(record, trials)
        self.optimiser.tell(candidate, score)
        self.done += 1
        self.walked = self.walked or record.success
        return record

    def commit_lost(self, eval_id: int, outcome: EvaluationOutcome, attempt: int, final: bool) -> None:
        """Keep a lost attempt (worker died) as an infrastructure failure; the optimiser is not told.
        After the ``final`` one the study stops asking: its point is evaluated again on resume."""
        self.store.add_lost_attempt(LostAttempt(eval_id, attempt, outcome.worker, outcome.detail,
                                                outcome.finished_at, final))
        self.failed = self.failed or final

    def set_status(self, status: StudyStatus) -> None:
        self.store.set_status(status)

    def final_status(self, stopped: bool) -> StudyStatus:
        if self.finished:
            return StudyStatus.FINISHED
        return StudyStatus.FAILED if self.failed else StudyStatus.INTERRUPTED if stopped else StudyStatus.FAILED

    def close(self) -> None:
        self.store.close()

    # --- scheduling, per kind ----------------------------------------------------------------
    @abc.abstractmethod
    def can_ask(self) -> bool: ...

    @abc.abstractmethod
    def load(self) -> float: ...

    @abc.abstractmethod
    def next_job(self) -> tuple[Any, tuple[float, ...], Any]: ...

    @abc.abstractmethod
    def record(self, ticket: Any, outcome: EvaluationOutcome) -> Any: ...

    @abc.abstractmethod
    def record_lost(self, ticket: Any, outcome: EvaluationOutcome, attempt: int, final: bool) -> None: ...

    @abc.abstractmethod
    def drop(self, ticket: Any) -> None: ...


class Study(StudyCore):
    """A full-fidelity study: each job walks every trial of one point (its score is told at once)."""

    def __init__(self, store: StudyStore, settings: StudySettings, label: str = "") -> None:
        super().__init__(store, settings, label)
        self._rerun = list(reversed(self.pending))  # pop() takes the lowest id first
        self._gains: dict[int, Gains] = {}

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
        self._gains.pop(candidate.id)
        record = self.commit(candidate, outcome.walk, trial_records(candidate.id, outcome), worker=outcome.worker,
                             wall_time_s=outcome.wall_time_s, started_at=outcome.started_at,
                             finished_at=outcome.finished_at)
        if self.best is None or record.score > self.best.score:
            self.best = record
        return record

    def record_lost(self, candidate: Candidate, outcome: EvaluationOutcome, attempt: int, final: bool) -> None:
        """Keep a lost attempt (``commit_lost``); after the final one its point waits for a resume."""
        self.commit_lost(candidate.id, outcome, attempt, final)
        if final:
            self._gains.pop(candidate.id, None)

    def drop(self, candidate: Candidate) -> None:
        """Forget a running evaluation (asked again on resume)."""
        self._gains.pop(candidate.id, None)


def trial_records(eval_id: int, outcome: EvaluationOutcome) -> list[TrialRecord]:
    """The rows of an outcome's trials (one row for a single walk), numbered as the task's trials."""
    return [TrialRecord.of_walk(eval_id, i, t) for i, t in enumerate(outcome.walk.trial_results, start=outcome.first_trial)]


def stored_settings(store: StudyStore) -> StudySettings:
    """The settings stored in a study file, checked like new ones (StudyError if unusable)."""
    try:
        return StudySettings.from_dict(store.settings()).resolved()
    except (ConfigurationError, KeyError, TypeError, ValueError) as exc:
        raise StudyError(f"study {str(store.path)!r} has unusable settings: {exc}") from None


__all__ = ["ReplayDiverged", "Study", "StudyCore", "open_stored", "replay", "stored_settings", "trial_records"]
