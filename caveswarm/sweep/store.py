"""The results store: one SQLite database per sweep, one row per finished run.

WAL mode and one committed transaction per run: a sweep killed at any moment loses only the runs
that were in flight, and SQLite's journal keeps the file consistent (`PRAGMA integrity_check`).
Only the process driving the sweep writes; workers return results to it. A run's row is keyed by
its run key (a hash of its resolved scenario), so a rerun replaces, never duplicates.

Tables: ``meta`` (key/value: the sweep definition, code version, creation time) and ``runs``.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import caveswarm
from caveswarm.errors import ConfigError

SCHEMA_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,
    idx INTEGER NOT NULL,
    params TEXT NOT NULL,
    seed INTEGER NOT NULL,
    scenario TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    metrics TEXT,
    error TEXT,
    started_at REAL,
    duration_s REAL,
    worker TEXT,
    code_version TEXT
);
"""


@dataclass(frozen=True)
class RunRecord:
    """A finished run as stored: parameters, seed, status, metrics (or error) and timing."""

    key: str
    index: int
    params: dict[str, Any]
    seed: int
    status: str
    metrics: dict[str, Any]
    error: str | None
    started_at: float | None
    duration_s: float | None
    worker: str | None
    code_version: str | None
    scenario: dict[str, Any]


def code_version() -> str:
    """``caveswarm.__version__``, plus ``git describe`` of the source tree when there is one."""
    version = caveswarm.__version__
    root = Path(caveswarm.__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return version
    described = out.stdout.strip()
    return f"{version}+{described}" if out.returncode == 0 and described else version


def _dumps(value: Any) -> str:
    # allow_nan: a metric may legitimately be inf or NaN (e.g. time_s of a mission never done);
    # Python's json writes and reads them back as Infinity / NaN. Values are plain already (the
    # runner checks what a run returns).
    return json.dumps(value, sort_keys=True, allow_nan=True)


class Store:
    """A sweep's results database. Use as a context manager, or call `close()`."""

    def __init__(self, path: str | Path, readonly: bool = False):
        self.path = Path(path)
        if readonly and not self.path.is_file():
            raise ConfigError("results", str(self.path), "no such database")
        if not readonly:
            parent = self.path.resolve().parent
            if not parent.is_dir():
                raise ConfigError("--db", str(self.path), f"its folder {parent} does not exist")
        # The sweep lock (see `_lock`), held until `close()`, after the connection closes.
        self._lock_fd, locked = _lock(self.path, readonly)
        mode = "ro" if readonly else "rwc"
        if readonly and locked and not _wal_files(self.path):
            # No writer (we hold the lock that every sweep takes) and no WAL left by a killed
            # one: everything is in the main file, which nobody can change while we read it.
            # `immutable` reads it without the -wal and -shm files a WAL reader would create.
            mode = "ro&immutable=1"
        uri = f"file:{self.path.resolve()}?mode={mode}"
        try:
            self.conn = sqlite3.connect(uri, uri=True, timeout=30.0, isolation_level=None)
            # WAL: readers (a report while the sweep runs) never block the writer; a killed
            # writer leaves only an uncommitted tail in the WAL, which SQLite discards.
            if not readonly:
                self.conn.execute("PRAGMA journal_mode=WAL")
                self.conn.execute("PRAGMA synchronous=NORMAL")
                self.conn.executescript(_SCHEMA)
            self.conn.execute("SELECT count(*) FROM runs").fetchone()
        except sqlite3.DatabaseError as exc:
            self._unlock()
            raise ConfigError(
                "results", str(self.path), f"is not a sweep database ({exc})"
            ) from None

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if getattr(self, "conn", None) is not None:
            self.conn.close()
            self.conn = None
        self._unlock()

    def _unlock(self) -> None:
        # Closed only after SQLite's connection: closing any descriptor of the file drops
        # the process's POSIX locks on it, SQLite's own included.
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    # --- meta ------------------------------------------------------------------------------
    def meta(self) -> dict[str, Any]:
        rows = self.conn.execute("SELECT key, value FROM meta").fetchall()
        return {k: json.loads(v) for k, v in rows}

    def set_meta(self, **items: Any) -> None:
        with self._transaction():
            self.conn.executemany(
                "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                [(k, _dumps(v)) for k, v in items.items()],
            )

    def begin_sweep(self, definition: dict[str, Any], order: dict[str, int]) -> str:
        """Record the sweep (first time) or check that a resumed sweep runs the same function;
        number the stored runs by their place in this sweep (`order`: key -> index). Returns the
        code version, for the rows to come.

        Changing the grid between runs is allowed (new points run, finished ones are kept);
        changing the run function is not, since old and new rows would not be comparable.
        """
        meta = self.meta()
        old = meta.get("sweep")
        if old is not None and old.get("run") != definition.get("run"):
            raise ConfigError(
                "run",
                definition.get("run"),
                f"this database holds runs of {old.get('run')!r}; use another --db",
            )
        now = time.time()
        code = code_version()
        items: dict[str, Any] = {
            "sweep": definition,
            "code_version": code,
            "schema_version": SCHEMA_VERSION,
            "updated_at": now,
        }
        if "created_at" not in meta:
            items["created_at"] = now
        with self._transaction():
            self.conn.executemany(
                "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                [(k, _dumps(v)) for k, v in items.items()],
            )
            # A grown sweep may have moved old points; report order follows the current file.
            self.conn.executemany(
                "UPDATE runs SET idx = ? WHERE key = ?", [(i, k) for k, i in order.items()]
            )
        return code

    # --- runs ------------------------------------------------------------------------------
    def record(
        self,
        result: dict[str, Any],
        params: dict[str, Any],
        index: int,
        scenario: dict[str, Any],
        code: str | None = None,
    ) -> None:
        """Write one finished run (ok or failed) in its own committed transaction."""
        row = (
            result["key"],
            index,
            _dumps(params),
            int(scenario["seed"]),
            _dumps(scenario),
            result["status"],
            _dumps(result.get("metrics") or {}),
            result.get("error"),
            result.get("started_at"),
            result.get("duration_s"),
            result.get("worker"),
            code,
        )
        with self._transaction():
            self.conn.execute(
                "INSERT OR REPLACE INTO runs (key, idx, params, seed, scenario, status, metrics,"
                " error, started_at, duration_s, worker, code_version)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                row,
            )

    def statuses(self) -> dict[str, str]:
        """Run key -> 'ok' or 'failed' for every run stored."""
        return dict(self.conn.execute("SELECT key, status FROM runs").fetchall())

    def runs(self, status: str | None = None) -> list[RunRecord]:
        """Stored runs in sweep order, optionally only 'ok' or 'failed' ones."""
        sql = (
            "SELECT key, idx, params, seed, status, metrics, error, started_at, duration_s,"
            " worker, code_version, scenario FROM runs"
        )
        args: tuple[Any, ...] = ()
        if status is not None:
            sql += " WHERE status = ?"
            args = (status,)
        rows = self.conn.execute(sql + " ORDER BY idx, key", args).fetchall()
        return [
            RunRecord(
                key=r[0],
                index=r[1],
                params=json.loads(r[2]),
                seed=r[3],
                status=r[4],
                metrics=json.loads(r[5]) if r[5] else {},
                error=r[6],
                started_at=r[7],
                duration_s=r[8],
                worker=r[9],
                code_version=r[10],
                scenario=json.loads(r[11]),
            )
            for r in rows
        ]

    def count(self) -> dict[str, int]:
        rows = self.conn.execute("SELECT status, count(*) FROM runs GROUP BY status").fetchall()
        out = {"ok": 0, "failed": 0}
        out.update(dict(rows))
        return out

    def integrity_ok(self) -> bool:
        return self.conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"

    def _transaction(self) -> _Tx:
        return _Tx(self.conn)


def _lock(path: Path, shared: bool) -> tuple[int | None, bool]:
    """The sweep lock: an flock on the database file itself (no lock file to leave behind;
    SQLite's own locks are POSIX locks, which flock does not touch on Linux).

    A sweep (a writer) takes it exclusive and refuses to start while another sweep or a report
    holds it; a reader takes it shared, without waiting: if a sweep is running, the reader
    reads alongside it (WAL), holding no lock. Returns (descriptor, whether the lock is held).
    The kernel drops the lock when its process dies,
    so a killed sweep never leaves the database locked.
    """
    try:
        import fcntl
    except ImportError:  # not on POSIX: no lock, as before
        return None, False
    flags = os.O_RDONLY if shared else os.O_RDWR | os.O_CREAT
    try:
        fd = os.open(path, flags | os.O_CLOEXEC, 0o666)
    except OSError as exc:
        field = "results" if shared else "--db"
        raise ConfigError(field, str(path), f"cannot be opened ({exc.strerror})") from None
    try:
        fcntl.flock(fd, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
    except BlockingIOError:
        if shared:
            return fd, False  # a sweep is writing: read alongside it, holding no lock
        os.close(fd)
        raise ConfigError(
            "--db", str(path),
            "is in use by another sweep (or a report reading it); wait for it to finish, "
            "or give this sweep another --db",
        ) from None  # fmt: skip
    return fd, True


def _wal_files(path: Path) -> bool:
    return any(Path(f"{path}{s}").exists() for s in ("-wal", "-shm"))


class _Tx:
    """BEGIN IMMEDIATE ... COMMIT (ROLLBACK on error): one durable unit of work."""

    def __init__(self, conn: sqlite3.Connection):
        self.conn = conn

    def __enter__(self) -> None:
        self.conn.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type: object, *rest: object) -> None:
        self.conn.execute("ROLLBACK" if exc_type else "COMMIT")
