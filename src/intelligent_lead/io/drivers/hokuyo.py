"""Hokuyo UTM-30LX laser scanner over SCIP 2.0.

SCIP 2.0 in brief (docs/drivers.md has the full summary):

* A command is ASCII ending in LF. The reply echoes the command line, then a status
  line (2 characters + checksum), then payload lines, and ends with an empty line
  (``LF LF``).
* Every payload line ends with a checksum character: the byte sum of the line's data,
  low 6 bits, plus 0x30 (:func:`scip_checksum`). Parameter lines ``KEY:value;c`` (VV, PP,
  II) exclude the ``;`` from the sum.
* Numbers are sent as 2, 3 or 4 characters of 6 bits each, each character = bits + 0x30,
  most significant first (:func:`decode_scip`). Distances (MD) use 3 characters, the
  timestamp (ms, 24 bit, wraps every 4.66 h) 4 characters.
* ``MDsssseeeeccinn`` starts continuous distance scans from step ssss to eeee, cluster
  cc, skipping i scans, nn scans (00 = forever). The first reply has status ``00``; each
  scan then arrives with status ``99``, a timestamp line and 64-character data blocks,
  each with its own checksum.

Beam angles come from the PP parameters: step s is at (s − AFRT)·2π/ARES rad, counter-
clockwise from the front; ranges are mm → m and distances below ``min_valid_mm`` (the
UTM-30LX's error codes 0–19) become ``inf`` (no echo).
"""

from __future__ import annotations

import contextlib
import math
import re
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers._common import (
    Clock,
    DecoderStats,
    DeviceClockMapper,
    FrameDecoder,
    MonotonicClock,
    read_available,
)
from intelligent_lead.io.drivers._device import SerialDevice
from intelligent_lead.io.serial_port import SerialPort
from intelligent_lead.messages import Frame, InputMessage, LaserScan

__all__ = [
    "HokuyoConfig",
    "HokuyoDriver",
    "ScipDecoder",
    "ScipResponse",
    "ScipScan",
    "ScipSensorInfo",
    "decode_scip",
    "encode_scip",
    "md_command",
    "open_hokuyo",
    "parse_parameters",
    "parse_scan",
    "scan_to_laser_scan",
    "scip_checksum",
]

TIMESTAMP_WRAP_S = 2**24 / 1000.0
"""The 24-bit millisecond timestamp of SCIP wraps after this many seconds."""
_MAX_BUFFER = 65536
_SCAN_ECHO = re.compile(rb"(MD|MS)(\d{4})(\d{4})(\d{2})(\d)(\d{2})(;[\x20-\x7e]{0,16})?")
_SINGLE_ECHO = re.compile(rb"(GD|GS)(\d{4})(\d{4})(\d{2})(;[\x20-\x7e]{0,16})?")
_OTHER_ECHO = re.compile(rb"(BM|QT|VV|PP|II|RS|TM\d|SCIP2\.0)(;[\x20-\x7e]{0,16})?")
_ECHO_START = re.compile(rb"(?=MD|MS|GD|GS|BM|QT|VV|PP|II|RS|TM|SCIP2\.0)")
_PARAMETER_COMMANDS = (b"VV", b"PP", b"II")


def scip_checksum(data: bytes) -> int:
    """SCIP 2.0 checksum character of ``data``: (byte sum & 0x3F) + 0x30."""
    return (sum(data) & 0x3F) + 0x30


def decode_scip(chars: bytes) -> int:
    """Decode a 2-, 3- or 4-character SCIP number (6 bits per character, + 0x30).

    Raises:
        DeviceError: a character outside 0x30–0x6F.
    """
    value = 0
    for c in chars:
        bits = c - 0x30
        if not 0 <= bits < 64:
            raise DeviceError(f"SCIP character {c:#04x} outside 0x30-0x6f")
        value = (value << 6) | bits
    return value


def encode_scip(value: int, n_chars: int) -> bytes:
    """Encode ``value`` (0 ≤ value < 64^n_chars) in ``n_chars`` SCIP characters."""
    if not 0 <= value < 64**n_chars:
        raise DeviceError(f"{value} does not fit in {n_chars} SCIP characters")
    return bytes(((value >> (6 * (n_chars - 1 - i))) & 0x3F) + 0x30 for i in range(n_chars))


def md_command(first_step: int, last_step: int, cluster: int, skip: int, scans: int) -> bytes:
    """The ``MD`` command line (without LF); ``scans`` = 0 streams until QT."""
    if not (0 <= first_step <= last_step <= 9999 and 1 <= cluster <= 99):
        raise DeviceError(f"bad MD range {first_step}..{last_step} cluster {cluster}")
    if not (0 <= skip <= 9 and 0 <= scans <= 99):
        raise DeviceError(f"bad MD skip {skip} or scan count {scans}")
    return b"MD%04d%04d%02d%d%02d" % (first_step, last_step, cluster, skip, scans)


@dataclass(frozen=True, slots=True)
class ScipResponse:
    """One SCIP reply: echoed command, 2-character status, payload lines.

    Attributes:
        echo: the command line as echoed (for MD: with the remaining scan count).
        status: e.g. ``b"00"`` (accepted) or ``b"99"`` (scan data follows).
        lines: payload lines with checksum (and a parameter line's ``;``) removed.
    """

    echo: bytes
    status: bytes
    lines: tuple[bytes, ...]

    @property
    def command(self) -> bytes:
        """The two-letter command (or ``SCIP2.0``)."""
        return self.echo[:7] if self.echo.startswith(b"SCIP2.0") else self.echo[:2]


class _Failure(Enum):
    MALFORMED = "malformed"
    CHECKSUM = "checksum"
    TRUNCATED = "truncated"


def _expected_values(echo: bytes) -> int | None:
    """Number of distance values a scan reply with this echo carries, or None."""
    m = _SCAN_ECHO.fullmatch(echo) or _SINGLE_ECHO.fullmatch(echo)
    if m is None:
        return None
    first, last, cluster = int(m.group(2)), int(m.group(3)), max(1, int(m.group(4)))
    if last < first:
        return None
    return -(-(last - first + 1) // cluster)


def _parse_block(block: bytes) -> ScipResponse | _Failure:
    lines = block.split(b"\n")
    if len(lines) < 2:
        return _Failure.MALFORMED
    echo, status_line = lines[0], lines[1]
    is_scan = bool(_SCAN_ECHO.fullmatch(echo) or _SINGLE_ECHO.fullmatch(echo))
    if not (is_scan or _OTHER_ECHO.fullmatch(echo)):
        return _Failure.MALFORMED
    if len(status_line) != 3:
        return _Failure.MALFORMED
    if status_line[2] != scip_checksum(status_line[:2]):
        return _Failure.CHECKSUM
    payload: list[bytes] = []
    parameter = echo[:2] in _PARAMETER_COMMANDS
    for line in lines[2:]:
        if len(line) < 2:
            return _Failure.MALFORMED
        if parameter:
            if len(line) < 3 or line[-2:-1] != b";":
                return _Failure.MALFORMED
            body = line[:-2]
        else:
            body = line[:-1]
        if line[-1] != scip_checksum(body):
            return _Failure.CHECKSUM
        payload.append(body)
    status = status_line[:2]
    if is_scan and status == b"99":
        expected = _expected_values(echo)
        data_chars = sum(len(p) for p in payload[1:])
        if not payload or len(payload[0]) != 4 or expected is None:
            return _Failure.MALFORMED
        if any(len(p) > 64 for p in payload[1:]) or data_chars != 3 * expected:
            return _Failure.TRUNCATED
    return ScipResponse(echo=echo, status=status, lines=tuple(payload))


def _is_echo(line: bytes) -> bool:
    return any(r.fullmatch(line) for r in (_SCAN_ECHO, _SINGLE_ECHO, _OTHER_ECHO))


class ScipDecoder(FrameDecoder[ScipResponse]):
    """Incremental SCIP 2.0 reply decoder (bytes in, :class:`ScipResponse` out).

    Never raises on input: a reply with a bad checksum, a cut-off reply or garbage is
    dropped and counted, and decoding resumes at the next echoed command. A reply ends in
    an empty line (the terminator: two line feeds).
    """

    def feed(self, data: bytes) -> list[ScipResponse]:
        """Add received bytes; return the replies completed by them."""
        self._buffer.extend(data)
        out: list[ScipResponse] = []
        while True:
            end = self._buffer.find(b"\n\n")
            if end < 0:
                if len(self._buffer) > _MAX_BUFFER:
                    self._stats.resyncs += 1
                    self._stats.bytes_discarded += len(self._buffer)
                    self._buffer.clear()
                return out
            block = bytes(self._buffer[:end])
            del self._buffer[: end + 2]
            response = self._decode_block(block)
            if response is not None:
                out.append(response)

    def _decode_block(self, block: bytes) -> ScipResponse | None:
        s = self._stats
        if not block:
            s.bytes_discarded += 2
            return None
        result = _parse_block(block)
        if isinstance(result, ScipResponse):
            s.frames_ok += 1
            return result
        for m in _ECHO_START.finditer(block, 1):
            inner = _parse_block(block[m.start() :])
            if isinstance(inner, ScipResponse):
                prefix = block[: m.start()]
                cut = [
                    p.start()
                    for p in _ECHO_START.finditer(prefix)
                    if _is_echo(prefix[p.start() :].split(b"\n", 1)[0])
                ]
                s.truncated += len(cut)
                if not cut or cut[0] > 0:
                    s.resyncs += 1
                s.bytes_discarded += len(prefix)
                s.frames_ok += 1
                return inner
        if result is _Failure.CHECKSUM:
            s.checksum_errors += 1
        elif result is _Failure.TRUNCATED:
            s.truncated += 1
        elif _ECHO_START.match(block) is not None and b"\n" in block:
            s.malformed += 1
        else:
            s.resyncs += 1
        s.bytes_discarded += len(block) + 2
        return None


def parse_parameters(response: ScipResponse) -> dict[str, str]:
    """``KEY:value`` lines of a VV/PP/II reply as a dict."""
    out: dict[str, str] = {}
    for line in response.lines:
        key, sep, value = line.decode("ascii", errors="replace").partition(":")
        if sep:
            out[key] = value
    return out


@dataclass(frozen=True, slots=True)
class ScipSensorInfo:
    """Scanner geometry from the PP reply.

    Attributes:
        model: MODL.
        dmin_mm, dmax_mm: DMIN, DMAX, mm.
        ares: ARES, steps per full turn.
        amin, amax: AMIN, AMAX, first and last measurable step.
        afrt: AFRT, the step pointing straight ahead.
        scan_rpm: SCAN, motor speed, rev/min.
    """

    model: str
    dmin_mm: int
    dmax_mm: int
    ares: int
    amin: int
    amax: int
    afrt: int
    scan_rpm: int

    @classmethod
    def from_parameters(cls, params: dict[str, str]) -> ScipSensorInfo:
        """Build from :func:`parse_parameters` of a PP reply.

        Raises:
            DeviceError: a key is missing or not an integer.
        """
        try:
            info = cls(
                model=params.get("MODL", ""),
                dmin_mm=int(params["DMIN"]),
                dmax_mm=int(params["DMAX"]),
                ares=int(params["ARES"]),
                amin=int(params["AMIN"]),
                amax=int(params["AMAX"]),
                afrt=int(params["AFRT"]),
                scan_rpm=int(params["SCAN"].split()[0]),
            )
        except (KeyError, ValueError, IndexError) as exc:
            raise DeviceError(f"Hokuyo PP reply incomplete: {params}") from exc
        if info.ares <= 0 or info.scan_rpm <= 0 or not info.amin <= info.afrt <= info.amax:
            raise DeviceError(f"Hokuyo PP parameters inconsistent: {info}")
        return info

    def step_angle(self, step: float) -> float:
        """Angle of step ``step``, rad, counter-clockwise from the front."""
        return (step - self.afrt) * 2.0 * math.pi / self.ares


@dataclass(frozen=True, slots=True, eq=False)
class ScipScan:
    """A decoded MD/GD scan (device units).

    Attributes:
        first_step, last_step, cluster: as requested.
        timestamp_ms: the scanner's 24-bit millisecond counter.
        ranges_mm: one distance per cluster, mm (values < 20 are error codes).
    """

    first_step: int
    last_step: int
    cluster: int
    timestamp_ms: int
    ranges_mm: NDArray[np.int64]


def parse_scan(response: ScipResponse) -> ScipScan:
    """Decode a scan reply (status 99) of an MD/MS/GD/GS command.

    Raises:
        DeviceError: not a scan reply (the decoder already checked lengths).
    """
    m = _SCAN_ECHO.fullmatch(response.echo) or _SINGLE_ECHO.fullmatch(response.echo)
    if m is None or response.status != b"99" or not response.lines:
        raise DeviceError(f"not a SCIP scan reply: {response.echo!r} {response.status!r}")
    data = b"".join(response.lines[1:])
    codes = np.frombuffer(data, dtype=np.uint8).astype(np.int64) - 0x30
    if codes.size % 3 or np.any((codes < 0) | (codes > 63)):
        raise DeviceError("SCIP scan data is not 3-character encoded")
    triples = codes.reshape(-1, 3)
    ranges = (triples[:, 0] << 12) | (triples[:, 1] << 6) | triples[:, 2]
    return ScipScan(
        first_step=int(m.group(2)),
        last_step=int(m.group(3)),
        cluster=max(1, int(m.group(4))),
        timestamp_ms=decode_scip(response.lines[0]),
        ranges_mm=ranges,
    )


@dataclass(frozen=True, slots=True)
class HokuyoConfig:
    """Settings of :class:`HokuyoDriver`.

    Attributes:
        baudrate: bit/s (ignored by the USB-CDC UTM-30LX, used by RS-232 URGs).
        timeout: s without a valid reply or scan before DeviceError.
        first_step, last_step: scan window in steps; None = AMIN / AMAX from PP.
        cluster: steps merged into one range (1 = full resolution).
        skip: scans skipped between two sent (0 = every scan, 40 Hz on the UTM).
        min_valid_mm: distances below this are error codes → inf, mm.
        frame: frame of the produced scans.
        read_timeout: serial read timeout, s (granularity of the polling loop).
    """

    baudrate: int = 115200
    timeout: float = 1.0
    first_step: int | None = None
    last_step: int | None = None
    cluster: int = 1
    skip: int = 0
    min_valid_mm: int = 20
    frame: Frame = Frame.LASER
    read_timeout: float = 0.02


def scan_to_laser_scan(
    scan: ScipScan, info: ScipSensorInfo, config: HokuyoConfig, t: float
) -> LaserScan:
    """Convert a device scan to :class:`LaserScan` at host time ``t`` (s).

    The angle of cluster k is that of its centre step; ranges below ``min_valid_mm`` or
    above DMAX become ``inf``.
    """
    mm = scan.ranges_mm.astype(np.float64)
    invalid = (scan.ranges_mm < config.min_valid_mm) | (scan.ranges_mm > info.dmax_mm)
    ranges = np.where(invalid, np.inf, mm / 1000.0)
    centre = scan.first_step + (scan.cluster - 1) / 2.0
    return LaserScan(
        t=t,
        angle_min=info.step_angle(centre),
        angle_increment=scan.cluster * 2.0 * math.pi / info.ares,
        range_min=info.dmin_mm / 1000.0,
        range_max=info.dmax_mm / 1000.0,
        ranges=ranges,
        scan_time=60.0 / info.scan_rpm,
        frame=config.frame,
    )


class HokuyoDriver(SerialDevice):
    """Live UTM-30LX: queries VV/PP, switches the laser on, streams MD scans.

    Args:
        port: open serial port (owned by the driver).
        config: settings.
        clock: host clock; scanner timestamps are unwrapped and mapped onto it.

    Raises:
        DeviceError: no or a refused reply during the start-up handshake.
    """

    def __init__(
        self, port: SerialPort, config: HokuyoConfig | None = None, clock: Clock | None = None
    ) -> None:
        self.config = config or HokuyoConfig()
        super().__init__(port, clock or MonotonicClock(), self.config.timeout, "Hokuyo")
        self._decoder = ScipDecoder()
        self._time = DeviceClockMapper(TIMESTAMP_WRAP_S)
        self._streaming = False
        try:
            self._request(b"QT", (b"00",))
            self.version = parse_parameters(self._request(b"VV", (b"00",)))
            self.info = ScipSensorInfo.from_parameters(
                parse_parameters(self._request(b"PP", (b"00",)))
            )
            self._request(b"BM", (b"00", b"02"))  # 02: the laser was already on
            first = self.info.amin if self.config.first_step is None else self.config.first_step
            last = self.info.amax if self.config.last_step is None else self.config.last_step
            if not self.info.amin <= first <= last <= self.info.amax:
                raise DeviceError(
                    f"Hokuyo scan window {first}..{last} outside {self.info.amin}..{self.info.amax}"
                )
            self._streaming = True
            self._request(
                md_command(first, last, self.config.cluster, self.config.skip, 0), (b"00",)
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

    def _request(self, command: bytes, accepted: tuple[bytes, ...]) -> ScipResponse:
        self._port.write(command + b"\n")
        deadline = self._clock.now() + self.config.timeout
        while True:
            data = read_available(self._port)
            responses = self._decoder.feed(data)
            for i, response in enumerate(responses):
                if response.echo == command:
                    if response.status not in accepted:
                        raise DeviceError(
                            f"Hokuyo refused {command.decode()}: status "
                            f"{response.status.decode(errors='replace')}"
                        )
                    if self._streaming:
                        self._pending.extend(self._process(responses[i + 1 :], self._clock.now()))
                    return response
            if self._clock.now() > deadline:
                raise DeviceError(
                    f"Hokuyo: no reply to {command.decode()} within {self.config.timeout} s"
                )

    def _handle(self, data: bytes, host_time: float) -> list[InputMessage]:
        return self._process(self._decoder.feed(data), host_time)

    def _process(self, responses: list[ScipResponse], host_time: float) -> list[InputMessage]:
        scans: list[ScipScan] = []
        for response in responses:
            if response.command not in (b"MD", b"MS") or response.status == b"00":
                continue
            if response.status != b"99":
                raise DeviceError(
                    f"Hokuyo scan error status {response.status.decode(errors='replace')}"
                )
            scans.append(parse_scan(response))
        times = self._time.to_host_batch([s.timestamp_ms / 1000.0 for s in scans], host_time)
        return [
            scan_to_laser_scan(scan, self.info, self.config, t)
            for scan, t in zip(scans, times, strict=True)
        ]

    def _shutdown(self) -> None:
        self._port.write(b"QT\n")


def open_hokuyo(
    url: str, config: HokuyoConfig | None = None, clock: Clock | None = None
) -> HokuyoDriver:
    """Open the serial port at ``url`` and start a :class:`HokuyoDriver`."""
    from intelligent_lead.io.serial_port import open_serial

    cfg = config or HokuyoConfig()
    return HokuyoDriver(open_serial(url, cfg.baudrate, cfg.read_timeout), cfg, clock)
