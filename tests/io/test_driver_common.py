"""Shared driver machinery: clock mapping, stats, the registry and NAME=PORT parsing."""

from __future__ import annotations

import pytest

from intelligent_lead.errors import ConfigurationError, DeviceError
from intelligent_lead.io import drivers
from intelligent_lead.io.drivers import (
    DEVICES,
    DeviceClockMapper,
    HokuyoConfig,
    ManualClock,
    XsensConfig,
    open_device,
    parse_device_option,
)
from intelligent_lead.io.drivers._common import DecoderStats
from intelligent_lead.io.serial_port import FakeSerialPort


def test_clock_mapper_unwraps_and_keeps_min_latency_offset() -> None:
    m = DeviceClockMapper(wrap_period=10.0, max_drift=0.0)
    # device 9.0 s received at host 100.05 (50 ms latency) → offset 91.05
    assert m.to_host(9.0, 100.05) == pytest.approx(100.05)
    # lower latency sample: offset shrinks to 91.01
    assert m.to_host(9.5, 100.51) == pytest.approx(100.51)
    # counter wrapped 9.9 → 0.4: unwrapped 10.4, high latency ignored
    assert m.to_host(0.4, 101.6) == pytest.approx(10.4 + 91.01)


def test_clock_mapper_reanchors_on_reset_and_stays_increasing() -> None:
    m = DeviceClockMapper(wrap_period=1000.0, reset_threshold=1.0, max_drift=0.0)
    t0 = m.to_host(500.0, 10.0)
    t1 = m.to_host(1.0, 12.0)  # device rebooted: offset jumps, re-anchored
    assert t1 == pytest.approx(12.0)
    assert t1 > t0
    assert m.to_host(1.0, 12.0) > t1  # identical stamp still strictly increasing


def test_clock_mapper_batch_keeps_device_spacing() -> None:
    m = DeviceClockMapper(wrap_period=1000.0, max_drift=0.0)
    assert m.to_host_batch([1.0, 1.5, 2.0], 50.0) == pytest.approx([49.0, 49.5, 50.0])
    assert m.to_host_batch([], 51.0) == []


def test_clock_mapper_follows_a_slow_device_clock() -> None:
    # device clock 100 ppm slow, constant 5 ms latency: after 1000 s the stamps must not
    # lag the true send time by the accumulated 0.1 s (only by the latency jitter bound)
    m = DeviceClockMapper(wrap_period=1e9, max_drift=2e-4)
    lag = 0.0
    for k in range(10001):
        true_send = 0.1 * k
        t = m.to_host(true_send * (1 - 1e-4), true_send + 0.005)
        lag = true_send + 0.005 - t
    assert 0.0 <= lag < 0.005 + 0.1 * 2e-4 + 1e-9
    with pytest.raises(DeviceError):
        DeviceClockMapper(wrap_period=1.0, max_drift=0.5)


def test_manual_clock_refuses_going_back() -> None:
    c = ManualClock(5.0)
    c.advance(0.25)
    assert c.now() == 5.25
    with pytest.raises(DeviceError):
        c.advance(-1.0)


def test_decoder_stats_dropped() -> None:
    assert DecoderStats(checksum_errors=2, truncated=1, malformed=3).dropped == 6


def test_registry_names() -> None:
    assert set(DEVICES) == {"hokuyo", "stargazer", "xsens", "servo", "lead"}
    for spec in DEVICES.values():
        assert spec.description


def test_exports_match_all() -> None:
    for name in drivers.__all__:
        assert hasattr(drivers, name), name


@pytest.mark.parametrize(
    ("option", "expected"),
    [
        ("hokuyo=/dev/ttyACM0", ("hokuyo", "/dev/ttyACM0")),
        (" servo = loop:// ", ("servo", "loop://")),
    ],
)
def test_parse_device_option(option: str, expected: tuple[str, str]) -> None:
    assert parse_device_option(option) == expected


@pytest.mark.parametrize("option", ["hokuyo", "=x", "hokuyo=", "lidar=/dev/x"])
def test_parse_device_option_rejects(option: str) -> None:
    with pytest.raises(ConfigurationError):
        parse_device_option(option)


def test_open_device_rejects_unknown_name_and_wrong_config() -> None:
    with pytest.raises(ConfigurationError, match="unknown device"):
        open_device("lidar", FakeSerialPort())
    with pytest.raises(ConfigurationError, match="HokuyoConfig"):
        open_device("hokuyo", FakeSerialPort(), XsensConfig())


def test_open_device_timeout_on_silent_port() -> None:
    clock = ManualClock()
    port = FakeSerialPort(read_timeout=0.1, on_idle=clock.advance)
    with pytest.raises(DeviceError, match="no reply to QT"):
        open_device("hokuyo", port, HokuyoConfig(timeout=0.5), clock)
    assert port.closed
