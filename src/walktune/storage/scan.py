"""A study read and checked in chunks: the checks of ``StudyStore.records`` and ``StudyStore.check``,
with memory bounded by the chunk, not by the study (a report reads studies of 10^6 rows).

Every row is converted to its record (``walktune.storage.records``: each value checked) exactly as
the whole-file readers do, and the errors come in the same order: an invalid evaluation value
anywhere before a gap in the tell indexes, then the study row, the asks (values, then ids 0, 1,
2, ...), the lost attempts, the trials, and last whether each evaluation is the point asked under
its id. The caller sees each chunk of evaluation records (tell order) and each evaluation's trials
(eval-id order) as they are read, and must keep only what it needs of them.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from walktune.errors import StudyError
from walktune.gains import N_GAINS
from walktune.storage.records import (
    EVALUATION_COLUMNS,
    UNIT_COLUMNS,
    AskRecord,
    EvaluationRecord,
    LostAttempt,
    TrialRecord,
)
from walktune.storage.study_row import StudyRecord
from walktune.storage.study_store import StudyStore

CHUNK_ROWS = 20_000  # rows converted at a time: a few MB of records
_ATOL = 1e-12  # an evaluation's unit vector against its ask's (``StudyStore.check``)


def scan_study(store: StudyStore, on_evaluations: Callable[[list[EvaluationRecord]], None],
               on_trials: Callable[[int, tuple[TrialRecord, ...]], None] | None = None,
               chunk_rows: int = CHUNK_ROWS) -> StudyRecord:
    """Read and check every row of ``store`` (StudyError naming what is wrong); returns its study row."""
    sql = (f"SELECT {store.evaluation_columns('e.')}, a.eval_id IS NULL, {', '.join(f'a.{c}' for c in UNIT_COLUMNS)} "
           "FROM evaluations e LEFT JOIN asks a ON a.eval_id = e.eval_id ORDER BY e.tell_index")
    width = len(EVALUATION_COLUMNS)
    gap: int | None = None  # the first tell index missing or repeated
    stray: int | None = None  # the first evaluation (tell order) that is not its ask's point
    unread_asks = False  # an ask value that is no number: the asks' own check refuses it below
    expected = 0
    for rows in store.chunks(sql, chunk_rows):
        with store.checked():
            records = [EvaluationRecord.from_row(r[:width]) for r in rows]
        for record in records:
            if gap is None and record.tell_index != expected:
                gap = expected
            expected += 1
        if stray is None and not unread_asks:
            stray, unread_asks = _first_stray(records, rows, width)
        on_evaluations(records)
        del records, rows
    if gap is not None:
        raise StudyError(f"study {str(store.path)!r} holds an invalid value: tell indexes must be 0, 1, 2, ...; "
                         f"{gap} is missing or repeated")
    row = store.study_row()
    _check_asks(store, chunk_rows)
    for rows in store.chunks("SELECT eval_id, attempt, worker, detail, lost_at, final FROM lost_attempts "
                             "ORDER BY lost_at, eval_id, attempt", chunk_rows) if store.has_table("lost_attempts") else ():
        with store.checked():
            for r in rows:
                LostAttempt(*r)
    if store.has_table("trials"):
        for eval_id, trials in itertools.groupby(_trials(store, chunk_rows), key=lambda t: t.eval_id):
            group = tuple(trials)
            if on_trials is not None:
                on_trials(eval_id, group)
    if unread_asks:  # not reached: an ask that is no number is refused by _check_asks
        raise StudyError(f"study {str(store.path)!r} holds an invalid value: an asked point is not a number")
    if stray is not None:
        raise StudyError(f"study {str(store.path)!r} is inconsistent: evaluation {stray} is not the point asked "
                         "under its id")
    return row


def _first_stray(records: list[EvaluationRecord], rows: Sequence[tuple[Any, ...]], width: int) -> tuple[int | None, bool]:
    """The first of ``records`` whose ask is missing or another point (``np.allclose``, rtol 0), and
    whether an ask value was no number."""
    missing = np.fromiter((bool(r[width]) for r in rows), dtype=bool, count=len(rows))
    try:
        asked = np.array([[0.0] * N_GAINS if m else r[width + 1:] for r, m in zip(rows, missing)], dtype=float)
    except (TypeError, ValueError):
        return None, True
    told = np.array([r.unit_vector for r in records], dtype=float).reshape(len(records), N_GAINS)
    bad = missing | ~np.all(np.abs(told - asked.reshape(told.shape)) <= _ATOL, axis=1)
    hits = np.flatnonzero(bad)
    return (records[int(hits[0])].eval_id if hits.size else None), False


def _check_asks(store: StudyStore, chunk_rows: int) -> None:
    """Every asked point checked, and the ids 0, 1, 2, ... (``StudyStore.asks``), a chunk at a time."""
    gap: int | None = None
    expected = 0
    for rows in store.chunks(f"SELECT eval_id, generation, tells_before, {', '.join(UNIT_COLUMNS)} FROM asks "
                             "ORDER BY eval_id", chunk_rows):
        with store.checked():
            asks = [AskRecord(r[0], r[1], r[2], r[3:]) for r in rows]
        for ask in asks:
            if gap is None and ask.eval_id != expected:
                gap = expected
            expected += 1
    if gap is not None:
        raise StudyError(f"study {str(store.path)!r} holds an invalid value: asked points must have the ids "
                         f"0, 1, 2, ...; id {gap} is missing")


def _trials(store: StudyStore, chunk_rows: int) -> Iterator[TrialRecord]:
    for rows in store.chunks(f"SELECT {', '.join(TrialRecord.COLUMNS)} FROM trials ORDER BY eval_id, trial", chunk_rows):
        with store.checked():
            records = [TrialRecord.from_row(r) for r in rows]
        yield from records


__all__ = ["CHUNK_ROWS", "scan_study"]
