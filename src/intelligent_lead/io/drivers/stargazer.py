"""Hagisonic StarGazer ceiling-landmark localiser (ASCII protocol, 115200 bit/s).

Every frame starts with ``~`` and ends with a back-quote (written ``` ` ``` below); the
character after ``~`` gives its kind:

* ``~^I<id>|<angle>|<x>|<y>|<z>``` — a fix: landmark id, the camera's heading in the
  landmark's frame (degrees), its position x, y and the height z (cm);
* ``~*DeadZone``` — no landmark in view (counted, no fix);
* ``~!<text>``` — acknowledgement of a command (``~!CalcStart```, ``~!CalcStop```);
* ``~$<name>|<value>``` — a parameter value, the answer to ``~@<name>```.

The host sends ``~#CalcStop``` / ``~#CalcStart``` to stop / start calculation,
``~#<name>|<value>``` to set a parameter (then ``~#SetEnd```), ``~@<name>``` to read
one. The protocol has no checksum; a frame is accepted only if every field parses.

A fix is converted to the robot's base pose in the world frame with a landmark map
(id → landmark pose in the world) and the camera's mount in ``base_link``.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers._common import (
    Clock,
    DecoderStats,
    DelimitedFrameDecoder,
    MonotonicClock,
    read_available,
)
from intelligent_lead.io.drivers._device import SerialDevice
from intelligent_lead.io.serial_port import SerialPort
from intelligent_lead.messages import InputMessage, LandmarkFix

__all__ = [
    "LandmarkPose",
    "StarGazerAck",
    "StarGazerConfig",
    "StarGazerDeadZone",
    "StarGazerDecoder",
    "StarGazerDriver",
    "StarGazerFrame",
    "StarGazerParameter",
    "StarGazerPose",
    "camera_fix_to_base_pose",
    "encode_command",
    "open_stargazer",
]

_MAX_FRAME = 96
_NUMBER = r"[+-]?\d{1,6}(?:\.\d{1,4})?"
_POSE = re.compile(rb"\^I(\d{1,6})\|(%s)\|(%s)\|(%s)\|(%s)" % ((_NUMBER.encode(),) * 4))
_TEXT = re.compile(rb"[A-Za-z][A-Za-z0-9_]{0,31}(?:\|[\x20-\x5f\x61-\x7d]{0,32})?")


@dataclass(frozen=True, slots=True)
class StarGazerPose:
    """A fix in the landmark's frame (device units).

    Attributes:
        landmark_id: the landmark's id.
        angle_deg: camera heading in the landmark frame, degrees, counter-clockwise.
        x_cm, y_cm: camera position in the landmark frame, cm.
        z_cm: camera-to-landmark height, cm.
    """

    landmark_id: int
    angle_deg: float
    x_cm: float
    y_cm: float
    z_cm: float


@dataclass(frozen=True, slots=True)
class StarGazerDeadZone:
    """``~*DeadZone```: no landmark in view."""


@dataclass(frozen=True, slots=True)
class StarGazerAck:
    """``~!<text>```: acknowledgement (``text`` without the ``!``)."""

    text: str


@dataclass(frozen=True, slots=True)
class StarGazerParameter:
    """``~$<name>|<value>```: a parameter value."""

    name: str
    value: str


StarGazerFrame = StarGazerPose | StarGazerDeadZone | StarGazerAck | StarGazerParameter


def encode_command(kind: str, text: str) -> bytes:
    """A host command frame: ``kind`` is ``"#"`` (do/set) or ``"@"`` (read).

    Raises:
        DeviceError: a kind other than # and @, or text with framing characters.
    """
    if kind not in ("#", "@") or _TEXT.fullmatch(text.encode("ascii", "replace")) is None:
        raise DeviceError(f"bad StarGazer command {kind!r} {text!r}")
    return f"~{kind}{text}`".encode("ascii")


def _parse_body(body: bytes) -> StarGazerFrame | None:
    if not body:
        return None
    kind, rest = body[:1], body[1:]
    if kind == b"^":
        m = _POSE.fullmatch(body)
        if m is None:
            return None
        return StarGazerPose(int(m.group(1)), *(float(m.group(i)) for i in range(2, 6)))
    if _TEXT.fullmatch(rest) is None:
        return None
    text = rest.decode("ascii")
    if kind == b"*":
        return StarGazerDeadZone() if text == "DeadZone" else None
    if kind == b"!":
        return StarGazerAck(text)
    if kind == b"$":
        name, sep, value = text.partition("|")
        return StarGazerParameter(name, value) if sep else None
    return None


class StarGazerDecoder(DelimitedFrameDecoder[StarGazerFrame]):
    """Incremental StarGazer frame decoder (``~`` … `` ` ``); never raises on input (drops
    are counted)."""

    start = b"~"
    end = b"`"
    max_frame = _MAX_FRAME

    def _parse(self, body: bytes) -> StarGazerFrame | None:
        return _parse_body(body)


@dataclass(frozen=True, slots=True)
class LandmarkPose:
    """Pose of a ceiling landmark's frame projected on the floor, world frame.

    Attributes:
        x, y: m.
        yaw: rad, counter-clockwise from world x.
    """

    x: float
    y: float
    yaw: float


def _wrap(angle: float) -> float:
    a = math.remainder(angle, 2.0 * math.pi)
    return math.pi if a <= -math.pi else a


def camera_fix_to_base_pose(
    fix: StarGazerPose, landmark: LandmarkPose, mount: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Base pose (x, y in m, yaw in rad) in the world from a fix and the camera mount.

    The camera's pose in the world is the landmark pose composed with the fix, and the
    base's is that composed with the inverse mount:
    T_world_base = T_world_landmark · T_landmark_camera · T_base_camera⁻¹.

    Args:
        fix: the StarGazer fix (degrees, cm).
        landmark: the landmark's pose in the world.
        mount: camera pose (x, y, yaw) in ``base_link``, m and rad.
    """
    theta = math.radians(fix.angle_deg)
    fx, fy = fix.x_cm / 100.0, fix.y_cm / 100.0
    c, s = math.cos(landmark.yaw), math.sin(landmark.yaw)
    cam_x = landmark.x + c * fx - s * fy
    cam_y = landmark.y + s * fx + c * fy
    base_yaw = landmark.yaw + theta - mount[2]
    cb, sb = math.cos(base_yaw), math.sin(base_yaw)
    x = cam_x - (cb * mount[0] - sb * mount[1])
    y = cam_y - (sb * mount[0] + cb * mount[1])
    return x, y, _wrap(base_yaw)


@dataclass(frozen=True, slots=True)
class StarGazerConfig:
    """Settings of :class:`StarGazerDriver`.

    Attributes:
        landmarks: landmark id → its pose in the world; a fix from another id is dropped.
        camera_mount: camera pose (x, y, yaw) in ``base_link``, m and rad.
        baudrate: bit/s (the StarGazer uses 115200).
        timeout: s without a valid frame (fix or DeadZone) before DeviceError.
        latency: subtracted from the host receive time of a fix, s.
        parameters: (name, value) pairs set at start-up (e.g. ("MarkType", "HLD1L")).
        read_timeout: serial read timeout, s.
    """

    landmarks: Mapping[int, LandmarkPose] = field(default_factory=dict)
    camera_mount: tuple[float, float, float] = (0.0, 0.0, 0.0)
    baudrate: int = 115200
    timeout: float = 1.0
    latency: float = 0.0
    parameters: tuple[tuple[str, str], ...] = ()
    read_timeout: float = 0.02


class StarGazerDriver(SerialDevice):
    """Live StarGazer: stops calculation, sets parameters, starts it, yields LandmarkFix.

    Args:
        port: open serial port (owned by the driver).
        config: settings (landmark map, mount).
        clock: host clock (fixes are stamped on arrival minus ``latency``).

    Raises:
        DeviceError: a command is not acknowledged within the timeout.
    """

    def __init__(
        self, port: SerialPort, config: StarGazerConfig | None = None, clock: Clock | None = None
    ) -> None:
        self.config = config or StarGazerConfig()
        super().__init__(port, clock or MonotonicClock(), self.config.timeout, "StarGazer")
        self._decoder = StarGazerDecoder()
        self.no_fix_count = 0
        self.unknown_landmark_count = 0
        self._last_t = -math.inf
        try:
            self._request(encode_command("#", "CalcStop"), "CalcStop")
            for name, value in self.config.parameters:
                self._request(encode_command("#", f"{name}|{value}"), f"{name}|{value}")
            if self.config.parameters:
                self._request(encode_command("#", "SetEnd"), "ParameterUpdate")
            self._request(encode_command("#", "CalcStart"), "CalcStart")
        except DeviceError:
            self._closed = True
            with contextlib.suppress(DeviceError):
                port.close()
            raise

    @property
    def stats(self) -> DecoderStats:
        """Decoder counters."""
        return self._decoder.stats

    def read_parameter(self, name: str) -> str:
        """Read a parameter (calculation must be stopped for most of them).

        Raises:
            DeviceError: no answer within the timeout.
        """
        self._port.write(encode_command("@", name))
        deadline = self._clock.now() + self.config.timeout
        while self._clock.now() <= deadline:
            for frame in self._decoder.feed(read_available(self._port)):
                if isinstance(frame, StarGazerParameter) and frame.name == name:
                    return frame.value
        raise DeviceError(f"StarGazer: no value for {name} within {self.config.timeout} s")

    def _request(self, command: bytes, ack: str) -> None:
        self._port.write(command)
        deadline = self._clock.now() + self.config.timeout
        while self._clock.now() <= deadline:
            frames = self._decoder.feed(read_available(self._port))
            for i, frame in enumerate(frames):
                if isinstance(frame, StarGazerAck) and frame.text == ack:
                    self._pending.extend(self._process(frames[i + 1 :], self._clock.now()))
                    return
        raise DeviceError(
            f"StarGazer: no acknowledgement of {command.decode()} within {self.config.timeout} s"
        )

    def _handle(self, data: bytes, host_time: float) -> list[InputMessage]:
        return self._process(self._decoder.feed(data), host_time)

    def _process(self, frames: list[StarGazerFrame], host_time: float) -> list[InputMessage]:
        out: list[InputMessage] = []
        for frame in frames:
            if isinstance(frame, StarGazerDeadZone):
                self.no_fix_count += 1
            elif isinstance(frame, StarGazerPose):
                landmark = self.config.landmarks.get(frame.landmark_id)
                if landmark is None:
                    self.unknown_landmark_count += 1
                    continue
                x, y, yaw = camera_fix_to_base_pose(frame, landmark, self.config.camera_mount)
                t = max(host_time - self.config.latency, self._last_t + 1e-9)
                self._last_t = t
                out.append(LandmarkFix(t=t, x=x, y=y, yaw=yaw, landmark_id=frame.landmark_id))
        return out

    def _shutdown(self) -> None:
        self._port.write(encode_command("#", "CalcStop"))


def open_stargazer(
    url: str, config: StarGazerConfig | None = None, clock: Clock | None = None
) -> StarGazerDriver:
    """Open the serial port at ``url`` and start a :class:`StarGazerDriver`."""
    from intelligent_lead.io.serial_port import open_serial

    cfg = config or StarGazerConfig()
    return StarGazerDriver(open_serial(url, cfg.baudrate, cfg.read_timeout), cfg, clock)
