"""Export a study's evaluations to CSV and Parquet (same columns as the ``evaluations`` table)."""

from __future__ import annotations

from pathlib import Path

from walktune.errors import StudyError
from walktune.files import write_file
from walktune.storage.study_store import StudyStore


def export_study(
    study: str | Path, csv_path: str | Path | None = None, parquet_path: str | Path | None = None
) -> list[Path]:
    """Write the evaluations of ``study`` to the given files; returns the paths written.

    With neither path given, writes ``<study>.csv`` and ``<study>.parquet`` next to the study.
    """
    study = Path(study)
    if csv_path is None and parquet_path is None:
        csv_path, parquet_path = study.with_suffix(".csv"), study.with_suffix(".parquet")
    with StudyStore.open(study, readonly=True) as store:
        frame = store.evaluations()
    written = []
    if csv_path is not None:
        write_file(Path(csv_path), frame.to_csv(index=False, float_format="%.17g"), StudyError)  # through no link
        written.append(Path(csv_path))
    if parquet_path is not None:
        write_file(Path(parquet_path), frame.to_parquet(index=False), StudyError)
        written.append(Path(parquet_path))
    return written
