"""One SQLite file per study: its settings, every asked point, every finished evaluation.

Tables (schema version ``SCHEMA_VERSION``, checked on open):
  * ``meta(key, value)``: schema version, walktune version, creation time.
  * ``studies``: one row, the settings (algorithm, objective, budget, popsize, seed, robot, robot
    model, trajectory, duration, bounds, options, walktune version) plus the full settings JSON,
    status and timestamps.
  * ``asks``: one row per asked point, written before it is evaluated: eval id, generation, the
    number of scores told when it was asked (``tells_before``: with ``evaluations.tell_index`` this
    orders every ask and tell, which is what a deterministic replay needs) and its unit vector.
  * ``evaluations``: one row per finished evaluation, committed as soon as it finishes: eval id,
    tell index, unit vector and gains, score, walked time, torque, distance, success, failure,
    generation, worker, wall time, timestamps.
  * ``snapshots``: the latest pickled optimiser state, with its numbers of tells and asks: the
    fallback when a replay cannot reproduce the history (other library versions).

WAL journal with ``synchronous=NORMAL``: a committed evaluation survives SIGKILL (an OS crash or a
power loss can drop the last commits, never corrupt the file); readers (reports, exports) can read
while a study runs.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import StudyError
from walktune.gains import GAIN_NAMES, N_GAINS

SCHEMA_VERSION = 1
UNIT_COLUMNS: tuple[str, ...] = tuple(f"u_{i:02d}" for i in range(N_GAINS))
GAIN_COLUMNS: tuple[str, ...] = GAIN_NAMES
STUDY_COLUMNS: tuple[str, ...] = (
    "algorithm", "objective", "budget", "popsize", "seed", "robot", "robot_model", "trajectory",
    "duration_s", "lower", "upper", "options", "problem", "walktune_version",
)
EVALUATION_COLUMNS: tuple[str, ...] = (
    "eval_id", "tell_index", "generation", "score", "success", "walked_time_s", "duration_s",
    "mean_torque_norm_nm", "distance_m", "failure", "failure_detail", "worker", "wall_time_s",
    "sim_wall_time_s", "started_at", "finished_at", *UNIT_COLUMNS, *GAIN_COLUMNS,
)
_JSON_STUDY_COLUMNS = ("lower", "upper", "options")

_SCHEMA = f"""
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE studies (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    algorithm TEXT NOT NULL, objective TEXT NOT NULL, budget INTEGER NOT NULL, popsize INTEGER NOT NULL,
    seed INTEGER NOT NULL, robot TEXT NOT NULL, robot_model TEXT, trajectory TEXT NOT NULL,
    duration_s REAL NOT NULL, lower TEXT NOT NULL, upper TEXT NOT NULL, options TEXT NOT NULL,
    problem TEXT NOT NULL, walktune_version TEXT NOT NULL, settings TEXT NOT NULL,
    status TEXT NOT NULL, created_at REAL NOT NULL, updated_at REAL NOT NULL
);
CREATE TABLE asks (
    eval_id INTEGER PRIMARY KEY, generation INTEGER NOT NULL, tells_before INTEGER NOT NULL,
    asked_at REAL NOT NULL, {", ".join(f"{c} REAL NOT NULL" for c in UNIT_COLUMNS)}
);
CREATE TABLE evaluations (
    eval_id INTEGER PRIMARY KEY REFERENCES asks(eval_id), tell_index INTEGER NOT NULL UNIQUE,
    generation INTEGER NOT NULL, score REAL NOT NULL, success INTEGER NOT NULL,
    walked_time_s REAL NOT NULL, duration_s REAL NOT NULL, mean_torque_norm_nm REAL NOT NULL,
    distance_m REAL NOT NULL, failure TEXT NOT NULL, failure_detail TEXT NOT NULL, worker TEXT NOT NULL,
    wall_time_s REAL NOT NULL, sim_wall_time_s REAL NOT NULL, started_at REAL NOT NULL, finished_at REAL NOT NULL,
    {", ".join(f"{c} REAL NOT NULL" for c in (*UNIT_COLUMNS, *GAIN_COLUMNS))}
);
CREATE INDEX evaluations_score ON evaluations(score DESC);
CREATE TABLE snapshots (tell_count INTEGER PRIMARY KEY, n_asked INTEGER NOT NULL, state BLOB NOT NULL, created_at REAL NOT NULL);
"""


@dataclass(frozen=True)
class AskRecord:
    eval_id: int
    generation: int
    tells_before: int
    unit_vector: np.ndarray


class StudyStore:
    """A study file, open for writing (the tuning loop) or reading (reports, exports)."""

    def __init__(self, path: Path, connection: sqlite3.Connection, readonly: bool) -> None:
        self.path = path
        self._db = connection
        self.readonly = readonly

    # --- opening -----------------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | Path, settings: Mapping[str, Any], walktune_version: str) -> StudyStore:
        """Create a new study file; refuses to overwrite one that exists."""
        path = Path(path)
        if path.exists():
            raise StudyError(f"study {str(path)!r} already exists; resume it with --resume or choose another --study")
        path.parent.mkdir(parents=True, exist_ok=True)
        db = cls._connect(path, readonly=False)
        now = time.time()
        row = {name: settings[name] for name in STUDY_COLUMNS if name != "walktune_version"}
        row["walktune_version"] = walktune_version
        for name in _JSON_STUDY_COLUMNS:
            row[name] = json.dumps(row[name], sort_keys=True)
        with db:
            db.executescript(_SCHEMA)
            db.executemany(
                "INSERT INTO meta VALUES (?, ?)",
                [("schema_version", str(SCHEMA_VERSION)), ("walktune_version", walktune_version), ("created_at", str(now))],
            )
            columns = [*STUDY_COLUMNS, "settings", "status", "created_at", "updated_at"]
            values = [*(row[c] for c in STUDY_COLUMNS), json.dumps(dict(settings), sort_keys=True), "created", now, now]
            db.execute(
                f"INSERT INTO studies (id, {', '.join(columns)}) VALUES (1, {', '.join('?' * len(columns))})", values
            )
        return cls(path, db, readonly=False)

    @classmethod
    def open(cls, path: str | Path, readonly: bool = False) -> StudyStore:
        """Open an existing study (StudyError if missing, unreadable or of another schema)."""
        path = Path(path)
        if not path.is_file():
            raise StudyError(f"study {str(path)!r} does not exist")
        try:
            db = cls._connect(path, readonly=readonly)
            rows = dict(db.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError as exc:
            raise StudyError(f"cannot read study {str(path)!r}: not a walktune study file ({exc})") from None
        version = rows.get("schema_version")
        if version != str(SCHEMA_VERSION):
            db.close()
            raise StudyError(
                f"study {str(path)!r} has schema version {version}, this walktune reads version {SCHEMA_VERSION}"
            )
        return cls(path, db, readonly=readonly)

    @staticmethod
    def _connect(path: Path, readonly: bool) -> sqlite3.Connection:
        if readonly:
            db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=30.0)
        else:
            db = sqlite3.connect(path, timeout=30.0)
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")
        db.execute("PRAGMA foreign_keys=ON")
        return db

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> StudyStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # --- settings and status -----------------------------------------------------------------
    def settings(self) -> dict[str, Any]:
        (text,) = self._db.execute("SELECT settings FROM studies WHERE id = 1").fetchone()
        return json.loads(text)

    def study_row(self) -> dict[str, Any]:
        cursor = self._db.execute("SELECT * FROM studies WHERE id = 1")
        row = dict(zip([d[0] for d in cursor.description], cursor.fetchone()))
        for name in (*_JSON_STUDY_COLUMNS, "settings"):
            row[name] = json.loads(row[name])
        return row

    def set_status(self, status: str) -> None:
        with self._db:
            self._db.execute("UPDATE studies SET status = ?, updated_at = ? WHERE id = 1", (status, time.time()))

    # --- writing -----------------------------------------------------------------------------
    def record_asks(self, asks: Iterable[tuple[int, int, int, np.ndarray]]) -> None:
        """Write asked points (eval_id, generation, tells_before, unit_vector) in one transaction."""
        now = time.time()
        rows = [(int(i), int(g), int(t), now, *map(float, u)) for i, g, t, u in asks]
        with self._db:
            self._db.executemany(f"INSERT INTO asks VALUES ({', '.join('?' * (4 + N_GAINS))})", rows)

    def add_evaluation(self, record: Mapping[str, Any]) -> None:
        """Commit one finished evaluation (keys: ``EVALUATION_COLUMNS``)."""
        values = [record[c] for c in EVALUATION_COLUMNS]
        with self._db:
            self._db.execute(
                f"INSERT INTO evaluations ({', '.join(EVALUATION_COLUMNS)}) VALUES ({', '.join('?' * len(values))})",
                values,
            )

    def save_snapshot(self, tell_count: int, n_asked: int, state: bytes) -> None:
        with self._db:  # only the latest is kept: states grow with the optimiser's archive
            self._db.execute("DELETE FROM snapshots")
            self._db.execute("INSERT INTO snapshots VALUES (?, ?, ?, ?)", (tell_count, n_asked, state, time.time()))

    # --- reading -----------------------------------------------------------------------------
    def count(self) -> int:
        (n,) = self._db.execute("SELECT COUNT(*) FROM evaluations").fetchone()
        return int(n)

    def asks(self) -> list[AskRecord]:
        rows = self._db.execute(
            f"SELECT eval_id, generation, tells_before, {', '.join(UNIT_COLUMNS)} FROM asks ORDER BY eval_id"
        ).fetchall()
        return [AskRecord(r[0], r[1], r[2], np.array(r[3:], dtype=float)) for r in rows]

    def scores_in_tell_order(self) -> list[tuple[int, float]]:
        """(eval_id, score) of every finished evaluation, in the order they were told."""
        return [(int(i), float(s)) for i, s in self._db.execute(
            "SELECT eval_id, score FROM evaluations ORDER BY tell_index"
        )]

    def evaluations(self) -> Any:
        """Every finished evaluation as a pandas DataFrame, one row each, in eval id order."""
        import pandas as pd

        frame = pd.read_sql_query(
            f"SELECT {', '.join(EVALUATION_COLUMNS)} FROM evaluations ORDER BY eval_id", self._db
        )
        frame["success"] = frame["success"].astype(bool)
        return frame

    def best(self) -> dict[str, Any] | None:
        """The best finished evaluation (highest score; the earliest on ties), or None."""
        cursor = self._db.execute(
            f"SELECT {', '.join(EVALUATION_COLUMNS)} FROM evaluations ORDER BY score DESC, tell_index ASC LIMIT 1"
        )
        row = cursor.fetchone()
        if row is None:
            return None
        record = dict(zip(EVALUATION_COLUMNS, row))
        record["success"] = bool(record["success"])
        return record

    def latest_snapshot(self) -> tuple[int, int, bytes] | None:
        row = self._db.execute(
            "SELECT tell_count, n_asked, state FROM snapshots ORDER BY tell_count DESC LIMIT 1"
        ).fetchone()
        return None if row is None else (int(row[0]), int(row[1]), bytes(row[2]))
