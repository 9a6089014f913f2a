"""What a replay compares and writes: values lined up by tick, the differences, the files.

A replay's outputs are compared with the recorded ones tick by tick on the fields of
:data:`COMPARED_FIELDS`. :class:`TickRows` lines both up as the replay goes and hands on
each tick's row once no more values can arrive for it, so a replay keeps a bounded
window of rows, never the whole run; :class:`Differences` keeps the largest difference
per field; :class:`ReplayFiles` writes ``OUT/log`` (the recorded records on their topics,
the replayed outputs under :data:`REPLAY_PREFIX`) and ``OUT/outputs.csv`` record by
record and row by row.
"""

from __future__ import annotations

import contextlib
import csv
import math
import shutil
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import Self

from intelligent_lead.atomic import atomic_write
from intelligent_lead.io.bag import LogRecord, LogWriter
from intelligent_lead.io.ros_convert import seconds_to_ns
from intelligent_lead.messages import LEAD_OUTPUT_VALUES, LeadOutput, VelocityCommand, WheelCommand

__all__ = [
    "COMPARED_FIELDS",
    "COMPARED_NAMES",
    "REPLAY_PREFIX",
    "ROW_WINDOW",
    "Differences",
    "ReplayFiles",
    "Row",
    "TickRows",
    "compared_values",
    "gap",
]

REPLAY_PREFIX = "/replay"
"""Replayed outputs are written under this prefix (``/replay/lead/output`` …)."""

COMPARED_FIELDS: tuple[tuple[str, type, str], ...] = (
    *((name, LeadOutput, name) for name in LEAD_OUTPUT_VALUES[:5]),
    ("linear", VelocityCommand, "linear"),
    ("angular", VelocityCommand, "angular"),
    ("wheel_left", WheelCommand, "left"),
    ("wheel_right", WheelCommand, "right"),
)
"""(column name, output class, attribute) compared tick by tick."""

COMPARED_NAMES: tuple[str, ...] = tuple(name for name, _, _ in COMPARED_FIELDS)
"""The column names of :data:`COMPARED_FIELDS`, in order."""

ROW_WINDOW = 64
"""Ticks a row stays open for values stamped at it that arrive later (a user's bag whose
outputs were received after their stamps); ours arrive at their own tick."""

Row = tuple[float, Mapping[str, float], Mapping[str, float]]
"""(tick time s, recorded values by name, replayed values by name); absent names have none."""


def compared_values(msg: object) -> Iterator[tuple[str, float]]:
    """(name, value) of every compared field that ``msg`` carries."""
    for name, cls, attr in COMPARED_FIELDS:
        if isinstance(msg, cls):
            yield name, float(getattr(msg, attr))


def gap(recorded: float, replayed: float) -> float:
    """|recorded − replayed|; NaN in both counts as equal (0.0), NaN in one only as inf."""
    rec_nan, rep_nan = math.isnan(recorded), math.isnan(replayed)
    if rec_nan or rep_nan:
        return 0.0 if rec_nan and rep_nan else math.inf
    return abs(recorded - replayed)


class Differences:
    """The largest :func:`gap` per compared name, over the ticks the recording has it at."""

    def __init__(self) -> None:
        self._worst: dict[str, float] = {}

    def add(self, row: Row) -> None:
        """Take one tick's row (a name the recording lacks at this tick is not compared)."""
        _, recorded, replayed = row
        for name, value in recorded.items():
            d = gap(value, replayed.get(name, math.nan))
            self._worst[name] = max(self._worst.get(name, 0.0), d)

    @property
    def compared(self) -> tuple[str, ...]:
        """Names the recording has values of, in :data:`COMPARED_FIELDS` order."""
        return tuple(name for name in COMPARED_NAMES if name in self._worst)

    def difference(self, name: str) -> float:
        """Largest difference of ``name`` (0.0 when the recording has no value of it)."""
        return self._worst.get(name, 0.0)

    @property
    def max_difference(self) -> float:
        """Largest difference over every compared name (0.0 if none)."""
        return max(self._worst.values(), default=0.0)


class TickRows:
    """Recorded and replayed values lined up by control tick, handed on row by row.

    Values are filed under the tick of their own stamp (both on the bag's
    integer-nanosecond grid, ``seconds_to_ns``); a value whose stamp is no tick
    of the replay is not compared. A tick's row is handed to ``emit`` once
    :data:`ROW_WINDOW` later ticks have run (or at :meth:`close`), in tick order.

    Args:
        emit: receives each finished row.
    """

    def __init__(self, emit: Callable[[Row], None]) -> None:
        self._emit = emit
        self._open: list[float] = []  # ticks run, not yet handed on (at most ROW_WINDOW)
        self._values: dict[str, dict[int, dict[str, float]]] = {"recorded": {}, "replayed": {}}
        self._done_key = -1  # key of the last tick handed on
        self.ticks = 0
        """Ticks run so far."""

    def recorded(self, msg: object) -> None:
        """A recorded output."""
        self._file("recorded", msg)

    def replayed(self, msg: object) -> None:
        """A replayed output."""
        self._file("replayed", msg)

    def _file(self, which: str, msg: object) -> None:
        values = dict(compared_values(msg))
        if not values:
            return
        key = seconds_to_ns(float(msg.t))  # type: ignore[attr-defined]  # every output has t
        if key <= self._done_key:
            return  # its tick was handed on (or lies before it): not a replayed tick
        self._values[which].setdefault(key, {}).update(values)

    def tick(self, t: float) -> None:
        """The tick at ``t`` (s) has run (its replayed outputs are in)."""
        self._open.append(t)
        self.ticks += 1
        if len(self._open) > ROW_WINDOW:
            self._hand_on(1)

    def close(self) -> None:
        """Hand on every open row."""
        self._hand_on(len(self._open))

    def _hand_on(self, n: int) -> None:
        for t in self._open[:n]:
            key = seconds_to_ns(t)
            for values in self._values.values():
                # values stamped between the previous tick and this one match no tick
                for stale in [k for k in values if k < key]:
                    del values[stale]
            self._emit(
                (t, self._values["recorded"].pop(key, {}), self._values["replayed"].pop(key, {}))
            )
            self._done_key = key
        del self._open[:n]


class ReplayFiles:
    """``OUT/log`` and ``OUT/outputs.csv`` of a replay, written as the replay goes.

    The bag holds the recorded records on their topics (at their bag times) and the
    replayed outputs under :data:`REPLAY_PREFIX` (at their stamps), in the order given;
    the CSV has one row per tick: ``t``, then ``recorded_<name>``, ``replayed_<name>``
    for each name of :data:`COMPARED_FIELDS` (empty where there is no value). The CSV
    appears only when the replay completes; the bag is written record by record, and a
    replay that fails removes it again (and ``OUT`` when it made it), so that a failed
    replay leaves nothing that looks like a result.

    Args:
        out_dir: the output folder (created).
        metadata: the recorded log's metadata strings, copied into the bag.

    Raises:
        LogFormatError: ``OUT/log`` exists already.
        OutputError: the CSV cannot be created.
    """

    def __init__(self, out_dir: str | Path, metadata: Mapping[str, str]) -> None:
        out = Path(out_dir)
        self._made = [p for p in (out, *out.parents) if not p.exists()]
        self.bag = out / "log"
        self.table = out / "outputs.csv"
        self._bag_made = False
        self._stack = contextlib.ExitStack()
        try:
            out.mkdir(parents=True, exist_ok=True)
            with self._stack as stack:
                self._writer = stack.enter_context(LogWriter(self.bag))
                self._bag_made = True
                for key, text in metadata.items():
                    self._writer.set_metadata(key, text)
                table = stack.enter_context(atomic_write(self.table, "w", newline=""))
                self._csv = csv.writer(table)
                pairs = [
                    f"{which}_{n}" for n in COMPARED_NAMES for which in ("recorded", "replayed")
                ]
                self._csv.writerow(["t", *pairs])
                self._stack = stack.pop_all()
        except BaseException:
            self._discard()
            raise

    def recorded(self, record: LogRecord) -> None:
        """Copy a record of the log."""
        self._writer.write(record.value, record.topic, log_time=record.t)

    def replayed(self, topic: str, msg: object) -> None:
        """Write a replayed output of ``topic`` (our name, without the prefix)."""
        t = float(msg.t)  # type: ignore[attr-defined]  # every output has t
        self._writer.write(msg, REPLAY_PREFIX + topic, log_time=t)

    def row(self, row: Row) -> None:
        """Write one tick's row of the CSV."""
        t, recorded, replayed = row
        cells = [repr(float(t))]
        for name in COMPARED_NAMES:
            for values in (recorded, replayed):
                v = values.get(name, math.nan)
                cells.append("" if math.isnan(v) else repr(v))
        self._csv.writerow(cells)

    def close(self) -> None:
        """Finish both files."""
        self._stack.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        # an error discards the unfinished CSV (atomic_write) and the bag
        self._stack.__exit__(exc_type, exc, tb)
        if exc_type is not None:
            self._discard()

    def _discard(self) -> None:
        """Remove the bag this made and the folders it made (those still empty)."""
        if self._bag_made:
            shutil.rmtree(self.bag, ignore_errors=True)
        for folder in self._made:  # innermost first
            with contextlib.suppress(OSError):
                folder.rmdir()
