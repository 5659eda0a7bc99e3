"""Typed rows of a study file: every value is checked when it is made, so also when it is read back.

A study file may come from someone else (``docs/results/``, a mailed campaign): what is read from it
is data only, and a row that breaks a rule (a score that is not a finite number, a unit vector
outside [0, 1], a gain outside Table I) is refused with the column and the evaluation named.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from walktune.files import preview
from walktune.gains import GAIN_NAMES, N_GAINS, box_specs
from walktune.simulation.result import EpisodeResult, Failure

UNIT_COLUMNS: tuple[str, ...] = tuple(f"u_{i:02d}" for i in range(N_GAINS))
GAIN_COLUMNS: tuple[str, ...] = GAIN_NAMES
# Failures an evaluation row may carry: an episode's, and the two of older files (a lost worker
# scored as the worst walk, an error) that today's engine no longer stores as evaluations.
FAILURES: frozenset[str] = frozenset({f.value for f in Failure} | {"worker_lost", "error"})
MAX_TEXT = 100_000  # characters: a failure detail or worker name longer than this is not ours


class StudyStatus(str, enum.Enum):
    """Where a study stands; stored as its text value."""

    CREATED = "created"
    RUNNING = "running"
    FINISHED = "finished"
    INTERRUPTED = "interrupted"
    FAILED = "failed"

    def __str__(self) -> str:
        return self.value


class RecordError(ValueError):
    """A stored value breaks its rule (the store adds the file's name)."""


def check_int(name: str, value: Any, low: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise RecordError(f"{name} must be an integer >= {low}, got {preview(value)}")
    return value


def check_float(name: str, value: Any, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and low <= value <= high):
        raise RecordError(f"{name} must be a finite number in [{low:g}, {high:g}], got {preview(value)}")
    return float(value)


def check_text(name: str, value: Any) -> str:
    if not isinstance(value, str) or len(value) > MAX_TEXT:
        raise RecordError(f"{name} must be a text of at most {MAX_TEXT} characters, got {type(value).__name__}")
    return value


def check_unit_vector(values: Sequence[Any]) -> tuple[float, ...]:
    if len(values) != N_GAINS:
        raise RecordError(f"a unit vector has {N_GAINS} entries, got {len(values)}")
    return tuple(check_float(column, v, 0.0, 1.0) for column, v in zip(UNIT_COLUMNS, values))


def check_gain_values(values: Sequence[Any]) -> tuple[float, ...]:
    if len(values) != N_GAINS:
        raise RecordError(f"a gain vector has {N_GAINS} entries, got {len(values)}")
    # the wide box (``gains.WIDE_BOUNDS``) holds Table I and every value the real robots run: a study tuned with
    # ``--bounds wide`` stores gains outside Table I
    return tuple(check_float(spec.name, v, spec.lower, spec.upper) for spec, v in zip(box_specs("wide"), values))


@dataclass(frozen=True)
class AskRecord:
    """One asked point: written before it is evaluated (``tells_before``: scores told when asked)."""

    eval_id: int
    generation: int
    tells_before: int
    unit_vector: tuple[float, ...]

    def __post_init__(self) -> None:
        check_int("eval_id", self.eval_id)
        check_int("generation", self.generation)
        check_int("tells_before", self.tells_before)
        object.__setattr__(self, "unit_vector", check_unit_vector(tuple(self.unit_vector)))


@dataclass(frozen=True)
class EvaluationRecord:
    """One finished evaluation, as stored: its place in the study, its score and its walk."""

    eval_id: int
    tell_index: int
    generation: int
    score: float
    success: bool
    walked_time_s: float
    duration_s: float
    mean_torque_norm_nm: float
    distance_m: float
    failure: str
    failure_detail: str
    worker: str
    wall_time_s: float
    sim_wall_time_s: float
    started_at: float
    finished_at: float
    unit_vector: tuple[float, ...]
    gains: tuple[float, ...]
    # every figure the objectives read is stored (None: a file written before schema 4 lacks it)
    com_tracking_rms_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("eval_id", "tell_index", "generation"):
            check_int(name, getattr(self, name))
        if not isinstance(self.success, bool) and self.success not in (0, 1):
            raise RecordError(f"success must be 0 or 1, got {preview(self.success)}")
        object.__setattr__(self, "success", bool(self.success))
        check_float("score", self.score)
        for name in ("walked_time_s", "duration_s", "mean_torque_norm_nm", "wall_time_s", "sim_wall_time_s",
                     "started_at", "finished_at"):
            check_float(name, getattr(self, name), 0.0)
        check_float("distance_m", self.distance_m)
        if self.failure not in FAILURES:
            raise RecordError(f"failure must be one of {', '.join(sorted(FAILURES))}, got {preview(self.failure)}")
        check_text("failure_detail", self.failure_detail)
        check_text("worker", self.worker)
        object.__setattr__(self, "unit_vector", check_unit_vector(tuple(self.unit_vector)))
        object.__setattr__(self, "gains", check_gain_values(tuple(self.gains)))
        if self.com_tracking_rms_m is not None:
            object.__setattr__(self, "com_tracking_rms_m", check_float("com_tracking_rms_m", self.com_tracking_rms_m, 0.0))

    @classmethod
    def of_walk(cls, walk: EpisodeResult, *, eval_id: int, tell_index: int, generation: int, score: float,
                worker: str, wall_time_s: float, started_at: float, finished_at: float,
                unit_vector: Sequence[float], gains: Sequence[float]) -> EvaluationRecord:
        """The stored row of a scored walk: its figures taken as they are (``walk_fields``)."""
        return cls(eval_id=eval_id, tell_index=tell_index, generation=generation, score=score, worker=worker,
                   wall_time_s=wall_time_s, started_at=started_at, finished_at=finished_at,
                   unit_vector=tuple(map(float, unit_vector)), gains=tuple(map(float, gains)), **walk_fields(walk))

    def with_walk(self, walk: EpisodeResult, score: float) -> EvaluationRecord:
        """This evaluation scored on another walk of its trials (a multi-fidelity vector at a higher rung):
        the figures its trial rows keep are that walk's; distance, worker and times stay this one's."""
        fields = walk_fields(walk)
        kept = {name: fields[name] for name in (*TrialRecord.COLUMNS[2:], "failure_detail")}
        return dataclasses.replace(self, score=score, **kept)

    SCALARS = ("eval_id", "tell_index", "generation", "score", "success", "walked_time_s", "duration_s",
               "mean_torque_norm_nm", "distance_m", "com_tracking_rms_m", "failure", "failure_detail", "worker",
               "wall_time_s", "sim_wall_time_s", "started_at", "finished_at")

    def row(self) -> tuple[Any, ...]:
        """Values in ``EVALUATION_COLUMNS`` order (success as 0/1)."""
        scalars = [int(self.success) if name == "success" else getattr(self, name) for name in self.SCALARS]
        return (*scalars, *self.unit_vector, *self.gains)

    @classmethod
    def from_row(cls, row: Sequence[Any]) -> EvaluationRecord:
        n = len(cls.SCALARS)
        values = dict(zip(cls.SCALARS, row[:n]))
        return cls(**values, unit_vector=tuple(row[n:n + N_GAINS]), gains=tuple(row[n + N_GAINS:]))

    def as_dict(self) -> dict[str, Any]:
        """Column name -> value (a row of the ``evaluations`` table)."""
        return dict(zip(EVALUATION_COLUMNS, self.row())) | {"success": self.success}


def best_of(records: Sequence[EvaluationRecord]) -> EvaluationRecord | None:
    """The best evaluation: the highest score, the earliest told on ties (None if there is none)."""
    return max(records, key=lambda r: (r.score, -r.tell_index)) if records else None


@dataclass(frozen=True)
class TrialRecord:
    """One trial (walk) of an evaluation on a task of several trials: trial ``trial`` of the task's
    plan (``walktune.tasks.plan_trials``), the same draw for every evaluation of the study."""

    eval_id: int
    trial: int
    success: bool
    walked_time_s: float
    duration_s: float
    mean_torque_norm_nm: float
    com_tracking_rms_m: float
    failure: str

    def __post_init__(self) -> None:
        check_int("eval_id", self.eval_id)
        check_int("trial", self.trial)
        if not isinstance(self.success, bool) and self.success not in (0, 1):
            raise RecordError(f"trial success must be 0 or 1, got {preview(self.success)}")
        object.__setattr__(self, "success", bool(self.success))
        for name in ("walked_time_s", "duration_s", "mean_torque_norm_nm", "com_tracking_rms_m"):
            object.__setattr__(self, name, check_float(f"trial {name}", getattr(self, name), 0.0))
        if self.failure not in FAILURES:
            raise RecordError(f"trial failure must be one of {', '.join(sorted(FAILURES))}, got {preview(self.failure)}")

    COLUMNS = ("eval_id", "trial", "success", "walked_time_s", "duration_s", "mean_torque_norm_nm",
               "com_tracking_rms_m", "failure")

    @classmethod
    def of_walk(cls, eval_id: int, trial: int, walk: EpisodeResult) -> TrialRecord:
        """The stored row of trial ``trial``'s walk (the figures the objectives read)."""
        fields = walk_fields(walk)
        return cls(eval_id, trial, **{name: fields[name] for name in cls.COLUMNS[2:]})

    def walk(self) -> EpisodeResult:
        """The trial as the walk the objectives score; what a trial row does not keep (distance, wall
        time) is 0."""
        return EpisodeResult(
            success=self.success, walked_time_s=self.walked_time_s, duration_s=self.duration_s,
            failure=Failure(self.failure), distance_m=0.0, mean_torque_norm_nm=self.mean_torque_norm_nm,
            wall_time_s=0.0, com_tracking_rms_m=self.com_tracking_rms_m,
        )

    def row(self) -> tuple[Any, ...]:
        return tuple(int(self.success) if name == "success" else getattr(self, name) for name in self.COLUMNS)

    @classmethod
    def from_row(cls, row: Sequence[Any]) -> TrialRecord:
        return cls(*row)


def walk_fields(walk: EpisodeResult) -> dict[str, Any]:
    """A walk's figures under their stored names: the one place a walk becomes a row's values."""
    return {
        "success": bool(walk.success), "walked_time_s": float(walk.walked_time_s), "duration_s": float(walk.duration_s),
        "mean_torque_norm_nm": float(walk.mean_torque_norm_nm), "distance_m": float(walk.distance_m),
        "failure": Failure(walk.failure).value, "failure_detail": walk.failure_detail,
        "sim_wall_time_s": float(walk.wall_time_s), "com_tracking_rms_m": float(walk.com_tracking_rms_m),
    }


@dataclass(frozen=True)
class LostAttempt:
    """An evaluation whose worker died: an infrastructure failure, never told to the optimiser."""

    eval_id: int
    attempt: int
    worker: str
    detail: str
    lost_at: float
    final: bool  # the last allowed attempt: the evaluation is left for a later resume

    def __post_init__(self) -> None:
        check_int("eval_id", self.eval_id)
        check_int("attempt", self.attempt, 1)
        check_text("worker", self.worker)
        check_text("detail", self.detail)
        check_float("lost_at", self.lost_at, 0.0)
        object.__setattr__(self, "final", bool(self.final))


EVALUATION_COLUMNS: tuple[str, ...] = (*EvaluationRecord.SCALARS, *UNIT_COLUMNS, *GAIN_COLUMNS)

__all__ = [
    "EVALUATION_COLUMNS", "FAILURES", "GAIN_COLUMNS", "UNIT_COLUMNS", "AskRecord", "EvaluationRecord", "LostAttempt",
    "RecordError", "TrialRecord", "StudyStatus", "best_of",
]
