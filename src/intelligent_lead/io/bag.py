"""The project's log format: ROS 2 bags with MCAP storage, written and read with rosbags.

A log is a rosbag2 directory (``metadata.yaml`` + one ``.mcap`` file). Standard ROS 2
types are used where one exists; the rest are defined in :mod:`intelligent_lead.io.msgdefs`
and embedded in the file, so ``ros2 bag info``/``play``, Foxglove and
``rosbags.highlevel.AnyReader`` open it without this package.

Crash safety: the writer closes an MCAP chunk and flushes it to disk at least every
``flush_interval`` seconds of wall time *and* of message time, so a killed run loses at most
the last second. A log without ``metadata.yaml`` or without its MCAP summary (a crash, a
full disk) is read by scanning its records up to the cut; :attr:`LogReader.truncated` says
so and :attr:`LogReader.problem` says where it stopped.
"""

from __future__ import annotations

import json
import logging
import struct
import time
from collections import defaultdict
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import numpy as np

from intelligent_lead.errors import LogFormatError
from intelligent_lead.io.ros_convert import (
    DEFAULT_TOPICS,
    RosConverter,
    custom_typestore,
    ns_to_seconds,
    seconds_to_ns,
)
from intelligent_lead.messages import HistogramRecord, NamedValuesRecord

__all__ = ["METADATA_TOPIC", "LogInfo", "LogReader", "LogRecord", "LogWriter", "TopicSummary"]

_log = logging.getLogger(__name__)
_MAGIC = b"\x89MCAP0\r\n"
METADATA_TOPIC = "/metadata"
"""Topic of the ``std_msgs/String`` copies of :meth:`LogWriter.set_metadata` (JSON)."""
_STRING = "std_msgs/msg/String"
_EXTRA_TOPICS = {
    HistogramRecord: ("/vfh", "intelligent_lead_msgs/msg/VfhHistogram"),
    NamedValuesRecord: ("/truth", "intelligent_lead_msgs/msg/NamedValues"),
}


class LogWriter:
    """Writes messages of a run (simulated or live) to a ROS 2 MCAP bag.

    Args:
        path: bag directory to create (must not exist).
        flush_interval: seconds (wall and message time) between forced chunk flushes.
        compress: zstd-compress chunks.

    Use as a context manager; :meth:`write` takes any message of
    :mod:`intelligent_lead.messages` or a record of :mod:`intelligent_lead.io.ros_convert`,
    on its default topic unless ``topic`` is given.
    """

    def __init__(
        self, path: str | Path, *, flush_interval: float = 1.0, compress: bool = True
    ) -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        self.path = Path(path)
        if self.path.exists():
            raise LogFormatError(f"{self.path} exists already; a log is never overwritten")
        self._store = custom_typestore()
        self._conv = RosConverter(self._store)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._connections: dict[str, Any] = {}
        self._flush_interval = flush_interval
        self._last_flush_wall = time.monotonic()
        self._last_flush_t: float | None = None
        self.counts: dict[str, int] = defaultdict(int)
        self._closed = False
        self._last_t = 0.0

    def _connection(self, topic: str, msgtype: str) -> Any:
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, msgtype, typestore=self._store)
            self._connections[topic] = conn
        elif conn.msgtype != msgtype:
            raise LogFormatError(f"topic {topic} already carries {conn.msgtype}, not {msgtype}")
        return conn

    def write(
        self, msg: object, topic: str | None = None, *, log_time: float | None = None
    ) -> None:
        """Serialise ``msg`` and append it.

        Args:
            msg: the message (its ``t`` becomes the header stamp).
            topic: None = the type's default topic.
            log_time: the bag timestamp (when the message was *received*, the ROS 2
                convention; s); None = the header stamp. A run records the control tick
                at which each input was handed to the system, so a replay delivers it
                at the same tick even when the sensor stamped it earlier.
        """
        if self._closed:
            raise LogFormatError("write after close")
        kind = type(msg)
        default = DEFAULT_TOPICS.get(kind) or _EXTRA_TOPICS.get(kind)
        if default is None:
            raise LogFormatError(f"no log topic for {kind.__name__}")
        name, msgtype = default
        topic = topic or name
        ros = self._conv.to_ros(msg)
        t = float(msg.t)  # type: ignore[attr-defined]  # every message and record has t
        if log_time is not None:
            t = float(log_time)
        self._writer.write(
            self._connection(topic, msgtype),
            seconds_to_ns(t),
            self._store.serialize_cdr(ros, msgtype),
        )
        self.counts[topic] += 1
        self._last_t = t
        self._maybe_flush(t)

    def set_metadata(self, key: str, value: str, t: float | None = None) -> None:
        """Store a ``key: value`` string with the log (e.g. the run's configuration).

        It goes into ``metadata.yaml``'s ``custom_data`` (written on close) and, so that a
        cut-short log keeps it, into a ``std_msgs/String`` message on
        :data:`METADATA_TOPIC` holding ``{"key": key, "value": value}`` as JSON, stamped
        ``t`` (default: the last message's time, 0 before any) and flushed at once.
        :meth:`LogReader.metadata` reads either.
        """
        if self._closed:
            raise LogFormatError("write after close")
        if not isinstance(key, str) or not isinstance(value, str):
            raise LogFormatError("metadata keys and values are strings")
        self._writer.set_custom_data(key, value)
        stamp = self._last_t if t is None else float(t)
        ros = self._store.types[_STRING](data=json.dumps({"key": key, "value": value}))
        self._writer.write(
            self._connection(METADATA_TOPIC, _STRING),
            seconds_to_ns(stamp),
            self._store.serialize_cdr(ros, _STRING),
        )
        self.counts[METADATA_TOPIC] += 1
        self.flush()

    def write_truth(self, t: float, values: Mapping[str, float], topic: str = "/truth") -> None:
        """Log named ground-truth values (simulator) at time ``t``."""
        self.write(NamedValuesRecord(t=t, values=dict(values)), topic)

    def _maybe_flush(self, t: float) -> None:
        if self._last_flush_t is None:
            self._last_flush_t = t
        now = time.monotonic()
        if (
            now - self._last_flush_wall >= self._flush_interval
            or t - self._last_flush_t >= self._flush_interval
        ):
            self.flush()
            self._last_flush_wall = now
            self._last_flush_t = t

    def flush(self) -> None:
        """Close the pending chunk and push it to the operating system."""
        storage: Any = self._writer.storage
        if storage is None:
            return
        # rosbags' MCAP writer keeps a pending chunk in memory; closing it early bounds the
        # data a crash can lose (its public API only flushes on close).
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


@dataclass(frozen=True)
class LogRecord:
    """One message read back: its topic, bag time (s), ROS type and converted value.

    ``t`` is the bag (receive) time; the message's own stamp is ``value.t``. They are
    equal unless the writer was given a ``log_time``.
    """

    topic: str
    t: float
    msgtype: str
    value: object


@dataclass(frozen=True)
class TopicSummary:
    """Per-topic statistics of a log."""

    topic: str
    msgtype: str
    count: int
    first: float
    last: float
    rate_hz: float
    max_gap: float


@dataclass(frozen=True)
class LogInfo:
    """Summary of a log (``ilead log info``)."""

    path: Path
    topics: tuple[TopicSummary, ...]
    start: float
    end: float
    truncated: bool
    problem: str = ""
    message_count: int = field(default=0)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last message."""
        return max(0.0, self.end - self.start)


class LogReader:
    """Reads a log written by :class:`LogWriter` or any ROS 2 MCAP bag with known types.

    Args:
        path: the bag directory or its ``.mcap`` file.
        remap: topic in the file → topic our pipeline expects (e.g. ``{"/my/scan": "/scan"}``).
    """

    def __init__(self, path: str | Path, remap: Mapping[str, str] | None = None) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise LogFormatError(f"no log at {self.path}")
        self.remap = dict(remap or {})
        self._store = custom_typestore()
        self._conv = RosConverter(self._store)
        self.mcap = self._find_mcap()
        self.truncated = False
        self.problem = ""
        self._complete = self._is_complete()
        if not self._complete:
            self.truncated = True

    def _find_mcap(self) -> Path:
        if self.path.is_file():
            return self.path
        files = sorted(self.path.glob("*.mcap"))
        if not files:
            raise LogFormatError(f"{self.path} holds no .mcap file")
        return files[0]

    def _is_complete(self) -> bool:
        with self.mcap.open("rb") as f:
            head = f.read(8)
            if head != _MAGIC:
                raise LogFormatError(f"{self.mcap} is not an MCAP file (bad magic)")
            f.seek(0, 2)
            if f.tell() < 8 + 37:
                return False
            f.seek(-8, 2)
            return f.read(8) == _MAGIC and (self.mcap.parent / "metadata.yaml").exists()

    def raw(self) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, msgtype, timestamp ns, CDR bytes) in file order (time order for our logs)."""
        if self._complete:
            from rosbags.highlevel import AnyReader

            with AnyReader(
                [self.mcap.parent if self.path.is_file() else self.path],
                default_typestore=self._store,
            ) as reader:
                for conn, ts, data in reader.messages():
                    yield conn.topic, conn.msgtype, ts, bytes(data)
            return
        yield from self._scan_truncated()

    def _scan_truncated(self) -> Iterator[tuple[str, str, int, bytes]]:
        """Walk MCAP records until the first incomplete one (crash recovery)."""
        from rosbags.typesys import get_types_from_msg

        data = self.mcap.read_bytes()
        channels: dict[int, tuple[str, str]] = {}
        schemas: dict[int, str] = {}

        def walk(buf: bytes, start: int) -> Iterator[tuple[str, str, int, bytes]]:
            pos = start
            while pos < len(buf):
                if pos + 9 > len(buf):
                    self.problem = f"cut inside a record header at byte {pos}"
                    return
                op = buf[pos]
                (length,) = struct.unpack_from("<Q", buf, pos + 1)
                body_start, body_end = pos + 9, pos + 9 + length
                if body_end > len(buf):
                    self.problem = f"cut inside a record (opcode 0x{op:02x}) at byte {pos}"
                    return
                body = buf[body_start:body_end]
                if op == 0x03:  # schema
                    (sid,) = struct.unpack_from("<H", body, 0)
                    name, off = _string(body, 2)
                    _enc, off = _string(body, off)
                    (dlen,) = struct.unpack_from("<I", body, off)
                    text = body[off + 4 : off + 4 + dlen].decode()
                    schemas[sid] = name
                    if name not in self._store.types:
                        self._store.register(get_types_from_msg(text, name))
                elif op == 0x04:  # channel
                    cid, sid = struct.unpack_from("<HH", body, 0)
                    topic, _ = _string(body, 4)
                    channels[cid] = (topic, schemas.get(sid, ""))
                elif op == 0x05:  # message
                    cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", body, 0)
                    if cid in channels:
                        topic, msgtype = channels[cid]
                        yield topic, msgtype, log_time, body[22:]
                elif op == 0x06:  # chunk
                    _s, _e, usize, _crc = struct.unpack_from("<QQQI", body, 0)
                    comp, off = _string(body, 28)
                    (clen,) = struct.unpack_from("<Q", body, off)
                    payload = body[off + 8 : off + 8 + clen]
                    if comp == "zstd":
                        payload = _zstd_decompress(payload, usize)
                    elif comp:
                        self.problem = f"unsupported chunk compression {comp!r}"
                        return
                    yield from walk(payload, 0)
                elif op == 0x02:  # footer
                    return
                pos = body_end

        header_end = 8
        if len(data) >= 17 and data[8] == 0x01:
            (hlen,) = struct.unpack_from("<Q", data, 9)
            header_end = 17 + hlen
        yield from walk(data, header_end)
        if not self.problem:
            self.problem = "metadata.yaml or MCAP summary missing (run was not closed)"
        _log.warning("log %s was cut short: %s; read up to the cut", self.path, self.problem)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[LogRecord]:
        """Decoded records in time order, topics remapped; unknown types are skipped."""
        wanted = None if topics is None else set(topics)
        for topic, msgtype, ts, data in self.raw():
            name = self.remap.get(topic, topic)
            if wanted is not None and name not in wanted:
                continue
            ros = self._store.deserialize_cdr(data, msgtype)
            if msgtype == _STRING:  # no header: its value is the text
                yield LogRecord(name, ns_to_seconds(ts), msgtype, str(ros.data))
                continue
            try:
                value = self._conv.from_ros(msgtype, ros, name)
            except KeyError:
                value = ros
            yield LogRecord(name, ns_to_seconds(ts), msgtype, value)

    def metadata(self) -> dict[str, str]:
        """The strings stored by :meth:`LogWriter.set_metadata`.

        From ``metadata.yaml``'s ``custom_data`` of a closed log, else (a cut-short log)
        from the :data:`METADATA_TOPIC` messages that survived the cut.
        """
        if self._complete and not self.path.is_file():
            import yaml

            info = yaml.safe_load((self.path / "metadata.yaml").read_text())
            custom = (info or {}).get("rosbag2_bagfile_information", {}).get("custom_data")
            if isinstance(custom, dict):
                return {str(k): str(v) for k, v in custom.items()}
        found: dict[str, str] = {}
        for topic, msgtype, _ts, data in self.raw():
            if topic != METADATA_TOPIC or msgtype != _STRING:
                continue
            try:
                entry = json.loads(str(self._store.deserialize_cdr(data, msgtype).data))
                found[str(entry["key"])] = str(entry["value"])
            except (ValueError, KeyError, TypeError):
                _log.warning("log %s: unreadable %s message skipped", self.path, METADATA_TOPIC)
        return found

    def info(self) -> LogInfo:
        """Topics, counts, rates and the largest gap of each."""
        times: dict[tuple[str, str], list[int]] = defaultdict(list)
        for topic, msgtype, ts, _ in self.raw():
            times[(self.remap.get(topic, topic), msgtype)].append(ts)
        summaries = []
        for (topic, msgtype), stamps in sorted(times.items()):
            arr = np.sort(np.asarray(stamps, dtype=np.int64)) / 1e9
            span = float(arr[-1] - arr[0])
            gaps = np.diff(arr)
            summaries.append(
                TopicSummary(
                    topic=topic,
                    msgtype=msgtype,
                    count=arr.size,
                    first=float(arr[0]),
                    last=float(arr[-1]),
                    rate_hz=(arr.size - 1) / span if span > 0 else 0.0,
                    max_gap=float(gaps.max()) if gaps.size else 0.0,
                )
            )
        start = min((s.first for s in summaries), default=0.0)
        end = max((s.last for s in summaries), default=0.0)
        return LogInfo(
            path=self.path,
            topics=tuple(summaries),
            start=start,
            end=end,
            truncated=self.truncated,
            problem=self.problem,
            message_count=sum(s.count for s in summaries),
        )


def _string(buf: bytes, off: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, off)
    return buf[off + 4 : off + 4 + n].decode(), off + 4 + n


def _zstd_decompress(payload: bytes, size: int) -> bytes:
    try:
        from compression import zstd  # type: ignore[import-not-found]
    except ImportError:
        from backports import zstd
    out: bytes = zstd.decompress(payload)
    if len(out) != size:
        raise LogFormatError("corrupt zstd chunk")
    return out
