"""Live device drivers: Hokuyo laser, StarGazer localiser, Xsens IMU, wheel servo, lead board.

Each driver speaks the device's real serial protocol through
:class:`~intelligent_lead.io.serial_port.SerialPort`, resynchronises on corrupt or cut
frames (counting them in :class:`DecoderStats`) and yields the same message types as
the simulator. :func:`open_device` opens one by registry name, which is what a
``--device NAME=PORT`` option needs; :func:`parse_device_option` splits that option.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.io.drivers._common import (
    Clock,
    DecoderStats,
    DeviceClockMapper,
    ManualClock,
    MonotonicClock,
)
from intelligent_lead.io.drivers._device import Device, SerialDevice
from intelligent_lead.io.drivers.hokuyo import HokuyoConfig, HokuyoDriver
from intelligent_lead.io.drivers.leadboard import LeadBoardConfig, LeadBoardDriver
from intelligent_lead.io.drivers.servo import ServoConfig, ServoDriver
from intelligent_lead.io.drivers.stargazer import StarGazerConfig, StarGazerDriver
from intelligent_lead.io.drivers.xsens import XsensConfig, XsensDriver
from intelligent_lead.io.serial_port import SerialPort, open_serial

__all__ = [
    "DEVICES",
    "Clock",
    "DecoderStats",
    "Device",
    "DeviceClockMapper",
    "DeviceSpec",
    "HokuyoConfig",
    "HokuyoDriver",
    "LeadBoardConfig",
    "LeadBoardDriver",
    "ManualClock",
    "MonotonicClock",
    "SerialDevice",
    "ServoConfig",
    "ServoDriver",
    "StarGazerConfig",
    "StarGazerDriver",
    "XsensConfig",
    "XsensDriver",
    "open_device",
    "parse_device_option",
]

DeviceConfig = HokuyoConfig | StarGazerConfig | XsensConfig | ServoConfig | LeadBoardConfig


@dataclass(frozen=True, slots=True)
class DeviceSpec:
    """A registry entry: the config type and the driver factory.

    Attributes:
        config_type: the driver's frozen config class (its defaults are used for None).
        factory: builds the driver from (port, config, clock).
        description: one line for ``--help``.
    """

    config_type: type
    factory: Callable[[SerialPort, object, Clock | None], SerialDevice]
    description: str


def _check(config: object, config_type: type, port: SerialPort) -> None:
    if not isinstance(config, config_type):
        port.close()
        raise ConfigurationError(
            f"this device needs a {config_type.__name__}, got {type(config).__name__}"
        )


def _hokuyo(port: SerialPort, config: object, clock: Clock | None) -> SerialDevice:
    _check(config, HokuyoConfig, port)
    assert isinstance(config, HokuyoConfig)
    return HokuyoDriver(port, config, clock)


def _stargazer(port: SerialPort, config: object, clock: Clock | None) -> SerialDevice:
    _check(config, StarGazerConfig, port)
    assert isinstance(config, StarGazerConfig)
    return StarGazerDriver(port, config, clock)


def _xsens(port: SerialPort, config: object, clock: Clock | None) -> SerialDevice:
    _check(config, XsensConfig, port)
    assert isinstance(config, XsensConfig)
    return XsensDriver(port, config, clock)


def _servo(port: SerialPort, config: object, clock: Clock | None) -> SerialDevice:
    _check(config, ServoConfig, port)
    assert isinstance(config, ServoConfig)
    return ServoDriver(port, config, clock)


def _lead(port: SerialPort, config: object, clock: Clock | None) -> SerialDevice:
    _check(config, LeadBoardConfig, port)
    assert isinstance(config, LeadBoardConfig)
    return LeadBoardDriver(port, config, clock)


DEVICES: dict[str, DeviceSpec] = {
    "hokuyo": DeviceSpec(HokuyoConfig, _hokuyo, "Hokuyo UTM-30LX (SCIP 2.0) → LaserScan"),
    "stargazer": DeviceSpec(
        StarGazerConfig,
        _stargazer,
        "Hagisonic StarGazer → LandmarkFix",
    ),
    "xsens": DeviceSpec(XsensConfig, _xsens, "Xsens MTi (MTData2) → ImuSample"),
    "servo": DeviceSpec(ServoConfig, _servo, "wheel servo controller → WheelOdometry"),
    "lead": DeviceSpec(
        LeadBoardConfig, _lead, "lead board (8 MAE2 encoders, force) → EncoderReading, ForceReading"
    ),
}
"""Device name → :class:`DeviceSpec`."""


def open_device(
    name: str,
    port: str | SerialPort,
    config: DeviceConfig | None = None,
    clock: Clock | None = None,
) -> SerialDevice:
    """Open the device ``name`` on ``port`` and run its start-up handshake.

    Args:
        name: a key of :data:`DEVICES`.
        port: a serial URL or path (opened with the config's baud rate and read timeout),
            or an already open :class:`SerialPort`.
        config: the driver's config; None = its defaults.
        clock: host clock; None = monotonic.

    Raises:
        ConfigurationError: unknown name or a config of the wrong type.
        DeviceError: the port cannot be opened or the device does not answer.
    """
    spec = DEVICES.get(name)
    if spec is None:
        raise ConfigurationError(f"unknown device {name!r}; known: {', '.join(sorted(DEVICES))}")
    cfg: DeviceConfig = spec.config_type() if config is None else config
    if not isinstance(cfg, spec.config_type):
        raise ConfigurationError(
            f"device {name!r} needs a {spec.config_type.__name__}, got {type(cfg).__name__}"
        )
    if isinstance(port, str):
        opened: SerialPort = open_serial(port, cfg.baudrate, cfg.read_timeout)
    else:
        opened = port
    return spec.factory(opened, cfg, clock)


def parse_device_option(option: str) -> tuple[str, str]:
    """Split a ``NAME=PORT`` command-line value (e.g. ``hokuyo=/dev/ttyACM0``).

    Raises:
        ConfigurationError: no ``=``, an empty part, or an unknown device name.
    """
    name, sep, port = option.partition("=")
    name, port = name.strip(), port.strip()
    if not sep or not name or not port:
        raise ConfigurationError(f"--device expects NAME=PORT, got {option!r}")
    if name not in DEVICES:
        raise ConfigurationError(f"unknown device {name!r}; known: {', '.join(sorted(DEVICES))}")
    return name, port
