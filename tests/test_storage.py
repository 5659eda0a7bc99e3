"""Study file: round trip, exports equal to the database, schema and error handling."""

from __future__ import annotations

import dataclasses
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from walktune.errors import StudyError
from walktune.gains import GAIN_NAMES, Gains
from walktune.storage import (
    EVALUATION_COLUMNS,
    EvaluationRecord,
    StudyStore,
    best_evaluation,
    export_study,
    load_evaluations,
)
from walktune.storage.study_store import UNIT_COLUMNS

SETTINGS = {
    "algorithm": "ga", "objective": "g2", "budget": 10, "popsize": 4, "seed": 3, "robot": "icub",
    "robot_model": None, "trajectory": "forward", "duration_s": 20.0, "lower": [0.0] * 14, "upper": [1.0] * 14,
    "options": {"k_tournament": 4}, "problem": "walk", "extra": "kept in the settings JSON",
}


def record(eval_id: int, tell_index: int, score: float, u: np.ndarray) -> EvaluationRecord:
    gains = Gains.from_normalised(u)
    row = {
        "eval_id": eval_id, "tell_index": tell_index, "generation": eval_id // 4, "score": score,
        "success": int(score > 1), "walked_time_s": 20.0 if score > 1 else 3.5, "duration_s": 20.0,
        "mean_torque_norm_nm": 24.5, "distance_m": 0.3, "failure": "none" if score > 1 else "ik_failed",
        "failure_detail": "" if score > 1 else "whole-body QP failed, exitflag -1", "worker": "vm:123",
        "wall_time_s": 1.25, "sim_wall_time_s": 1.2, "started_at": 1.7e9 + eval_id, "finished_at": 1.7e9 + eval_id + 1.25,
        "com_tracking_rms_m": 0.004,
    }
    row.update(zip(UNIT_COLUMNS, u.tolist()))
    row.update(gains.to_dict())
    return EvaluationRecord.from_row([row[c] for c in EVALUATION_COLUMNS])


@pytest.fixture
def filled(tmp_path: Path) -> tuple[Path, list[EvaluationRecord]]:
    path = tmp_path / "study.sqlite"
    rng = np.random.default_rng(0)
    rows = []
    with StudyStore.create(path, SETTINGS, "0.1.0") as store:
        units = [rng.random(14) for _ in range(6)]
        store.record_asks((i, i // 4, 0, u) for i, u in enumerate(units))
        for tell_index, eval_id in enumerate([1, 0, 3, 2, 5]):  # completion order != ask order
            row = record(eval_id, tell_index, float(rng.random() * (10 if eval_id == 3 else 1)), units[eval_id])
            store.add_evaluation(row)
            rows.append(row)
    return path, rows


def test_round_trip(filled: tuple[Path, list[dict]]) -> None:
    path, rows = filled
    with StudyStore.open(path) as store:
        assert store.settings() == SETTINGS
        row = store.study_row()
        assert (row.algorithm, row.budget, row.seed, row.walktune_version) == ("ga", 10, 3, "0.1.0")
        assert row.lower == (0.0,) * 14 and row.options == {"k_tournament": 4} and row.status == "created"
        assert store.count() == 5
        assert [a.eval_id for a in store.asks()] == [0, 1, 2, 3, 4, 5]
        assert store.scores_in_tell_order() == [(r.eval_id, r.score) for r in rows]
        assert store.records() == rows
        frame = store.evaluations()
    expected = pd.DataFrame([r.as_dict() for r in sorted(rows, key=lambda r: r.eval_id)])[list(EVALUATION_COLUMNS)]
    expected["success"] = expected["success"].astype(bool)
    pd.testing.assert_frame_equal(frame, expected, check_exact=True)
    assert list(frame.columns[-14:]) == list(GAIN_NAMES)


def test_best_is_the_highest_score(filled: tuple[Path, list[dict]]) -> None:
    path, rows = filled
    best = best_evaluation(path)
    assert best == max(rows, key=lambda r: r.score) == rows[2]
    assert Gains.from_vector(best.gains) == Gains.from_vector(rows[2].gains)


def test_csv_and_parquet_exports_equal_the_database(filled: tuple[Path, list[dict]], tmp_path: Path) -> None:
    path, _ = filled
    written = export_study(path)
    assert written == [path.with_suffix(".csv"), path.with_suffix(".parquet")]
    frame = load_evaluations(path)
    # CSV carries no types: read it back with the database's dtypes; the values must be exact.
    from_csv = pd.read_csv(written[0], keep_default_na=False, dtype=frame.dtypes.to_dict())
    from_parquet = pd.read_parquet(written[1])
    pd.testing.assert_frame_equal(from_parquet, frame, check_exact=True)
    pd.testing.assert_frame_equal(from_csv, frame, check_exact=True)


def test_evaluations_are_committed_one_by_one(tmp_path: Path) -> None:
    """A reader sees each evaluation as soon as it is added (nothing batched in memory)."""
    path = tmp_path / "s.sqlite"
    with StudyStore.create(path, SETTINGS, "0.1.0") as writer:
        writer.record_asks([(0, 0, 0, np.full(14, 0.5))])
        writer.add_evaluation(record(0, 0, 0.5, np.full(14, 0.5)))
        reader = sqlite3.connect(path)
        assert reader.execute("SELECT COUNT(*) FROM evaluations").fetchone() == (1,)
        assert reader.execute("PRAGMA journal_mode").fetchone() == ("wal",)
        reader.close()


def test_refuses_to_overwrite(filled: tuple[Path, list[dict]]) -> None:
    path, _ = filled
    with pytest.raises(StudyError, match="already exists; resume it with --resume"):
        StudyStore.create(path, SETTINGS, "0.1.0")


def test_missing_and_unreadable_studies(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="does not exist"):
        StudyStore.open(tmp_path / "nope.sqlite")
    junk = tmp_path / "junk.sqlite"
    junk.write_text("not a database, just text " * 100)
    with pytest.raises(StudyError, match="not a walktune study file"):
        StudyStore.open(junk)
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.close()
    with pytest.raises(StudyError, match="not a walktune study file"):
        StudyStore.open(other)


def test_schema_version_is_checked(filled: tuple[Path, list[dict]]) -> None:
    path, _ = filled
    db = sqlite3.connect(path)
    with db:
        db.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    db.close()
    with pytest.raises(StudyError, match="has schema version 99, this walktune reads versions 1, 2"):
        StudyStore.open(path)


def test_duplicate_evaluation_ids_are_impossible(filled: tuple[Path, list[dict]]) -> None:
    path, rows = filled
    with StudyStore.open(path) as store, pytest.raises(sqlite3.IntegrityError):
        store.add_evaluation(dataclasses.replace(rows[0], tell_index=99))
