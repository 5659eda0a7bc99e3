"""One study reduced to what a report shows, read in chunks (``storage.scan``): memory bounded by
the chunk and the per-evaluation scalars of one study, never by the folder.

``read_study`` checks every row exactly as the whole-file readers do, then keeps a ``StudyData``:
the best score, best share of trials walked and CPU-seconds after n evaluations at a bounded set
of evaluations (``Curve``: every evaluation of a study of up to ``CURVE_POINTS``, else that many
evenly spaced plus every evaluation where a curve changes, so the step curves, their medians and
the first evaluation reaching a target are exact), the best row, the first full walk and the sums
the tables need. The full walks go to a ``WalkColumns`` when one is given.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from walktune.errors import StudyError
from walktune.gains import GAIN_NAMES
from walktune.reports.walks import WalkColumns
from walktune.storage.records import EVALUATION_COLUMNS, EvaluationRecord, TrialRecord
from walktune.storage.scan import CHUNK_ROWS, scan_study
from walktune.storage.study_store import StudyStore

CURVE_POINTS = 2_000  # evenly spaced evaluations a curve keeps (besides its change points) past this many


@dataclass(frozen=True)
class Curve:
    """A run's step curves at kept evaluations: ``index`` (0-based, completion order) ascending from 0
    to the last, holding every evaluation where ``best_score`` or ``best_share`` changes."""

    index: np.ndarray
    best_score: np.ndarray  # best score after index + 1 evaluations
    best_share: np.ndarray  # best share of the task's trials walked
    cpu_s: np.ndarray  # the evaluations' summed wall times (each on one core)

    @property
    def x(self) -> np.ndarray:
        """Evaluations finished (1-based)."""
        return self.index + 1

    def position(self, evaluations: int) -> int:
        """Where the curve holds the value after ``evaluations`` (1-based) evaluations."""
        return int(np.searchsorted(self.index, evaluations - 1, side="right")) - 1

    def sample(self, values: np.ndarray, index: np.ndarray, past_end: float | None = None) -> np.ndarray:
        """The step curve ``values`` (one of this curve's) at evaluations ``index`` (0-based); past the
        last: ``past_end``, or the last value when None."""
        at = values[np.clip(np.searchsorted(self.index, index, side="right") - 1, 0, None)]
        if past_end is not None:
            at = np.where(index > self.index[-1], past_end, at)
        return at


@dataclass
class StudyData:
    """One study's settings and the summary of its finished evaluations (completion order)."""

    path: Path
    algorithm: str
    objective: str
    run: int
    seed: int
    budget: int
    popsize: int
    duration_s: float
    lower: np.ndarray
    upper: np.ndarray
    status: str
    n_done: int
    curve: Curve
    best_score: float
    best_row: dict[str, Any] | None  # the first evaluation that reached the best score (the store's ``best()`` rule)
    first_walk: int | None  # evaluations finished when the first full walk finished (1-based), or None
    full_walks: int
    mean_eval_wall_time_s: float
    wall_time_sum_s: float  # of every evaluation
    full_walk_wall_time_sum_s: float  # of the full walks
    cpu_s_first_walk: float | None  # CPU-seconds spent when the first full walk finished
    task: str = ""  # the name of the study's task ("" for a study made without --task)
    verdict: Any = None  # the held-out verdict (validation.verdict.Verdict) stored at the end of its run, or None

    @property
    def complete(self) -> bool:
        return self.n_done >= self.budget

    @cached_property
    def evaluations(self) -> pd.DataFrame:
        """Every finished evaluation with its ``trial_share`` (and, multi-fidelity, its K-trial score and
        success), in completion order: the file read again, whole, for a look at one study. A report
        never reads this: it is what streaming avoids."""
        return read_study(self.path, self.run, keep_rows=True)[1]

    def best_gains_normalised(self) -> np.ndarray | None:
        """The best gain set, normalised to the study's bounds: 0 = lower, 1 = upper bound."""
        row = self.best_row
        if row is None:
            return None
        values = np.array([row[name] for name in GAIN_NAMES], dtype=float)
        return (values - self.lower) / (self.upper - self.lower)

    @property
    def label(self) -> str:
        return f"{self.algorithm}-{self.objective}-run{self.run:02d}"


class _Rows:
    """The per-evaluation scalars of one study, chunk by chunk (tell order)."""

    def __init__(self, keep_rows: bool) -> None:
        self.parts: list[tuple[np.ndarray, ...]] = []
        self.rows: list[tuple[Any, ...]] | None = [] if keep_rows else None

    def add(self, records: list[EvaluationRecord]) -> None:
        n = len(records)
        self.parts.append((np.fromiter((r.eval_id for r in records), dtype=np.int64, count=n),
                           np.fromiter((r.score for r in records), dtype=float, count=n),
                           np.fromiter((r.success for r in records), dtype=bool, count=n),
                           np.fromiter((r.wall_time_s for r in records), dtype=float, count=n)))
        if self.rows is not None:
            self.rows.extend(r.row() for r in records)

    def arrays(self) -> tuple[np.ndarray, ...]:
        if not self.parts:
            return (np.empty(0, np.int64), np.empty(0), np.empty(0, bool), np.empty(0))
        return tuple(np.concatenate(column) for column in zip(*self.parts))


class _Trials:
    """Per evaluation with trials (eval-id order): trials walked, trials stored and, for a
    multi-fidelity study, its K-trial lower-bound score and success (``fidelity_study.k_trial_lower_bound``)."""

    def __init__(self, settings: Any) -> None:
        self.ids: list[int] = []
        self.wins: list[int] = []
        self.counts: list[int] = []
        self.scores: list[float] = []
        self.successes: list[bool] = []
        self.rescore = None
        if settings is not None and settings.fidelity != "full":
            from walktune.objectives import get_objective
            from walktune.tuning.fidelity_study import k_trial_lower_bound

            score, k = get_objective(settings.objective), settings.walks_per_vector
            self.rescore = lambda trials: (lambda walk: (float(score(walk)), bool(walk.success)))(
                k_trial_lower_bound(trials, k))

    def add(self, eval_id: int, trials: tuple[TrialRecord, ...]) -> None:
        self.ids.append(eval_id)
        self.wins.append(sum(t.success for t in trials))
        self.counts.append(len(trials))
        if self.rescore is not None:
            score, success = self.rescore(trials)
            self.scores.append(score)
            self.successes.append(success)


def read_study(path: Path, run: int | None = None, walks: WalkColumns | None = None,
               wanted: Callable[[str], bool] | None = None, keep_rows: bool = False,
               chunk_rows: int = CHUNK_ROWS) -> tuple[StudyData, pd.DataFrame | None]:
    """One study's summary (and, ``keep_rows``, its every row as a frame); the whole file is checked
    first (a study may come from someone else). ``walks``: where its full walks go, if ``wanted``
    says yes to its task's name."""
    from walktune.tuning.study import stored_settings
    from walktune.validation.verdict import stored_verdict

    with StudyStore.open(path, readonly=True) as store:
        try:  # read first (a multi-fidelity study's trials are rescored while read), refused in its turn
            settings, unusable = stored_settings(store), None
        except StudyError as exc:
            settings, unusable = None, exc
        rows, trials = _Rows(keep_rows), _Trials(settings)
        row = scan_study(store, rows.add, trials.add, chunk_rows)
        if unusable is not None:
            raise unusable
        verdict = stored_verdict(store)
        task = str(settings.task["name"]) if settings.task else ""
        eval_id, score, success, wall = rows.arrays()
        share = _trial_share(eval_id, score, success, trials, settings)
        if trials.rescore is not None and trials.ids:
            score, success = _rescored(eval_id, score, success, trials)
        lower, upper = np.asarray(row.lower, dtype=float), np.asarray(row.upper, dtype=float)
        best_i = int(np.argmax(score)) if score.size else None
        take_walks = walks is not None and bool(success.any()) and (wanted is None or wanted(task))
        best_row = _best_and_walks(store, best_i, success, lower, upper, walks if take_walks else None, chunk_rows)
    data = _summary(eval_id.size, score, success, wall, share, best_row)
    study = StudyData(
        path=path, algorithm=row.algorithm, objective=row.objective.lower(),
        run=int(run) if run is not None else -1, seed=row.seed, budget=row.budget, popsize=row.popsize,
        duration_s=row.duration_s, lower=lower, upper=upper, status=row.status.value, task=task, verdict=verdict,
        **data,
    )
    frame = None
    if rows.rows is not None:
        frame = pd.DataFrame(rows.rows, columns=list(EVALUATION_COLUMNS))
        for name in ("eval_id", "tell_index", "generation"):
            frame[name] = frame[name].astype(np.int64)
        frame["success"], frame["score"], frame["trial_share"] = success, score, share
    return study, frame


def _trial_share(eval_id: np.ndarray, score: np.ndarray, success: np.ndarray, trials: _Trials,
                 settings: Any) -> np.ndarray:
    """Share of the task's K trials walked to the end (a single walk: its success; older files have no
    trial rows, so a robust study's evaluation counts as walked only if all its walks did). The
    denominator is K, not the trials walked: a multi-fidelity vector stopped at a low rung has walked
    only some, and its 1 of 1 is not a success rate of 100 %."""
    share = success.astype(float)
    if not trials.ids:
        return share
    k = settings.walks_per_vector
    ids = np.asarray(trials.ids, dtype=np.int64)
    pos = np.clip(np.searchsorted(ids, eval_id), 0, ids.size - 1)
    has = ids[pos] == eval_id
    shares = np.asarray(trials.wins, dtype=np.int64) / np.maximum(k, np.asarray(trials.counts, dtype=np.int64))
    return np.where(has, shares[pos], share)


def _rescored(eval_id: np.ndarray, score: np.ndarray, success: np.ndarray,
              trials: _Trials) -> tuple[np.ndarray, np.ndarray]:
    """A multi-fidelity study's rows on the scale of its K-trial scores.

    Its evaluation rows hold what the optimiser was told: the first rung's score (one trial by
    default), not comparable with a K-trial score. Each vector is scored here on the lower bound of
    its K-trial walk (the trials it did not walk count as falls), exact for the vectors promoted to
    the top rung, so the best and the curves compare with a full-fidelity study's. Its ``success`` is
    then "walked all K"."""
    ids = np.asarray(trials.ids, dtype=np.int64)
    pos = np.clip(np.searchsorted(ids, eval_id), 0, ids.size - 1)
    has = ids[pos] == eval_id
    return (np.where(has, np.asarray(trials.scores, dtype=float)[pos], score),
            np.where(has, np.asarray(trials.successes, dtype=bool)[pos], success))


_BEST_COLUMNS = ("tell_index", "eval_id", "walked_time_s", "mean_torque_norm_nm", *GAIN_NAMES)


def _best_and_walks(store: StudyStore, best_i: int | None, success: np.ndarray, lower: np.ndarray,
                    upper: np.ndarray, walks: WalkColumns | None, chunk_rows: int) -> dict[str, Any] | None:
    """The best row (tell position ``best_i``), and every full walk into ``walks``: a second read of
    rows already checked (a study's rows are never rewritten; a live one only gains rows past them)."""
    if best_i is None:
        return None
    where = f"tell_index < {success.size}" if walks is not None else f"tell_index = {best_i}"
    best = None
    gains = slice(4, 4 + len(GAIN_NAMES))
    for rows in store.chunks(f"SELECT {', '.join(_BEST_COLUMNS)} FROM evaluations WHERE {where} ORDER BY tell_index",
                             chunk_rows):
        if rows[0][0] <= best_i <= rows[-1][0]:
            values = rows[best_i - rows[0][0]]
            best = {"eval_id": int(values[1]), "walked_time_s": float(values[2]), "success": bool(success[best_i]),
                    "mean_torque_norm_nm": float(values[3]),
                    **{name: float(v) for name, v in zip(GAIN_NAMES, values[gains])}}
        if walks is not None:
            table = np.array(rows, dtype=float)
            walked = table[success[table[:, 0].astype(np.int64)]]
            walks.add(walked[:, 3], (walked[:, gains] - lower) / (upper - lower))
    if best is None:
        raise StudyError(f"cannot read study {str(store.path)!r}: its best evaluation was not found again")
    return best


def _summary(n: int, score: np.ndarray, success: np.ndarray, wall: np.ndarray, share: np.ndarray,
             best_row: dict[str, Any] | None) -> dict[str, Any]:
    best_so_far = np.maximum.accumulate(score) if n else np.empty(0)
    best_share = np.maximum.accumulate(share) if n else np.empty(0)
    cpu = np.cumsum(wall)
    hits = np.flatnonzero(success)
    first = int(hits[0]) if hits.size else None
    if n <= CURVE_POINTS:
        index = np.arange(n)
    else:
        index = np.unique(np.concatenate([
            np.linspace(0, n - 1, CURVE_POINTS).round().astype(np.int64), [0, n - 1],
            np.flatnonzero(np.diff(best_so_far) != 0) + 1, np.flatnonzero(np.diff(best_share) != 0) + 1,
            [] if first is None else [first]]).astype(np.int64))
    return {
        "n_done": int(n),
        "curve": Curve(index, best_so_far[index], best_share[index], cpu[index]),
        "best_score": float(score.max()) if n else float("nan"),
        "best_row": best_row,
        "first_walk": None if first is None else first + 1,
        "full_walks": int(success.sum()),
        "mean_eval_wall_time_s": float(pd.Series(wall).mean()) if n else float("nan"),
        "wall_time_sum_s": float(wall.sum()),
        "full_walk_wall_time_sum_s": float(wall[success].sum()),
        "cpu_s_first_walk": None if first is None else float(cpu[first]),
    }


__all__ = ["CURVE_POINTS", "Curve", "StudyData", "read_study"]
