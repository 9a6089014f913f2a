"""Hokuyo SCIP 2.0: encoding, checksums, decoder resync, fuzzing, live emulator."""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers import HokuyoConfig, HokuyoDriver, ManualClock, open_device
from intelligent_lead.io.drivers.hokuyo import (
    ScipDecoder,
    ScipResponse,
    ScipScan,
    ScipSensorInfo,
    decode_scip,
    encode_scip,
    md_command,
    parse_parameters,
    parse_scan,
    scan_to_laser_scan,
    scip_checksum,
)
from intelligent_lead.messages import LaserScan
from tests.io.emulators.base import Fault, poll_repeatedly
from tests.io.emulators.hokuyo import PP, HokuyoEmulator, checksum, encode

# --- hand-computed values from the SCIP 2.0 specification's examples ------------------


def test_checksum_of_status_lines() -> None:
    # "00" → 0x30+0x30 = 0x60, & 0x3F = 0x20, + 0x30 = 0x50 'P'; "99" → 0x72&0x3F+0x30 = 'b'
    assert scip_checksum(b"00") == ord("P")
    assert scip_checksum(b"99") == ord("b")


def test_checksum_of_parameter_line_excludes_semicolon() -> None:
    # spec example: "VEND:Hokuyo Automatic Co.,Ltd.;[" (sum 0x0A6B → 0x2B + 0x30 = '[')
    assert scip_checksum(b"VEND:Hokuyo Automatic Co.,Ltd.") == ord("[")


@pytest.mark.parametrize(
    ("chars", "value"),
    [(b"CB", 1234), (b"1Dh", 5432), (b"m2@0", 16000000), (b"000", 0), (b"ooo", 64**3 - 1)],
)
def test_decode_spec_examples(chars: bytes, value: int) -> None:
    # spec: 2-char "CB" = 1234, 3-char "1Dh" = 5432, 4-char "m2@0" = 16 000 000
    assert decode_scip(chars) == value
    assert encode_scip(value, len(chars)) == chars


@given(st.integers(0, 64**3 - 1))
def test_encode_decode_round_trip(value: int) -> None:
    assert decode_scip(encode_scip(value, 3)) == value


def test_decode_rejects_bad_character() -> None:
    with pytest.raises(DeviceError):
        decode_scip(b"\x20AB")
    with pytest.raises(DeviceError):
        encode_scip(64**2, 2)


def test_md_command_format() -> None:
    assert md_command(0, 1080, 1, 0, 0) == b"MD0000108001000"
    with pytest.raises(DeviceError):
        md_command(10, 5, 1, 0, 0)


# --- frames built with the emulator's independent encoder -----------------------------


def scan_frame(ranges: list[int], stamp: int, first: int = 0) -> bytes:
    echo = b"MD%04d%04d01000" % (first, first + len(ranges) - 1)
    data = b"".join(encode(r, 3) for r in ranges)
    out = echo + b"\n99b\n" + encode(stamp, 4) + checksum(encode(stamp, 4)) + b"\n"
    for i in range(0, len(data), 64):
        out += data[i : i + 64] + checksum(data[i : i + 64]) + b"\n"
    return out + b"\n"


def test_decoder_parses_scan() -> None:
    ranges = [1000, 23, 5, 60000, 1234, 30000] * 20  # 120 values = 360 chars, 6 blocks
    decoder = ScipDecoder()
    responses = decoder.feed(scan_frame(ranges, 16000000))
    assert len(responses) == 1
    scan = parse_scan(responses[0])
    assert scan.timestamp_ms == 16000000
    assert scan.ranges_mm.tolist() == ranges
    assert decoder.stats.frames_ok == 1
    assert decoder.stats.dropped == 0


def test_decoder_counts_checksum_error_and_resyncs() -> None:
    good = scan_frame([1500] * 40, 10)
    bad = bytearray(good)
    bad[good.index(b"\n", 20) + 5] ^= 0x01  # one data character: only the checksum breaks
    decoder = ScipDecoder()
    out = decoder.feed(bytes(bad) + b"\x00garbage" + good)
    assert len(out) == 1
    assert decoder.stats.checksum_errors == 1
    assert decoder.stats.resyncs == 1


def test_decoder_counts_truncated_frame() -> None:
    good = scan_frame([1500] * 40, 10)
    decoder = ScipDecoder()
    out = decoder.feed(good[: len(good) // 2] + good)
    assert len(out) == 1
    assert decoder.stats.truncated == 1
    assert decoder.stats.bytes_discarded == len(good) // 2


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=3000))
def test_fuzz_random_bytes_never_raise(data: bytes) -> None:
    decoder = ScipDecoder()
    decoder.feed(data)
    assert decoder.stats.bytes_discarded <= len(data)


def test_fuzz_garbage_between_frames_recovers_every_frame() -> None:
    rng = random.Random(7)
    frames, expected = [], []
    for k in range(60):
        ranges = [rng.randrange(0, 60000) for _ in range(rng.randrange(1, 200))]
        frames.append(scan_frame(ranges, k))
        expected.append(ranges)
    stream = b"".join(
        bytes(rng.randrange(256) for _ in range(rng.randrange(0, 50))) + f for f in frames
    )
    decoder = ScipDecoder()
    got: list[ScipResponse] = []
    i = 0
    while i < len(stream):
        n = rng.randrange(1, 700)
        got += decoder.feed(stream[i : i + n])
        i += n
    assert [parse_scan(r).ranges_mm.tolist() for r in got] == expected


def test_parameters_and_sensor_info() -> None:
    lines = []
    for key, value in PP.items():
        body = f"{key}:{value}".encode()
        lines.append(body + b";" + checksum(body))
    decoder = ScipDecoder()
    (resp,) = decoder.feed(b"PP\n00P\n" + b"\n".join(lines) + b"\n\n")
    info = ScipSensorInfo.from_parameters(parse_parameters(resp))
    assert (info.ares, info.amin, info.amax, info.afrt, info.dmax_mm) == (1440, 0, 1080, 540, 60000)
    # UTM-30LX: step 0 at −135°, step 1080 at +135°
    assert info.step_angle(0) == pytest.approx(-0.75 * math.pi)
    assert info.step_angle(1080) == pytest.approx(0.75 * math.pi)
    with pytest.raises(DeviceError, match="incomplete"):
        ScipSensorInfo.from_parameters({"DMIN": "20"})


def test_cluster_angles_and_error_codes() -> None:
    info = ScipSensorInfo.from_parameters(dict(PP))
    scan = ScipScan(
        first_step=0,
        last_step=8,
        cluster=3,
        timestamp_ms=0,
        ranges_mm=np.array([19, 20, 60001]),
    )
    out = scan_to_laser_scan(scan, info, HokuyoConfig(), t=1.0)
    # centre of cluster 0 is step 1: (1 − 540)·2π/1440; three steps per beam
    assert out.angle_min == pytest.approx((1 - 540) * 2 * math.pi / 1440)
    assert out.angle_increment == pytest.approx(3 * 2 * math.pi / 1440)
    assert out.ranges.tolist() == [math.inf, 0.02, math.inf]  # error code, 20 mm, > DMAX


# --- live, over a pseudo-terminal ------------------------------------------------------


@pytest.fixture
def emulator() -> Iterator[HokuyoEmulator]:
    emu = HokuyoEmulator(start_ms=(1 << 24) - 120).start()
    try:
        yield emu
    finally:
        emu.stop()


def wait_for(condition: Callable[[], bool], limit: float = 1.0) -> bool:
    end = time.monotonic() + limit
    while not condition():
        if time.monotonic() > end:
            return False
        time.sleep(0.005)
    return True


def collect(driver: HokuyoDriver, n: int) -> list[LaserScan]:
    out: list[LaserScan] = []
    while len(out) < n:
        for msg in driver.poll(0.5):
            assert isinstance(msg, LaserScan)
            out.append(msg)
    return out


def check_scans_match(scans: list[LaserScan], emulator: HokuyoEmulator) -> None:
    for k, scan in enumerate(scans):
        sent = np.array(emulator.sent_scans[k][1], dtype=float)
        expected = np.where(sent < 20, np.inf, sent / 1000.0)
        np.testing.assert_array_equal(scan.ranges, expected)  # mm are exact in m/1000
        assert scan.ranges.size == 1081
        assert scan.angle_min == pytest.approx(-0.75 * math.pi)
        assert scan.angle_increment == pytest.approx(2 * math.pi / 1440)
        assert scan.scan_time == pytest.approx(0.025)
    stamps = np.array([emulator.sent_scans[k][0] for k in range(len(scans))])
    assert np.any(np.diff(stamps) < 0)  # the 24-bit stamp wrapped ~120 ms after start
    assert np.all(np.diff([s.t for s in scans]) > 0)


def test_live_scans_match_emulator(emulator: HokuyoEmulator) -> None:
    with open_device("hokuyo", emulator.path, HokuyoConfig(timeout=1.0)) as driver:
        assert isinstance(driver, HokuyoDriver)
        assert driver.version["PROT"] == "SCIP 2.0"
        scans = collect(driver, 10)
    check_scans_match(scans, emulator)
    assert wait_for(lambda: not emulator.streaming)  # QT sent on close


def test_scans_stamped_on_the_host_clock_across_the_wrap() -> None:
    clock = ManualClock(100.0)
    emulator = HokuyoEmulator(start_ms=(1 << 24) - 120, clock=clock)
    config = HokuyoConfig(timeout=1.0)
    with open_device("hokuyo", emulator.port(config.read_timeout), config, clock) as driver:
        assert isinstance(driver, HokuyoDriver)
        scans = collect(driver, 10)
    assert not emulator.streaming  # QT sent on close
    check_scans_match(scans, emulator)
    # host steps follow the device steps (mod 2^24 ms): the stamps are whole ms, so
    # they agree to 1 ms; the newest scan is stamped within 1 ms of its arrival
    stamps = np.array([emulator.sent_scans[k][0] for k in range(len(scans))])
    device_dt = (np.diff(stamps) % (1 << 24)) / 1000.0
    np.testing.assert_allclose(np.diff([s.t for s in scans]), device_dt, atol=1e-3 + 1e-9)
    assert 0.0 <= clock.now() - scans[-1].t <= 1e-3 + 1e-9


@pytest.mark.parametrize("fault", [Fault.CORRUPT, Fault.TRUNCATE, Fault.GARBAGE])
def test_live_faults_are_counted_and_recovered(emulator: HokuyoEmulator, fault: Fault) -> None:
    with open_device("hokuyo", emulator.path) as driver:
        collect(driver, 2)
        emulator.set_fault(fault, frames=3)
        scans = collect(driver, 6)
        stats = driver.stats
    assert len(scans) == 6
    if fault is Fault.CORRUPT:
        assert stats.checksum_errors == 3
    elif fault is Fault.TRUNCATE:
        # the 3 cut frames, plus at most one scan that was in flight on the pty when the
        # emulator switched into the fault mode (seen once in ~20 runs on a loaded machine)
        assert 3 <= stats.truncated <= 4
    else:
        assert stats.bytes_discarded > 0
    assert emulator.faulted_frames == 3


def test_stall_raises_at_the_timeout() -> None:
    clock = ManualClock(100.0)
    emulator = HokuyoEmulator(clock=clock)
    config = HokuyoConfig(timeout=0.3)
    with open_device("hokuyo", emulator.port(config.read_timeout), config, clock) as driver:
        collect(driver, 1)
        last = clock.now()
        emulator.set_fault(Fault.STALL)
        with pytest.raises(DeviceError, match="no valid data"):
            poll_repeatedly(driver)
        # detected on the first read after the timeout has passed
        assert config.timeout < clock.now() - last <= config.timeout + config.read_timeout + 1e-9


def test_live_unplug_raises(emulator: HokuyoEmulator) -> None:
    with open_device("hokuyo", emulator.path) as driver:
        collect(driver, 1)
        emulator.set_fault(Fault.UNPLUG)
        with pytest.raises(DeviceError):
            poll_repeatedly(driver)


def test_refused_scan_window(emulator: HokuyoEmulator) -> None:
    with pytest.raises(DeviceError, match="outside"):
        open_device("hokuyo", emulator.path, HokuyoConfig(first_step=0, last_step=2000))
