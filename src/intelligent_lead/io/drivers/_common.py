"""What every driver shares: clocks, decoder statistics, device-to-host time mapping."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.serial_port import SerialPort

__all__ = [
    "Clock",
    "DecoderStats",
    "DeviceClockMapper",
    "ManualClock",
    "MonotonicClock",
    "StatsCounter",
    "SyncFrameDecoder",
    "read_available",
]


class Clock(Protocol):
    """The host clock: seconds, monotonic."""

    def now(self) -> float:
        """Current host time, s."""
        ...


class MonotonicClock:
    """:class:`Clock` on ``time.monotonic`` (the default for live devices)."""

    def now(self) -> float:
        """Current host time, s."""
        return time.monotonic()


class ManualClock:
    """A :class:`Clock` that moves only when told (for tests and replays).

    Args:
        start: initial time, s.
    """

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)

    def now(self) -> float:
        """Current time, s."""
        return self._t

    def advance(self, dt: float) -> None:
        """Move the clock forward by ``dt`` ≥ 0 seconds."""
        if not dt >= 0.0:
            raise DeviceError(f"a clock cannot go backwards (dt = {dt})")
        self._t += dt


@dataclass(frozen=True, slots=True)
class DecoderStats:
    """Counters of a frame decoder (a snapshot).

    Attributes:
        frames_ok: frames that passed every check and were decoded.
        checksum_errors: frames dropped because a checksum did not match.
        truncated: frames cut short (a new frame started before this one ended).
        malformed: frames with valid framing but fields that do not parse.
        resyncs: times the decoder had to hunt for the next frame start.
        bytes_discarded: bytes thrown away while resynchronising or dropping frames.
    """

    frames_ok: int = 0
    checksum_errors: int = 0
    truncated: int = 0
    malformed: int = 0
    resyncs: int = 0
    bytes_discarded: int = 0

    @property
    def dropped(self) -> int:
        """Frames dropped for any reason."""
        return self.checksum_errors + self.truncated + self.malformed


class StatsCounter:
    """The mutable counters behind :class:`DecoderStats` (owned by one decoder)."""

    def __init__(self) -> None:
        self.frames_ok = 0
        self.checksum_errors = 0
        self.truncated = 0
        self.malformed = 0
        self.resyncs = 0
        self.bytes_discarded = 0

    def snapshot(self) -> DecoderStats:
        """Frozen copy of the counters."""
        return DecoderStats(
            frames_ok=self.frames_ok,
            checksum_errors=self.checksum_errors,
            truncated=self.truncated,
            malformed=self.malformed,
            resyncs=self.resyncs,
            bytes_discarded=self.bytes_discarded,
        )


class DeviceClockMapper:
    """Map a wrapping device clock onto the host clock.

    The device counter (seconds, wrapping every ``wrap_period``) is unwrapped, then
    shifted by the smallest ``host - device`` offset seen so far: the message with the
    least transport latency defines the offset, so later latency jitter does not move
    the timestamps. The kept offset is let rise by ``max_drift`` seconds per host second,
    so a device clock running slow (crystal tolerance) is followed instead of lagging
    without bound. A jump of the offset by more than ``reset_threshold`` (device reboot,
    counter reset) re-anchors it. Results are strictly increasing.

    Args:
        wrap_period: period of the device counter, s (e.g. 2^24 ms for SCIP).
        reset_threshold: offset growth taken as a device clock reset, s.
        max_drift: largest clock-rate difference followed, s/s (2e-4 = 200 ppm).
    """

    def __init__(
        self, wrap_period: float, reset_threshold: float = 1.0, max_drift: float = 2e-4
    ) -> None:
        if not wrap_period > 0.0:
            raise DeviceError(f"wrap period must be positive, got {wrap_period}")
        if not 0.0 <= max_drift < 0.01:
            raise DeviceError(f"max drift must be in [0, 0.01), got {max_drift}")
        self._wrap = wrap_period
        self._reset = reset_threshold
        self._drift = max_drift
        self._last_host = -float("inf")
        self._last_raw: float | None = None
        self._wraps = 0
        self._offset = 0.0
        self._last_t = -float("inf")

    def _observe(self, device_time: float, host_time: float) -> float:
        if self._last_raw is not None and device_time < self._last_raw - self._wrap / 2:
            self._wraps += 1
        self._last_raw = device_time
        unwrapped = device_time + self._wraps * self._wrap
        offset = host_time - unwrapped
        if self._last_t == -float("inf") or offset > self._offset + self._reset:
            self._offset = offset
        else:
            leak = self._drift * max(0.0, host_time - self._last_host)
            self._offset = min(self._offset + leak, offset)
        self._last_host = host_time
        return unwrapped

    def _stamp(self, unwrapped: float) -> float:
        t = unwrapped + self._offset
        if t <= self._last_t:
            t = self._last_t + 1e-9
        self._last_t = t
        return t

    def to_host(self, device_time: float, host_time: float) -> float:
        """Host-clock time of a message stamped ``device_time`` and received at ``host_time``."""
        return self._stamp(self._observe(device_time, host_time))

    def to_host_batch(self, device_times: list[float], host_time: float) -> list[float]:
        """Host times of messages (in order) that arrived together at ``host_time``.

        The offset is updated from the whole batch before any is stamped, so a burst of
        buffered messages keeps its device spacing instead of collapsing onto host_time.
        """
        unwrapped = [self._observe(d, host_time) for d in device_times]
        return [self._stamp(u) for u in unwrapped]


FrameT = TypeVar("FrameT")


class FrameDecoder(ABC, Generic[FrameT]):
    """The frame-sync base of every driver decoder: bytes in, frames out, drops counted.

    Holds the receive buffer and the :class:`DecoderStats` counters; :meth:`feed` never
    raises on input. Subclasses decide where a frame starts and ends: a sync word and a
    length (:class:`SyncFrameDecoder`: Xsens, servo), start and end bytes
    (:class:`DelimitedFrameDecoder`: StarGazer) or a terminator (the Hokuyo SCIP decoder).
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._stats = StatsCounter()

    @property
    def stats(self) -> DecoderStats:
        """Counters so far."""
        return self._stats.snapshot()

    def _drop(self, n: int) -> None:
        """Remove ``n`` bytes from the buffer's head, counted as discarded."""
        self._stats.bytes_discarded += n
        del self._buffer[:n]

    @abstractmethod
    def feed(self, data: bytes) -> list[FrameT]:
        """Add received bytes; return the frames they complete."""


class DelimitedFrameDecoder(FrameDecoder[FrameT]):
    """Frames between a ``start`` and an ``end`` byte (text protocols).

    Bytes before a ``start`` are a resync; a second ``start`` before the ``end`` cuts the
    first frame short (truncated); a frame longer than ``max_frame`` without its ``end`` is
    malformed. Subclasses parse the body (None: malformed).
    """

    start: bytes = b""
    end: bytes = b""
    max_frame: int = 256

    @abstractmethod
    def _parse(self, body: bytes) -> FrameT | None:
        """The frame of the bytes between start and end (None: malformed)."""

    def feed(self, data: bytes) -> list[FrameT]:
        """Add received bytes; return the frames they complete."""
        s = self._stats
        buf = self._buffer
        buf.extend(data)
        out: list[FrameT] = []
        while buf:
            begin = buf.find(self.start)
            if begin < 0:
                s.resyncs += 1
                self._drop(len(buf))
                break
            if begin > 0:
                s.resyncs += 1
                self._drop(begin)
            end = buf.find(self.end, 1)
            restart = buf.find(self.start, 1)
            if restart > 0 and (end < 0 or restart < end):
                s.truncated += 1
                self._drop(restart)
                continue
            if end < 0:
                if len(buf) > self.max_frame:
                    s.malformed += 1
                    self._drop(len(buf))
                break
            frame = self._parse(bytes(buf[1:end]))
            if frame is None:
                s.malformed += 1
                s.bytes_discarded += end + 1
            else:
                s.frames_ok += 1
                out.append(frame)
            del buf[: end + 1]
        return out


class SyncFrameDecoder(FrameDecoder[FrameT]):
    """Incremental decoder of binary frames that start with ``sync`` and end in a check.

    Never raises on input; every drop is counted in :attr:`stats`. A failed check drops
    one byte and the hunt resumes at the next ``sync``. If another ``sync`` starts inside
    the failed frame, the failed one is taken as cut short (truncated, hunting resumes
    there); otherwise it is a checksum error, and false syncs inside its span are not
    counted again. Subclasses say how long a frame is, whether it is intact, and what it
    decodes to.
    """

    sync: bytes = b""

    def __init__(self) -> None:
        super().__init__()
        self._quiet = 0  # bytes at the buffer's head inside a span already counted bad

    @abstractmethod
    def _frame_length(self) -> int | None:
        """Total length of the frame at the buffer's head; None = incomplete, -1 = invalid."""

    @abstractmethod
    def _frame_ok(self, total: int) -> bool:
        """Whether the ``total`` bytes at the head are an intact frame (its check)."""

    @abstractmethod
    def _make(self, total: int) -> FrameT:
        """The decoded frame of the ``total`` bytes at the head."""

    def _discard(self, n: int) -> None:
        self._stats.bytes_discarded += n
        self._quiet = max(0, self._quiet - n)
        del self._buffer[:n]

    def feed(self, data: bytes) -> list[FrameT]:
        """Add received bytes; return the frames they complete."""
        buf = self._buffer
        s = self._stats
        sync = self.sync
        buf.extend(data)
        out: list[FrameT] = []
        while buf:
            start = buf.find(sync)
            if start < 0:
                keep = 1 if buf[-1] == sync[0] else 0
                if len(buf) - keep > 0:
                    if self._quiet == 0:
                        s.resyncs += 1
                    self._discard(len(buf) - keep)
                break
            if start > 0:
                if self._quiet == 0:
                    s.resyncs += 1
                self._discard(start)
            total = self._frame_length()
            if total is None:
                break
            if total < 0:
                if self._quiet == 0:
                    s.malformed += 1
                self._discard(1)
                continue
            if len(buf) < total:
                break
            if self._frame_ok(total):
                out.append(self._make(total))
                s.frames_ok += 1
                self._quiet = 0
                del buf[:total]
                continue
            if self._quiet == 0:
                inner = buf.find(sync, 2, total)
                if inner > 0:
                    s.truncated += 1
                    self._discard(inner)
                    continue
                s.checksum_errors += 1
                self._quiet = total
            self._discard(1)
        return out


def read_available(port: SerialPort, max_bytes: int = 4096) -> bytes:
    """Read what is waiting (at least one byte or the port's read timeout)."""
    waiting = port.in_waiting
    return port.read(min(max(1, waiting), max_bytes))
