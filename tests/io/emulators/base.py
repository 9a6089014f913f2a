"""A device emulator with fault injection, on a pseudo-terminal or on a manual clock.

The emulator answers host commands (:meth:`PtyEmulator.on_bytes`) and, while streaming,
sends one frame every ``period`` seconds (:meth:`PtyEmulator.next_frame`). It runs in one
of two ways:

- on the wall clock (the default): a thread serves a pty; the driver under test opens
  :attr:`PtyEmulator.path` (the slave) through pyserial. This exercises the real serial
  path, so its tests must not assert wall-clock durations (a loaded machine stretches them).
- on a :class:`~intelligent_lead.io.drivers.ManualClock`: no thread, no pty. The driver
  talks to :meth:`PtyEmulator.port`, a :class:`~intelligent_lead.io.serial_port.SerialPort`
  that serves the emulator inside each call and, when nothing is waiting, moves the clock
  on to the next frame (at most one read timeout), as a blocking read would. Driver and
  emulator share the clock, so timeouts, watchdogs and stamps are exact and the test
  takes no wall time.
"""

from __future__ import annotations

import abc
import contextlib
import os
import random
import select
import threading
import time
import tty
from enum import Enum
from typing import Any, Protocol

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers import ManualClock


class Fault(Enum):
    """Fault modes applied to streamed frames."""

    NONE = "none"
    STALL = "stall"
    """Send nothing (replies included): the host sees a timeout."""
    UNPLUG = "unplug"
    """Close the master side: the host's reads fail."""
    CORRUPT = "corrupt"
    """Damage one byte of each frame (checksum error)."""
    TRUNCATE = "truncate"
    """Send only the first part of each frame."""
    GARBAGE = "garbage"
    """Send random bytes before each frame."""


class PtyEmulator(abc.ABC):
    """Base class: output queue, faults, and the pty thread or the manual-clock port.

    Args:
        period: streaming period, s.
        seed: seed of the garbage generator.
        clock: run on this manual clock (talk to it through :meth:`port`); None: serve a
            pty from a thread on the monotonic clock.
    """

    def __init__(self, period: float, seed: int = 0, clock: ManualClock | None = None) -> None:
        self.period = period
        self.rng = random.Random(seed)
        self.streaming = False
        self._fault = Fault.NONE
        self._fault_left: int | None = None
        self.faulted_frames = 0
        self._tx = bytearray()
        self._rx = bytearray()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._clock = clock
        self._master: int | None = None
        self._slave: int | None = None
        self.path = ""
        """The pty slave's path (wall-clock emulators only)."""
        if clock is None:
            master, slave = os.openpty()
            tty.setraw(slave)
            self._master, self._slave = master, slave
            os.set_blocking(master, False)
            self.path = os.ttyname(slave)
        self._t0 = self._host_now()
        self._next_t = 0.0
        self._thread = threading.Thread(target=self._run, daemon=True)

    # --- lifecycle -------------------------------------------------------------------
    def start(self) -> PtyEmulator:
        """Start the thread (a no-op on a manual clock); returns self."""
        if self._clock is None:
            self._thread.start()
        return self

    def port(self, read_timeout: float = 0.02) -> EmulatedPort:
        """The serial port of a manual-clock emulator (``read_timeout``: s per empty read)."""
        if self._clock is None:
            raise ValueError("a wall-clock emulator is reached through its pty path")
        return EmulatedPort(self, self._clock, read_timeout)

    def stop(self) -> None:
        """Stop the thread and close both pty ends."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._close_master()
        if self._slave is not None:
            os.close(self._slave)
            self._slave = None

    def _close_master(self) -> None:
        with self._lock:
            if self._master is not None:
                os.close(self._master)
                self._master = None

    def _host_now(self) -> float:
        return time.monotonic() if self._clock is None else self._clock.now()

    def now(self) -> float:
        """Seconds since the emulator was created."""
        return self._host_now() - self._t0

    @property
    def unplugged(self) -> bool:
        """Whether the UNPLUG fault is on (the host's reads and writes fail)."""
        return self._fault is Fault.UNPLUG

    def next_due(self) -> float:
        """Emulator time of the next streamed frame, s (inf when not streaming)."""
        if not self.streaming:
            return float("inf")
        now = self.now()
        return now if now - self._next_t > self.period else self._next_t

    def set_fault(self, fault: Fault, frames: int | None = None) -> None:
        """Apply ``fault`` to the next ``frames`` streamed frames (None: until changed)."""
        with self._lock:
            self._fault = fault
            self._fault_left = frames

    # --- hooks -----------------------------------------------------------------------
    @abc.abstractmethod
    def on_bytes(self, data: bytearray) -> None:
        """Consume complete host commands from ``data`` (in place); reply with send()."""

    @abc.abstractmethod
    def next_frame(self) -> bytes:
        """The next streamed frame."""

    def corrupt(self, frame: bytes) -> bytes:
        """A copy of ``frame`` with a checksum-breaking change (default: flip a bit)."""
        i = len(frame) // 2
        return frame[:i] + bytes((frame[i] ^ 0x01,)) + frame[i + 1 :]

    def on_tick(self) -> None:  # noqa: B027 - optional hook
        """Called every loop iteration (watchdogs)."""

    # --- machinery -------------------------------------------------------------------
    def send(self, data: bytes) -> None:
        """Queue bytes for the host (unless stalled)."""
        if self._fault is Fault.STALL:
            return
        self._tx.extend(data)

    def _faulted(self, frame: bytes) -> bytes:
        with self._lock:
            fault, left = self._fault, self._fault_left
            if fault is not Fault.NONE and left is not None:
                self._fault_left = left - 1
                if self._fault_left <= 0:
                    self._fault, self._fault_left = Fault.NONE, None
        if fault in (Fault.NONE, Fault.STALL, Fault.UNPLUG):
            return frame
        self.faulted_frames += 1
        if fault is Fault.CORRUPT:
            return self.corrupt(frame)
        if fault is Fault.TRUNCATE:
            return frame[: max(1, len(frame) // 2)]
        garbage = bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(1, 40)))
        return garbage + frame

    def serve(self) -> None:
        """Answer the received commands, run the watchdogs, queue the frame that is due."""
        if self._rx:
            self.on_bytes(self._rx)
        self.on_tick()
        now = self.now()
        if self.streaming and now >= self._next_t - 1e-9:  # tolerance: clock sums round
            if now - self._next_t > self.period:
                self._next_t = now  # (re)started streaming: no burst of catch-up frames
            self._next_t += self.period
            frame = self._faulted(self.next_frame())
            self.send(frame)

    def _run(self) -> None:
        self._next_t = self.now()
        while not self._stop.is_set():
            if self._fault is Fault.UNPLUG:
                self._close_master()
                return
            master = self._master
            if master is None:
                return
            readable, _, _ = select.select([master], [], [], 0.002)
            if readable:
                with contextlib.suppress(OSError):  # no slave open right now
                    self._rx.extend(os.read(master, 4096))
            self.serve()
            if self._tx and self._fault is not Fault.STALL:
                try:
                    n = os.write(master, bytes(self._tx[:4096]))
                    del self._tx[:n]
                except (BlockingIOError, OSError):
                    pass
            if len(self._tx) > 1 << 18:
                self._tx.clear()  # host not reading: the device overruns


class EmulatedPort:
    """A :class:`~intelligent_lead.io.serial_port.SerialPort` wired to a manual-clock emulator.

    A write hands the bytes to the emulator (its reply is queued at once); a read serves
    the emulator and, if nothing is waiting, advances the shared clock to the next frame
    or by ``read_timeout``, whichever comes first, as a blocking read would wait.

    Args:
        emulator: the emulator (built with ``clock``).
        clock: the clock shared with the driver under test.
        read_timeout: the port's read timeout, s.
    """

    def __init__(self, emulator: PtyEmulator, clock: ManualClock, read_timeout: float) -> None:
        self._emu = emulator
        self._clock = clock
        self._read_timeout = read_timeout
        self.closed = False

    def _check(self) -> None:
        if self._emu.unplugged:
            raise DeviceError("emulated port: device unplugged")
        if self.closed:
            raise DeviceError("emulated port: port is closed")

    def read(self, n: int) -> bytes:
        """Up to ``n`` bytes; waits (on the clock) for at most the read timeout."""
        self._check()
        emu = self._emu
        emu.serve()
        if not emu._tx:
            wait = min(self._read_timeout, max(0.0, emu.next_due() - emu.now()))
            self._clock.advance(wait)
            emu.serve()
            self._check()
        out = bytes(emu._tx[:n])
        del emu._tx[:n]
        return out

    def write(self, data: bytes) -> int:
        """Hand ``data`` to the emulator."""
        self._check()
        self._emu._rx.extend(data)
        self._emu.serve()
        return len(data)

    def close(self) -> None:
        """Close the port (the emulator keeps its state)."""
        self.closed = True

    @property
    def in_waiting(self) -> int:
        """Bytes the emulator has queued for the host."""
        self._check()
        self._emu.serve()
        return len(self._emu._tx)

    def reset_input_buffer(self) -> None:
        """Discard what the emulator queued."""
        self._check()
        self._emu._tx.clear()


class _Pollable(Protocol):
    def poll(self, timeout: float | None = None) -> list[Any]: ...


def poll_repeatedly(device: _Pollable, step: float = 0.05, attempts: int = 200) -> None:
    """Poll ``device`` in ``step`` s slices ``attempts`` times (a test expects it to raise)."""
    for _ in range(attempts):
        device.poll(step)


def poll_for(
    device: _Pollable, clock: ManualClock, seconds: float, step: float = 0.02
) -> list[Any]:
    """Everything ``device`` decodes in the next ``seconds`` of ``clock`` (``step`` s polls)."""
    out: list[Any] = []
    end = clock.now() + seconds
    while clock.now() < end - 1e-9:
        out += device.poll(min(step, end - clock.now()))
    return out


def hang(emulator: PtyEmulator, clock: ManualClock, seconds: float) -> None:
    """The host stops talking for ``seconds``; the emulated device keeps running."""
    end = clock.now() + seconds
    while clock.now() < end - 1e-9:
        clock.advance(min(emulator.period, end - clock.now()))
        emulator.serve()
