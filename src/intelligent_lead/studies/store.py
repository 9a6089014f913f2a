"""The sweep's result store: one SQLite row per run, written as results arrive.

The database (stdlib :mod:`sqlite3`, WAL journal, ``synchronous=NORMAL``) has two tables:

* ``meta(key PRIMARY KEY, value)`` — the spec (name, JSON of its expansion size, …);
* ``runs(run_id PRIMARY KEY, idx, status, spec_json, metrics_json, error, wall_time,
  finished_at)`` — one row per finished run, keyed by the run's stable id.

Each result is committed on its own, so a sweep killed at any moment keeps every run that
had finished; rerunning the sweep skips the ids already present (:meth:`ResultStore.done`).
An ``INSERT OR IGNORE`` on the primary key makes a duplicate impossible even if a run were
delivered twice. Only the sweep's driver process writes; workers return results to it.
Non-finite floats are stored as the JSON strings ``"nan"``, ``"inf"``, ``"-inf"`` and read
back as floats.
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.studies.runner import RunResult, RunStatus

__all__ = ["ResultStore", "StoredRun", "decode_json", "encode_json"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    run_id TEXT PRIMARY KEY,
    idx INTEGER NOT NULL,
    status TEXT NOT NULL,
    spec_json TEXT NOT NULL,
    metrics_json TEXT NOT NULL,
    error TEXT NOT NULL,
    wall_time REAL NOT NULL,
    finished_at REAL NOT NULL
);
"""


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


_SPECIAL = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def _restore(value: Any) -> Any:
    if isinstance(value, str) and value in _SPECIAL:
        return _SPECIAL[value]
    if isinstance(value, dict):
        return {k: _restore(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_restore(v) for v in value]
    return value


def encode_json(value: Any) -> str:
    """Strict JSON text (non-finite floats as strings)."""
    return json.dumps(_clean(value), allow_nan=False, sort_keys=True)


def decode_json(text: str) -> Any:
    """Inverse of :func:`encode_json`."""
    return _restore(json.loads(text))


@dataclass(frozen=True, slots=True)
class StoredRun:
    """A row of ``runs``, decoded."""

    run_id: str
    index: int
    status: RunStatus
    spec: dict[str, Any]
    metrics: dict[str, Any]
    error: str
    wall_time: float


class ResultStore:
    """A sweep's SQLite results file (see the module docstring).

    Args:
        path: the database file (created with its folder when missing).
        readonly: open an existing file for reading only.
    """

    def __init__(self, path: Path, *, readonly: bool = False) -> None:
        self.path = path
        if readonly:
            if not path.is_file():
                raise ConfigurationError(f"no results file {path}")
            # as_uri() percent-escapes '#', '?' and '%', which would otherwise end the path
            # part of the URI (and lose mode=ro).
            uri = f"{path.resolve().as_uri()}?mode=ro"
            self._db = sqlite3.connect(uri, uri=True, timeout=30.0)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(path, timeout=30.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(_SCHEMA)
            self._db.commit()
        try:
            self._db.execute("SELECT count(*) FROM runs").fetchone()
        except sqlite3.DatabaseError as exc:
            self._db.close()
            raise ConfigurationError(f"{path} is not a sweep results file: {exc}") from exc

    def close(self) -> None:
        """Close the connection (the data is already committed)."""
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def set_meta(self, key: str, value: Any) -> None:
        """Store a metadata value (JSON)."""
        self._db.execute(
            "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, encode_json(value))
        )
        self._db.commit()

    def meta(self) -> dict[str, Any]:
        """All metadata."""
        rows = self._db.execute("SELECT key, value FROM meta").fetchall()
        return {k: decode_json(v) for k, v in rows}

    def done(self) -> set[str]:
        """Ids of the runs already stored."""
        return {r[0] for r in self._db.execute("SELECT run_id FROM runs")}

    def add(self, result: RunResult) -> bool:
        """Commit one result; False if its id was already stored (nothing written)."""
        cur = self._db.execute(
            "INSERT OR IGNORE INTO runs (run_id, idx, status, spec_json, metrics_json, error, "
            "wall_time, finished_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (
                result.run_id,
                result.index,
                result.status.value,
                encode_json(result.spec),
                encode_json(result.metrics),
                result.error,
                result.wall_time,
                time.time(),
            ),
        )
        self._db.commit()
        return cur.rowcount == 1

    def count(self) -> int:
        """Number of stored runs."""
        return int(self._db.execute("SELECT count(*) FROM runs").fetchone()[0])

    def runs(self) -> Iterator[StoredRun]:
        """Every stored run, in sweep order."""
        for row in self._db.execute(
            "SELECT run_id, idx, status, spec_json, metrics_json, error, wall_time FROM runs "
            "ORDER BY idx"
        ):
            yield StoredRun(
                run_id=row[0],
                index=int(row[1]),
                status=RunStatus(row[2]),
                spec=decode_json(row[3]),
                metrics=decode_json(row[4]),
                error=row[5],
                wall_time=float(row[6]),
            )
