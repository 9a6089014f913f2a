"""Wheel servo controller over RS-232: our own binary frame (docs/drivers.md).

Frame, both directions::

    0xAA 0x55 | seq u8 | cmd u8 | len u8 | payload (len bytes) | CRC-16 (2 bytes, big-endian)

The CRC is CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection,
no final XOR; check value of ``b"123456789"`` = 0x29B1) over seq, cmd, len and payload.
Integers are big-endian; ``len`` ≤ 32.

Commands (host → controller): ``0x01`` SET_SPEED, payload int16 left, int16 right rim
speed, mm/s; ``0x02`` STOP, no payload. Feedback (controller → host, 50 Hz):
``0x81`` ODOMETRY, payload u32 controller time (ms, wraps), int16 left, int16 right
measured rim speed (mm/s), u8 flags (bit 0: the watchdog stopped the wheels since the
last command; bit 1: wheels stopped).

Watchdog: the controller stops the wheels when no SET_SPEED arrived for 200 ms. The
driver repeats the last command every ``keepalive_period`` (≥ 10 Hz) from its polling
loop, so a stuck host program stops the robot; :meth:`ServoDriver.close` sends STOP.
"""

from __future__ import annotations

import contextlib
import math
import struct
import threading
from dataclasses import dataclass
from enum import IntEnum

from intelligent_lead.errors import DeviceError, InvalidInputError
from intelligent_lead.io.drivers._common import (
    Clock,
    DecoderStats,
    DeviceClockMapper,
    MonotonicClock,
    SyncFrameDecoder,
    read_available,
)
from intelligent_lead.io.drivers._device import SerialDevice
from intelligent_lead.io.serial_port import SerialPort
from intelligent_lead.messages import InputMessage, WheelCommand, WheelOdometry

__all__ = [
    "FLAG_STOPPED",
    "FLAG_WATCHDOG",
    "ServoCommand",
    "ServoConfig",
    "ServoDecoder",
    "ServoDriver",
    "ServoFrame",
    "ServoOdometry",
    "crc16_ccitt",
    "decode_odometry",
    "encode_frame",
    "encode_odometry",
    "open_servo",
]

SYNC = b"\xaa\x55"
MAX_PAYLOAD = 32
WATCHDOG_S = 0.2
"""The controller's watchdog: no SET_SPEED for this long stops the wheels, s."""
FLAG_WATCHDOG = 0x01
FLAG_STOPPED = 0x02
_ODOMETRY = struct.Struct(">IhhB")
_SPEED = struct.Struct(">hh")
_TIME_WRAP_S = 2**32 / 1000.0


class ServoCommand(IntEnum):
    """Command bytes of the servo frame."""

    SET_SPEED = 0x01
    STOP = 0x02
    ODOMETRY = 0x81


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (poly 0x1021, init 0xFFFF)."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def encode_frame(seq: int, cmd: int, payload: bytes = b"") -> bytes:
    """A complete servo frame.

    Raises:
        DeviceError: payload longer than 32 bytes or seq/cmd outside 0..255.
    """
    if len(payload) > MAX_PAYLOAD or not (0 <= seq <= 0xFF and 0 <= cmd <= 0xFF):
        raise DeviceError(f"bad servo frame seq={seq} cmd={cmd} len={len(payload)}")
    body = bytes((seq, cmd, len(payload))) + payload
    return SYNC + body + struct.pack(">H", crc16_ccitt(body))


@dataclass(frozen=True, slots=True)
class ServoFrame:
    """A decoded frame: sequence number, command, payload."""

    seq: int
    cmd: int
    payload: bytes


@dataclass(frozen=True, slots=True)
class ServoOdometry:
    """ODOMETRY payload (device units).

    Attributes:
        time_ms: controller clock, ms (u32, wraps).
        left_mm_s, right_mm_s: measured rim speeds, mm/s.
        flags: FLAG_WATCHDOG | FLAG_STOPPED bits.
    """

    time_ms: int
    left_mm_s: int
    right_mm_s: int
    flags: int


def encode_odometry(odometry: ServoOdometry) -> bytes:
    """ODOMETRY payload bytes."""
    return _ODOMETRY.pack(odometry.time_ms, odometry.left_mm_s, odometry.right_mm_s, odometry.flags)


def decode_odometry(payload: bytes) -> ServoOdometry:
    """Parse an ODOMETRY payload.

    Raises:
        DeviceError: wrong payload size.
    """
    if len(payload) != _ODOMETRY.size:
        raise DeviceError(f"servo ODOMETRY payload has {len(payload)} bytes, not 9")
    return ServoOdometry(*_ODOMETRY.unpack(payload))


class ServoDecoder(SyncFrameDecoder[ServoFrame]):
    """Incremental servo-frame decoder; never raises on input (drops are counted)."""

    sync = SYNC

    def _frame_length(self) -> int | None:
        buf = self._buffer
        if len(buf) < 5:
            return None
        return -1 if buf[4] > MAX_PAYLOAD else 7 + buf[4]

    def _frame_ok(self, total: int) -> bool:
        buf = self._buffer
        return crc16_ccitt(bytes(buf[2 : total - 2])) == int.from_bytes(buf[total - 2 : total])

    def _make(self, total: int) -> ServoFrame:
        buf = self._buffer
        return ServoFrame(seq=buf[2], cmd=buf[3], payload=bytes(buf[5 : total - 2]))


@dataclass(frozen=True, slots=True)
class ServoConfig:
    """Settings of :class:`ServoDriver`.

    Attributes:
        baudrate: bit/s.
        timeout: s without valid feedback before DeviceError.
        keepalive_period: the last command is repeated at least this often, s
            (must be < the controller's 200 ms watchdog; 0.05 s = 20 Hz).
        max_wheel_speed: commands are saturated to ±this rim speed, m/s.
        read_timeout: serial read timeout, s (bounds the keep-alive jitter).
    """

    baudrate: int = 115200
    timeout: float = 0.5
    keepalive_period: float = 0.05
    max_wheel_speed: float = 1.5
    read_timeout: float = 0.01


class ServoDriver(SerialDevice):
    """Live wheel servo controller: speed commands out, :class:`WheelOdometry` in.

    Args:
        port: open serial port (owned by the driver).
        config: settings.
        clock: host clock; the controller's ms clock is unwrapped and mapped onto it.

    Raises:
        DeviceError: no feedback after the initial STOP within the timeout.
    """

    commands_while_reading = True
    """:meth:`command` and :meth:`stop` may be called from another thread while
    :meth:`poll` waits for feedback: the driver serialises its own writes (a reader
    holding a lock through its blocking read would delay every command)."""

    def __init__(
        self, port: SerialPort, config: ServoConfig | None = None, clock: Clock | None = None
    ) -> None:
        self.config = config or ServoConfig()
        if not 0.0 < self.config.keepalive_period <= 0.1:
            with contextlib.suppress(DeviceError):
                port.close()
            raise DeviceError(
                f"keep-alive period {self.config.keepalive_period} s must be in (0, 0.1] "
                "(≥ 10 Hz, under the 200 ms watchdog)"
            )
        super().__init__(port, clock or MonotonicClock(), self.config.timeout, "servo")
        self._decoder = ServoDecoder()
        self._time = DeviceClockMapper(_TIME_WRAP_S)
        self._seq = 0
        self._speeds: tuple[int, int] | None = None
        self._last_sent = -math.inf
        self._tx = threading.Lock()
        """Guards the frame counter, the held speeds and the port's write side."""
        self.saturated_count = 0
        self.watchdog_trips = 0
        self._watchdog_active = False
        try:
            self.stop()
            deadline = self._clock.now() + self.config.timeout
            while not self._pending:
                self._pending.extend(self._handle(read_available(port), self._clock.now()))
                if self._clock.now() > deadline:
                    raise DeviceError(
                        f"servo: no odometry within {self.config.timeout} s after STOP"
                    )
        except DeviceError:
            self._closed = True
            with contextlib.suppress(DeviceError):
                port.close()
            raise

    @property
    def stats(self) -> DecoderStats:
        """Decoder counters."""
        return self._decoder.stats

    def _send(self, cmd: int, payload: bytes = b"") -> None:
        self._port.write(encode_frame(self._seq, cmd, payload))
        self._seq = (self._seq + 1) & 0xFF
        self._last_sent = self._clock.now()

    def command(self, command: WheelCommand) -> None:
        """Send wheel rim speeds (m/s); they are repeated until the next command or stop.

        Raises:
            InvalidInputError: a speed is not finite.
            DeviceError: the port failed.
        """
        if not (math.isfinite(command.left) and math.isfinite(command.right)):
            raise InvalidInputError(f"wheel command must be finite: {command}")
        limit = self.config.max_wheel_speed
        speeds = []
        for v in (command.left, command.right):
            if abs(v) > limit:
                self.saturated_count += 1
                v = math.copysign(limit, v)
            speeds.append(round(v * 1000.0))
        with self._tx:
            self._speeds = (speeds[0], speeds[1])
            self._send(ServoCommand.SET_SPEED, _SPEED.pack(*self._speeds))

    def stop(self) -> None:
        """Stop the wheels now and stop repeating the last command."""
        with self._tx:
            self._speeds = None
            self._send(ServoCommand.STOP)

    def _on_idle(self, host_time: float) -> None:
        with self._tx:
            held = self._speeds
            if held is not None and host_time - self._last_sent >= self.config.keepalive_period:
                self._send(ServoCommand.SET_SPEED, _SPEED.pack(*held))

    def _handle(self, data: bytes, host_time: float) -> list[InputMessage]:
        readings: list[ServoOdometry] = []
        for frame in self._decoder.feed(data):
            if frame.cmd != ServoCommand.ODOMETRY:
                continue
            try:
                odo = decode_odometry(frame.payload)
            except DeviceError:
                continue
            tripped = bool(odo.flags & FLAG_WATCHDOG)
            if tripped and not self._watchdog_active:
                self.watchdog_trips += 1
            self._watchdog_active = tripped
            readings.append(odo)
        times = self._time.to_host_batch([o.time_ms / 1000.0 for o in readings], host_time)
        return [
            WheelOdometry(t=t, left=o.left_mm_s / 1000.0, right=o.right_mm_s / 1000.0)
            for o, t in zip(readings, times, strict=True)
        ]

    def _shutdown(self) -> None:
        self.stop()


def open_servo(
    url: str, config: ServoConfig | None = None, clock: Clock | None = None
) -> ServoDriver:
    """Open the serial port at ``url`` and start a :class:`ServoDriver`."""
    from intelligent_lead.io.serial_port import open_serial

    cfg = config or ServoConfig()
    return ServoDriver(open_serial(url, cfg.baudrate, cfg.read_timeout), cfg, clock)
