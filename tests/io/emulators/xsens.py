"""Xsens MTi emulator: config/measurement states, MTData2 at 100 Hz (independent encoder)."""

from __future__ import annotations

import math
import struct

from intelligent_lead.io.drivers import ManualClock
from tests.io.emulators.base import PtyEmulator


def message(mid: int, data: bytes = b"") -> bytes:
    """An Xbus message (standard or extended length)."""
    if len(data) < 255:
        body = bytes((0xFF, mid, len(data))) + data
    else:
        body = bytes((0xFF, mid, 0xFF)) + struct.pack(">H", len(data)) + data
    return b"\xfa" + body + bytes(((256 - sum(body) % 256) % 256,))


class XsensEmulator(PtyEmulator):
    """Xsens MTi in config mode until GoToMeasurement.

    Args:
        start_ticks: initial SampleTimeFine (near 2^32 to test wrapping).
    """

    DEVICE_ID = 0x03780123

    def __init__(
        self, start_ticks: int = 0, seed: int = 0, clock: ManualClock | None = None
    ) -> None:
        super().__init__(period=0.01, seed=seed, clock=clock)
        self.start_ticks = start_ticks
        self.counter = 0
        self.output_configuration = b""
        self.sent: list[tuple[int, tuple[float, ...], tuple[float, ...], tuple[float, ...]]] = []
        """(SampleTimeFine, acceleration, rate of turn, magnetic field) as float32 values."""

    def on_bytes(self, data: bytearray) -> None:
        while True:
            start = data.find(b"\xfa\xff")
            if start < 0 or len(data) < start + 4:
                return
            n = data[start + 3]
            if len(data) < start + 5 + n:
                return
            mid = data[start + 2]
            payload = bytes(data[start + 4 : start + 4 + n])
            del data[: start + 5 + n]
            self._command(mid, payload)

    def _command(self, mid: int, payload: bytes) -> None:
        if mid == 0x30:
            self.streaming = False
            self.send(message(0x31))
        elif mid == 0x00:
            self.send(message(0x01, struct.pack(">I", self.DEVICE_ID)))
        elif mid == 0xC0:
            self.output_configuration = payload
            self.send(message(0xC1, payload))
        elif mid == 0x10:
            self.streaming = True
            self.send(message(0x11))
        else:
            self.send(message(0x42, b"\x04"))  # invalid message

    def next_frame(self) -> bytes:
        k = self.counter
        self.counter += 1
        ticks = (self.start_ticks + int(self.now() * 10000)) % (1 << 32)
        acc = (0.1 * math.sin(0.1 * k), -0.2, 9.81)
        gyro = (0.01, -0.02 * math.cos(0.05 * k), 0.5)
        mag = (0.3, 0.0, -0.9)
        quat = (1.0, 0.0, 0.0, 0.0)
        f32 = [struct.unpack(">3f", struct.pack(">3f", *v)) for v in (acc, gyro, mag)]
        self.sent.append((ticks, f32[0], f32[1], f32[2]))
        data = struct.pack(">HBH", 0x1020, 2, k & 0xFFFF)
        data += struct.pack(">HBI", 0x1060, 4, ticks)
        data += struct.pack(">HB4f", 0x2010, 16, *quat)
        data += struct.pack(">HB3f", 0x4020, 12, *acc)
        data += struct.pack(">HB3f", 0x8020, 12, *gyro)
        data += struct.pack(">HB3f", 0xC020, 12, *mag)
        return message(0x36, data)
