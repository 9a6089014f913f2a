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
import zlib
from collections import defaultdict
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, Self

from intelligent_lead.errors import LogFormatError
from intelligent_lead.input_files import refuse_special_file, special_file_kind
from intelligent_lead.io._cdr_layout import CdrLayouts
from intelligent_lead.io.mcap_crc import (
    MAX_CHUNK_BYTES,
    CorruptRegion,
    VerifyReport,
    _check_data_crc,
    _check_data_section,
    _check_summary_crc,
    _record_chunk_crcs,
    _record_data_crc,
    _record_summary_crc,
)
from intelligent_lead.io.ros_convert import (
    DEFAULT_TOPICS,
    RECORD_TOPICS,
    RosConverter,
    custom_typestore,
    ns_to_seconds,
    seconds_to_ns,
)
from intelligent_lead.io.stamps import StampStats
from intelligent_lead.messages import NamedValuesRecord

__all__ = [
    "MAX_CHUNK_BYTES",
    "METADATA_TOPIC",
    "CorruptRegion",
    "LogInfo",
    "LogReader",
    "LogRecord",
    "LogWriter",
    "TopicSummary",
    "VerifyReport",
]

_log = logging.getLogger(__name__)
_MAGIC = b"\x89MCAP0\r\n"
METADATA_TOPIC = "/metadata"
"""Topic of the ``std_msgs/String`` copies of :meth:`LogWriter.set_metadata` (JSON)."""
_STRING = "std_msgs/msg/String"
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""An MCAP Message record's opcode, length, channel id, sequence, log and publish time."""
_MESSAGE_OPCODE = 0x05
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
_MAX_PENDING_CHUNK = 2**20
"""rosbags' McapWriter closes its pending chunk past this many bytes."""
# Errors of these libraries while decoding a file mean the file is damaged.
_DECODER_MODULES = frozenset({"rosbags", "backports", "compression", "zstandard", "struct"})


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
        self._layouts = CdrLayouts(self._store, self._conv)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        _record_chunk_crcs(self._writer.storage)
        # append message records to rosbags' pending chunk directly (see _append)
        self._direct = (
            type(self._writer.storage).__name__ == "McapWriter"
            and self._writer.compression_mode is not CompressionMode.MESSAGE
        )
        self._connections: dict[str, Any] = {}
        self._flush_interval = flush_interval
        self._last_flush_wall = time.monotonic()
        self._last_flush_t: float | None = None
        self.counts: dict[str, int] = defaultdict(int)
        self._closed = False
        self._last_t = 0.0

    def prepare(self) -> None:
        """Build the serialiser of every message type the log can carry now.

        The type store generates each serialiser on its first message (a few tens of ms
        per type); a live run calls this before its clock starts so that its first
        control tick does not pay for it.
        """
        for _, msgtype in (*DEFAULT_TOPICS.values(), *RECORD_TOPICS.values()):
            self._store.get_msgdef(msgtype)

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
        default = DEFAULT_TOPICS.get(kind) or RECORD_TOPICS.get(kind)
        if default is None:
            raise LogFormatError(f"no log topic for {kind.__name__}")
        name, msgtype = default
        topic = topic or name
        data = self._layouts.serialize(msg)
        if data is None:
            data = self._store.serialize_cdr(self._conv.to_ros(msg), msgtype)
        t = float(msg.t)  # type: ignore[attr-defined]  # every message and record has t
        if log_time is not None:
            t = float(log_time)
        self._append(self._connection(topic, msgtype), seconds_to_ns(t), data)
        self.counts[topic] += 1
        self._last_t = t
        self._maybe_flush(t)

    def _append(self, conn: Any, ns: int, data: bytes | memoryview) -> None:
        """``Writer.write(conn, ns, data)`` of rosbags' MCAP storage: the same record and
        bookkeeping, without its per-message checks and temporary buffers (the connection
        is one of ours, and chunks are compressed whole, never message by message)."""
        if not self._direct:
            self._writer.write(conn, ns, data)
            return
        writer: Any = self._writer
        storage: Any = writer.storage
        cid = conn.id
        writer.counts[cid] += 1
        writer.min_timestamp = min(ns, writer.min_timestamp)
        writer.max_timestamp = max(ns, writer.max_timestamp)
        storage.message_start_time = min(ns, storage.message_start_time)
        storage.message_end_time = max(ns, storage.message_end_time)
        storage.channel_stats[cid] += 1
        chunk = storage.chunk
        chunk.message_start_time = min(ns, chunk.message_start_time)
        chunk.message_end_time = max(ns, chunk.message_end_time)
        bio = chunk.bio
        chunk.msgs[cid].append((ns, bio.tell()))
        size = _MESSAGE_FIELDS + len(data)
        bio.write(_MESSAGE_HEAD.pack(_MESSAGE_OPCODE, size, cid, 0, ns, ns))
        bio.write(data)
        if bio.tell() > _MAX_PENDING_CHUNK:
            storage.close_chunk()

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
            mcap = self._writer.path / f"{self._writer.path.name}.mcap"
            _record_data_crc(mcap)
            _record_summary_crc(mcap)

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class _CorruptIndexedError(Exception):
    """The indexed (rosbags) read of a complete log hit damaged data."""


def _metadata_files(folder: Path) -> set[str]:
    """The storage file names metadata.yaml lists (empty when it cannot be read)."""
    if special_file_kind(folder / "metadata.yaml") is not None:
        return set()
    try:
        import yaml

        info = yaml.safe_load((folder / "metadata.yaml").read_text(encoding="utf-8"))
        paths = info["rosbag2_bagfile_information"]["relative_file_paths"]
        return {str(p) for p in paths}
    except Exception:  # any damage: no names, the caller reports the ambiguity
        return set()


def _metadata_problem(folder: Path) -> str:
    """Why ``folder/metadata.yaml`` is not a usable rosbag2 metadata file ("" if it is)."""
    import yaml

    kind = special_file_kind(folder / "metadata.yaml")
    if kind is not None:
        return f"metadata.yaml is {kind}, not a regular file"
    try:
        info = yaml.safe_load((folder / "metadata.yaml").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        return f"metadata.yaml unreadable ({' '.join(str(exc).split())})"
    if not isinstance(info, dict) or not isinstance(info.get("rosbag2_bagfile_information"), dict):
        return "metadata.yaml holds no rosbag2_bagfile_information mapping"
    return ""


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
    out_of_order: int = 0
    """Messages whose stamp is older than an earlier message's on the same topic."""

    @classmethod
    def from_stats(cls, topic: str, msgtype: str, stats: StampStats) -> TopicSummary:
        """The summary of a topic's streamed stamps."""
        span = stats.last - stats.first
        return cls(
            topic=topic,
            msgtype=msgtype,
            count=stats.count,
            first=stats.first,
            last=stats.last,
            rate_hz=(stats.count - 1) / span if span > 0 else 0.0,
            max_gap=stats.max_gap,
            out_of_order=stats.out_of_order,
        )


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
        skip_corrupt: skip a chunk whose CRC or framing is wrong (listed in
            :attr:`corrupt`) instead of raising :class:`LogFormatError`.
    """

    def __init__(
        self,
        path: str | Path,
        remap: Mapping[str, str] | None = None,
        *,
        skip_corrupt: bool = False,
    ) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise LogFormatError(f"no log at {self.path}")
        self.remap = dict(remap or {})
        self._store = custom_typestore()
        self._conv = RosConverter(self._store)
        self.mcap = self._find_mcap()
        self.truncated = False
        self.problem = ""
        self.skip_corrupt = skip_corrupt
        self.corrupt: list[CorruptRegion] = []
        self._quiet = False
        self._data_end: tuple[int, int] | None = None
        self._complete = self._is_complete()
        if self._complete and not self.path.is_file():
            problem = _metadata_problem(self.mcap.parent)
            if problem:
                # The records are still readable by walking them; say what is wrong.
                self._complete = False
                self.problem = problem
        if not self._complete:
            self.truncated = True

    def _find_mcap(self) -> Path:
        mcap = self._choose_mcap()
        refuse_special_file(mcap, "log file", LogFormatError)
        return mcap

    def _choose_mcap(self) -> Path:
        refuse_special_file(self.path, "log", LogFormatError)
        if self.path.is_file():
            return self.path
        if not self.path.is_dir():
            raise LogFormatError(f"{self.path} is neither a bag directory nor an .mcap file")
        files = sorted(self.path.glob("*.mcap"))
        if not files:
            raise LogFormatError(f"{self.path} holds no .mcap file")
        if len(files) > 1:
            named = _metadata_files(self.path)
            chosen = [f for f in files if f.name in named]
            if len(chosen) != 1:
                raise LogFormatError(
                    f"{self.path} holds {len(files)} .mcap files "
                    f"({', '.join(f.name for f in files)}); give the one to read"
                )
            return chosen[0]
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
        """(topic, msgtype, timestamp ns, CDR bytes) in time order (file order after a cut).

        Every chunk's CRC-32 is checked (MCAP: the CRC of the uncompressed records; 0 =
        not recorded). A corrupt chunk raises :class:`LogFormatError` naming its byte
        offset, or with ``skip_corrupt`` is skipped and listed in :attr:`corrupt`.
        """
        if self._complete and not self.skip_corrupt:
            try:
                yield from self._read_indexed()
            except _CorruptIndexedError as exc:
                raise self._locate(str(exc)) from None
            return
        # Walking the records in file order skips what is damaged and stops at a cut.
        self.corrupt.clear()
        yield from self._walk(complete=self._complete)

    def _read_indexed(self) -> Iterator[tuple[str, str, int, bytes]]:
        from rosbags.highlevel import AnyReader

        # The index (summary) tells rosbags the topics and where the chunks are: check it.
        bad = _check_summary_crc(self.mcap) or _check_data_section(self.mcap)
        if bad is not None:
            raise LogFormatError(
                f"{self.mcap}: corrupt at byte {bad.offset}: {bad.message}; "
                "'ilead log info' reads the records without the index"
            )

        try:
            with AnyReader(
                [self.mcap.parent if self.path.is_file() else self.path],
                default_typestore=self._store,
            ) as reader:
                for conn, ts, data in reader.messages():
                    yield conn.topic, conn.msgtype, ts, bytes(data)
        except LogFormatError:
            raise
        except Exception as exc:  # rosbags/zstd/struct errors of a damaged file
            if type(exc).__module__.split(".")[0] not in _DECODER_MODULES:
                raise
            raise _CorruptIndexedError(str(exc) or type(exc).__name__) from None

    def _locate(self, reason: str) -> LogFormatError:
        """The error for a damaged complete log, with the first bad chunk's offset."""
        report = self.verify()
        if report.problems:
            first = report.problems[0]
            return LogFormatError(
                f"{self.mcap}: corrupt at byte {first.offset}: {first.message} "
                f"({len(report.problems)} problem(s); see 'ilead log info --verify')"
            )
        return LogFormatError(f"{self.mcap}: unreadable ({reason})")

    def verify(self) -> VerifyReport:
        """Check the whole file: record framing, every chunk's size and CRC-32, the end.

        Streams the file once (memory bounded by one chunk).
        """
        problems: list[CorruptRegion] = []
        saved = (self.skip_corrupt, list(self.corrupt), self.problem)
        self.skip_corrupt, self.corrupt = True, []
        self._quiet = True
        chunks = checked = messages = 0
        try:
            for kind, _item in self._walk_records(complete=self._complete, collect=True):
                if kind == "chunk":
                    chunks += 1
                elif kind == "chunk_crc":
                    checked += 1
                elif kind == "message":
                    messages += 1
            problems = list(self.corrupt)
            end_problem = self.problem
            summary = _check_summary_crc(self.mcap) if self._complete else None
            if summary is not None:
                problems.append(summary)
            if self._data_end is not None and not problems:
                data = _check_data_crc(self.mcap, *self._data_end)
                if data is not None:
                    problems.append(data)
        finally:
            self.skip_corrupt, self.corrupt, self.problem = saved[0], saved[1], saved[2]
            self._quiet = False
        return VerifyReport(
            path=self.mcap,
            size=self.mcap.stat().st_size,
            chunks=chunks,
            chunks_with_crc=checked,
            messages=messages,
            problems=tuple(problems),
            end_problem=end_problem,
        )

    def _walk(self, *, complete: bool) -> Iterator[tuple[str, str, int, bytes]]:
        for kind, item in self._walk_records(complete=complete, collect=False):
            if kind == "message":
                yield item  # type: ignore[misc]
        if not complete:
            if not self.problem:
                self.problem = "metadata.yaml or MCAP summary missing (run was not closed)"
            _log.warning("log %s was cut short: %s; read up to the cut", self.path, self.problem)

    def _corrupt(self, offset: int, message: str) -> None:
        if not self.skip_corrupt:
            raise LogFormatError(f"{self.mcap}: corrupt at byte {offset}: {message}")
        self.corrupt.append(CorruptRegion(offset, message))
        if not self._quiet:
            _log.warning("log %s: corrupt at byte %d: %s; skipped", self.mcap, offset, message)

    def _walk_records(self, *, complete: bool, collect: bool) -> Iterator[tuple[str, object]]:
        """Stream the file's records: ("message", (topic, type, ns, cdr)), "chunk", ….

        Reads one record at a time (a chunk at most :data:`MAX_CHUNK_BYTES`), so memory
        does not grow with the file.
        """
        from rosbags.typesys import get_types_from_msg

        channels: dict[int, tuple[str, str]] = {}
        schemas: dict[int, str] = {}

        def records(buf: bytes, base: int, inside_chunk: bool) -> Iterator[tuple[str, object]]:
            pos = 0
            while pos < len(buf):
                if pos + 9 > len(buf):
                    self._corrupt(base + pos, "record header runs past the end of its chunk")
                    return
                op = buf[pos]
                (length,) = struct.unpack_from("<Q", buf, pos + 1)
                if op == 0 or pos + 9 + length > len(buf):
                    self._corrupt(base + pos, f"bad record (opcode 0x{op:02x}, length {length})")
                    return
                yield from handle(op, buf[pos + 9 : pos + 9 + length], base + pos, inside_chunk)
                pos += 9 + length

        def handle(
            op: int, body: bytes, offset: int, inside_chunk: bool
        ) -> Iterator[tuple[str, object]]:
            try:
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
                        yield "message", (topic, msgtype, log_time, body[22:])
            except (struct.error, UnicodeDecodeError, ValueError) as exc:
                self._corrupt(offset, f"unreadable record (opcode 0x{op:02x}): {exc}")
            except Exception as exc:  # rosbags' message-definition parser
                if type(exc).__module__.split(".")[0] not in _DECODER_MODULES:
                    raise
                self._corrupt(offset, f"unreadable schema: {exc}")

        def chunk(body: bytes, offset: int) -> Iterator[tuple[str, object]]:
            try:
                _s, _e, usize, crc = struct.unpack_from("<QQQI", body, 0)
                comp, off = _string(body, 28)
                (clen,) = struct.unpack_from("<Q", body, off)
            except (struct.error, UnicodeDecodeError) as exc:
                self._corrupt(offset, f"unreadable chunk header: {exc}")
                return
            payload = body[off + 8 : off + 8 + clen]
            if len(payload) != clen or usize > MAX_CHUNK_BYTES:
                self._corrupt(offset, f"chunk sizes inconsistent ({clen} stored, {usize} raw)")
                return
            if comp == "zstd":
                try:
                    payload = _zstd_decompress(payload, usize)
                except LogFormatError as exc:
                    self._corrupt(offset, str(exc))
                    return
            elif comp:
                self._corrupt(offset, f"unsupported chunk compression {comp!r}")
                return
            if len(payload) != usize:
                self._corrupt(offset, f"chunk holds {len(payload)} bytes, header says {usize}")
                return
            if crc:
                actual = zlib.crc32(payload)
                if actual != crc:
                    self._corrupt(
                        offset,
                        f"chunk CRC-32 mismatch (stored 0x{crc:08x}, computed 0x{actual:08x})",
                    )
                    return
                yield "chunk_crc", offset
            # Messages of one chunk in time order (stable: equal times keep file order).
            inner = list(records(payload, offset, True))
            msgs = sorted(
                (i for i in inner if i[0] == "message"),
                key=lambda i: i[1][2],  # type: ignore[index]
            )
            yield from msgs

        with self.mcap.open("rb") as f:
            size = f.seek(0, 2)
            f.seek(8)
            pos = 8
            while True:
                if pos == size:
                    if complete:
                        self._corrupt(pos, "file ends without an MCAP footer")
                    else:
                        self.problem = self.problem or f"cut after byte {pos}"
                    return
                head = f.read(9)
                if len(head) < 9:
                    self.problem = f"cut inside a record header at byte {pos}"
                    if complete:
                        self._corrupt(pos, self.problem)
                    return
                op = head[0]
                (length,) = struct.unpack_from("<Q", head, 1)
                if op == 0:
                    # Zeros where a record should start: a preallocated or damaged file.
                    if complete:
                        self._corrupt(pos, "invalid record opcode 0x00")
                    else:
                        self.problem = f"no record at byte {pos} (opcode 0x00)"
                    return
                if pos + 9 + length > size:
                    self.problem = f"cut inside a record (opcode 0x{op:02x}) at byte {pos}"
                    if complete:
                        self._corrupt(pos, self.problem)
                    return
                if op == 0x02:  # footer
                    return
                if op == 0x0F and length == 4:  # data end: keep its CRC for verify()
                    (data_crc,) = struct.unpack("<I", f.read(4))
                    self._data_end = (pos, data_crc)
                    pos += 9 + length
                    continue
                if op in (0x03, 0x04, 0x05, 0x06):
                    if length > MAX_CHUNK_BYTES:
                        self._corrupt(pos, f"record of {length} bytes is over the limit")
                        f.seek(pos + 9 + length)
                    else:
                        body = f.read(length)
                        if op == 0x06:
                            yield "chunk", pos
                            yield from chunk(body, pos)
                        else:
                            yield from handle(op, body, pos, False)
                else:  # indexes, attachments, metadata, summary: not needed to read
                    f.seek(pos + 9 + length)
                pos += 9 + length

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[LogRecord]:
        """Decoded records in time order, topics remapped; unknown types are skipped."""
        wanted = None if topics is None else set(topics)
        for topic, msgtype, ts, data in self.raw():
            name = self.remap.get(topic, topic)
            if wanted is not None and name not in wanted:
                continue
            try:
                ros = self._store.deserialize_cdr(data, msgtype)
            except Exception as exc:  # rosbags' CDR decoder on damaged or foreign data
                if type(exc).__module__.split(".")[0] not in _DECODER_MODULES and not isinstance(
                    exc, ValueError | IndexError | struct.error
                ):
                    raise
                raise LogFormatError(
                    f"{self.mcap}: message on {topic} at t = {ns_to_seconds(ts):.6f} s cannot "
                    f"be decoded as {msgtype} ({type(exc).__name__}: {exc})"
                ) from None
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

            info = yaml.safe_load((self.path / "metadata.yaml").read_text(encoding="utf-8"))
            custom = info["rosbag2_bagfile_information"].get("custom_data")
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
        """Topics, counts, rates and the largest gap of each, by bag time (streamed)."""
        stats: dict[tuple[str, str], StampStats] = {}
        for topic, msgtype, ts, _ in self.raw():
            key = (self.remap.get(topic, topic), msgtype)
            entry = stats.get(key)
            if entry is None:
                stats[key] = StampStats(ts / 1e9)
            else:
                entry.add(ts / 1e9)
        summaries = [
            TopicSummary.from_stats(topic, msgtype, st)
            for (topic, msgtype), st in sorted(stats.items())
        ]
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
    try:
        # At most size + 1 bytes: a chunk claiming a small size cannot inflate without bound.
        out: bytes = zstd.ZstdDecompressor().decompress(payload, max_length=size + 1)
    except zstd.ZstdError as exc:
        raise LogFormatError(f"corrupt zstd chunk ({exc})") from None
    if len(out) != size:
        raise LogFormatError(f"corrupt zstd chunk ({len(out)} bytes, header says {size})")
    return out
