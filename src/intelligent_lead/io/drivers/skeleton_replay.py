"""Replay a recorded skeleton CSV (the ``ilead lead`` input format) in real time.

The file has ``t`` and the groups ``head_*``, ``left_shoulder_*``, ``right_shoulder_*``,
``torso_*`` (and optionally ``left_wrist_*``, ``right_wrist_*``; ``_x _y _z``, m,
``lead_base``), as docs/lead.md describes; other columns (``wrist_*``, ``enc_*``, IMU) are
ignored. A row whose joint cells are all empty is a frame without the user. Row ``k`` is
handed out when the host clock reaches ``start + (t_k − t_0) / speed`` and is stamped with
that host time, so a recorded session drives ``ilead live`` as the tracker did.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import TracebackType

import numpy as np

from intelligent_lead.errors import DeviceError, LogFormatError
from intelligent_lead.input_files import csv_rows
from intelligent_lead.io.drivers._common import Clock, DecoderStats, MonotonicClock
from intelligent_lead.io.drivers.skeleton import (
    SkeletonConverter,
    SkeletonSourceConfig,
    SkeletonSourceStats,
    TrackedUser,
    TrackerAxes,
    TrackerFrame,
)
from intelligent_lead.messages import InputMessage, Joint

__all__ = ["CsvSkeletonReplay", "read_skeleton_csv"]

_GROUPS = (
    Joint.HEAD,
    Joint.LEFT_SHOULDER,
    Joint.RIGHT_SHOULDER,
    Joint.TORSO,
    Joint.LEFT_WRIST,
    Joint.RIGHT_WRIST,
)


def read_skeleton_csv(path: Path) -> list[TrackerFrame]:
    """The rows of a skeleton CSV as tracker frames (axes ``lead_base``, user 1).

    Raises:
        LogFormatError: unreadable file, no ``t`` or ``torso_x`` column, a bad cell, half
            a group, or time going backwards (with the line number).
    """
    rows = csv_rows(path, "skeleton CSV", LogFormatError)
    if not rows:
        raise LogFormatError(f"{path} is empty (no header)")
    header = rows[0][1]
    index = {name.strip(): k for k, name in enumerate(header)}
    if "t" not in index or "torso_x" not in index:
        raise LogFormatError(f"{path}: a skeleton CSV needs 't' and 'torso_x' columns")
    groups = [j for j in _GROUPS if f"{j.value}_x" in index]
    frames: list[TrackerFrame] = []
    last = -math.inf
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise LogFormatError(f"{path}:{line}: {len(row)} cells, header has {len(header)}")
        try:
            t = float(row[index["t"]])
            if not math.isfinite(t) or t < last:
                raise ValueError(f"t = {row[index['t']]} is not finite or goes backwards")
            last = t
            joints = {}
            for joint in groups:
                cells = [row[index[f"{joint.value}_{ax}"]].strip() for ax in "xyz"]
                if not any(cells):
                    continue
                if not all(cells):
                    raise ValueError(f"incomplete group {joint.value}")
                p = np.array([float(c) for c in cells], dtype=np.float64)
                if not np.all(np.isfinite(p)):
                    raise ValueError(f"{joint.value} is not finite")
                joints[joint] = (p, 1.0)
        except (ValueError, KeyError) as exc:
            raise LogFormatError(f"{path}:{line}: {exc}") from None
        users = (TrackedUser(1, joints),) if Joint.TORSO in joints else ()
        frames.append(TrackerFrame(t, TrackerAxes.LEAD_BASE, users))
    if not frames:
        raise LogFormatError(f"{path} has no rows")
    return frames


class CsvSkeletonReplay:
    """A recorded skeleton CSV as a live skeleton source.

    Args:
        path: the CSV.
        config: confidence settings (the mount is not used: the file is in lead_base).
        clock: host clock.
        speed: replay speed factor (1 = real time).
        loop: start over at the end (otherwise the source goes quiet: the user is lost).
        sleep: sleeper, s (injected for tests).
    """

    def __init__(
        self,
        path: Path,
        config: SkeletonSourceConfig | None = None,
        clock: Clock | None = None,
        speed: float = 1.0,
        loop: bool = False,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise DeviceError(f"replay speed must be positive, got {speed}")
        self.frames = read_skeleton_csv(path)
        self.config = config or SkeletonSourceConfig()
        self._clock = clock or MonotonicClock()
        self._converter = SkeletonConverter(self.config, self._clock, map_clock=False)
        self._speed = speed
        self._loop = loop
        self._sleep = sleep
        self._next = 0
        self._start: float | None = None
        self._closed = False

    @property
    def skeleton_stats(self) -> SkeletonSourceStats:
        """The converter's counters."""
        return self._converter.stats

    @property
    def stats(self) -> DecoderStats:
        """Rows handed out, as decoder counters (for the Device protocol)."""
        return DecoderStats(frames_ok=self._converter.stats.frames)

    @property
    def finished(self) -> bool:
        """Every row has been handed out (never, when looping)."""
        return self._next >= len(self.frames)

    def _due(self, k: int) -> float:
        assert self._start is not None
        span = self.frames[-1].stamp - self.frames[0].stamp + 1.0 / 30.0
        lap, i = divmod(k, len(self.frames))
        offset = self.frames[i].stamp - self.frames[0].stamp + lap * span
        return self._start + offset / self._speed

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        """The rows that fall due within ``timeout`` s (None: 1 s)."""
        if self._closed:
            raise DeviceError("skeleton replay is closed")
        now = self._clock.now()
        if self._start is None:
            self._start = now
        deadline = now + (1.0 if timeout is None else max(0.0, timeout))
        out: list[InputMessage] = []
        while True:
            while (self._loop or not self.finished) and self._due(self._next) <= now:
                due = self._due(self._next)
                frame = self.frames[self._next % len(self.frames)]
                self._next += 1
                msg = self._converter.convert(
                    TrackerFrame(due, frame.axes, frame.users), host_time=due
                )
                if msg is not None:
                    out.append(msg)
            if out or now >= deadline:
                return out
            upcoming = self._due(self._next) if (self._loop or not self.finished) else deadline
            self._sleep(max(0.0, min(upcoming, deadline) - now))
            now = self._clock.now()

    def messages(self) -> Iterator[InputMessage]:
        """All skeletons until the end of the file (or :meth:`close`)."""
        while not self._closed and (self._loop or not self.finished):
            yield from self.poll()

    def close(self) -> None:
        """Stop (idempotent)."""
        self._closed = True

    def __enter__(self) -> CsvSkeletonReplay:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
