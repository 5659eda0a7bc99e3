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
  * ``evaluations.com_tracking_rms_m`` (schema 4): the CoM tracking the ``success`` objective reads
    (NULL in rows written before; a schema-3 file opened for writing gains the column).
  * ``trials`` (schema 3): one row per walk of an evaluation (its task's trials: success, walked
    time, torque, CoM tracking), so objectives and reports see each trial, not only their mean.
  * ``lost_attempts``: every evaluation whose worker died (an infrastructure failure: the point is
    evaluated again, and never told to the optimiser as a fall).

WAL journal with ``synchronous=NORMAL``: a committed evaluation survives SIGKILL (an OS crash or a
power loss can drop the last commits, never corrupt the file); readers (reports, exports) can read
while a study runs. One writer at a time: opening for writing takes the study's lease
(``walktune.storage.lease``).

A study file is data only. Nothing in it is executed or unpickled: every value read back is
checked (``walktune.storage.records``), and a file holding triggers or views is refused, so a study
received from someone else can at worst be refused with a one-line error. Schema 1 files (before
version 2 added ``lost_attempts``), schema 2 files (before 3 added ``trials``) and schema 3 files
(before 4 added ``evaluations.com_tracking_rms_m``) are read as they are; opening one for writing
migrates it in place (and drops a schema-1 ``snapshots`` table, a
pickled optimiser state that is never read).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import sqlite3
import stat
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from walktune.errors import StudyError
from walktune.files import escape
from walktune.gains import N_GAINS
from walktune.storage.lease import Lease, lock_path
from walktune.storage.records import (
    EVALUATION_COLUMNS,
    GAIN_COLUMNS,
    UNIT_COLUMNS,
    AskRecord,
    EvaluationRecord,
    LostAttempt,
    RecordError,
    StudyStatus,
    TrialRecord,
    best_of,
)
from walktune.storage.study_row import JSON_COLUMNS, RECORD_COLUMNS, STUDY_COLUMNS, StudyRecord

SCHEMA_VERSION = 4
READABLE_VERSIONS = ("1", "2", "3", "4")
_JSON_STUDY_COLUMNS = ("lower", "upper", "options")
T = TypeVar("T")

_LOST_TABLE = """CREATE TABLE IF NOT EXISTS lost_attempts (
    eval_id INTEGER NOT NULL REFERENCES asks(eval_id), attempt INTEGER NOT NULL, worker TEXT NOT NULL,
    detail TEXT NOT NULL, lost_at REAL NOT NULL, final INTEGER NOT NULL
);"""
_TRIALS_TABLE = """CREATE TABLE IF NOT EXISTS trials (
    eval_id INTEGER NOT NULL REFERENCES evaluations(eval_id), trial INTEGER NOT NULL, success INTEGER NOT NULL,
    walked_time_s REAL NOT NULL, duration_s REAL NOT NULL, mean_torque_norm_nm REAL NOT NULL,
    com_tracking_rms_m REAL NOT NULL, failure TEXT NOT NULL, PRIMARY KEY (eval_id, trial)
);"""
TRACKING_COLUMN = "com_tracking_rms_m"  # the column schema 4 added to ``evaluations`` (NULL in older rows)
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
    {", ".join(f"{c} REAL NOT NULL" for c in (*UNIT_COLUMNS, *GAIN_COLUMNS))}, {TRACKING_COLUMN} REAL
);
CREATE INDEX evaluations_score ON evaluations(score DESC);
{_LOST_TABLE}
{_TRIALS_TABLE}
"""
_INSERT_TRIAL = f"INSERT INTO trials VALUES ({', '.join('?' * len(TrialRecord.COLUMNS))})"
MAX_VERDICT_CHARS = 65_536
# Schema 1 kept a pickled optimiser state here; it is never read, and dropped on migration.
_SNAPSHOTS_TABLE = ("CREATE TABLE snapshots (tell_count INTEGER PRIMARY KEY, n_asked INTEGER NOT NULL, "
                    "state BLOB NOT NULL, created_at REAL NOT NULL)")
# Limits checked on open, before any work (a study from someone else may be huge or hold huge texts):
MAX_ROWS = 2_000_000  # asks, evaluations, lost attempts: twice the largest budget (1,000,000)
MAX_TRIAL_ROWS = 20_000_000  # trials: up to 100 per evaluation, but not for a million of them
MAX_STORED_TEXT = 1 << 20  # characters in one stored text (settings JSON, a meta value, a failure detail)
_TEXT_COLUMNS = {"meta": ("key", "value"), "studies": ("settings", "lower", "upper", "options", "algorithm", "objective",
                                                       "robot", "robot_model", "trajectory", "problem", "status",
                                                       "walktune_version"),
                 "evaluations": ("failure", "failure_detail", "worker"), "trials": ("failure",),
                 "lost_attempts": ("worker", "detail")}


def _expected_objects() -> frozenset[tuple[Any, ...]]:
    """(type, name, table, sql) of every object a walktune study may hold, as SQLite stores them:
    what ``_SCHEMA`` creates; schemas 1-3 (``evaluations`` without the tracking column, schema 1's
    ``snapshots``); and such a file migrated in place (the column added by ``ALTER TABLE``)."""
    older = _SCHEMA.replace(f", {TRACKING_COLUMN} REAL\n);", "\n);", 1)
    assert older != _SCHEMA
    found: set[tuple[Any, ...]] = set()
    for script, migrate in ((_SCHEMA, False), (older, False), (older, True)):
        db = sqlite3.connect(":memory:")
        try:
            db.executescript(script)
            db.execute(_SNAPSHOTS_TABLE)
            if migrate:
                db.execute(f"ALTER TABLE evaluations ADD COLUMN {TRACKING_COLUMN} REAL")
            found |= {_canonical(row) for row in db.execute("SELECT type, name, tbl_name, sql FROM sqlite_master")}
        finally:
            db.close()
    return frozenset(found)


def _canonical(row: tuple[Any, ...]) -> tuple[Any, ...]:
    """An object's row with its SQL's whitespace made canonical (SQLite keeps the text as written,
    and its ALTER TABLE rewrites it: the same schema can differ in spaces and line breaks only).
    Our schema has no string literal, so no SQL that differs from it otherwise can match."""
    kind, name, table, sql = row
    if isinstance(sql, str):
        sql = re.sub(r"\s*([(),])\s*", r"\1", re.sub(r"\s+", " ", sql)).strip()
    return kind, name, table, sql


_EXPECTED = _expected_objects()


def _header(path: Path) -> bytes:
    """The first 16 bytes of the regular file ``path`` (opened without blocking: a FIFO is refused)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise StudyError(f"cannot read study {str(path)!r}: {exc.strerror or exc}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise StudyError(f"study {str(path)!r} is not a regular file (a folder, FIFO or device); refused")
        return os.pread(fd, 16, 0)
    finally:
        os.close(fd)


def _check_sidecars(path: Path) -> None:
    """SQLite opens ``-wal``, ``-shm`` and ``-journal`` next to the study and writes them (even a
    reader writes ``-shm``): a link planted there would make it write outside the folder."""
    for suffix in ("-wal", "-shm", "-journal", ".lock"):
        side = path.with_name(path.name + suffix)
        try:
            info = os.lstat(side)
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise StudyError(f"cannot use study {str(path)!r}: {side}: {exc.strerror or exc}") from None
        if not stat.S_ISREG(info.st_mode) or info.st_nlink > 1:
            raise StudyError(f"{side} is a link or a special file; refused (walktune writes no file through a link): "
                             "remove it")


class StudyStore:
    """A study file, open for writing (the engine, holding the study's lease) or reading (reports)."""

    def __init__(self, path: Path, connection: sqlite3.Connection, readonly: bool, lease: Lease | None) -> None:
        self.path = path
        self._db = connection
        self.readonly = readonly
        self._lease = lease

    # --- opening -----------------------------------------------------------------------------
    @staticmethod
    def check_new(path: Path) -> None:
        """Refuse a path that holds something already (checked again under the lease by ``create``;
        callers check it first too, before workers load a robot for nothing)."""
        if path.exists():
            raise StudyError(f"study {str(path)!r} already exists; resume it with --resume or choose another --study")

    @classmethod
    def create(cls, path: str | Path, settings: Mapping[str, Any], walktune_version: str) -> StudyStore:
        """Create a new study file; refuses to overwrite one that exists."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        lease = Lease.acquire(path)
        try:
            cls.check_new(path)
            db = cls._connect(path, readonly=False)
            cls._writer_pragmas(db)
            cls._write_schema(db, settings, walktune_version)
        except BaseException:
            lease.release()
            raise
        return cls(path, db, readonly=False, lease=lease)

    @staticmethod
    def _write_schema(db: sqlite3.Connection, settings: Mapping[str, Any], walktune_version: str) -> None:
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
            values = [*(row[c] for c in STUDY_COLUMNS), json.dumps(dict(settings), sort_keys=True),
                      StudyStatus.CREATED.value, now, now]
            db.execute(
                f"INSERT INTO studies (id, {', '.join(columns)}) VALUES (1, {', '.join('?' * len(columns))})", values
            )

    @classmethod
    def open(cls, path: str | Path, readonly: bool = False) -> StudyStore:
        """Open an existing study (StudyError if missing, unreadable, of another schema or held by
        another writer); opening a schema-1 file for writing migrates it."""
        path = Path(path)
        if not path.exists():
            raise StudyError(f"study {str(path)!r} does not exist")
        # SQLite would turn an empty or foreign file into a database; a FIFO would block the read
        header = _header(path)
        if header != b"SQLite format 3\x00":
            raise StudyError(f"cannot read study {str(path)!r}: not a walktune study file (no SQLite header)")
        _check_sidecars(path)
        lease = None if readonly else Lease.acquire(path)
        db = None
        try:
            try:
                db = cls._connect(path, readonly=readonly)
            except sqlite3.DatabaseError as exc:
                raise StudyError(f"cannot read study {str(path)!r}: not a walktune study file ({exc})") from None
            version, tables = cls._check_schema(path, db)
            if not readonly:  # only now: these pragmas write to the file
                cls._writer_pragmas(db)
            store = cls(path, db, readonly=readonly, lease=lease)
            if not readonly and (version != str(SCHEMA_VERSION) or "snapshots" in tables):
                store._migrate()
            return store
        except BaseException:
            if db is not None:
                db.close()
            if lease is not None:
                lease.release()
            raise

    @staticmethod
    def _check_schema(path: Path, db: sqlite3.Connection) -> tuple[str, set[str]]:
        """Every table, index and constraint is exactly one walktune creates (its SQL compared, not
        only its name: an index with a planted expression or a partial UNIQUE is refused), and no
        table or stored text exceeds the limits, before anything else is read."""
        try:
            objects = db.execute("SELECT type, name, tbl_name, sql FROM sqlite_master").fetchall()
        except sqlite3.DatabaseError as exc:
            raise StudyError(f"cannot read study {str(path)!r}: not a walktune study file ({exc})") from None
        if not any(kind == "table" and name == "meta" for kind, name, _, _ in objects):
            raise StudyError(f"cannot read study {str(path)!r}: not a walktune study file (no meta table)")
        unexpected = sorted(f"{kind} {escape(str(name))[:100]}" for kind, name, table, sql in objects
                            if _canonical((kind, name, table, sql)) not in _EXPECTED)
        if unexpected:
            raise StudyError(f"study {str(path)!r} holds what no walktune study has ({', '.join(unexpected)[:300]}); "
                             "refused")
        tables = {str(name) for kind, name, _, _ in objects if kind == "table"}
        try:
            StudyStore._check_sizes(path, db, tables)
            rows = dict(db.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError as exc:
            raise StudyError(f"cannot read study {str(path)!r}: not a walktune study file ({exc})") from None
        version = rows.get("schema_version")
        if version not in READABLE_VERSIONS:
            raise StudyError(
                f"study {str(path)!r} has schema version {version}, this walktune reads versions "
                f"{', '.join(READABLE_VERSIONS)}"
            )
        return str(version), tables

    @staticmethod
    def _check_sizes(path: Path, db: sqlite3.Connection, tables: set[str]) -> None:
        for table in ("asks", "evaluations", "lost_attempts", "trials"):
            if table not in tables:
                continue
            limit = MAX_TRIAL_ROWS if table == "trials" else MAX_ROWS
            (count,) = db.execute(f"SELECT COUNT(*) FROM (SELECT 1 FROM {table} LIMIT {limit + 1})").fetchone()
            if count > limit:
                raise StudyError(f"study {str(path)!r} has more than {limit:,} rows in {table}; refused (a walktune "
                                 f"study has at most {limit:,})")
        for table, columns in _TEXT_COLUMNS.items():
            if table not in tables:
                continue
            longest = db.execute(f"SELECT {', '.join(f'MAX(LENGTH({c}))' for c in columns)} FROM {table}").fetchone()
            for column, length in zip(columns, longest):
                if length is not None and length > MAX_STORED_TEXT:
                    raise StudyError(f"study {str(path)!r} stores a {table}.{column} of {length:,} characters; refused "
                                     f"(at most {MAX_STORED_TEXT:,})")

    def _migrate(self) -> None:
        """Schema 1 -> 2 -> 3 -> 4: add ``lost_attempts``, ``trials`` and ``evaluations.com_tracking_rms_m``,
        drop the never-read pickled ``snapshots`` (also from a later file someone added it to)."""
        with self._db:
            self._db.execute("DROP TABLE IF EXISTS snapshots")
            self._db.execute(_LOST_TABLE)
            self._db.execute(_TRIALS_TABLE)
            if not self.has_tracking():
                self._db.execute(f"ALTER TABLE evaluations ADD COLUMN {TRACKING_COLUMN} REAL")
            self._db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))

    @staticmethod
    def _connect(path: Path, readonly: bool) -> sqlite3.Connection:
        if readonly:
            # A reader leaves no file behind: with no writer (no lease file) and no unmerged WAL, the
            # file is opened immutable (SQLite then creates no -wal/-shm); else as WAL's readers do.
            wal = path.with_name(path.name + "-wal")
            live = lock_path(path).exists() or (wal.exists() and wal.stat().st_size > 0)
            uri = f"{path.resolve().as_uri()}?mode=ro" + ("" if live else "&immutable=1")
            db = sqlite3.connect(uri, uri=True, timeout=30.0)
        else:
            db = sqlite3.connect(path, timeout=30.0)
        db.execute("PRAGMA trusted_schema=OFF")  # no SQL function with side effects from the file's schema
        return db

    @staticmethod
    def _writer_pragmas(db: sqlite3.Connection) -> None:
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")
        db.execute("PRAGMA foreign_keys=ON")

    def close(self) -> None:
        self._db.close()
        if self._lease is not None:
            self._lease.release()
            self._lease = None

    def __enter__(self) -> StudyStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # --- reading, checked ----------------------------------------------------------------------
    def _read(self, sql: str, convert: Callable[[list[tuple]], T]) -> T:
        """Run a query and convert its rows; an SQLite error or a broken value is a StudyError."""
        with self.checked():
            return convert(self._db.execute(sql).fetchall())

    @contextlib.contextmanager
    def checked(self) -> Iterator[None]:
        """Reading and converting rows inside: an SQLite error or a broken value becomes a StudyError."""
        try:
            yield
        except sqlite3.Error as exc:
            raise StudyError(f"cannot read study {str(self.path)!r}: {exc}") from None
        except (RecordError, ValueError, TypeError, KeyError, IndexError, RecursionError) as exc:
            raise StudyError(f"study {str(self.path)!r} holds an invalid value: {exc}") from None

    def chunks(self, sql: str, rows: int) -> Iterator[list[tuple]]:
        """A query's rows, ``rows`` at a time (a report reads a study of 10^6 rows without holding them);
        the caller converts each chunk inside ``checked()``."""
        with self.checked():
            cursor = self._db.execute(sql)
            while chunk := cursor.fetchmany(rows):
                yield chunk

    def settings(self) -> dict[str, Any]:
        """The study's full settings, as stored (a JSON object; its meaning is checked by the engine)."""
        def convert(rows: list[tuple]) -> dict[str, Any]:
            if len(rows) != 1:
                raise RecordError(f"the studies table must have one row, it has {len(rows)}")
            data = json.loads(rows[0][0])
            if not isinstance(data, dict):
                raise RecordError(f"settings must be a JSON object, got {type(data).__name__}")
            return data

        return self._read("SELECT settings FROM studies WHERE id = 1", convert)

    def study_row(self) -> StudyRecord:
        """The study's row (settings, status, times), checked."""
        def convert(rows: list[tuple]) -> StudyRecord:
            if len(rows) != 1:
                raise RecordError(f"the studies table must have one row, it has {len(rows)}")
            row = dict(zip(RECORD_COLUMNS, rows[0]))
            for name in JSON_COLUMNS:
                row[name] = json.loads(row[name])
            if row.get("status") == StudyStatus.RUNNING.value and not self._writer_alive():
                row["status"] = StudyStatus.INTERRUPTED.value  # its writer died before it could say so (a full disk, SIGKILL)
            return StudyRecord(**row)

        return self._read(f"SELECT {', '.join(RECORD_COLUMNS)} FROM studies WHERE id = 1", convert)

    def _writer_alive(self) -> bool:
        """Whether a writer holds this study's lease (this store's own, or another process's)."""
        if self._lease is not None:
            return True
        try:
            fd = os.open(lock_path(self.path), os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            return False
        except OSError:
            return True
        finally:
            os.close(fd)

    def status(self) -> StudyStatus:
        return self.study_row().status

    def count(self) -> int:
        return self._read("SELECT COUNT(*) FROM evaluations", lambda rows: int(rows[0][0]))

    def asks(self) -> list[AskRecord]:
        """Every asked point in eval-id order; the ids must be 0, 1, 2, ... (no gap)."""
        def convert(rows: list[tuple]) -> list[AskRecord]:
            asks = [AskRecord(r[0], r[1], r[2], r[3:]) for r in rows]
            for expected, ask in enumerate(asks):
                if ask.eval_id != expected:
                    raise RecordError(f"asked points must have the ids 0, 1, 2, ...; id {expected} is missing")
            return asks

        return self._read(
            f"SELECT eval_id, generation, tells_before, {', '.join(UNIT_COLUMNS)} FROM asks ORDER BY eval_id", convert
        )

    def records(self, since: int = 0) -> list[EvaluationRecord]:
        """Every finished evaluation in the order it was told (``tell_index`` 0, 1, 2, ...: checked);
        ``since``: only those told from that index on (a follower reads what is new)."""
        def convert(rows: list[tuple]) -> list[EvaluationRecord]:
            records = [EvaluationRecord.from_row(r) for r in rows]
            for expected, record in enumerate(records, start=since):
                if record.tell_index != expected:
                    raise RecordError(f"tell indexes must be 0, 1, 2, ...; {expected} is missing or repeated")
            return records

        return self._read(f"SELECT {self.evaluation_columns()} FROM evaluations WHERE tell_index >= {int(since)} "
                          "ORDER BY tell_index", convert)

    def evaluation_columns(self, prefix: str = "") -> str:
        """The SELECT list of ``EVALUATION_COLUMNS`` (each name after ``prefix``, a table alias and its dot); a file
        without the tracking column schema 4 added reads it as NULL."""
        old = not self.has_tracking()
        return ", ".join(f"NULL AS {c}" if old and c == TRACKING_COLUMN else f"{prefix}{c}" for c in EVALUATION_COLUMNS)

    def has_tracking(self) -> bool:
        """Whether ``evaluations`` has the column schema 4 added (a read-only older file has not)."""
        return self._read("PRAGMA table_info(evaluations)", lambda rows: any(r[1] == TRACKING_COLUMN for r in rows))

    def check(self, records: list[EvaluationRecord] | None = None) -> None:
        """Read and check everything (rows, asks, lost attempts), and that each finished evaluation
        is the point that was asked under its id (StudyError naming what is wrong); ``records``:
        the evaluations if already read."""
        self.study_row()
        asks = self.asks()
        self.lost_attempts()
        self.trials()
        for record in self.records() if records is None else records:
            if record.eval_id >= len(asks) or not np.allclose(record.unit_vector, asks[record.eval_id].unit_vector,
                                                              rtol=0, atol=1e-12):
                raise StudyError(f"study {str(self.path)!r} is inconsistent: evaluation {record.eval_id} is not "
                                 "the point asked under its id")

    def scores_in_tell_order(self) -> list[tuple[int, float]]:
        """(eval_id, score) of every finished evaluation, in the order they were told."""
        return [(r.eval_id, r.score) for r in self.records()]

    def evaluations(self, records: list[EvaluationRecord] | None = None) -> Any:
        """Every finished evaluation as a pandas DataFrame, one row each, in eval id order (checked);
        ``records``: the evaluations if already read (a report reads them once: 100,000 of them are
        hundreds of MB as objects)."""
        import pandas as pd

        records = self.records() if records is None else records
        frame = pd.DataFrame([r.row() for r in records], columns=list(EVALUATION_COLUMNS))
        frame["success"] = frame["success"].astype(bool)
        for name in ("eval_id", "tell_index", "generation"):
            frame[name] = frame[name].astype(np.int64)
        return frame.sort_values("eval_id", kind="stable").reset_index(drop=True)

    def best(self) -> EvaluationRecord | None:
        """The best finished evaluation (highest score; the earliest told on ties), or None."""
        return best_of(self.records())

    def has_table(self, name: str) -> bool:
        return name in self._read("SELECT name FROM sqlite_master WHERE type = 'table'", lambda rows: {r[0] for r in rows})

    def trials(self, from_eval_id: int | None = None) -> dict[int, tuple[TrialRecord, ...]]:
        """eval_id -> its trials in trial order (none in files before schema 3, nor for lost work);
        ``from_eval_id``: only the trials of evaluations from that id on."""
        if not self.has_table("trials"):
            return {}

        def convert(rows: list[tuple]) -> dict[int, tuple[TrialRecord, ...]]:
            out: dict[int, list[TrialRecord]] = {}
            for row in rows:
                record = TrialRecord.from_row(row)
                out.setdefault(record.eval_id, []).append(record)
            return {eval_id: tuple(trials) for eval_id, trials in out.items()}

        where = "" if from_eval_id is None else f"WHERE eval_id >= {int(from_eval_id)} "
        return self._read(f"SELECT {', '.join(TrialRecord.COLUMNS)} FROM trials {where}ORDER BY eval_id, trial", convert)

    def lost_attempts(self) -> list[LostAttempt]:
        """Every lost attempt (worker died), in the order they happened; none in schema-1 files."""
        if not self.has_table("lost_attempts"):
            return []
        return self._read(
            "SELECT eval_id, attempt, worker, detail, lost_at, final FROM lost_attempts ORDER BY lost_at, eval_id, attempt",
            lambda rows: [LostAttempt(*r) for r in rows],
        )

    # --- writing -----------------------------------------------------------------------------
    def set_status(self, status: StudyStatus) -> None:
        with self._db:
            self._db.execute("UPDATE studies SET status = ?, updated_at = ? WHERE id = 1",
                             (StudyStatus(status).value, time.time()))

    def record_asks(self, asks: Iterable[tuple[int, int, int, Any]]) -> None:
        """Write asked points (eval_id, generation, tells_before, unit_vector) in one transaction."""
        now = time.time()
        records = [AskRecord(int(i), int(g), int(t), tuple(map(float, u))) for i, g, t, u in asks]
        rows = [(r.eval_id, r.generation, r.tells_before, now, *r.unit_vector) for r in records]
        with self._db:
            self._db.executemany(f"INSERT INTO asks VALUES ({', '.join('?' * (4 + N_GAINS))})", rows)

    def add_evaluation(self, record: EvaluationRecord, trials: Iterable[TrialRecord] = ()) -> None:
        """Commit one finished evaluation and its trials, in one transaction."""
        with self._db:
            self._db.execute(
                f"INSERT INTO evaluations ({', '.join(EVALUATION_COLUMNS)}) VALUES ({', '.join('?' * len(EVALUATION_COLUMNS))})",
                record.row(),
            )
            self._db.executemany(_INSERT_TRIAL, [t.row() for t in trials])

    def add_trials(self, trials: Iterable[TrialRecord]) -> None:
        """Commit more trials of an evaluation already stored (a multi-fidelity promotion)."""
        with self._db:
            self._db.executemany(_INSERT_TRIAL, [t.row() for t in trials])

    def record_verdict(self, verdict: Mapping[str, Any]) -> None:
        """Store the held-out verdict (``validation.verdict``) as one JSON value in ``meta`` (no new table:
        files with a verdict keep the schema every reader checks)."""
        text = json.dumps(dict(verdict), sort_keys=True)
        with self._db:
            self._db.execute("INSERT OR REPLACE INTO meta VALUES ('verdict', ?)", (text,))

    def verdict(self) -> dict[str, Any] | None:
        """The stored verdict's JSON object (None without one); its fields are checked by the reader
        (``validation.verdict.Verdict.from_dict``)."""
        rows = self._read("SELECT value FROM meta WHERE key = 'verdict'", lambda rows: rows)
        if not rows:
            return None
        text = rows[0][0]
        if not isinstance(text, str) or len(text) > MAX_VERDICT_CHARS:
            raise StudyError(f"study {str(self.path)!r}: its verdict is not a short JSON text; refused")
        try:
            value = json.loads(text)
        except ValueError:
            raise StudyError(f"study {str(self.path)!r}: its verdict is not JSON; refused") from None
        if not isinstance(value, dict):
            raise StudyError(f"study {str(self.path)!r}: its verdict is not a JSON object; refused")
        return value

    def add_lost_attempt(self, lost: LostAttempt) -> None:
        with self._db:
            self._db.execute(
                "INSERT INTO lost_attempts VALUES (?, ?, ?, ?, ?, ?)",
                (lost.eval_id, lost.attempt, lost.worker, lost.detail, lost.lost_at, int(lost.final)),
            )
