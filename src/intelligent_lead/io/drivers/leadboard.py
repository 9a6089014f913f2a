"""The lead's board: eight MAE2 absolute encoders and the force sensor (docs/hardware.md).

A microcontroller at the lead's base measures the PWM duty cycle of the eight US Digital
MAE2-A2 encoders (12 bit, 4 ms period: thesis §2.3) and samples the force sensor, and
streams one fixed-length frame per 4 ms period (250 Hz) at 230400 bit/s, 8N1::

    0xA5 0x5A | type u8 (0x01) | seq u16 | time u32 (µs) | 8 × count u16 | force i16
              | flags u8 | CRC-16 (2 bytes)

All integers big-endian; 30 bytes in all (75 kbit/s at 250 Hz). The CRC is
CRC-16/CCITT-FALSE (the servo frame's) over the bytes from ``type`` to ``flags``. A count
carries the 12-bit value in bits 0-11 and :data:`COUNT_INVALID` (bit 15) when the board
saw no PWM period from that encoder in the last 8 ms (cable, dead encoder). ``force`` is
the load cell in board units (``force_scale`` N per unit after subtracting
``force_offset``). ``flags`` bit 0: the trim button is down; bit 1: the first frame after
a board reset.

The driver (:class:`LeadBoardDriver`) checks every frame and turns it into an
:class:`~intelligent_lead.messages.EncoderReading` and a
:class:`~intelligent_lead.messages.ForceReading` (plus a
:class:`~intelligent_lead.messages.TrimPressed` on a press), stamped on the host clock
through the board's µs counter. It counts frames lost on the wire (a gap in ``seq``),
drops duplicates and frames that arrive out of order, and withholds the encoder reading
while a count is invalid or an encoder is *stuck* (its count unchanged for
``stuck_time`` while the others moved ``stuck_motion`` counts): a reading the forward
kinematics cannot trust is not sent, so the safety supervisor sees the encoders go stale
and stops the robot. Counts wrap at 4096 (a joint passing its zero); ``seq`` wraps at
65536 and the µs clock every 71.6 min.
"""

from __future__ import annotations

import contextlib
import math
import struct
from collections import deque
from dataclasses import dataclass

import numpy as np

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers._common import (
    Clock,
    DecoderStats,
    DeviceClockMapper,
    MonotonicClock,
    SyncFrameDecoder,
    read_available,
)
from intelligent_lead.io.drivers._device import SerialDevice
from intelligent_lead.io.drivers.servo import crc16_ccitt
from intelligent_lead.io.serial_port import SerialPort
from intelligent_lead.messages import EncoderReading, ForceReading, InputMessage, TrimPressed

__all__ = [
    "COUNT_INVALID",
    "FLAG_RESET",
    "FLAG_TRIM",
    "FRAME_SIZE",
    "LeadBoardConfig",
    "LeadBoardDecoder",
    "LeadBoardDriver",
    "LeadBoardFrame",
    "LeadBoardStats",
    "encode_lead_frame",
]

SYNC = b"\xa5\x5a"
FRAME_TYPE = 0x01
N_ENCODERS = 8
COUNTS_PER_REV = 4096
COUNT_MASK = 0x0FFF
COUNT_INVALID = 0x8000
"""Bit 15 of a count: no PWM period seen from this encoder."""
FLAG_TRIM = 0x01
FLAG_RESET = 0x02
_BODY = struct.Struct(">BHI8HhB")
FRAME_SIZE = len(SYNC) + _BODY.size + 2
"""30 bytes."""
_TIME_WRAP_S = 2**32 / 1e6
_SEQ_MOD = 1 << 16


@dataclass(frozen=True, slots=True)
class LeadBoardFrame:
    """One decoded board frame (device units).

    Attributes:
        seq: frame counter, wraps at 65536.
        time_us: board clock, µs (u32, wraps).
        counts: the eight raw count words (12-bit value, bit 15 = invalid).
        force: load-cell value, board units.
        flags: FLAG_TRIM | FLAG_RESET bits.
    """

    seq: int
    time_us: int
    counts: tuple[int, ...]
    force: int
    flags: int


def encode_lead_frame(frame: LeadBoardFrame) -> bytes:
    """The 30 bytes of ``frame`` on the wire.

    Raises:
        DeviceError: a field outside its range or not eight counts.
    """
    if len(frame.counts) != N_ENCODERS:
        raise DeviceError(f"a lead frame carries 8 counts, got {len(frame.counts)}")
    try:
        body = _BODY.pack(
            FRAME_TYPE, frame.seq, frame.time_us, *frame.counts, frame.force, frame.flags
        )
    except struct.error as exc:
        raise DeviceError(f"bad lead frame {frame}: {exc}") from None
    return SYNC + body + struct.pack(">H", crc16_ccitt(body))


class LeadBoardDecoder(SyncFrameDecoder[LeadBoardFrame]):
    """Incremental lead-board frame decoder; never raises on input (drops are counted)."""

    sync = SYNC

    def _frame_length(self) -> int | None:
        buf = self._buffer
        if len(buf) < 3:
            return None
        return FRAME_SIZE if buf[2] == FRAME_TYPE else -1

    def _frame_ok(self, total: int) -> bool:
        buf = self._buffer
        return crc16_ccitt(bytes(buf[2 : total - 2])) == int.from_bytes(buf[total - 2 : total])

    def _make(self, total: int) -> LeadBoardFrame:
        _, seq, time_us, *rest = _BODY.unpack(bytes(self._buffer[2 : total - 2]))
        counts, force, flags = tuple(rest[:N_ENCODERS]), rest[N_ENCODERS], rest[N_ENCODERS + 1]
        return LeadBoardFrame(seq, time_us, counts, force, flags)


@dataclass(frozen=True, slots=True)
class LeadBoardConfig:
    """Settings of :class:`LeadBoardDriver`.

    Attributes:
        baudrate: bit/s (a 30-byte frame every 4 ms needs 75 kbit/s: 230400 leaves room).
        timeout: s without a valid frame before DeviceError (the safety supervisor has
            braked long before: the encoders are stale after 0.1 s).
        read_timeout: serial read timeout, s.
        force_scale: N per board unit.
        force_offset: board units read with no load.
        attach_threshold: force above which the lead counts as held, N.
        release_threshold: force below which it counts as released, N (Schmitt trigger).
        stuck_time: an encoder whose count has not changed for this long, s, while the
            others moved, is stuck; None turns the check off.
        stuck_motion: summed |Δcount| of the other encoders over that time that makes
            the standstill suspicious (150 counts ≈ 13°).
        reorder_window: seq distance, frames, within which a frame older than the newest
            counts as out of order (a larger backward jump is taken as a board reset).
    """

    baudrate: int = 230400
    timeout: float = 0.5
    read_timeout: float = 0.005
    force_scale: float = 0.01
    force_offset: float = 0.0
    attach_threshold: float = 2.0
    release_threshold: float = 1.0
    stuck_time: float | None = 1.0
    stuck_motion: int = 150
    reorder_window: int = 1000

    def __post_init__(self) -> None:
        if not (math.isfinite(self.force_scale) and self.force_scale != 0.0):
            raise DeviceError(f"force_scale must be finite and non-zero, got {self.force_scale}")
        if not self.release_threshold <= self.attach_threshold:
            raise DeviceError("release_threshold must not exceed attach_threshold")
        if self.stuck_time is not None and not self.stuck_time > 0.0:
            raise DeviceError(f"stuck_time must be positive, got {self.stuck_time}")
        if self.stuck_motion < 1 or not 1 <= self.reorder_window < _SEQ_MOD // 2:
            raise DeviceError("stuck_motion must be ≥ 1 and reorder_window in [1, 32768)")


@dataclass(frozen=True, slots=True)
class LeadBoardStats:
    """What the lead driver saw besides the decoder's counters.

    Attributes:
        lost: frames missing from the sequence (gaps in ``seq``).
        duplicates: frames with the seq of the previous one (dropped).
        out_of_order: frames older than the newest one (dropped).
        resets: board resets seen (FLAG_RESET or a large backward seq jump).
        invalid_counts: frames with at least one invalid count (reading withheld).
        stuck_frames: frames withheld because an encoder was stuck.
    """

    lost: int = 0
    duplicates: int = 0
    out_of_order: int = 0
    resets: int = 0
    invalid_counts: int = 0
    stuck_frames: int = 0


def count_step(a: int, b: int) -> int:
    """Shortest signed step from count ``a`` to ``b`` on the 4096-count circle."""
    d = (b - a) % COUNTS_PER_REV
    return d - COUNTS_PER_REV if d >= COUNTS_PER_REV // 2 else d


class _StuckDetector:
    """Flags an encoder frozen on one count while the other encoders move."""

    def __init__(self, stuck_time: float, motion: int) -> None:
        self._time = stuck_time
        self._motion = motion
        self._last: list[int] | None = None
        self._since = [0.0] * N_ENCODERS  # time the count last changed, s
        self._moves: deque[tuple[float, list[int]]] = deque()  # (t, |Δ| per joint)
        self._sums = [0] * N_ENCODERS  # |Δ| per joint summed over the window

    def update(self, t: float, counts: list[int]) -> tuple[int, ...]:
        """Feed one frame's counts at time ``t``, s; the stuck joints (0-based)."""
        if self._last is None:
            self._last = counts
            self._since = [t] * N_ENCODERS
            return ()
        steps = [abs(count_step(a, b)) for a, b in zip(self._last, counts, strict=True)]
        for j, s in enumerate(steps):
            if s:
                self._since[j] = t
            self._sums[j] += s
        self._last = counts
        self._moves.append((t, steps))
        while self._moves and self._moves[0][0] < t - self._time:
            _, old = self._moves.popleft()
            for j, s in enumerate(old):
                self._sums[j] -= s
        total = sum(self._sums)
        return tuple(
            j
            for j in range(N_ENCODERS)
            if t - self._since[j] >= self._time and total - self._sums[j] >= self._motion
        )

    def reset(self) -> None:
        self._last = None
        self._moves.clear()
        self._sums = [0] * N_ENCODERS


class LeadBoardDriver(SerialDevice):
    """Live lead board: :class:`EncoderReading`, :class:`ForceReading`, :class:`TrimPressed`.

    Args:
        port: open serial port (owned by the driver).
        config: settings.
        clock: host clock; the board's µs clock is unwrapped and mapped onto it.

    Raises:
        DeviceError: no valid frame within the timeout after opening.
    """

    def __init__(
        self, port: SerialPort, config: LeadBoardConfig | None = None, clock: Clock | None = None
    ) -> None:
        self.config = config or LeadBoardConfig()
        super().__init__(port, clock or MonotonicClock(), self.config.timeout, "lead")
        self._decoder = LeadBoardDecoder()
        self._time = DeviceClockMapper(_TIME_WRAP_S)
        self._seq: int | None = None
        self._last_us: int | None = None
        self._board_s = 0.0
        self._attached = False
        self._trim_down = False
        self._stuck = (
            None
            if self.config.stuck_time is None
            else _StuckDetector(self.config.stuck_time, self.config.stuck_motion)
        )
        self.stuck_joints: tuple[int, ...] = ()
        """Encoders (0-based) judged stuck at the last frame."""
        self._lost = self._dup = self._ooo = self._resets = self._invalid = self._stuck_n = 0
        try:
            deadline = self._clock.now() + self.config.timeout
            while not self._pending:
                self._pending.extend(self._handle(read_available(port), self._clock.now()))
                if not self._pending and self._clock.now() > deadline:
                    raise DeviceError(
                        f"lead: no valid frame within {self.config.timeout} s "
                        f"(wrong port or baud rate?); stats {self._decoder.stats}"
                    )
            self._last_message_t = self._clock.now()
        except DeviceError:
            self._closed = True
            with contextlib.suppress(DeviceError):
                port.close()
            raise

    @property
    def stats(self) -> DecoderStats:
        """Decoder counters."""
        return self._decoder.stats

    @property
    def board_stats(self) -> LeadBoardStats:
        """Sequence, reset and encoder-health counters."""
        return LeadBoardStats(
            self._lost, self._dup, self._ooo, self._resets, self._invalid, self._stuck_n
        )

    def _accept(self, frame: LeadBoardFrame) -> bool:
        """Sequence bookkeeping: whether ``frame`` is new and in order."""
        if frame.flags & FLAG_RESET or self._seq is None:
            if self._seq is not None:
                self._resets += 1
                if self._stuck is not None:
                    self._stuck.reset()
            self._seq = frame.seq
            self._last_us = None
            return True
        ahead = (frame.seq - self._seq) % _SEQ_MOD
        if ahead == 0:
            self._dup += 1
            return False
        if ahead > _SEQ_MOD - self.config.reorder_window:
            self._ooo += 1
            return False
        if ahead >= _SEQ_MOD // 2:
            # far behind and no reset flag: a reset whose first frame was lost
            self._resets += 1
            self._last_us = None
            if self._stuck is not None:
                self._stuck.reset()
        else:
            self._lost += ahead - 1
        self._seq = frame.seq
        return True

    def _board_time(self, frame: LeadBoardFrame) -> float:
        """The board clock unwrapped, s (the stuck check runs on the board's own time)."""
        if self._last_us is not None:
            self._board_s += ((frame.time_us - self._last_us) % (1 << 32)) / 1e6
        self._last_us = frame.time_us
        return self._board_s

    def _handle(self, data: bytes, host_time: float) -> list[InputMessage]:
        frames = [f for f in self._decoder.feed(data) if self._accept(f)]
        times = self._time.to_host_batch([f.time_us / 1e6 for f in frames], host_time)
        cfg = self.config
        out: list[InputMessage] = []
        for frame, t in zip(frames, times, strict=True):
            counts = [c & COUNT_MASK for c in frame.counts]
            invalid = any(c & COUNT_INVALID for c in frame.counts)
            board_t = self._board_time(frame)
            stuck = () if self._stuck is None else self._stuck.update(board_t, counts)
            self.stuck_joints = stuck
            if invalid:
                self._invalid += 1
            elif stuck:
                self._stuck_n += 1
            else:
                out.append(EncoderReading(t, np.asarray(counts, dtype=np.int64)))
            force = (frame.force - cfg.force_offset) * cfg.force_scale
            if force > cfg.attach_threshold:
                self._attached = True
            elif force < cfg.release_threshold:
                self._attached = False
            out.append(ForceReading(t, force, self._attached))
            trim = bool(frame.flags & FLAG_TRIM)
            if trim and not self._trim_down:
                out.append(TrimPressed(t))
            self._trim_down = trim
        return out
