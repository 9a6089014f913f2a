"""Wheel servo controller emulator: SET_SPEED/STOP in, 50 Hz ODOMETRY out, 200 ms watchdog."""

from __future__ import annotations

import struct

from intelligent_lead.io.drivers import ManualClock
from tests.io.emulators.base import PtyEmulator


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE, bitwise (independent of the driver's)."""
    crc = 0xFFFF
    for b in data:
        for i in range(8):
            bit = (b >> (7 - i)) & 1
            top = (crc >> 15) & 1
            crc = (crc << 1) & 0xFFFF
            if top ^ bit:
                crc ^= 0x1021
    return crc


def frame(seq: int, cmd: int, payload: bytes) -> bytes:
    """A servo frame."""
    body = bytes((seq, cmd, len(payload))) + payload
    return b"\xaa\x55" + body + struct.pack(">H", crc16(body))


class ServoEmulator(PtyEmulator):
    """Servo controller; the watchdog zeroes the speeds 200 ms after the last SET_SPEED."""

    WATCHDOG_S = 0.2

    def __init__(self, seed: int = 0, clock: ManualClock | None = None) -> None:
        super().__init__(period=0.02, seed=seed, clock=clock)
        self.streaming = True
        self.speeds = (0, 0)
        self.last_command_t = self.now()
        self.watchdog_tripped = False
        self.trips = 0
        self.set_speed_times: list[float] = []
        self.stops = 0
        self.seq = 0
        self.bad_frames = 0
        self.received_seqs: list[int] = []

    def on_bytes(self, data: bytearray) -> None:
        while True:
            start = data.find(b"\xaa\x55")
            if start < 0 or len(data) < start + 5:
                return
            n = data[start + 4]
            if len(data) < start + 7 + n:
                return
            body = bytes(data[start + 2 : start + 5 + n])
            crc = int.from_bytes(data[start + 5 + n : start + 7 + n], "big")
            del data[: start + 7 + n]
            if crc != crc16(body):
                self.bad_frames += 1
                continue
            self.received_seqs.append(body[0])
            cmd, payload = body[1], body[3:]
            if cmd == 0x01 and len(payload) == 4:
                self.speeds = struct.unpack(">hh", payload)
                self.last_command_t = self.now()
                self.set_speed_times.append(self.last_command_t)
                self.watchdog_tripped = False
            elif cmd == 0x02:
                self.speeds = (0, 0)
                self.stops += 1
                self.watchdog_tripped = False

    def on_tick(self) -> None:
        if self.speeds != (0, 0) and self.now() - self.last_command_t > self.WATCHDOG_S:
            self.speeds = (0, 0)
            self.watchdog_tripped = True
            self.trips += 1

    def next_frame(self) -> bytes:
        flags = (1 if self.watchdog_tripped else 0) | (2 if self.speeds == (0, 0) else 0)
        payload = struct.pack(">IhhB", int(self.now() * 1000) & 0xFFFFFFFF, *self.speeds, flags)
        self.seq = (self.seq + 1) & 0xFF
        return frame(self.seq, 0x81, payload)
