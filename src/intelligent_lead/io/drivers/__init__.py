"""Live device drivers: Hokuyo laser, StarGazer localiser, Xsens IMU, wheel servo, lead board.

Each driver speaks the device's real serial protocol through
:class:`~intelligent_lead.io.serial_port.SerialPort`, resynchronises on corrupt or cut
frames (counting them in :class:`DecoderStats`) and yields the same message types as
the simulator. :func:`open_device` opens one by registry name, which is what a
``--device NAME=PORT`` option needs; :func:`parse_device_option` splits that option.
The skeleton trackers are not serial devices: :func:`open_skeleton` opens one from a
``--device skeleton=SOURCE`` value (``udp://HOST:PORT``, ``openni[://LIBDIR]``,
``csv:PATH``), and :func:`open_source` opens either kind.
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
from intelligent_lead.io.drivers.skeleton import SkeletonSourceConfig, TrackerAxes
from intelligent_lead.io.drivers.stargazer import StarGazerConfig, StarGazerDriver
from intelligent_lead.io.drivers.xsens import XsensConfig, XsensDriver
from intelligent_lead.io.serial_port import SerialPort, open_serial

__all__ = [
    "DEVICES",
    "SKELETON",
    "SOURCE_NAMES",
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
    "SkeletonSourceConfig",
    "StarGazerConfig",
    "StarGazerDriver",
    "TrackerAxes",
    "XsensConfig",
    "XsensDriver",
    "open_device",
    "open_skeleton",
    "open_source",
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


SKELETON = "skeleton"
"""The ``--device`` name of the skeleton tracker (any of the skeleton sources)."""

SOURCE_NAMES = (*DEVICES, SKELETON)
"""Every name a ``--device NAME=PORT`` option accepts."""


def open_skeleton(
    source: str, config: SkeletonSourceConfig | None = None, clock: Clock | None = None
) -> Device:
    """Open a skeleton tracker: ``udp://HOST:PORT``, ``openni`` / ``openni://LIBDIR``, ``csv:PATH``.

    Raises:
        ConfigurationError: an unknown form.
        DeviceError: the tracker cannot be opened (port in use, no native libraries, ...).
    """
    from pathlib import Path

    if source.startswith("udp://"):
        from intelligent_lead.io.drivers.skeleton_net import UdpSkeletonSource, parse_udp_address

        return UdpSkeletonSource(parse_udp_address(source), config, clock)
    if source == "openni" or source.startswith("openni://"):
        from intelligent_lead.io.drivers.openni import OpenNISkeletonSource

        library = source.removeprefix("openni").removeprefix("://") or None
        return OpenNISkeletonSource(config, clock, library_dir=library)
    if source.startswith("csv:"):
        from intelligent_lead.io.drivers.skeleton_replay import CsvSkeletonReplay

        return CsvSkeletonReplay(Path(source[len("csv:") :]), config, clock)
    raise ConfigurationError(
        f"unknown skeleton source {source!r}; use udp://HOST:PORT, openni[://LIBDIR] or csv:PATH"
    )


def open_source(
    name: str, port: str, config: object | None = None, clock: Clock | None = None
) -> Device:
    """Open any ``--device`` source: a serial driver of :data:`DEVICES` or the skeleton.

    Raises:
        ConfigurationError: unknown name or a config of the wrong type.
        DeviceError: the device cannot be opened or does not answer.
    """
    if name == SKELETON:
        if config is not None and not isinstance(config, SkeletonSourceConfig):
            raise ConfigurationError(
                f"the skeleton needs a SkeletonSourceConfig, got {type(config).__name__}"
            )
        return open_skeleton(port, config, clock)
    return open_device(name, port, config, clock)  # type: ignore[arg-type]


def parse_device_option(option: str) -> tuple[str, str]:
    """Split a ``NAME=PORT`` command-line value (e.g. ``hokuyo=/dev/ttyACM0``).

    Raises:
        ConfigurationError: no ``=``, an empty part, or an unknown device name.
    """
    name, sep, port = option.partition("=")
    name, port = name.strip(), port.strip()
    if not sep or not name or not port:
        raise ConfigurationError(f"--device expects NAME=PORT, got {option!r}")
    if name not in SOURCE_NAMES:
        known = ", ".join(sorted(SOURCE_NAMES))
        raise ConfigurationError(f"unknown device {name!r}; known: {known}")
    return name, port
