"""Xsens MT protocol: checksum, extended length, MTData2, resync, fuzzing, live emulator."""

from __future__ import annotations

import contextlib
import random
import struct
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers import ManualClock, XsensConfig, XsensDriver, open_device
from intelligent_lead.io.drivers.xsens import (
    DataId,
    MtData2,
    XbusDecoder,
    XbusMessage,
    encode_message,
    encode_mtdata2,
    output_configuration,
    parse_mtdata2,
    xbus_checksum,
)
from intelligent_lead.io.serial_port import FakeSerialPort
from intelligent_lead.messages import ImuSample
from tests.io.emulators.base import Fault, poll_repeatedly
from tests.io.emulators.xsens import XsensEmulator, message


def test_known_messages() -> None:
    # GoToConfig: FA FF 30 00 D1 (0xFF + 0x30 + 0x00 + 0xD1 = 0x200 ≡ 0 mod 256);
    # GoToMeasurement: FA FF 10 00 F1
    assert encode_message(0x30) == bytes.fromhex("FAFF3000D1")
    assert encode_message(0x10) == bytes.fromhex("FAFF1000F1")
    # ReqDID: FA FF 00 00 01
    assert encode_message(0x00) == bytes.fromhex("FAFF000001")
    assert xbus_checksum(bytes.fromhex("FF3000")) == 0xD1


def test_extended_length_round_trip() -> None:
    data = bytes(range(256)) * 2  # 512 bytes → 0xFF marker + 2-byte length
    msg = encode_message(0x36, data)
    assert msg[3] == 0xFF
    assert msg[4:6] == b"\x02\x00"
    assert msg == message(0x36, data)  # the emulator's independent encoder agrees
    assert XbusDecoder().feed(msg) == [XbusMessage(0x36, data)]
    with pytest.raises(DeviceError):
        encode_message(0x36, bytes(2049))


def test_mtdata2_parse_hand_built() -> None:
    data = struct.pack(">HBH", 0x1020, 2, 513)
    data += struct.pack(">HBI", 0x1060, 4, 123456)
    data += struct.pack(">HB3f", 0x4020, 12, 0.5, -1.0, 9.75)
    data += struct.pack(">HB3f", 0x8020, 12, 0.25, 0.0, -2.0)
    data += struct.pack(">HBB", 0x0810, 1, 7)  # unknown id (temperature-like): skipped
    s = parse_mtdata2(data)
    assert (s.packet_counter, s.sample_time_fine) == (513, 123456)
    assert (s.acceleration, s.rate_of_turn) == ((0.5, -1.0, 9.75), (0.25, 0.0, -2.0))
    assert s.magnetic_field is None
    assert parse_mtdata2(encode_mtdata2(s)) == s


def test_mtdata2_float64_variant() -> None:
    data = struct.pack(">HB3d", 0x4023, 24, 1.0, 2.0, 3.0)
    assert parse_mtdata2(data).acceleration == (1.0, 2.0, 3.0)


@pytest.mark.parametrize(
    "data",
    [
        struct.pack(">HB", 0x4020, 12) + bytes(4),  # runs past the end
        struct.pack(">HBH", 0x1060, 2, 1),  # wrong size
        struct.pack(">HB3f", 0x4020, 12, float("nan"), 0, 0),
        b"\x40",
    ],
)
def test_mtdata2_malformed(data: bytes) -> None:
    with pytest.raises(DeviceError):
        parse_mtdata2(data)


def test_output_configuration_layout() -> None:
    cfg = output_configuration(
        XsensConfig(output_rate_hz=100, magnetometer=False, quaternion=False)
    )
    pairs = struct.unpack(">8H", cfg)
    assert pairs == (0x1020, 0xFFFF, 0x1060, 0xFFFF, 0x4020, 100, 0x8020, 100)


def test_decoder_checksum_truncation_garbage() -> None:
    good = message(0x36, encode_mtdata2(MtData2(packet_counter=1, acceleration=(1.0, 2.0, 3.0))))
    bad = bytearray(good)
    bad[8] ^= 0x10
    d = XbusDecoder()
    out = d.feed(b"\x00\x01garbage" + bytes(bad) + good + good[:9] + good)
    assert len(out) == 2
    s = d.stats
    assert s.checksum_errors == 1
    assert s.truncated == 1
    assert s.resyncs == 1
    assert s.frames_ok == 2


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=3000))
def test_fuzz_random_bytes_never_raise(data: bytes) -> None:
    d = XbusDecoder()
    for m in d.feed(data):
        if m.mid == 0x36:
            with contextlib.suppress(DeviceError):  # counted as malformed by the driver
                parse_mtdata2(m.data)
    assert d.stats.bytes_discarded <= len(data)


def test_fuzz_garbage_between_messages_recovers_every_message() -> None:
    rng = random.Random(11)
    sent = []
    stream = b""
    for k in range(300):
        sample = MtData2(packet_counter=k, acceleration=(rng.random(), 0.0, 9.8))
        sent.append(k)
        garbage = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
        stream += garbage + message(0x36, encode_mtdata2(sample))
    stream += b"\x55" * 2100  # flush a bogus extended-length candidate at the very end
    d = XbusDecoder()
    got = []
    for i in range(0, len(stream), 97):
        got += d.feed(stream[i : i + 97])
    counters = [parse_mtdata2(m.data).packet_counter for m in got if m.mid == 0x36]
    assert [c for c in counters if c in set(sent)][-300:] == sent


@pytest.fixture
def emulator() -> Iterator[XsensEmulator]:
    emu = XsensEmulator(start_ticks=(1 << 32) - 1000).start()
    try:
        yield emu
    finally:
        emu.stop()


def collect(driver: XsensDriver, n: int) -> list[ImuSample]:
    out: list[ImuSample] = []
    while len(out) < n:
        for msg in driver.poll(0.5):
            assert isinstance(msg, ImuSample)
            out.append(msg)
    return out


def test_live_samples_match_emulator(emulator: XsensEmulator) -> None:
    with open_device("xsens", emulator.path, XsensConfig()) as driver:
        assert isinstance(driver, XsensDriver)
        assert driver.device_id == XsensEmulator.DEVICE_ID
        samples = collect(driver, 20)
        assert driver.last_quaternion == (1.0, 0.0, 0.0, 0.0)
    assert emulator.output_configuration == output_configuration(XsensConfig())
    for sample, (_, acc, gyro, mag) in zip(samples, emulator.sent, strict=False):
        np.testing.assert_array_equal(sample.specific_force, acc)  # float32 values exact
        np.testing.assert_array_equal(sample.angular_velocity, gyro)
        assert sample.magnetic_field is not None
        np.testing.assert_array_equal(sample.magnetic_field, mag)
    # SampleTimeFine (10 kHz) wrapped 0.1 s after start; host steps follow device steps,
    # up to the min-latency offset settling by a few ms
    ticks = np.array([emulator.sent[k][0] for k in range(len(samples))], dtype=np.int64)
    assert np.any(np.diff(ticks) < 0)
    dt = np.diff([s.t for s in samples])
    assert np.all(dt > 0)
    np.testing.assert_allclose(dt, (np.diff(ticks) % (1 << 32)) / 10000.0, atol=0.02)


@pytest.mark.parametrize("fault", [Fault.CORRUPT, Fault.TRUNCATE, Fault.GARBAGE])
def test_live_faults_counted(emulator: XsensEmulator, fault: Fault) -> None:
    with open_device("xsens", emulator.path) as driver:
        collect(driver, 2)
        emulator.set_fault(fault, frames=3)
        collect(driver, 10)
        stats = driver.stats
    if fault is Fault.CORRUPT:
        assert stats.checksum_errors == 3
    elif fault is Fault.TRUNCATE:
        assert stats.truncated == 3
    else:
        assert stats.bytes_discarded > 0


def test_stall_raises_at_the_timeout() -> None:
    clock = ManualClock(100.0)
    emulator = XsensEmulator(clock=clock)
    config = XsensConfig(timeout=0.3)
    with open_device("xsens", emulator.port(config.read_timeout), config, clock) as driver:
        samples = collect(driver, 20)
        last = clock.now()
        # 100 Hz on the device clock (10 kHz ticks), mapped onto the host clock exactly
        np.testing.assert_allclose(np.diff([s.t for s in samples]), 0.01, atol=1e-4 + 1e-9)
        emulator.set_fault(Fault.STALL)
        with pytest.raises(DeviceError, match="no valid data"):
            poll_repeatedly(driver)
        # detected on the first read after the timeout has passed
        assert config.timeout < clock.now() - last <= config.timeout + config.read_timeout + 1e-9


def test_live_unplug_raises(emulator: XsensEmulator) -> None:
    with open_device("xsens", emulator.path) as driver:
        collect(driver, 1)
        emulator.set_fault(Fault.UNPLUG)
        with pytest.raises(DeviceError):
            poll_repeatedly(driver)


def test_bad_rate_refused(emulator: XsensEmulator) -> None:
    with pytest.raises(DeviceError, match="out of range"):
        open_device("xsens", emulator.path, XsensConfig(output_rate_hz=0))


def test_ids() -> None:
    assert (DataId.ACCELERATION, DataId.RATE_OF_TURN, DataId.MAGNETIC_FIELD) == (
        0x4020,
        0x8020,
        0xC020,
    )


def test_fake_port_and_manual_clock_session() -> None:
    """The whole driver on an in-memory port and a manual clock: no threads, no sleeping."""
    clock = ManualClock(100.0)

    def responder(data: bytes) -> bytes:
        mid = data[2]
        replies = {
            0x30: message(0x31),
            0x00: message(0x01, b"\x00\x00\x00\x07"),
            0xC0: message(0xC1),
        }
        if mid == 0x10:
            samples = [
                MtData2(
                    sample_time_fine=k * 100,
                    acceleration=(0.0, 0.0, 9.8),
                    rate_of_turn=(0.0, 0.0, 0.1),
                )
                for k in range(3)
            ]
            return message(0x11) + b"".join(message(0x36, encode_mtdata2(s)) for s in samples)
        return replies.get(mid, b"")

    port = FakeSerialPort(responder=responder, read_timeout=0.02, on_idle=clock.advance)
    with XsensDriver(port, XsensConfig(timeout=0.5), clock) as driver:
        assert driver.device_id == 7
        samples = driver.poll()
        # a burst arriving at once: the newest is taken as least delayed, spacing kept
        assert [s.t for s in samples] == pytest.approx([99.98, 99.99, 100.0])
        with pytest.raises(DeviceError, match="no valid data"):
            poll_repeatedly(driver, attempts=100)
        assert clock.now() == pytest.approx(100.5, abs=0.03)  # detected at the timeout
    assert port.closed
    assert port.written.endswith(encode_message(0x30))  # GoToConfig on close
