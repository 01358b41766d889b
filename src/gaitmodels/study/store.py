"""The results store of a study: one SQLite file in WAL mode (stdlib :mod:`sqlite3`).

Tables:

* ``meta(key, value)`` — the study definition (JSON), package version, creation time;
* ``trials(trial_id, path, forces, subject_id, mass_kg, leg_length_m, foot_length_m, speed_label, speed_m_s,
  condition, problem)``;
* ``tasks(key, trial_id, analysis, options, status, reason, attempt, current, worker, submitted_at, started_at,
  finished_at, load_s, run_s)`` — status ``pending``, ``running``, ``done``, ``failed`` or ``unprocessable``;
  ``current`` = 1 for the tasks of the last registered definition (the report uses those);
* ``metrics(task_key, name, value)`` — long format, one row per scalar metric;
* ``solver(task_key, stats)`` — JSON (status, iterations, attempts, times, reasons);
* ``trajectories(task_key, npz)`` — compressed ``numpy.savez_compressed`` blob of the task's arrays;
* ``task_notes(task_key, notes)`` — JSON list of the analysis's notes (what it assumed or derived);
* ``trial_info(trial_id, info)`` — JSON of what the reader found in the trial file (reader notes, subject fields
  and sources, marker labels, plates, rates; or the load error), written with the trial's first result.

Each task result is written in ONE transaction (old metrics, solver stats, trajectories and notes of the key
replaced, the task row set to its final status), so a crash or kill loses at most the tasks in flight, and a rerun
skips every task whose status is final. Only the parent process writes (single writer); readers may open the file
at any time.
"""

from __future__ import annotations

import errno
import io
import json
import os
import socket
import sqlite3
import time
import urllib.parse
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gaitmodels.errors import DataFormatError, InvalidParameterError, OutputError
from gaitmodels.io.files import make_output_dir, os_failure, unwritable_reason

__all__ = ["TaskResult", "StudyStore", "RunnerLock", "FINAL_STATUSES", "STATUSES", "pack_arrays",
           "unpack_arrays"]

STATUSES = ("pending", "running", "done", "failed", "unprocessable")
FINAL_STATUSES = ("done", "failed", "unprocessable")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    trial_id TEXT PRIMARY KEY, path TEXT NOT NULL, forces TEXT, subject_id TEXT, mass_kg REAL, leg_length_m REAL,
    foot_length_m REAL, speed_label TEXT, speed_m_s REAL, condition TEXT, problem TEXT, style TEXT);
CREATE TABLE IF NOT EXISTS tasks (
    key TEXT PRIMARY KEY, trial_id TEXT NOT NULL, analysis TEXT NOT NULL, options TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('pending', 'running', 'done', 'failed', 'unprocessable')),
    reason TEXT, attempt INTEGER NOT NULL DEFAULT 0, current INTEGER NOT NULL DEFAULT 1, worker TEXT,
    submitted_at REAL, started_at REAL, finished_at REAL, load_s REAL, run_s REAL);
CREATE INDEX IF NOT EXISTS tasks_status ON tasks (status);
CREATE TABLE IF NOT EXISTS metrics (task_key TEXT NOT NULL, name TEXT NOT NULL, value REAL,
    PRIMARY KEY (task_key, name));
CREATE TABLE IF NOT EXISTS solver (task_key TEXT PRIMARY KEY, stats TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trajectories (task_key TEXT PRIMARY KEY, npz BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS task_notes (task_key TEXT PRIMARY KEY, notes TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trial_info (trial_id TEXT PRIMARY KEY, info TEXT NOT NULL);
"""


def pack_arrays(arrays: Mapping[str, np.ndarray]) -> bytes:
    """Arrays → one compressed ``.npz`` blob."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def unpack_arrays(blob: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@dataclass(frozen=True)
class TaskResult:
    """What a worker sends back for one task (arrays already packed, so the pickle stays small); ``trial_info``
    is set on the first result of a trial's chunk only."""

    key: str
    status: str
    reason: str | None = None
    metrics: Mapping[str, float] = field(default_factory=dict)
    solver: Mapping[str, Any] | None = None
    arrays_npz: bytes | None = None
    worker: str = ""
    started_at: float | None = None
    finished_at: float | None = None
    load_s: float | None = None
    run_s: float | None = None
    notes: tuple[str, ...] = ()
    trial_info: Mapping[str, Any] | None = None


_SQLITE_CAUSE = {  # sqlite3 error code → cause and fix, for the database on a full, read-only or failing disk
    13: "the disk is full; free space or move --db elsewhere (every result written so far is kept)",
    8: "the database or its folder is read-only; copy it to a writable disk or fix the permissions",
    14: "the database (or its -wal/-shm file beside it) cannot be opened for writing; choose a writable folder "
        "for --db",
    10: "a disk I/O error; check the disk, or move --db elsewhere",
    5: "the database is locked by another process; wait for it and run again",
}


def db_failure(exc: sqlite3.Error, path: Path, *, action: str) -> Exception:
    """An sqlite3 error on the study database as a gaitmodels error naming the file, the cause and the fix: a
    full, read-only or failing disk → OutputError, a damaged file → DataFormatError."""
    code = getattr(exc, "sqlite_errorcode", 0) & 0xFF
    if isinstance(exc, sqlite3.OperationalError) and unwritable_reason(path.absolute().parent) == errno.ENOSPC:
        code = 13  # e.g. "disk I/O error" when not even the WAL index fits: the cause is the full disk
    if code in _SQLITE_CAUSE:
        return OutputError(f"--db {path}: cannot {action}: {_SQLITE_CAUSE[code]} (sqlite: {exc})")
    return DataFormatError(f"--db {path}: cannot {action}: not a readable gaitmodels study database ({exc})")


#: ``PRAGMA application_id`` of a gaitmodels study database ("GMST"): any other SQLite file is refused untouched.
APPLICATION_ID = 0x474D5354


def _uri(path: Path, query: str) -> str:
    """SQLite URI of ``path`` (quoted: a '?', '#' or '%' in a file name is part of the name)."""
    return f"file:{urllib.parse.quote(str(path.absolute()))}?{query}"


def _connect_read_only(path: Path) -> sqlite3.Connection:
    """A read-only connection; on a read-only medium, where the WAL index (-shm) cannot be made, an immutable one."""
    try:
        conn = sqlite3.connect(_uri(path, "mode=ro"), uri=True)
        conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return conn
    except sqlite3.OperationalError:
        if unwritable_reason(path.parent) is None:
            raise
        return sqlite3.connect(_uri(path, "immutable=1"), uri=True)


def _check_identity(path: Path) -> None:
    """Refuse, without changing a byte, a file that is not a gaitmodels study database: another program's SQLite
    file, an empty file, not SQLite at all. A database of an earlier gaitmodels (no id yet, but its ``meta``,
    ``trials`` and ``tasks`` tables) is accepted (the id is then set)."""
    if path.stat().st_size == 0:
        raise DataFormatError(f"{path}: the file exists and is empty, so it is not a study database; remove it or "
                              "choose another --db")
    try:
        probe = _connect_read_only(path)
        try:
            app_id = probe.execute("PRAGMA application_id").fetchone()[0]
            tables = {r[0] for r in probe.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            ours = app_id == APPLICATION_ID or (app_id == 0 and {"meta", "trials", "tasks"} <= tables)
        finally:
            probe.close()
    except sqlite3.OperationalError as exc:  # a full or failing disk, not the file's content
        raise db_failure(exc, path, action="open the study database") from exc
    except sqlite3.DatabaseError as exc:
        raise DataFormatError(f"{path}: not a gaitmodels study database ({exc}); choose another --db") from exc
    if not ours:
        raise DataFormatError(f"{path}: an SQLite database of another program (application id {app_id}, tables "
                              f"{', '.join(sorted(tables)[:6]) or 'none'}), not a gaitmodels study; left untouched — "
                              "choose another --db")


class RunnerLock:
    """One runner per study database: an exclusive ``flock`` on ``<db>.lock`` that dies with its holder (a killed
    runner releases it), holding the holder's host, PID and start time for the next runner's message."""

    def __init__(self, db: Path) -> None:
        self.path = db.with_name(db.name + ".lock")
        self.handle: Any = None

    def holder(self) -> str | None:
        """Who runs the study now ("host PID …, since …"), or None when nobody does."""
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not on POSIX: no lock, no claim
            return None
        if not self.path.exists():
            return None
        with open(self.path, encoding="utf-8") as f:  # read-only: works on a read-only disk too
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.seek(0)
                return f.read().strip() or "another process"
            fcntl.flock(f, fcntl.LOCK_UN)
        return None

    def __enter__(self) -> RunnerLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover
            return self
        try:
            self.handle = open(self.path, "a+", encoding="utf-8")  # noqa: SIM115 - held until __exit__
        except OSError as exc:
            raise DataFormatError(f"{self.path}: cannot create the runner lock beside the database ({exc}); put "
                                  "--db on a writable disk") from exc
        try:
            fcntl.flock(self.handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.handle.seek(0)
            who = self.handle.read().strip() or "another process"
            self.handle.close()
            raise InvalidParameterError(f"{self.path.with_suffix('')}: the study is being run by {who}; one runner "
                                        "per database — wait for it to finish (or stop it) and run again") from None
        self.handle.seek(0)
        self.handle.truncate()
        since = time.strftime("%Y-%m-%d %H:%M:%S")
        self.handle.write(f"host {socket.gethostname()} PID {os.getpid()}, since {since}")
        self.handle.flush()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.handle is not None:
            self.handle.seek(0)
            self.handle.truncate()
            self.handle.close()  # closing releases the flock
            self.handle = None


class StudyStore:
    """A study's SQLite database (created on first use). Use as a context manager or call :meth:`close`.

    The database carries its own identity (:data:`APPLICATION_ID`); any other file is refused untouched. With
    ``create=False`` (status, report, export) a database on a read-only disk or without write permission is
    opened read-only (``readonly`` is then True); a full or read-only disk when writing is an OutputError."""

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        self.path = Path(path)
        if not create and not self.path.is_file():
            raise DataFormatError(f"{self.path}: no study database here; run `gaitmodels study run DATA --db FILE`")
        if self.path.exists():
            if not self.path.is_file():
                raise DataFormatError(f"{self.path}: not a regular file, so not a study database; choose "
                                      "another --db")
            _check_identity(self.path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise os_failure(exc, path=self.path, action="create the folder of the study database",
                             option="--db") from exc
        self.readonly = False
        if not create and (unwritable_reason(self.path.parent) is not None or not os.access(self.path, os.W_OK)):
            self.readonly = True
            try:
                self.conn = _connect_read_only(self.path)
            except sqlite3.DatabaseError as exc:
                raise db_failure(exc, self.path, action="open the study database read-only") from exc
            return
        try:
            self.conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self.conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=NORMAL")
            self.conn.executescript(_SCHEMA)
            if "style" not in {r[1] for r in self.conn.execute("PRAGMA table_info(trials)")}:  # older databases
                self.conn.execute("ALTER TABLE trials ADD COLUMN style TEXT")
        except sqlite3.DatabaseError as exc:
            if hasattr(self, "conn"):
                self.conn.close()
            if not create and isinstance(exc, sqlite3.OperationalError):  # e.g. a full disk: read what is there
                try:
                    self.conn, self.readonly = _connect_read_only(self.path), True
                    return
                except sqlite3.Error:
                    pass
            raise db_failure(exc, self.path, action="open the study database") from exc

    def __enter__(self) -> StudyStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.conn.close()

    def _tx(self) -> _Transaction:
        return _Transaction(self.conn, self.path)

    # --- definition ---
    def register(self, definition: Any, tasks: Iterable[Any]) -> None:
        """Record the definition, its trials and tasks (new keys pending; known keys keep their status); the
        tasks of this definition become the ``current`` ones."""
        from gaitmodels.constants import VERSION as __version__

        tasks = list(tasks)
        now = time.time()
        with self._tx() as c:
            c.execute("INSERT OR REPLACE INTO meta VALUES ('definition', ?)", (json.dumps(definition.describe()),))
            c.execute("INSERT OR REPLACE INTO meta VALUES ('gaitmodels_version', ?)", (str(__version__),))
            c.execute("INSERT OR IGNORE INTO meta VALUES ('created', ?)", (repr(now),))
            for t in definition.trials:
                r = t.to_row()
                c.execute("INSERT OR REPLACE INTO trials VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
                          (r["trial_id"], r["path"], r["forces"], r["subject_id"], r["mass_kg"], r["leg_length_m"],
                           r["foot_length_m"], r["speed_label"], r["speed_m_s"], r["condition"], r["problem"],
                           r["style"]))
            c.execute("UPDATE tasks SET current = 0")
            for task in tasks:
                c.execute("INSERT OR IGNORE INTO tasks (key, trial_id, analysis, options, status) VALUES "
                          "(?, ?, ?, ?, 'pending')",
                          (task.key, task.trial.trial_id, task.analysis, task.options_json))
            c.executemany("UPDATE tasks SET current = 1 WHERE key = ?", [(t.key,) for t in tasks])

    def meta(self, key: str) -> Any:
        row = self.conn.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        if row is None:
            return None
        try:
            return json.loads(row[0])
        except json.JSONDecodeError:
            return row[0]

    # --- execution bookkeeping ---
    def to_run(self, keys: Iterable[str], *, retry_failed: bool = False) -> list[str]:
        """The keys among ``keys`` that still need running (pending, or running from an interrupted run; with
        ``retry_failed`` also failed and unprocessable)."""
        todo = ("pending", "running") + (("failed", "unprocessable") if retry_failed else ())
        status = dict(self.conn.execute("SELECT key, status FROM tasks").fetchall())
        return [k for k in keys if status.get(k) in todo]

    def mark_running(self, keys: Iterable[str]) -> None:
        now = time.time()
        with self._tx() as c:
            c.executemany("UPDATE tasks SET status = 'running', attempt = attempt + 1, submitted_at = ? "
                          "WHERE key = ?",
                          [(now, k) for k in keys])

    def write_result(self, r: TaskResult) -> None:
        """Store one task's result atomically (one transaction)."""
        with self._tx() as c:
            for table in ("metrics", "solver", "trajectories", "task_notes"):
                c.execute(f"DELETE FROM {table} WHERE task_key = ?", (r.key,))  # noqa: S608 - fixed table names
            c.executemany("INSERT INTO metrics VALUES (?, ?, ?)",
                          [(r.key, n, None if v is None or not np.isfinite(v) else float(v))
                           for n, v in r.metrics.items()])
            if r.solver is not None:
                c.execute("INSERT INTO solver VALUES (?, ?)", (r.key, json.dumps(r.solver, default=str)))
            if r.arrays_npz is not None:
                c.execute("INSERT INTO trajectories VALUES (?, ?)", (r.key, sqlite3.Binary(r.arrays_npz)))
            if r.notes:
                c.execute("INSERT INTO task_notes VALUES (?, ?)", (r.key, json.dumps(list(r.notes))))
            if r.trial_info is not None:
                c.execute("INSERT OR REPLACE INTO trial_info SELECT trial_id, ? FROM tasks WHERE key = ?",
                          (json.dumps(r.trial_info, default=str), r.key))
            cur = c.execute(
                "UPDATE tasks SET status = ?, reason = ?, worker = ?, started_at = ?, finished_at = ?, load_s = ?, "
                "run_s = ? WHERE key = ?",
                (r.status, r.reason, r.worker, r.started_at, r.finished_at, r.load_s, r.run_s, r.key))
            if cur.rowcount != 1:
                raise DataFormatError(f"{self.path}: result for unknown task {r.key[:12]}")

    # --- reading ---
    def status_counts(self, *, current_only: bool = True) -> dict[str, int]:
        where = "WHERE current = 1" if current_only else ""
        q = f"SELECT status, COUNT(*) FROM tasks {where} GROUP BY status"  # noqa: S608 - fixed clause
        rows = self.conn.execute(q).fetchall()
        return {s: 0 for s in STATUSES} | dict(rows)

    def tasks_frame(self, *, current_only: bool = True) -> pd.DataFrame:
        """Tasks joined with their trials (one row per task); ``notes`` = the analysis's notes as a JSON list."""
        q = ("SELECT t.*, r.path, r.forces, r.subject_id, r.mass_kg, r.leg_length_m, r.foot_length_m, r.speed_label, "
             "r.speed_m_s AS belt_speed_m_s, r.condition, r.style, n.notes FROM tasks t "
             "LEFT JOIN trials r USING (trial_id) LEFT JOIN task_notes n ON n.task_key = t.key"
             + (" WHERE t.current = 1" if current_only else "") + " ORDER BY t.trial_id, t.analysis")
        return pd.read_sql_query(q, self.conn)

    def trials_frame(self) -> pd.DataFrame:
        """The trials as defined (path, partner file, subject values, speed, condition, definition problem)."""
        return pd.read_sql_query("SELECT * FROM trials ORDER BY trial_id", self.conn)

    def metrics_frame(self, *, wide: bool = True, current_only: bool = True) -> pd.DataFrame:
        """Metrics of the tasks; ``wide``: one row per task with a column per metric, plus the task columns."""
        q = ("SELECT m.task_key AS key, m.name, m.value FROM metrics m JOIN tasks t ON t.key = m.task_key"
             + (" WHERE t.current = 1" if current_only else ""))
        long = pd.read_sql_query(q, self.conn)
        if not wide:
            return long
        tasks = self.tasks_frame(current_only=current_only)
        if long.empty:
            return tasks
        table = long.pivot(index="key", columns="name", values="value").reset_index()
        table.columns.name = None
        return tasks.merge(table, on="key", how="left", suffixes=("", "_metric"))

    def solver_frame(self) -> pd.DataFrame:
        rows = self.conn.execute("SELECT task_key, stats FROM solver").fetchall()
        recs = []
        for key, stats in rows:
            d = json.loads(stats)
            recs.append({"key": key} | {k: (json.dumps(v) if isinstance(v, (list, dict)) else v)
                                        for k, v in d.items()})
        return pd.DataFrame(recs)

    def task_notes(self) -> dict[str, list[str]]:
        """Task key → the analysis's notes (tasks without notes are absent)."""
        return {k: json.loads(v) for k, v in self.conn.execute("SELECT task_key, notes FROM task_notes")}

    def trial_info(self) -> dict[str, dict[str, Any]]:
        """Trial id → what the reader found in the file (see the module docstring); trials not loaded yet are
        absent."""
        return {k: json.loads(v) for k, v in self.conn.execute("SELECT trial_id, info FROM trial_info")}

    def trajectories(self, key: str) -> dict[str, np.ndarray]:
        row = self.conn.execute("SELECT npz FROM trajectories WHERE task_key = ?", (key,)).fetchone()
        return {} if row is None else unpack_arrays(row[0])

    def trajectories_frame(self) -> pd.DataFrame:
        """Every stored trajectory, tidy: one row per sample of a task (``task_key``, ``trial_id``, ``analysis``,
        ``sample``), a column per array or array column (``com_m_0``, ``com_m_1``, …; the units are in the names).
        Arrays with another length than the task's longest one-dimensional array are left out."""
        tasks = self.tasks_frame().set_index("key")
        frames = []
        for key, blob in self.conn.execute("SELECT task_key, npz FROM trajectories ORDER BY task_key"):
            arrays = unpack_arrays(blob)
            lengths = [a.shape[0] for a in arrays.values() if a.ndim == 1]
            if not lengths or key not in tasks.index:
                continue
            n = max(lengths)
            cols: dict[str, Any] = {"task_key": key, "trial_id": tasks.at[key, "trial_id"],
                                    "analysis": tasks.at[key, "analysis"], "sample": np.arange(n)}
            for name, a in arrays.items():
                if a.shape[:1] != (n,) or a.ndim > 2:
                    continue
                cols |= {name: a} if a.ndim == 1 else {f"{name}_{j}": a[:, j] for j in range(a.shape[1])}
            frames.append(pd.DataFrame(cols))
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=["task_key", "trial_id", "analysis", "sample"])

    def export(self, out_dir: str | Path, formats: Iterable[str] = ("parquet", "csv")) -> list[Path]:
        """Write ``tasks``, ``metrics`` (wide), ``solver`` and ``trajectories`` (:meth:`trajectories_frame`) tables
        as Parquet and/or CSV; returns the paths."""
        formats = list(formats)
        bad = [f for f in formats if f not in ("parquet", "csv")]
        if bad or not formats:
            raise InvalidParameterError(f"--format {','.join(formats)!r}: unknown export format "
                                        f"{', '.join(bad) or '(none)'}; use parquet, csv or parquet,csv")
        out = make_output_dir(out_dir)
        written = []
        for name, df in (("tasks", self.tasks_frame()), ("metrics", self.metrics_frame()),
                         ("solver", self.solver_frame()), ("trajectories", self.trajectories_frame())):  # fmt: skip
            for fmt in formats:
                p = out / f"{name}.{fmt}"
                try:
                    df.to_parquet(p, index=False) if fmt == "parquet" else df.to_csv(p, index=False)
                except OSError as exc:
                    raise os_failure(exc, path=p, action=f"write the {name} table") from exc
                written.append(p)
        return written


class _Transaction:
    """``BEGIN IMMEDIATE`` … ``COMMIT`` (``ROLLBACK`` on error) on an autocommit connection; a full, read-only or
    failing disk becomes :func:`db_failure`'s error (the transaction rolled back, earlier results intact)."""

    def __init__(self, conn: sqlite3.Connection, path: Path) -> None:
        self.conn, self.path = conn, path

    def __enter__(self) -> sqlite3.Connection:
        try:
            self.conn.execute("BEGIN IMMEDIATE")
        except sqlite3.Error as exc:
            raise db_failure(exc, self.path, action="write to the study database") from exc
        return self.conn

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        try:
            self.conn.execute("COMMIT" if exc_type is None else "ROLLBACK")
        except sqlite3.Error as err:
            if self.conn.in_transaction:
                self.conn.execute("ROLLBACK")
            raise db_failure(err, self.path, action="write to the study database") from err
        if isinstance(exc, sqlite3.Error):
            raise db_failure(exc, self.path, action="write to the study database") from exc
