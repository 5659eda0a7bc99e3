"""The ``studies`` row of a study file: its columns and the rule of each, checked on read."""

from __future__ import annotations

from typing import Any

from walktune.gains import N_GAINS
from walktune.storage.records import RecordError, StudyStatus, check_float, check_int, check_text

STUDY_COLUMNS: tuple[str, ...] = (
    "algorithm", "objective", "budget", "popsize", "seed", "robot", "robot_model", "trajectory",
    "duration_s", "lower", "upper", "options", "problem", "walktune_version",
)
_TEXT = ("algorithm", "objective", "robot", "trajectory", "problem", "walktune_version")


def check_study_row(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` (JSON columns already parsed) if every value keeps its rule, else RecordError."""
    for name in _TEXT:
        check_text(name, row[name])
    if row["robot_model"] is not None:
        check_text("robot_model", row["robot_model"])
    check_int("budget", row["budget"], 1)
    check_int("popsize", row["popsize"], 1)
    check_int("seed", row["seed"])
    check_float("duration_s", row["duration_s"], 0.0)
    for name in ("lower", "upper"):
        values = row[name]
        if not isinstance(values, list) or len(values) != N_GAINS:
            raise RecordError(f"{name} must be a list of {N_GAINS} numbers, got {values!r}")
        row[name] = [check_float(name, v) for v in values]
    for name in ("options", "settings"):
        if not isinstance(row[name], dict):
            raise RecordError(f"{name} must be a JSON object, got {type(row[name]).__name__}")
    try:
        row["status"] = StudyStatus(row["status"]).value
    except ValueError:
        raise RecordError(f"status must be one of {', '.join(s.value for s in StudyStatus)}, got {row['status']!r}") from None
    check_float("created_at", row["created_at"], 0.0)
    check_float("updated_at", row["updated_at"], 0.0)
    return row


__all__ = ["STUDY_COLUMNS", "check_study_row"]
