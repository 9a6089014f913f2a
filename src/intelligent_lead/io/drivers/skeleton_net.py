"""Skeletons over the network: one UDP datagram of JSON per tracker frame (docs/hardware.md).

Any modern body tracker (Azure Kinect or Orbbec body tracking, a ZED camera, a pose
estimator on an RGB-D camera) can drive the lead by sending, for every camera frame,
even one without a user, one UDP datagram (UTF-8 JSON, at most 65 507 bytes)::

    {"version": 1, "stamp": 1718.254, "frame": "optical", "seq": 812,
     "users": [{"id": 3, "joints": {
         "head":           {"position": [0.02, -0.61, 1.93], "confidence": 0.9},
         "left_shoulder":  {"position": [-0.18, -0.38, 1.95], "confidence": 0.9},
         "right_shoulder": {"position": [0.19, -0.37, 1.96], "confidence": 0.9},
         "torso":          {"position": [0.01, -0.12, 1.98], "confidence": 1.0},
         "right_wrist":    {"position": [0.32, 0.10, 1.70], "confidence": 0.6}}}]}

``stamp`` is the tracker's clock in seconds (any origin: the receiver maps it onto the
host clock); ``frame`` names the axes of the positions (:class:`TrackerAxes`: ``camera``,
``optical``, ``openni`` or ``lead_base``); positions are metres; confidences are in [0, 1];
``seq`` is optional (a frame with a seq not above the last one is dropped as out of
order). Joint names are those of :class:`~intelligent_lead.messages.Joint`
(``left_hand``/``right_hand`` are read as the wrists); other joints are ignored. A
datagram that does not parse is counted and dropped. :func:`encode_skeleton_message`
writes the message; ``examples/skeleton_udp_sender.py`` is a small sender.
"""

from __future__ import annotations

import contextlib
import json
import math
import select
import socket
from collections.abc import Iterator, Mapping, Sequence
from types import TracebackType

import numpy as np

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers._common import Clock, DecoderStats, MonotonicClock
from intelligent_lead.io.drivers.skeleton import (
    JOINT_ALIASES,
    SkeletonConverter,
    SkeletonSourceConfig,
    SkeletonSourceStats,
    TrackedUser,
    TrackerAxes,
    TrackerFrame,
)
from intelligent_lead.messages import InputMessage, Joint

__all__ = [
    "MESSAGE_VERSION",
    "UdpSkeletonSource",
    "decode_skeleton_message",
    "encode_skeleton_message",
    "parse_udp_address",
]

MESSAGE_VERSION = 1
MAX_DATAGRAM = 65507


def encode_skeleton_message(
    stamp: float,
    users: Mapping[int, Mapping[str, tuple[Sequence[float], float]]],
    axes: TrackerAxes = TrackerAxes.CAMERA,
    seq: int | None = None,
) -> bytes:
    """The datagram for one tracker frame.

    Args:
        stamp: tracker time, s.
        users: user id → joint name → (position, m; confidence).
        axes: axes of the positions.
        seq: frame counter (optional).
    """
    doc: dict[str, object] = {
        "version": MESSAGE_VERSION,
        "stamp": float(stamp),
        "frame": axes.value,
        "users": [
            {
                "id": int(uid),
                "joints": {
                    name: {"position": [float(v) for v in p], "confidence": float(c)}
                    for name, (p, c) in joints.items()
                },
            }
            for uid, joints in users.items()
        ],
    }
    if seq is not None:
        doc["seq"] = int(seq)
    return json.dumps(doc, separators=(",", ":")).encode("utf-8")


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DeviceError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise DeviceError(f"{what} must be finite, got {value!r}")
    return v


def decode_skeleton_message(data: bytes) -> tuple[TrackerFrame, int | None]:
    """Parse one datagram into a tracker frame and its seq (None if absent).

    Raises:
        DeviceError: not UTF-8 JSON, wrong version, or a field of the wrong type.
    """
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise DeviceError(f"skeleton message is not JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise DeviceError("skeleton message must be a JSON object")
    if doc.get("version") != MESSAGE_VERSION:
        raise DeviceError(f"skeleton message version {doc.get('version')!r} is not 1")
    stamp = _number(doc.get("stamp"), "stamp")
    try:
        axes = TrackerAxes(doc.get("frame", TrackerAxes.CAMERA.value))
    except ValueError:
        raise DeviceError(f"unknown skeleton frame {doc.get('frame')!r}") from None
    seq_raw = doc.get("seq")
    seq = None if seq_raw is None else int(_number(seq_raw, "seq"))
    users_raw = doc.get("users", [])
    if not isinstance(users_raw, list):
        raise DeviceError("users must be a list")
    users = []
    for u in users_raw:
        if not isinstance(u, dict) or not isinstance(u.get("joints"), dict):
            raise DeviceError("each user needs an id and a joints object")
        uid = int(_number(u.get("id"), "user id"))
        joints: dict[Joint, tuple[np.ndarray, float]] = {}
        for name, j in u["joints"].items():
            joint = JOINT_ALIASES.get(str(name))
            if joint is None:
                continue
            if not isinstance(j, dict):
                raise DeviceError(f"joint {name} must be an object")
            pos = j.get("position")
            if not isinstance(pos, list) or len(pos) != 3:
                raise DeviceError(f"joint {name}: position must be [x, y, z]")
            p = np.array([_number(v, f"{name} position") for v in pos], dtype=np.float64)
            c = _number(j.get("confidence", 1.0), f"{name} confidence")
            joints[joint] = (p, c)
        users.append(TrackedUser(uid, joints))
    return TrackerFrame(stamp, axes, tuple(users)), seq


def parse_udp_address(url: str) -> tuple[str, int]:
    """``udp://HOST:PORT`` (HOST may be empty: all interfaces) → (host, port).

    Raises:
        DeviceError: not that form or a port outside 0..65535.
    """
    if not url.startswith("udp://"):
        raise DeviceError(f"a network skeleton source is udp://HOST:PORT, got {url!r}")
    host, sep, port = url[len("udp://") :].rpartition(":")
    if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise DeviceError(f"a network skeleton source is udp://HOST:PORT, got {url!r}")
    return host.strip("[]") or "0.0.0.0", int(port)


class UdpSkeletonSource:
    """Receives skeleton datagrams and yields :class:`SkeletonFrame` messages.

    Args:
        address: (host, port) to bind; port 0 picks a free one (see :attr:`address`).
        config: mount, confidence and timeout.
        clock: host clock.
    """

    def __init__(
        self,
        address: tuple[str, int],
        config: SkeletonSourceConfig | None = None,
        clock: Clock | None = None,
    ) -> None:
        self.config = config or SkeletonSourceConfig()
        self._clock = clock or MonotonicClock()
        self._converter = SkeletonConverter(self.config, self._clock)
        try:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.bind(address)
        except OSError as exc:
            raise DeviceError(f"skeleton: cannot listen on udp {address}: {exc}") from None
        self._sock.setblocking(False)
        self._closed = False
        self._last_seq: int | None = None
        self._last_frame_t = self._clock.now()
        self.out_of_order = 0

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port)."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    @property
    def skeleton_stats(self) -> SkeletonSourceStats:
        """The converter's counters."""
        return self._converter.stats

    @property
    def stats(self) -> DecoderStats:
        """Frames as decoder counters (for the Device protocol)."""
        s = self._converter.stats
        return DecoderStats(frames_ok=s.frames, malformed=s.malformed)

    def _receive(self) -> list[InputMessage]:
        out: list[InputMessage] = []
        while True:
            try:
                data = self._sock.recv(MAX_DATAGRAM + 1)
            except BlockingIOError:
                return out
            except OSError as exc:
                raise DeviceError(f"skeleton: socket failed: {exc}") from None
            now = self._clock.now()
            try:
                frame, seq = decode_skeleton_message(data)
            except DeviceError:
                self._converter.stats.malformed += 1
                continue
            if seq is not None:
                if self._last_seq is not None and seq <= self._last_seq:
                    self.out_of_order += 1
                    continue
                self._last_seq = seq
            self._last_frame_t = now
            msg = self._converter.convert(frame, now)
            if msg is not None:
                out.append(msg)

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        """Skeletons received within ``timeout`` s (None: the stall timeout).

        Raises:
            DeviceError: closed, or no datagram for the configured timeout.
        """
        if self._closed:
            raise DeviceError("skeleton: source is closed")
        wait = self.config.timeout if timeout is None else max(0.0, timeout)
        deadline = self._clock.now() + wait
        while True:
            out = self._receive()
            now = self._clock.now()
            if out:
                return out
            if now - self._last_frame_t > self.config.timeout:
                raise DeviceError(
                    f"skeleton: no tracker frame for {now - self._last_frame_t:.3f} s "
                    f"(timeout {self.config.timeout} s) on udp {self.address}"
                )
            left = deadline - now
            if left <= 0:
                return []
            select.select([self._sock], [], [], min(left, 0.05))

    def messages(self) -> Iterator[InputMessage]:
        """All skeletons until :meth:`close`."""
        while not self._closed:
            yield from self.poll()

    def close(self) -> None:
        """Close the socket (idempotent)."""
        if not self._closed:
            self._closed = True
            with contextlib.suppress(OSError):
                self._sock.close()

    def __enter__(self) -> UdpSkeletonSource:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
