"""Servo frame: CRC, codec, resync, fuzzing; keep-alive, watchdog and faults on a manual
clock (exact timing); the serial path on a pseudo-terminal."""

from __future__ import annotations

import itertools
import random
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import DeviceError, InvalidInputError
from intelligent_lead.io.drivers import ManualClock, ServoConfig, ServoDriver, open_device
from intelligent_lead.io.drivers.servo import (
    ServoDecoder,
    ServoFrame,
    ServoOdometry,
    crc16_ccitt,
    decode_odometry,
    encode_frame,
    encode_odometry,
)
from intelligent_lead.io.serial_port import SerialPort
from intelligent_lead.messages import WheelCommand, WheelOdometry
from tests.io.emulators.base import Fault, hang, poll_for, poll_repeatedly
from tests.io.emulators.servo import ServoEmulator, crc16, frame


def test_crc_check_value() -> None:
    # CRC-16/CCITT-FALSE catalogue check value (Greg Cook's CRC catalogue): 0x29B1
    assert crc16_ccitt(b"123456789") == 0x29B1
    assert crc16(b"123456789") == 0x29B1


@given(st.binary(max_size=40))
def test_crc_matches_bitwise_reference(data: bytes) -> None:
    assert crc16_ccitt(data) == crc16(data)


def test_frame_layout() -> None:
    f = encode_frame(1, 0x02)
    assert f[:5] == bytes.fromhex("AA55010200")
    assert f == frame(1, 0x02, b"")
    odo = ServoOdometry(time_ms=123456, left_mm_s=-250, right_mm_s=500, flags=3)
    assert decode_odometry(encode_odometry(odo)) == odo
    with pytest.raises(DeviceError):
        encode_frame(0, 1, bytes(33))
    with pytest.raises(DeviceError):
        decode_odometry(b"\x00")


def test_decoder_counts() -> None:
    good = encode_frame(5, 0x81, encode_odometry(ServoOdometry(1, 2, 3, 0)))
    bad = bytearray(good)
    bad[7] ^= 0xFF
    d = ServoDecoder()
    out = d.feed(b"noise" + bytes(bad) + good + good[:6] + good)
    assert out == [ServoFrame(5, 0x81, good[5:-2])] * 2
    s = d.stats
    assert (s.checksum_errors, s.truncated, s.resyncs) == (1, 1, 1)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=2000))
def test_fuzz_random_bytes_never_raise(data: bytes) -> None:
    d = ServoDecoder()
    d.feed(data)
    assert d.stats.bytes_discarded <= len(data)


def test_fuzz_garbage_between_frames_recovers_every_frame() -> None:
    rng = random.Random(5)
    stream = b""
    for k in range(400):
        payload = encode_odometry(ServoOdometry(k, rng.randrange(-3000, 3000), 0, 0))
        stream += bytes(rng.randrange(256) for _ in range(rng.randrange(0, 30)))
        stream += frame(k & 0xFF, 0x81, payload)
    stream += b"\x00" * 64
    d = ServoDecoder()
    got = []
    for i in range(0, len(stream), 13):
        got += d.feed(stream[i : i + 13])
    times = [decode_odometry(f.payload).time_ms for f in got if len(f.payload) == 9]
    assert [t for t in times if t < 400][-400:] == list(range(400))


@pytest.fixture
def emulator() -> Iterator[ServoEmulator]:
    emu = ServoEmulator().start()
    try:
        yield emu
    finally:
        emu.stop()


def on_clock(config: ServoConfig | None = None) -> tuple[ManualClock, ServoEmulator, ServoDriver]:
    """A driver and an emulator sharing a manual clock (exact timing, no wall time)."""
    cfg = config or ServoConfig()
    clock = ManualClock(100.0)
    emulator = ServoEmulator(clock=clock)
    driver = open_device("servo", emulator.port(cfg.read_timeout), cfg, clock)
    assert isinstance(driver, ServoDriver)
    return clock, emulator, driver


def odometry(messages: list[object]) -> list[WheelOdometry]:
    assert all(isinstance(m, WheelOdometry) for m in messages)
    return messages  # type: ignore[return-value]


class RecordingPort:
    """A SerialPort that stamps every SET_SPEED frame the host writes (host-side timing)."""

    def __init__(self, port: SerialPort, clock: ManualClock) -> None:
        self._port = port
        self._clock = clock
        self.set_speed_times: list[float] = []

    def read(self, n: int) -> bytes:
        return self._port.read(n)

    def write(self, data: bytes) -> int:
        if data[3] == 0x01:
            self.set_speed_times.append(self._clock.now())
        return self._port.write(data)

    def close(self) -> None:
        self._port.close()

    @property
    def in_waiting(self) -> int:
        return self._port.in_waiting

    def reset_input_buffer(self) -> None:
        self._port.reset_input_buffer()


def test_command_keepalive_and_watchdog() -> None:
    clock = ManualClock(100.0)
    emulator = ServoEmulator(clock=clock)
    config = ServoConfig(timeout=0.5)
    port = RecordingPort(emulator.port(config.read_timeout), clock)
    with open_device("servo", port, config, clock) as driver:
        assert isinstance(driver, ServoDriver)
        driver.command(WheelCommand(t=0.0, left=0.5, right=-0.25))
        odo = odometry(poll_for(driver, clock, 0.5))
        assert (odo[-1].left, odo[-1].right) == (0.5, -0.25)
        gaps = np.diff(port.set_speed_times)
        assert len(gaps) >= 8
        # repeated from the polling loop: every keep-alive period, late by at most one
        # read timeout (the loop's granularity); well inside the 200 ms watchdog
        assert gaps.min() >= config.keepalive_period - 1e-9
        assert gaps.max() <= config.keepalive_period + config.read_timeout + 1e-9
        assert emulator.trips == 0
        hang(emulator, clock, 0.4)  # the host program "hangs": no keep-alive → it stops
        assert emulator.trips == 1
        assert emulator.speeds == (0, 0)
        odo = odometry(poll_for(driver, clock, 0.2))
        assert driver.watchdog_trips == 1
        t = np.array([o.t for o in odo])
        assert np.all(np.diff(t) > 0)
    assert emulator.stops == 2  # at start-up and on close


@pytest.mark.parametrize("fault", [Fault.CORRUPT, Fault.TRUNCATE, Fault.GARBAGE])
def test_faults_counted(fault: Fault) -> None:
    clock, emulator, driver = on_clock()
    with driver:
        good = poll_for(driver, clock, 0.05)
        emulator.set_fault(fault, frames=3)
        after = poll_for(driver, clock, 0.2)
        stats = driver.stats
    # 50 Hz: ten frames in 0.2 s; garbage in front of a frame leaves it intact, the
    # other faults lose the three frames they damage
    assert (len(good), len(after)) == (3, 10 if fault is Fault.GARBAGE else 7)
    if fault is Fault.CORRUPT:
        assert stats.checksum_errors == 3
    elif fault is Fault.TRUNCATE:
        assert stats.truncated == 3
    else:
        assert stats.bytes_discarded > 0


def test_stall_raises_at_the_timeout_and_unplug_raises() -> None:
    config = ServoConfig(timeout=0.2)
    clock, emulator, driver = on_clock(config)
    with driver:
        last = odometry(poll_for(driver, clock, 0.05))[-1].t
        emulator.set_fault(Fault.STALL)
        with pytest.raises(DeviceError, match="no valid data"):
            poll_repeatedly(driver)
        # detected on the first read after the timeout has passed
        assert config.timeout < clock.now() - last <= config.timeout + config.read_timeout + 1e-9
        emulator.set_fault(Fault.UNPLUG)
        with pytest.raises(DeviceError):
            poll_repeatedly(driver)


# ------------------------------------------------------------- live on a pseudo-terminal
def poll_live(driver: ServoDriver, n: int) -> list[WheelOdometry]:
    """The next ``n`` odometry frames (a stall raises after the driver's timeout)."""
    out: list[WheelOdometry] = []
    while len(out) < n:
        out += odometry(driver.poll(0.1))
    return out


def test_live_command_reaches_the_controller(emulator: ServoEmulator) -> None:
    with open_device("servo", emulator.path) as driver:
        assert isinstance(driver, ServoDriver)
        driver.command(WheelCommand(t=0.0, left=3.0, right=-0.1))
        assert driver.saturated_count == 1
        odo = poll_live(driver, 20)
        assert (odo[-1].left, odo[-1].right) == (1.5, -0.1)
        assert emulator.trips == 0
        with pytest.raises(InvalidInputError):
            driver.command(WheelCommand(t=0.0, left=float("nan"), right=0.0))


def test_bad_keepalive_period_refused(emulator: ServoEmulator) -> None:
    with pytest.raises(DeviceError, match="keep-alive"):
        open_device("servo", emulator.path, ServoConfig(keepalive_period=0.3))


def test_live_unplug_raises(emulator: ServoEmulator) -> None:
    with open_device("servo", emulator.path) as driver:
        poll_live(driver, 2)
        emulator.set_fault(Fault.UNPLUG)
        with pytest.raises(DeviceError):
            poll_repeatedly(driver)


def test_commands_from_the_loop_while_a_thread_polls(emulator: ServoEmulator) -> None:
    """The live plant commands from the control thread while a reader thread polls (and
    sends keep-alives): frames never interleave, none is lost, the last command holds."""
    with open_device("servo", emulator.path) as driver:
        assert isinstance(driver, ServoDriver)
        assert driver.commands_while_reading
        done = threading.Event()
        failures: list[BaseException] = []

        def read() -> None:
            try:
                while not done.is_set():
                    driver.poll(0.05)
            except BaseException as exc:  # reported by the test below
                failures.append(exc)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        for k in range(1, 61):
            driver.command(WheelCommand(t=0.0, left=0.01 * k, right=-0.01 * k))
            time.sleep(0.004)  # faster than the keep-alive: both threads send
        time.sleep(0.1)  # keep-alives of the last command only
        done.set()
        reader.join(timeout=2.0)
        assert not failures
        assert emulator.bad_frames == 0
        seqs = emulator.received_seqs
        # the initial STOP, 60 commands and the keep-alives, numbered without a gap
        assert len(seqs) >= 61
        assert all((b - a) % 256 == 1 for a, b in itertools.pairwise(seqs))
        assert emulator.speeds == (600, -600)
