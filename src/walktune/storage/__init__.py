"""Study storage: one SQLite file per study, its read API and its CSV/Parquet export."""

from __future__ import annotations

from walktune.storage.export import export_study
from walktune.storage.study_store import EVALUATION_COLUMNS, SCHEMA_VERSION, AskRecord, StudyStore


def load_evaluations(study: str):
    """Every finished evaluation of a study as a pandas DataFrame (read-only open)."""
    with StudyStore.open(study, readonly=True) as store:
        return store.evaluations()


def best_evaluation(study: str) -> dict | None:
    """The best finished evaluation of a study, or None if it has none."""
    with StudyStore.open(study, readonly=True) as store:
        return store.best()


__all__ = [
    "EVALUATION_COLUMNS",
    "SCHEMA_VERSION",
    "AskRecord",
    "StudyStore",
    "best_evaluation",
    "export_study",
    "load_evaluations",
]
