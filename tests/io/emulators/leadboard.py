"""Lead-board emulator: 250 Hz frames of eight encoder counts and a force value.

An independent encoder of the documented frame (struct layout and the bitwise CRC of the
servo emulator), with the board-specific faults on top of the base ones: frames skipped
(lost on the wire), duplicated, swapped (out of order), one encoder stuck, a board reset.
"""

from __future__ import annotations

import math
import struct
import threading
from collections.abc import Callable, Sequence

from intelligent_lead.io.drivers import ManualClock
from tests.io.emulators.base import PtyEmulator
from tests.io.emulators.servo import crc16

Pose = Callable[[float], Sequence[int]]
"""Emulator time, s → the eight 12-bit counts."""


def lead_frame(seq: int, time_us: int, counts: Sequence[int], force: int, flags: int) -> bytes:
    """One frame as docs/hardware.md lays it out."""
    body = struct.pack(">BHI8HhB", 0x01, seq & 0xFFFF, time_us & 0xFFFFFFFF, *counts, force, flags)
    return b"\xa5\x5a" + body + struct.pack(">H", crc16(body))


def swinging_arm(t: float) -> list[int]:
    """Each joint swings ±200 counts about 2000 at its own rate (all joints move)."""
    return [int(2000 + 200 * math.sin(0.7 * (j + 1) * t)) % 4096 for j in range(8)]


class LeadBoardEmulator(PtyEmulator):
    """The lead's microcontroller: streams from power-up, needs no command.

    Args:
        pose: counts as a function of time (default :func:`swinging_arm`).
        start_seq: first sequence number (near 65535 to test wrapping).
        start_us: board clock at start, µs (near 2^32 to test wrapping).
        period: frame period, s (the board's is 4 ms).
        clock: run on this manual clock (see :class:`~tests.io.emulators.base.PtyEmulator`).
    """

    def __init__(
        self,
        pose: Pose = swinging_arm,
        start_seq: int = 0,
        start_us: int = 0,
        seed: int = 0,
        period: float = 0.004,
        clock: ManualClock | None = None,
    ) -> None:
        super().__init__(period=period, seed=seed, clock=clock)
        self.streaming = True
        self.pose = pose
        self.seq = start_seq
        self.start_us = start_us
        self.force_units = 800  # 8 N at 0.01 N/unit: held
        self.trim = False
        self.stuck: dict[int, int] = {}
        """Joint (0-based) → the count it is frozen on."""
        self.invalid: set[int] = set()
        self.reset_next = False
        self._skip = 0
        self._duplicate = 0
        self._swap = 0
        self._held: bytes | None = None
        self.sent: list[tuple[int, float, tuple[int, ...]]] = []
        """(seq, board time s, counts) of every frame put on the wire."""
        self.frames_lock = threading.Lock()

    def on_bytes(self, data: bytearray) -> None:
        data.clear()  # the board takes no commands

    def skip(self, n: int) -> None:
        """Build but do not send the next ``n`` frames (lost on the wire)."""
        self._skip = n

    def duplicate(self, n: int) -> None:
        """Send each of the next ``n`` frames twice."""
        self._duplicate = n

    def swap(self, n: int) -> None:
        """Swap the next ``n`` pairs of frames (out of order)."""
        self._swap = n

    def next_frame(self) -> bytes:
        t = self.now()
        counts = list(self.pose(t))
        for j, c in self.stuck.items():
            counts[j] = c
        words = [(c & 0x0FFF) | (0x8000 if j in self.invalid else 0) for j, c in enumerate(counts)]
        flags = (1 if self.trim else 0) | (2 if self.reset_next else 0)
        if self.reset_next:
            self.reset_next = False
            self.seq = 0
            self.start_us = -int(t * 1e6)  # the board clock restarts from 0
        time_us = self.start_us + int(t * 1e6)
        frame = lead_frame(self.seq, time_us, words, self.force_units, flags)
        seq = self.seq
        self.seq = (self.seq + 1) & 0xFFFF
        if self._skip > 0:
            self._skip -= 1
            return b""
        with self.frames_lock:
            self.sent.append((seq, (time_us & 0xFFFFFFFF) / 1e6, tuple(counts)))
        if self._duplicate > 0:
            self._duplicate -= 1
            return frame + frame
        if self._swap > 0:
            if self._held is None:
                self._held = frame
                return b""
            held, self._held = self._held, None
            self._swap -= 1
            return frame + held
        return frame
