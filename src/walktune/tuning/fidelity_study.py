"""``FidelityStudy``: a study that walks the trials of its task rung by rung (ASHA, ``--fidelity asha``).

Each job is one walk: trial j of gain vector i (``RobustTrial(j)``: the task's trial j, the same
perturbation draw for every vector, common random numbers). The rungs are ``FidelitySpec.rungs(n)``
for the task's n trials, e.g. 1, 3, 10 for K = 10 and eta = 3.

* **What the optimiser is told, and when.** A vector's first-rung score (its first ``min`` trials),
  as soon as they are walked: ask/tell flows at the optimiser's pace (a generational optimiser never
  waits for promotions), and ``evaluations`` keeps one row per asked point in tell order, which is
  what replay needs. Promotions never re-tell it (an optimiser is told each point once); they decide
  which vectors earn the full, trusted score.
* **Promotion (asynchronous successive halving, Li et al. 2020).** When a worker is free the study
  first hands out the queued trials of a decided rung, then promotes: from the highest rung down, the
  first vector of the best ``floor(n_r / eta)`` of the n_r that completed rung r (by score, then id)
  that is not yet promoted; only then does it ask the optimiser for a new vector. After the last ask it
  keeps promoting, so every rung's best 1/eta end up promoted, as synchronous halving would.
* **Best.** The best score at the highest rung any vector completed (all n trials at the end), shown
  with its rung (``best_rung``): a 1-trial score is noisy and biased up (a lucky draw), so scores of
  different rungs are never compared.
* **Budget.** ``budget`` gain vectors, as at full fidelity; they cost episodes (``fidelity_summary``):
  successive halving's ``min + sum_r (k_r+1 - k_r) / eta^(r+1)`` walks a vector (2.4 for n = 10,
  eta = 3) instead of n, plus what ASHA's early promotions add.
* **Crash safety and resume.** Each walk is committed as it finishes (a row of the ``trials`` table);
  a vector's first rung commits with its evaluation row in one transaction (the rows reference it),
  so with ``min`` > 1 the first walks of an unfinished first rung wait in memory and are walked again
  after a crash. Resume replays the optimiser as for any study, rebuilds each vector's rung from its
  stored trials (a vector with a trial of rung r was promoted to r) and queues the missing trials
  first; the promotion rule is a function of the stored rung scores, so an interrupted serial study
  resumes into the very evaluations of an uninterrupted one (``tests/test_fidelity.py``).
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import StudyError
from walktune.execution.evaluation import EvaluationOutcome, RobustTrial
from walktune.optimisers import Candidate
from walktune.simulation.result import combine_results
from walktune.simulation.result import EpisodeResult, Failure
from walktune.storage import EvaluationRecord, StudyStore, TrialRecord
from walktune.tuning.fidelity import FidelitySpec
from walktune.tuning.settings import StudySettings
from walktune.tuning.study import StudyCore, trial_records


@dataclass(frozen=True)
class EpisodeTicket:
    """One job of a multi-fidelity study: trial ``trial`` of gain vector ``candidate``."""

    candidate: Candidate
    trial: int

    @property
    def id(self) -> int:  # the scheduler names a failed job by its ticket's id
        return self.candidate.id


class FidelityStudy(StudyCore):
    """A study whose gain vectors climb the rungs of their robust trials (see the module); the sibling
    of the full-fidelity ``Study``, sharing its core (file, optimiser, replay, commit)."""

    def __init__(self, store: StudyStore, settings: StudySettings, label: str = "") -> None:
        super().__init__(store, settings, label)
        self.fidelity = FidelitySpec.parse(settings.fidelity)
        self.rungs = self.fidelity.rungs(settings.walks_per_vector)
        self._evaluations = {r.eval_id: r for r in self.records}  # what the optimiser was told
        pending = {c.id: c for c in self.pending}
        self._candidates = {a.eval_id: pending.get(a.eval_id) or _told(a.eval_id, a.generation, a.unit_vector)
                            for a in store.asks()}
        self._episodes: dict[int, dict[int, TrialRecord]] = {}  # vector -> trial -> its stored walk
        for i, trials in store.trials().items():
            for trial in trials:
                if i not in self._candidates or trial.trial >= self.rungs[-1]:
                    raise StudyError(f"study {str(store.path)!r} is inconsistent: trial {trial.trial} of evaluation "
                                     f"{i} was never asked for")
                self._episodes.setdefault(i, {})[trial.trial] = trial
        self._first_rung: dict[int, dict[int, EvaluationOutcome]] = {}  # walked, stored with the evaluation
        self._level: dict[int, int] = {}  # the rung each vector is promoted to (its trials are asked)
        self._scores: list[dict[int, float]] = [{} for _ in self.rungs]  # rung -> vector -> score
        self._queue: deque[tuple[int, int]] = deque()
        self._running: set[tuple[int, int]] = set()
        for i in self._candidates:
            trials = self._episodes.get(i, {})
            position = {j: m for m, j in enumerate(self._order(i))}
            level = next(r for r, k in enumerate(self.rungs) if max(map(position.get, trials), default=-1) < k)
            self._level[i] = level
            if (i in self._evaluations) != (self._completed(i) >= 0):
                raise StudyError(f"study {str(store.path)!r} is inconsistent: evaluation {i}'s first-rung trials "
                                 "and its told score disagree")
            for r in range(self._completed(i) + 1):
                self._scores[r][i] = self._score(i, r)
            self._queue.extend((i, j) for j in self._rung_trials(i, level) if j not in trials)  # pending ones too
        self._update_best()

    # --- the rungs -----------------------------------------------------------------------------
    def _order(self, i: int) -> tuple[int, ...]:
        """The order in which vector ``i`` walks the trials (``FidelitySpec.order``: by its generation)."""
        return self.fidelity.order(self.rungs[-1], self._candidates[i].generation)

    def _rung_trials(self, i: int, r: int) -> list[int]:
        """The trials of vector ``i``'s rung ``r``, ascending (the first ``rungs[r]`` of its order)."""
        return sorted(self._order(i)[: self.rungs[r]])

    def _completed(self, i: int) -> int:
        """The highest rung whose trials vector ``i`` has all walked (-1: none)."""
        trials = self._episodes.get(i, {})
        return max((r for r in range(len(self.rungs)) if all(j in trials for j in self._rung_trials(i, r))),
                   default=-1)

    def _combined(self, i: int, r: int) -> EpisodeResult:
        """Vector ``i``'s mean walk over the trials of its rung ``r`` (as stored)."""
        return combine_results([self._episodes[i][j].walk() for j in self._rung_trials(i, r)])

    def _score(self, i: int, r: int) -> float:
        return float(self.objective(self._combined(i, r)))

    def _promotion(self) -> int | None:
        """The vector ASHA promotes next, or None (highest rung first; the best 1/eta of each rung). With ``end=1``
        none before the last ask, then the lowest rung's first, once its vectors have all been walked (synchronous
        halving: each rung's best 1/eta of all its vectors)."""
        if not self.fidelity.end:
            return next((i for r in range(len(self.rungs) - 2, -1, -1) if (i := self._unpromoted_best(r)) is not None),
                        None)
        if self.optimiser.n_asked < self.budget:
            return None
        for r in range(len(self.rungs) - 1):
            if any(level == r and i not in self._scores[r] for i, level in self._level.items()):
                return None  # rung r is still being walked: its best are not known yet
            if (i := self._unpromoted_best(r)) is not None:
                return i
        return None

    def _unpromoted_best(self, r: int) -> int | None:
        """The first of rung ``r``'s best 1/eta (by score, then id) that is not yet promoted above it."""
        scores = self._scores[r]
        top = sorted(scores, key=lambda i: (-scores[i], i))[: len(scores) // self.fidelity.eta]
        return next((i for i in top if self._level[i] == r), None)

    def _update_best(self) -> None:
        reached = [r for r, scores in enumerate(self._scores) if scores]
        if not reached:
            self.best, self.best_rung = None, -1
            return
        r = reached[-1]
        scores = self._scores[r]
        i = max(scores, key=lambda i: (scores[i], -self._evaluations[i].tell_index))
        self.best, self.best_rung = self._at_rung(i, r), r

    def _at_rung(self, i: int, r: int) -> EvaluationRecord:
        """Vector ``i``'s evaluation at rung ``r``: its told (first-rung) row with the walk fields and
        score of its first ``rungs[r]`` trials (distance, worker and times stay the first rung's)."""
        told = self._evaluations[i]
        if r == 0:
            return told
        episode = self._combined(i, r)
        return told.with_walk(episode, float(self.objective(episode)))

    # --- scheduling ----------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        return (self.done >= self.budget and not self._queue and not self._running
                and self._promotion() is None)

    @property
    def episodes(self) -> int:
        return sum(len(t) for t in self._episodes.values())

    def load(self) -> float:
        """Episodes done or running over what ``budget`` vectors cost under successive halving."""
        steps = np.diff((0, *self.rungs))
        expected = self.budget * float(sum(s / self.fidelity.eta**r for r, s in enumerate(steps)))
        return (self.episodes + len(self._running)) / expected

    def _can_ask_new(self) -> bool:
        limit = self.optimiser.ask_limit()
        return self.optimiser.n_asked < self.budget and (limit is None or limit > 0)

    def can_ask(self) -> bool:
        return self.active and bool(self._queue or self._promotion() is not None or self._can_ask_new())

    def next_job(self) -> tuple[EpisodeTicket, tuple[float, ...], RobustTrial]:
        if not self._queue:
            i = self._promotion()
            if i is None:
                (candidate,) = self.optimiser.ask(1)
                self.store.record_asks([(candidate.id, candidate.generation, self.optimiser.n_told,
                                         candidate.unit_vector)])
                i, self._candidates[candidate.id], self._level[candidate.id] = candidate.id, candidate, 0
                first = 0
            else:
                first = self.rungs[self._level[i]]
                self._level[i] += 1
            self._queue.extend((i, j) for j in self._order(i)[first: self.rungs[self._level[i]]])
        i, j = self._queue.popleft()
        self._running.add((i, j))
        candidate = self._candidates[i]
        gains = self._space.to_gains(candidate.unit_vector)
        return EpisodeTicket(candidate, j), tuple(map(float, gains.to_vector())), RobustTrial(j)

    # --- recording -----------------------------------------------------------------------------
    def record(self, ticket: EpisodeTicket, outcome: EvaluationOutcome) -> TrialRecord:
        """Commit the episode; the first rung's commit with the vector's evaluation, told to the optimiser."""
        i, j = ticket.candidate.id, ticket.trial
        self._running.discard((i, j))
        (trial,) = trial_records(i, outcome)
        trial = dataclasses.replace(trial, trial=j)
        self._episodes.setdefault(i, {})[j] = trial
        if i in self._evaluations:
            self.store.add_trials([trial])
        else:
            self._first_rung.setdefault(i, {})[j] = outcome
            if self._completed(i) == 0:
                self._tell(ticket.candidate)
        completed = self._completed(i)
        if completed == self._level[i] and i not in self._scores[completed]:
            self._scores[completed][i] = self._score(i, completed)
            self._update_best()
        return trial

    def _tell(self, candidate: Candidate) -> None:
        """The vector's first rung is walked: commit its evaluation and trials at once, tell the optimiser."""
        i = candidate.id
        outcomes = self._first_rung.pop(i)
        first = self._rung_trials(i, 0)
        episode = combine_results([outcomes[j].walk for j in first])
        self._evaluations[i] = self.commit(
            candidate, episode, [self._episodes[i][j] for j in first], worker=outcomes[first[0]].worker,
            wall_time_s=sum(o.wall_time_s for o in outcomes.values()),
            started_at=min(o.started_at for o in outcomes.values()),
            finished_at=max(o.finished_at for o in outcomes.values()))

    def record_lost(self, ticket: EpisodeTicket, outcome: EvaluationOutcome, attempt: int, final: bool) -> None:
        self.commit_lost(ticket.id, outcome, attempt, final)
        if final:
            self._running.discard((ticket.id, ticket.trial))

    def drop(self, ticket: EpisodeTicket) -> None:
        """Put a running episode back first in line (walked again if the study goes on, or on resume)."""
        if (ticket.id, ticket.trial) in self._running:
            self._running.discard((ticket.id, ticket.trial))
            self._queue.appendleft((ticket.id, ticket.trial))


def _told(eval_id: int, generation: int, unit_vector: Any) -> Candidate:
    """A stored vector already told to the optimiser: only its point is needed (for its later trials)."""
    u = np.asarray(unit_vector, dtype=float)
    u.setflags(write=False)
    return Candidate(eval_id, u, generation)


def k_trial_lower_bound(trials: Sequence[TrialRecord], k: int) -> EpisodeResult:
    """A vector's mean walk over all ``k`` trials from what it walked, the trials it did not walk (it
    stopped at a lower rung) counted as falls at 0 s: a lower bound of its K-trial walk under every
    objective, exact for a vector that walked all ``k``; comparable across rungs and with full fidelity."""
    walked = [t.walk() for t in sorted(trials, key=lambda t: t.trial)]
    missing = EpisodeResult(success=False, walked_time_s=0.0, duration_s=walked[0].duration_s, failure=Failure.NOT_WALKED,
                            distance_m=0.0, mean_torque_norm_nm=0.0, wall_time_s=0.0,
                            failure_detail="not walked (stopped at a lower rung)")
    return combine_results(walked + [missing] * max(k - len(walked), 0))


@dataclass(frozen=True)
class FidelitySummary:
    """What a multi-fidelity study spent: vectors per rung and episodes, against full fidelity."""

    rungs: tuple[int, ...]
    vectors_per_rung: tuple[int, ...]
    episodes: int
    full_fidelity_episodes: int  # what the same vectors cost at full fidelity (K each)

    def line(self) -> str:
        per = ", ".join(f"{n} on {k}" for n, k in zip(self.vectors_per_rung, self.rungs))
        return (f"multi-fidelity: {self.episodes} episodes, {self.episodes / max(1, self.full_fidelity_episodes):.0%} "
                f"of the {self.full_fidelity_episodes} of full fidelity; vectors per rung (trials): {per}")


def fidelity_summary(path: str | Path) -> FidelitySummary | None:
    """The study's rung counts and episodes (None for a full-fidelity study); opens it read-only."""
    from walktune.tuning.study import stored_settings

    with StudyStore.open(path, readonly=True) as store:
        settings = stored_settings(store)
        if FidelitySpec.parse(settings.fidelity).is_full:
            return None
        rungs = FidelitySpec.parse(settings.fidelity).rungs(settings.walks_per_vector)
        walked = {i: {t.trial for t in trials} for i, trials in store.trials().items()}
        n_asked = len(store.asks())
    counts = tuple(sum(len(s) >= k for s in walked.values()) for k in rungs)  # a rung is a prefix of the order
    return FidelitySummary(rungs, counts, sum(map(len, walked.values())), n_asked * rungs[-1])


def best_walk_count(path: str | Path, record: EvaluationRecord) -> int:
    """How many walks the stored ``record``'s score is the mean of: all of a vector's draws in a full-fidelity
    study, the highest rung the vector completed in a multi-fidelity one (a rung is a prefix of its order)."""
    from walktune.tuning.study import stored_settings

    with StudyStore.open(path, readonly=True) as store:
        settings = stored_settings(store)
        spec = FidelitySpec.parse(settings.fidelity)
        if spec.is_full:
            return settings.walks_per_vector
        walked = len(store.trials().get(record.eval_id, ()))
    return max((k for k in spec.rungs(settings.walks_per_vector) if k <= walked), default=1)


__all__ = ["EpisodeTicket", "FidelityStudy", "FidelitySummary", "best_walk_count", "fidelity_summary",
           "k_trial_lower_bound"]
