"""Study storage: one SQLite file per study, its typed records, its lease, and CSV/Parquet export."""

from __future__ import annotations

from walktune.storage.export import export_study
from walktune.storage.lease import Lease
from walktune.storage.records import (
    EVALUATION_COLUMNS,
    AskRecord,
    EvaluationRecord,
    LostAttempt,
    StudyStatus,
    TrialRecord,
)
from walktune.storage.study_row import StudyRecord
from walktune.storage.study_store import SCHEMA_VERSION, StudyStore


def load_evaluations(study: str):
    """Every finished evaluation of a study as a pandas DataFrame (read-only open, values checked)."""
    with StudyStore.open(study, readonly=True) as store:
        return store.evaluations()


def best_evaluation(study: str) -> EvaluationRecord | None:
    """The best finished evaluation of a study, or None if it has none."""
    with StudyStore.open(study, readonly=True) as store:
        return store.best()


__all__ = [
    "EVALUATION_COLUMNS",
    "SCHEMA_VERSION",
    "AskRecord",
    "EvaluationRecord",
    "Lease",
    "LostAttempt",
    "StudyRecord",
    "StudyStatus",
    "StudyStore",
    "TrialRecord",
    "best_evaluation",
    "export_study",
    "load_evaluations",
]
