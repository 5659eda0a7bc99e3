"""The ``studies`` row of a study file as a typed record, each value checked when it is read."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from walktune.files import preview
from walktune.gains import N_GAINS
from walktune.storage.records import RecordError, StudyStatus, check_float, check_int, check_text

STUDY_COLUMNS: tuple[str, ...] = (
    "algorithm", "objective", "budget", "popsize", "seed", "robot", "robot_model", "trajectory",
    "duration_s", "lower", "upper", "options", "problem", "walktune_version",
)
JSON_COLUMNS: tuple[str, ...] = ("lower", "upper", "options", "settings")


@dataclass(frozen=True)
class StudyRecord:
    """A study's row: the settings a report groups by, its status, and the full settings JSON
    (``settings``: a JSON object whose meaning the engine checks, ``tuning.study.stored_settings``)."""

    algorithm: str
    objective: str
    budget: int
    popsize: int
    seed: int
    robot: str
    robot_model: str | None
    trajectory: str
    duration_s: float
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    options: dict[str, Any]
    problem: str
    walktune_version: str
    settings: dict[str, Any]
    status: StudyStatus
    created_at: float
    updated_at: float

    def __post_init__(self) -> None:
        for name in ("algorithm", "objective", "robot", "trajectory", "problem", "walktune_version"):
            check_text(name, getattr(self, name))
        if self.robot_model is not None:
            check_text("robot_model", self.robot_model)
        check_int("budget", self.budget, 1)
        check_int("popsize", self.popsize, 1)
        check_int("seed", self.seed)
        check_float("duration_s", self.duration_s, 0.0)
        for name in ("lower", "upper"):
            values = getattr(self, name)
            if not isinstance(values, (list, tuple)) or len(values) != N_GAINS:
                raise RecordError(f"{name} must be a list of {N_GAINS} numbers, got {preview(values)}")
            object.__setattr__(self, name, tuple(check_float(name, v) for v in values))
        for name in ("options", "settings"):
            if not isinstance(getattr(self, name), dict):
                raise RecordError(f"{name} must be a JSON object, got {type(getattr(self, name)).__name__}")
        try:
            object.__setattr__(self, "status", StudyStatus(self.status))
        except ValueError:
            raise RecordError(f"status must be one of {', '.join(s.value for s in StudyStatus)}, "
                              f"got {preview(self.status)}") from None
        check_float("created_at", self.created_at, 0.0)
        check_float("updated_at", self.updated_at, 0.0)


RECORD_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(StudyRecord))

__all__ = ["JSON_COLUMNS", "RECORD_COLUMNS", "STUDY_COLUMNS", "StudyRecord"]
