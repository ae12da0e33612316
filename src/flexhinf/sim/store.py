r"""SQLite store of sweep runs: one row per run, keyed by a hash of its full input.

* WAL journal mode; each finished run is written in its own transaction (``INSERT OR
  IGNORE`` on the primary key), so a process killed at any moment leaves every committed
  run intact and none half-written; re-running a sweep skips the keys already present.
  ``synchronous=NORMAL`` with WAL is durable against a killed process (the OS keeps the
  WAL pages); only an operating-system crash can lose the last commits.
* ``meta`` holds ``schema_version``; opening a database of another schema (or a file that
  is not such a database, or one whose pages are damaged: ``PRAGMA quick_check``) raises
  :class:`~flexhinf.exceptions.DatabaseSchemaError` before anything is written.  A database
  that cannot be written (read-only file, a new file in a read-only folder, a directory)
  raises :class:`~flexhinf.exceptions.OutputPathError`; ``RunStore(path, readonly=True)``
  reads one without writing (``flexhinf sweep status`` / ``export``).
* The CSV export is written atomically (:func:`flexhinf.atomic.write_atomic`: an exclusive
  temporary file with an unpredictable name in the target folder, then :func:`os.replace`):
  a symlink planted in the folder is never followed.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import sqlite3
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..atomic import write_atomic
from ..exceptions import DatabaseSchemaError, OutputPathError
from ..provenance import versions

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    key       TEXT PRIMARY KEY,
    sweep     TEXT NOT NULL,
    task      TEXT NOT NULL,
    params    TEXT NOT NULL,
    status    TEXT NOT NULL,
    metrics   TEXT NOT NULL,
    message   TEXT NOT NULL,
    versions  TEXT NOT NULL,
    started   REAL NOT NULL,
    finished  REAL NOT NULL,
    duration  REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS runs_sweep ON runs (sweep);
"""
_COLUMNS = ("key", "sweep", "task", "params", "status", "metrics", "message", "versions",
            "started", "finished", "duration")


def canonical_json(obj: Any) -> str:
    """Deterministic JSON (sorted keys, no spaces) used for hashing run inputs."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_default)


def _default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def run_key(task: str, params: Mapping[str, Any], task_version: str = "1", *,
            sweep: str | None = None) -> str:
    """SHA-256 of the run's identity: sweep name (if given), task name, task version and all
    parameters.  :func:`~flexhinf.sim.sweep.run_sweep` always passes its sweep name, so two
    sweeps over the same parameters own separate rows."""
    ident: dict[str, Any] = {"task": task, "task_version": task_version,
                             "params": dict(params)}
    if sweep is not None:
        ident["sweep"] = str(sweep)
    return hashlib.sha256(canonical_json(ident).encode()).hexdigest()


@dataclass(frozen=True)
class RunRow:
    """One stored run."""

    key: str
    sweep: str
    task: str
    params: dict[str, Any]
    status: str
    metrics: dict[str, Any]
    message: str
    versions: dict[str, str]
    started: float
    finished: float
    duration: float


class RunStore:
    """A results database (see the module docstring).  Use as a context manager."""

    def __init__(self, path: str | Path, *, readonly: bool = False):
        self.path = Path(path)
        self.readonly = bool(readonly)
        self._check_path()
        self._check_existing()
        if self.readonly:
            self.conn = sqlite3.connect(_ro_uri(self.path), uri=True, timeout=60.0,
                                        isolation_level=None)
            return
        self.conn = sqlite3.connect(str(self.path), timeout=60.0, isolation_level=None)
        try:
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=NORMAL")
            self.conn.execute("BEGIN IMMEDIATE")
            for stmt in _SCHEMA.split(";"):
                if stmt.strip():
                    self.conn.execute(stmt)
            cur = self.conn.execute("SELECT value FROM meta WHERE key='schema_version'")
            row = cur.fetchone()
            if row is None:
                self.conn.execute("INSERT INTO meta VALUES ('schema_version', ?)",
                                  (str(SCHEMA_VERSION),))
                self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('created', ?)",
                                  (time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),))
            self.conn.execute("COMMIT")
        except sqlite3.DatabaseError as exc:
            self.conn.close()
            msg = str(exc)
            if "readonly" in msg or "unable to open" in msg or "disk I/O" in msg:
                raise OutputPathError(f"db {self.path}: cannot be written ({msg}); check that "
                                      "the file and its folder are writable, or choose "
                                      "another --db") from None
            raise DatabaseSchemaError(f"db {self.path}: cannot be used as a results database "
                                      f"({exc})") from None

    def _check_path(self) -> None:
        """Refuse, with the real cause, a path that cannot hold a (writable) database."""
        p = self.path
        if p.is_dir():
            raise OutputPathError(f"db {p}: is a directory; --db must name an SQLite file")
        if self.readonly:
            if not p.is_file():
                raise OutputPathError(f"db {p}: no such file")
            if not os.access(p, os.R_OK):
                raise OutputPathError(f"db {p}: the file is not readable (permissions)")
            return
        parent = p.parent
        if parent.exists() and not parent.is_dir():
            raise OutputPathError(f"db {p}: {parent} is not a directory")
        if not parent.exists():
            try:
                parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputPathError(f"db {p}: cannot create the folder {parent} "
                                      f"({exc.strerror})") from None
        if p.exists() and not os.access(p, os.W_OK):
            raise OutputPathError(f"db {p}: the file is read-only; a sweep writes its results "
                                  "there (make it writable, or choose another --db)")
        if not os.access(parent, os.W_OK | os.X_OK):
            what = "the database" if not p.exists() else "its journal (-wal / -shm files)"
            raise OutputPathError(f"db {p}: the folder {parent} is read-only, so {what} cannot "
                                  "be created there; choose another --db")

    def _check_existing(self) -> None:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return
        try:
            con = sqlite3.connect(_ro_uri(self.path), uri=True, timeout=60.0)
            try:
                tables = {r[0] for r in con.execute(
                    "SELECT name FROM sqlite_master WHERE type='table'")}
                if not tables:
                    return
                if "meta" not in tables or "runs" not in tables:
                    raise DatabaseSchemaError(
                        f"db {self.path}: not a flexhinf results database (tables "
                        f"{sorted(tables)}); choose another --db file")
                row = con.execute("SELECT value FROM meta WHERE key='schema_version'"
                                  ).fetchone()
                cols = [r[1] for r in con.execute("PRAGMA table_info(runs)")]
                check = [r[0] for r in con.execute("PRAGMA quick_check(5)")]
            finally:
                con.close()
        except sqlite3.DatabaseError as exc:
            if "unable to open" in str(exc):
                raise OutputPathError(f"db {self.path}: cannot be opened ({exc}); check the "
                                      "permissions of the file and its folder") from None
            with open(self.path, "rb") as fh:
                header = fh.read(16)
            if header != b"SQLite format 3\x00":
                raise DatabaseSchemaError(f"db {self.path}: not an SQLite database ({exc}); "
                                          "choose another --db file") from None
            raise DatabaseSchemaError(
                f"db {self.path}: the SQLite database is damaged ({exc}); restore it from a "
                "backup, or use a new --db file (sqlite3's .recover can salvage rows)"
            ) from None
        if check != ["ok"]:
            raise DatabaseSchemaError(
                f"db {self.path}: the SQLite database is damaged (integrity check: "
                f"{'; '.join(check)}); restore it from a backup, or use a new --db file")
        found = row[0] if row else None
        if found != str(SCHEMA_VERSION) or tuple(cols) != _COLUMNS:
            raise DatabaseSchemaError(
                f"db {self.path}: written by schema version {found!r} with columns {cols}; "
                f"this flexhinf reads schema version {SCHEMA_VERSION}; export it with the "
                "version that wrote it or use a new --db file")

    # ------------------------------------------------------------------ access
    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self.conn.close()

    def done_keys(self, keys: Iterable[str] | None = None) -> set[str]:
        """Keys already stored (restricted to ``keys`` if given)."""
        if keys is None:
            return {r[0] for r in self.conn.execute("SELECT key FROM runs")}
        want = list(keys)
        out: set[str] = set()
        for i in range(0, len(want), 500):
            chunk = want[i:i + 500]
            q = "SELECT key FROM runs WHERE key IN (" + ",".join("?" * len(chunk)) + ")"
            out.update(r[0] for r in self.conn.execute(q, chunk))
        return out

    def write(self, *, key: str, sweep: str, task: str, params: Mapping[str, Any],
              status: str, metrics: Mapping[str, Any], message: str, started: float,
              finished: float, run_versions: Mapping[str, str] | None = None) -> bool:
        """Insert one finished run in its own transaction; False if the key was present."""
        vals = (key, sweep, task, canonical_json(dict(params)), str(status),
                json.dumps(dict(metrics), default=_default, allow_nan=True), str(message),
                canonical_json(dict(run_versions or versions())), float(started),
                float(finished), float(finished - started))
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            cur = self.conn.execute(
                f"INSERT OR IGNORE INTO runs ({','.join(_COLUMNS)}) VALUES "
                f"({','.join('?' * len(_COLUMNS))})", vals)
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return cur.rowcount == 1

    def delete(self, keys: Iterable[str]) -> int:
        """Remove runs (e.g. errors to retry); returns the number removed."""
        ks = list(keys)
        self.conn.execute("BEGIN IMMEDIATE")
        n = 0
        for k in ks:
            n += self.conn.execute("DELETE FROM runs WHERE key=?", (k,)).rowcount
        self.conn.execute("COMMIT")
        return n

    def rows(self, *, sweep: str | None = None, keys: Iterable[str] | None = None
             ) -> list[RunRow]:
        """Stored runs (all, one sweep, or given keys), in insertion order."""
        q = f"SELECT {','.join(_COLUMNS)} FROM runs"
        args: list[Any] = []
        if sweep is not None:
            q += " WHERE sweep=?"
            args.append(sweep)
        q += " ORDER BY rowid"
        out = [_row(r) for r in self.conn.execute(q, args)]
        if keys is not None:
            want = set(keys)
            out = [r for r in out if r.key in want]
        return out

    def status_counts(self) -> dict[str, dict[str, int]]:
        """{sweep: {status: count}}."""
        out: dict[str, dict[str, int]] = {}
        for sw, st, n in self.conn.execute(
                "SELECT sweep, status, COUNT(*) FROM runs GROUP BY sweep, status"):
            out.setdefault(sw, {})[st] = n
        return out

    def export_csv(self, path: str | Path, *, sweep: str | None = None) -> int:
        """Write one CSV line per run: key, sweep, task, status, params.*, metrics.*."""
        rows = self.rows(sweep=sweep)
        pkeys = sorted({k for r in rows for k in r.params})
        mkeys = sorted({k for r in rows for k in r.metrics})
        p = Path(path)
        if p.is_dir():
            raise OutputPathError(f"--csv {p}: is a directory; give a file name")
        folder = p.parent if str(p.parent) else Path(".")
        if not folder.is_dir():
            raise OutputPathError(f"--csv {p}: the folder {folder} does not exist")
        buf = io.StringIO(newline="")
        w = csv.writer(buf)
        w.writerow(["key", "sweep", "task", "status", "message", "duration"]
                   + [f"param.{k}" for k in pkeys] + [f"metric.{k}" for k in mkeys])
        for r in rows:
            w.writerow([r.key, r.sweep, r.task, r.status, r.message, f"{r.duration:.6g}"]
                       + [_cell(r.params.get(k)) for k in pkeys]
                       + [_cell(r.metrics.get(k)) for k in mkeys])
        try:
            write_atomic(p, buf.getvalue(), mkdir=False)
        except OSError as exc:
            raise OutputPathError(f"--csv {p}: cannot write in {folder} ({exc.strerror})"
                                  ) from None
        return len(rows)


def _ro_uri(path: Path) -> str:
    """Read-only SQLite URI of a path (percent-encoded: '?' or '#' in a name are safe)."""
    return Path(path).resolve().as_uri() + "?mode=ro"


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, dict | list):
        return json.dumps(v)
    return str(v)


def _row(r: tuple) -> RunRow:
    return RunRow(key=r[0], sweep=r[1], task=r[2], params=json.loads(r[3]), status=r[4],
                  metrics=json.loads(r[5]), message=r[6], versions=json.loads(r[7]),
                  started=r[8], finished=r[9], duration=r[10])
