"""The results database: SQLite (stdlib), one row per trial, time series in a child table, committed per trial.

A trial's key is (policy, params JSON, N, D, seed, policy seed, time limit, config overrides, code version); a
sweep skips the keys already stored as 'ok', so rerunning an interrupted sweep resumes it. Failed cells are stored
with their error and tried again on the next run. WAL mode keeps the file consistent through `kill -9`.
"""

from __future__ import annotations

import functools
import json
import sqlite3
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from evaluation.setups import Setup
from evaluation.trial import BEHAVIOURS, Sample, TrialResult

SCHEMA_VERSION = 2
"""2 added the tolerant path test's columns; a version-1 file is upgraded in place on open (its rows get NULL)."""
_ADDED_IN_2 = ("tolerant_success INTEGER", "tolerant_completion_time REAL")
KEY_COLUMNS = ("policy", "params", "n_robots", "prey_distance", "seed", "policy_seed", "time_limit", "config",
               "code_version")
KEYS_PER_QUERY = 500  # SQLite's limit on bound parameters is 999 in its oldest builds
WALL_CLOCK_COLUMNS = ("id", "wall_time", "finished_at")
"""Columns that differ between two runs of the same cells."""

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    id INTEGER PRIMARY KEY,
    key TEXT NOT NULL UNIQUE,
    policy TEXT NOT NULL, params TEXT NOT NULL, n_robots INTEGER NOT NULL, prey_distance REAL,
    seed INTEGER NOT NULL, policy_seed INTEGER, time_limit REAL NOT NULL, config TEXT NOT NULL,
    code_version TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'failed')), error TEXT,
    success INTEGER, completion_time REAL, first_path_time REAL, path_robots TEXT, steps INTEGER, sim_time REAL,
    behaviour_source TEXT, wall_time REAL, finished_at TEXT NOT NULL DEFAULT (datetime('now')),
    {", ".join(_ADDED_IN_2)}
);
CREATE TABLE IF NOT EXISTS samples (
    trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
    time REAL NOT NULL, exploration REAL NOT NULL, chain_robots INTEGER NOT NULL, chain_reach REAL NOT NULL,
    n_chains INTEGER NOT NULL, {", ".join(f"n_{b} INTEGER" for b in BEHAVIOURS)},
    PRIMARY KEY (trial_id, time)
);
"""


def config_json(overrides: dict[str, Any]) -> str:
    """The canonical JSON of a trial's config overrides, as stored in its key ('{}' for the defaults)."""
    return json.dumps(overrides, sort_keys=True)


class StoreError(RuntimeError):
    """The database cannot be used: another schema version, or not a results database."""


_Method = TypeVar("_Method", bound=Callable[..., Any])


def _clear_errors(method: _Method) -> _Method:
    """Turn SQLite's errors for a damaged file (found by a read or write after opening) into a StoreError naming it."""

    @functools.wraps(method)
    def wrapper(self: Store, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except (sqlite3.IntegrityError, sqlite3.ProgrammingError):
            raise
        except sqlite3.DatabaseError as error:
            raise StoreError(f"{self.path} is damaged or not a results database ({error}); restore it from a "
                             "backup, or rerun into a new --db file") from error

    return wrapper  # type: ignore[return-value]


@dataclass(frozen=True)
class TrialKey:
    """Everything that decides a trial's outcome; two equal keys give the same row."""

    policy: str
    params: str  # canonical JSON
    setup: Setup
    seed: int
    policy_seed: int
    time_limit: float
    config: str  # canonical JSON of the config overrides
    code_version: str

    @property
    def text(self) -> str:
        return json.dumps([self.policy, self.params, self.setup.n_robots, self.setup.prey_distance, self.seed,
                           self.policy_seed, self.time_limit, self.config, self.code_version])

    def columns(self) -> dict[str, Any]:
        return {"key": self.text, "policy": self.policy, "params": self.params, "n_robots": self.setup.n_robots,
                "prey_distance": self.setup.prey_distance, "seed": self.seed, "policy_seed": self.policy_seed,
                "time_limit": self.time_limit, "config": self.config, "code_version": self.code_version}


class Store:
    """A results database file; writes go through `add_result` and `add_failure`, one transaction each.

    Opening checks the file: SQLite's `PRAGMA integrity_check`, this project's tables and columns, and the schema
    version; a file that fails is refused with a StoreError and left untouched. A missing file is created, unless
    `read_only` (what reports and exports use: they never write, so they work on a read-only file or folder).
    """

    def __init__(self, path: str | Path, read_only: bool = False) -> None:
        self.path = Path(path)
        self.read_only = read_only
        if self.path.is_dir():
            raise StoreError(f"{self.path} is not a usable SQLite results database: it is a directory")
        exists = self.path.exists()
        if read_only and not exists:
            raise StoreError(f"{self.path} does not exist")
        if exists and self.path.stat().st_size == 0:
            raise StoreError(f"{self.path} is an empty file, not a results database; give a new --db path "
                             "(a missing file is created)")
        try:
            self._db = self._open_read_only() if read_only else sqlite3.connect(self.path, isolation_level=None)
        except sqlite3.Error as error:  # a missing parent folder, no permission
            raise StoreError(f"{self.path} is not a usable SQLite results database: it cannot be opened "
                             f"({error})") from error
        self._db.row_factory = sqlite3.Row
        try:
            if exists:
                self._check()
            else:
                self._create()
            if not read_only:
                self._db.execute("PRAGMA journal_mode=WAL")
                self._db.execute("PRAGMA foreign_keys=ON")
        except (sqlite3.DatabaseError, StoreError) as error:
            self._db.close()
            if isinstance(error, StoreError):
                raise
            raise StoreError(f"{self.path} is not a usable SQLite results database: {error}") from error

    def _open_read_only(self) -> sqlite3.Connection:
        """A connection that cannot write. A WAL database in a folder we cannot write needs SQLite's `immutable`
        mode, which ignores a write-ahead log: used only when there is none (the last writer closed cleanly)."""
        uri = f"{self.path.resolve().as_uri()}?mode=ro"
        db = sqlite3.connect(uri, uri=True, isolation_level=None)
        try:
            db.execute("SELECT count(*) FROM sqlite_master").fetchone()
            return db
        except sqlite3.OperationalError:
            db.close()
            wal = self.path.with_name(self.path.name + "-wal")
            if wal.exists() and wal.stat().st_size > 0:
                raise StoreError(f"{self.path} has unmerged writes in {wal.name}, which SQLite can read only where "
                                 "it may write; copy both files to a writable folder") from None
            return sqlite3.connect(uri + "&immutable=1", uri=True, isolation_level=None)

    def _check(self) -> None:
        """Refuse a damaged file, a database of another project, or another schema version of ours."""
        problems = [r[0] for r in self._db.execute("PRAGMA integrity_check")]
        if problems != ["ok"]:
            raise StoreError(f"{self.path} is damaged (SQLite integrity check: {problems[0]}"
                             f"{f' and {len(problems) - 1} more' if len(problems) > 1 else ''}); restore it from a "
                             "backup, or rerun into a new --db file")
        found = _columns(self._db)
        expected = _expected_columns()
        if "meta" not in found or any(found.get(t) not in (cols, _version_1(t, cols))
                                      for t, cols in expected.items() if t != "meta"):
            tables = ", ".join(sorted(found)) or "none"
            raise StoreError(f"{self.path} is an SQLite database but not an evaluation results database "
                             f"(tables: {tables}; expected {', '.join(sorted(expected))} with this project's columns)")
        row = self._db.execute("SELECT value FROM meta WHERE name='schema_version'").fetchone()
        version = None if row is None else row[0]
        if version == "1" and not self.read_only:
            self._upgrade_from_1()
        elif version != str(SCHEMA_VERSION) and not (version == "1" and self.read_only):
            raise StoreError(f"{self.path} has results schema version {version}, this code reads and writes "
                             f"version {SCHEMA_VERSION}; use a new --db file or the code that wrote it")

    def _create(self) -> None:
        self._db.executescript(f"BEGIN; {_SCHEMA} INSERT INTO meta VALUES ('schema_version', '{SCHEMA_VERSION}'); "
                               "COMMIT;")

    def _upgrade_from_1(self) -> None:
        """Add version 2's columns to a version-1 file, in one transaction (its trials keep NULL there)."""
        added = "; ".join(f"ALTER TABLE trials ADD COLUMN {column}" for column in _ADDED_IN_2)
        self._db.executescript(f"BEGIN; {added}; UPDATE meta SET value = '{SCHEMA_VERSION}' "
                               "WHERE name = 'schema_version'; COMMIT;")

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @_clear_errors
    def code_versions(self) -> set[str]:
        """The code versions of the stored trials."""
        return {r[0] for r in self._db.execute("SELECT DISTINCT code_version FROM trials")}

    def check_code_version(self, version: str) -> None:
        """Refuse to add trials of `version` to a database that holds trials of other code versions: their numbers
        may differ, and a report over both would count the same cell twice."""
        others = sorted(self.code_versions() - {version})
        if others:
            raise StoreError(f"{self.path} holds trials of code version {', '.join(others)}; this code is {version}. "
                             "Use a new --db file for this code, or the code that wrote it")

    @_clear_errors
    def done_keys(self) -> set[str]:
        """Keys of the trials stored as finished ('ok'); failed ones are run again."""
        return {r[0] for r in self._db.execute("SELECT key FROM trials WHERE status='ok'")}

    @_clear_errors
    def add_result(self, key: TrialKey, result: TrialResult) -> None:
        """Store one finished trial and its samples, in one transaction."""
        behaviour_source = "policy" if any(s.behaviours is not None for s in result.samples) else None
        row = {**key.columns(), "status": "ok", "error": None, "success": int(result.success),
               "completion_time": result.completion_time, "first_path_time": result.first_path_time,
               "path_robots": None if result.path_robots is None else json.dumps(result.path_robots),
               "steps": result.steps, "sim_time": result.sim_time, "behaviour_source": behaviour_source,
               "wall_time": result.wall_time, "tolerant_success": int(result.tolerant_success),
               "tolerant_completion_time": result.tolerant_completion_time}
        with self._transaction():
            trial_id = self._replace(row)
            self._db.executemany(
                f"INSERT INTO samples VALUES (?, ?, ?, ?, ?, ?, {', '.join('?' * len(BEHAVIOURS))})",
                [(trial_id, *_sample_values(s)) for s in result.samples])

    @_clear_errors
    def add_failure(self, key: TrialKey, error: str, wall_time: float = 0.0) -> None:
        """Store a cell whose trial raised, with its error text."""
        with self._transaction():
            self._replace({**key.columns(), "status": "failed", "error": error, "wall_time": wall_time})

    def _replace(self, row: dict[str, Any]) -> int:
        self._db.execute("DELETE FROM trials WHERE key = ?", (row["key"],))
        names = ", ".join(row)
        cursor = self._db.execute(f"INSERT INTO trials ({names}) VALUES ({', '.join('?' * len(row))})",
                                  tuple(row.values()))
        return int(cursor.lastrowid)

    def _transaction(self) -> sqlite3.Connection:
        self._db.execute("BEGIN IMMEDIATE")
        return _Commit(self._db)

    @_clear_errors
    def trials(self, where: str = "", params: Iterable[Any] = ()) -> list[dict[str, Any]]:
        """Trial rows as dicts, in key order (stable across runs)."""
        sql = f"SELECT * FROM trials {('WHERE ' + where) if where else ''} ORDER BY key"
        return [dict(r) for r in self._db.execute(sql, tuple(params))]

    def trials_by_key(self, keys: Iterable[str]) -> dict[str, dict[str, Any]]:
        """The stored rows of these keys (key -> row; keys not stored are absent), read in batches of
        `KEYS_PER_QUERY` so that a race's block never reads the whole DB."""
        keys = list(dict.fromkeys(keys))
        rows: dict[str, dict[str, Any]] = {}
        for start in range(0, len(keys), KEYS_PER_QUERY):
            batch = keys[start:start + KEYS_PER_QUERY]
            rows.update((r["key"], r) for r in self.trials(f"key IN ({', '.join('?' * len(batch))})", batch))
        return rows

    @_clear_errors
    def samples(self) -> list[dict[str, Any]]:
        """Sample rows joined with their trial's key, in key and time order."""
        sql = ("SELECT t.key, s.* FROM samples s JOIN trials t ON t.id = s.trial_id ORDER BY t.key, s.time")
        return [dict(r) for r in self._db.execute(sql)]


def _columns(db: sqlite3.Connection) -> dict[str, list[str]]:
    """Table name -> its column names, in order."""
    tables = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")]
    return {t: [c[0] for c in db.execute("SELECT name FROM pragma_table_info(?)", (t,))] for t in tables}


def _version_1(table: str, columns: list[str]) -> list[str]:
    """The columns `table` had in schema version 1 (read, and upgraded in place when opened for writing)."""
    added = {column.split()[0] for column in _ADDED_IN_2} if table == "trials" else set()
    return [c for c in columns if c not in added]


@functools.lru_cache(maxsize=1)
def _expected_columns() -> dict[str, list[str]]:
    """The tables and columns of this schema, read from a database made with it in memory."""
    db = sqlite3.connect(":memory:")
    db.executescript(_SCHEMA)
    columns = _columns(db)
    db.close()
    return columns


class _Commit:
    """Commit on success, roll back on error, for a transaction already begun."""

    def __init__(self, db: sqlite3.Connection) -> None:
        self._db = db

    def __enter__(self) -> sqlite3.Connection:
        return self._db

    def __exit__(self, exc_type: type | None, *exc: object) -> None:
        self._db.execute("COMMIT" if exc_type is None else "ROLLBACK")


def _sample_values(s: Sample) -> tuple[Any, ...]:
    counts = s.behaviours if s.behaviours is not None else (None,) * len(BEHAVIOURS)
    return (s.time, s.exploration, s.chain_robots, s.chain_reach, s.n_chains, *counts)
