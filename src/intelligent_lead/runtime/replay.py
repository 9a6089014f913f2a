"""Replay a recorded log through the one pipeline, and the configuration stored with it.

A run (simulated or live) is recorded by :class:`RunRecorder`: every input message as the
loop hands it to :class:`~intelligent_lead.runtime.system.GuideRobotSystem`, with the
*control tick that delivered it* as its bag (receive) time, and every output the system
emits (its ``sink``). The system configuration and the control rate are stored in the log
by :func:`write_run_metadata` (``metadata.yaml`` custom data *and* a ``/metadata`` message,
so a cut-short log keeps it).

:func:`replay_log` reads the recorded inputs in bag-time order (ties in recording order) and
feeds them to a fresh system with :func:`~intelligent_lead.runtime.loop.run_closed_loop`,
the log acting as the plant (:class:`LogPlant`: each tick gets the inputs received by then),
so the control ticks fall at the recorded instants and each sees the batch it saw live.
That, not the messages' own stamps, is what makes a run replay bit-identically:
:func:`~intelligent_lead.runtime.loop.replay` delivers by stamp, and a sensor that reports
late (the simulated handle IMU lags one sample) would then reach a tick earlier than it did
live. Every input field survives the ROS types exactly (integer-nanosecond stamps, float64
fields, float32 laser values the simulator and :class:`~intelligent_lead.runtime.live.
LivePlant` already round to, encoder counts through radians and back). The replayed
outputs are lined up with the recorded ones tick by tick.

The log is read as the loop goes, never whole. :func:`replay_log` keeps what it lined up
(:class:`ReplayResult`: every tick record and output, for analysis and tests of short
logs); :func:`replay_to`, which ``ilead replay`` runs, writes the side-by-side bag and
``outputs.csv`` as it goes and keeps only the differences (:class:`ReplaySummary`), so its
memory does not grow with the log.

A user's bag works too: ``remap`` renames its topics to ours (e.g.
``{"/my/imu": "/lead/imu"}``) and the standard types (``sensor_msgs/Imu``, ``LaserScan``,
``JointState``) are converted by :mod:`intelligent_lead.io.ros_convert`; the configuration
then comes from the caller.
"""

from __future__ import annotations

import dataclasses
import heapq
import json
import math
import types
import typing
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, LogFormatError
from intelligent_lead.io.bag import LogInfo, LogReader, LogRecord, LogWriter, TopicSummary
from intelligent_lead.io.config_json import config_to_json, dataclass_from_json
from intelligent_lead.io.ros_convert import DEFAULT_TOPICS
from intelligent_lead.io.stamps import StampStats
from intelligent_lead.messages import (
    CONTROL_RATE_HZ,
    DriveMode,
    EncoderReading,
    ForceReading,
    GpsFix,
    HistogramRecord,
    ImuSample,
    InputMessage,
    LandmarkFix,
    LaserScan,
    LeadOutput,
    NamedValuesRecord,
    Pose2D,
    SafetyEvent,
    SkeletonFrame,
    TrimPressed,
    VelocityCommand,
    WheelCommand,
    WheelOdometry,
)
from intelligent_lead.runtime.configure import scenario_system_config
from intelligent_lead.runtime.loop import ControlClock, LoopHooks, run_closed_loop
from intelligent_lead.runtime.replay_files import (
    COMPARED_FIELDS,
    COMPARED_NAMES,
    REPLAY_PREFIX,
    Differences,
    ReplayFiles,
    Row,
    TickRows,
)
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord, SystemConfig

__all__ = [
    "COMPARED_FIELDS",
    "INPUT_TOPICS",
    "OUTPUT_TOPICS",
    "REPLAY_PREFIX",
    "RUN_METADATA_KEY",
    "LogPlant",
    "ReplayResult",
    "ReplaySummary",
    "RunMetadata",
    "RunRecorder",
    "config_from_json",
    "config_to_json",
    "dataclass_from_json",
    "read_run_metadata",
    "replay_log",
    "replay_to",
    "scenario_system_config",
    "summarise_log",
    "write_replay",
    "write_run_metadata",
]

T = TypeVar("T")

RUN_METADATA_KEY = "intelligent_lead.run"
"""Key of the run metadata (JSON) in a log's custom data and ``/metadata`` topic."""

_INPUT_TYPES: tuple[type, ...] = (
    EncoderReading,
    ImuSample,
    SkeletonFrame,
    ForceReading,
    TrimPressed,
    LaserScan,
    LandmarkFix,
    WheelOdometry,
    GpsFix,
)
_OUTPUT_TYPES: tuple[type, ...] = (
    LeadOutput,
    Pose2D,
    SafetyEvent,
    VelocityCommand,
    WheelCommand,
)

INPUT_TOPICS: Mapping[str, type] = types.MappingProxyType(
    {DEFAULT_TOPICS[k][0]: k for k in _INPUT_TYPES}
)
"""Topic → message class of every input the system reads."""

OUTPUT_TOPICS: Mapping[str, type] = types.MappingProxyType(
    {**{DEFAULT_TOPICS[k][0]: k for k in _OUTPUT_TYPES}, "/vfh": HistogramRecord}
)
"""Topic → message class of every output the system emits."""


# ---------------------------------------------------------------------------- JSON codec
def config_from_json(text: str) -> SystemConfig:
    """Rebuild a :class:`SystemConfig` from :func:`config_to_json` text.

    Raises:
        ConfigurationError: see :func:`dataclass_from_json`.
    """
    return dataclass_from_json(text, SystemConfig)


# ---------------------------------------------------------------------------- metadata
@dataclass(frozen=True, slots=True)
class RunMetadata:
    """What a log says about the run that produced it.

    Attributes:
        config: the system configuration used.
        control_rate_hz: the control loop's rate, Hz.
        source: ``"simulation"`` or ``"live"`` (or any label the recorder gave).
        scenario: scenario name of a simulated run ("" if none).
        seed: simulator seed (None if none).
    """

    config: SystemConfig
    control_rate_hz: float = CONTROL_RATE_HZ
    source: str = "simulation"
    scenario: str = ""
    seed: int | None = None


def write_run_metadata(writer: LogWriter, metadata: RunMetadata) -> None:
    """Store ``metadata`` in the log (custom data and the ``/metadata`` topic)."""
    text = json.dumps(
        {
            "format": 1,
            "config": json.loads(config_to_json(metadata.config)),
            "control_rate_hz": metadata.control_rate_hz,
            "source": metadata.source,
            "scenario": metadata.scenario,
            "seed": metadata.seed,
        },
        sort_keys=True,
        allow_nan=False,
    )
    writer.set_metadata(RUN_METADATA_KEY, text)


def read_run_metadata(reader: LogReader) -> RunMetadata | None:
    """The run metadata of a log, or None when it holds none (a user's bag).

    Raises:
        LogFormatError: the metadata is there but unreadable.
    """
    text = reader.metadata().get(RUN_METADATA_KEY)
    if text is None:
        return None
    try:
        data = json.loads(text)
        config = config_from_json(json.dumps(data["config"]))
        seed = data.get("seed")
        return RunMetadata(
            config=config,
            control_rate_hz=float(data.get("control_rate_hz", CONTROL_RATE_HZ)),
            source=str(data.get("source", "")),
            scenario=str(data.get("scenario", "")),
            seed=None if seed is None else int(seed),
        )
    except (KeyError, TypeError, ValueError, ConfigurationError) as exc:
        raise LogFormatError(f"{reader.path}: unreadable run metadata: {exc}") from exc


class RunRecorder:
    """Logs a run: every input at the control tick it is handed over, and every output.

    Pass :meth:`hooks` to :func:`~intelligent_lead.runtime.loop.run_closed_loop` and
    :meth:`sink` to the :class:`~intelligent_lead.runtime.system.GuideRobotSystem`. An
    input's bag time (``log_time``) is the tick whose batch delivered it, its header stamp
    the sensor's time: a sensor that delivers late (the simulated IMU's one-sample lag, a
    device's transfer delay) is replayed at the same tick, hence bit-identically.

    Args:
        writer: the open log.
        clock: the loop's control clock.
    """

    def __init__(self, writer: LogWriter, clock: ControlClock) -> None:
        self.writer = writer
        self.clock = clock
        self._tick = clock.tick(1)

    def on_tick(self, t: float) -> None:
        """The coming batch belongs to the tick at ``t`` (s)."""
        self._tick = t

    def on_message(self, msg: InputMessage) -> None:
        """Log an input message (it belongs to the batch of the coming tick)."""
        self.writer.write(msg, log_time=self._tick)

    def on_step(self, record: StepRecord) -> None:
        """The batch of the next tick follows (when no ``on_tick`` says its time)."""
        self._tick = self.clock.tick(round(record.t * self.clock.rate_hz) + 1)

    def sink(self, msg: object) -> None:
        """Log an output of the system (stamped at its tick)."""
        self.writer.write(msg)

    def hooks(self, base: LoopHooks | None = None) -> LoopHooks:
        """Loop hooks that record, then call ``base``'s."""
        base = base or LoopHooks()
        inner_tick, inner_message, inner_step = base.on_tick, base.on_message, base.on_step

        def on_tick(t: float) -> None:
            self.on_tick(t)
            if inner_tick is not None:
                inner_tick(t)

        def on_message(msg: InputMessage) -> None:
            self.on_message(msg)
            if inner_message is not None:
                inner_message(msg)

        def on_step(record: StepRecord) -> None:
            self.on_step(record)
            if inner_step is not None:
                inner_step(record)

        return LoopHooks(
            on_tick=on_tick, on_message=on_message, on_step=on_step, should_stop=base.should_stop
        )


class LogPlant:
    """A recorded log as a :class:`~intelligent_lead.runtime.loop.Plant`.

    :meth:`advance` hands over the inputs whose bag (receive) time is at or before
    ``until``, in recorded order; :meth:`apply` keeps the commands (the log cannot move).
    The inputs are read as the loop goes (one ahead), so a generator over a long log is
    never held whole.

    Args:
        inputs: (bag time s, message) in bag order.
        keep_commands: keep the applied commands in :attr:`commands` (False: a long
            replay keeps nothing).
    """

    def __init__(
        self, inputs: Iterable[tuple[float, InputMessage]], *, keep_commands: bool = True
    ) -> None:
        self._feed: _Ahead[InputMessage] = _Ahead(iter(inputs))
        self._keep = keep_commands
        self.commands: list[WheelCommand] = []
        self.last_time = 0.0
        """Bag time of the last input handed over, s (0 if none)."""

    def advance(self, until: float) -> list[InputMessage]:
        """Inputs received up to ``until`` (s)."""
        out: list[InputMessage] = []
        while (item := self._feed.take_until(until)) is not None:
            self.last_time = item[0]
            out.append(item[1])
        return out

    def apply(self, command: WheelCommand) -> None:
        """Keep ``command`` (for inspection)."""
        if self._keep:
            self.commands.append(command)


class _Ahead(typing.Generic[T]):
    """(bag time, item) pairs read one ahead, taken while their time is at most a bound."""

    def __init__(self, items: Iterator[tuple[float, T]]) -> None:
        self._items = items
        self._next: tuple[float, T] | None = next(items, None)

    def take_until(self, until: float) -> tuple[float, T] | None:
        """The next pair if its time is at most ``until`` (s), else None."""
        item = self._next
        if item is None or item[0] > until:
            return None
        self._next = next(self._items, None)
        return item


# ---------------------------------------------------------------------------- replay
@dataclass(frozen=True)
class ReplayResult:
    """Replayed outputs next to the recorded ones, everything kept (:func:`replay_log`).

    Attributes:
        log: the log replayed.
        config: the system configuration used for the replay.
        control_rate_hz: the control rate, Hz.
        steps: the replayed control ticks.
        inputs: number of input messages fed.
        recorded: recorded output records (topics of :data:`OUTPUT_TOPICS`).
        replayed: (topic, message) of every replayed output, in emission order.
        times: tick times compared, s (the replayed ticks).
        columns: ``recorded_<name>`` / ``replayed_<name>`` arrays over ``times`` for each
            name of :data:`COMPARED_FIELDS` (NaN where the output is absent), and
            ``has_recorded_<name>`` (1.0 where the recording has the value).
        truncated: the log was cut short.
        problem: where and why it was cut ("" if complete).
        remap: the topic remapping the log was read with.
        differences: the comparison, tick by tick (:meth:`difference` and the properties
            read it).
    """

    log: Path
    config: SystemConfig
    control_rate_hz: float
    steps: tuple[StepRecord, ...]
    inputs: int
    recorded: tuple[LogRecord, ...]
    replayed: tuple[tuple[str, object], ...]
    times: NDArray[np.float64]
    columns: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    truncated: bool = False
    problem: str = ""
    remap: Mapping[str, str] = field(default_factory=dict)
    differences: Differences = field(default_factory=Differences)

    def difference(self, name: str) -> float:
        """Largest |recorded − replayed| of column ``name`` over the ticks both have.

        NaN in both counts as equal; NaN in one only counts as ``inf``. 0.0 when the
        recording has no value of it (nothing to compare).
        """
        return self.differences.difference(name)

    @property
    def compared(self) -> tuple[str, ...]:
        """Names of :data:`COMPARED_FIELDS` the recording has values of."""
        return self.differences.compared

    @property
    def max_difference(self) -> float:
        """Largest difference over every compared column (0.0 if none)."""
        return self.differences.max_difference


@dataclass(frozen=True)
class ReplaySummary:
    """What :func:`replay_to` found and wrote (the run itself is in the files).

    Attributes:
        log: the log replayed.
        config: the system configuration used for the replay.
        control_rate_hz: the control rate, Hz.
        ticks: control ticks replayed.
        inputs: input messages fed.
        differences: the comparison (``compared``, ``difference(name)``,
            ``max_difference``).
        bag: ``OUT/log``.
        table: ``OUT/outputs.csv``.
        truncated: the log was cut short.
        problem: where and why it was cut ("" if complete).
    """

    log: Path
    config: SystemConfig
    control_rate_hz: float
    ticks: int
    inputs: int
    differences: Differences
    bag: Path
    table: Path
    truncated: bool = False
    problem: str = ""


class _RecordPlant:
    """The log's records as the plant, read as the loop goes: each record passes
    ``on_record`` when its bag time comes; the inputs among them go to the system."""

    def __init__(self, records: Iterable[LogRecord], on_record: Callable[[LogRecord], None]):
        self._feed: _Ahead[LogRecord] = _Ahead((rec.t, rec) for rec in records)
        self._on_record = on_record
        self.inputs = 0

    def advance(self, until: float) -> list[InputMessage]:
        out: list[InputMessage] = []
        while (item := self._feed.take_until(until)) is not None:
            rec = item[1]
            self._on_record(rec)
            if _is_input(rec):
                out.append(typing.cast(InputMessage, rec.value))
        self.inputs += len(out)
        return out

    def apply(self, command: WheelCommand) -> None:
        """The log cannot move."""

    def drain(self) -> None:
        """Pass on the records after the last tick."""
        self.advance(math.inf)


@dataclass(frozen=True, slots=True)
class _Replayed:
    reader: LogReader
    config: SystemConfig
    rate_hz: float
    steps: list[StepRecord]
    inputs: int
    ticks: int
    differences: Differences


def _is_output(rec: LogRecord) -> bool:
    cls = OUTPUT_TOPICS.get(rec.topic)
    return cls is not None and isinstance(rec.value, cls)


def _is_input(rec: LogRecord) -> bool:
    cls = INPUT_TOPICS.get(rec.topic)
    return cls is not None and isinstance(rec.value, cls)


def _replay(
    reader: LogReader,
    system_config: SystemConfig | None,
    control_rate_hz: float | None,
    mode: DriveMode | None,
    *,
    on_record: Callable[[LogRecord], None],
    on_output: Callable[[str, object], None],
    on_row: Callable[[Row], None],
    keep_steps: bool,
) -> _Replayed:
    """The one replay behind :func:`replay_log` and :func:`replay_to`, streaming.

    ``on_record`` gets every record of :data:`INPUT_TOPICS` and :data:`OUTPUT_TOPICS` (of
    the topic's type) in bag order as the loop passes it (a tick's records before its
    replayed outputs, those after the last tick at the end), ``on_output`` every replayed
    output (topic, message), ``on_row`` each tick's recorded and replayed values lined up.
    """
    stored = read_run_metadata(reader)
    if system_config is None:
        if stored is None:
            raise LogFormatError(
                f"{reader.path} stores no system configuration: give one "
                "(for a user's bag: --mode and --scenario)"
            )
        system_config = stored.config
    if mode is not None and mode is not system_config.mode:
        system_config = dataclasses.replace(system_config, mode=mode)
    rate = control_rate_hz or (stored.control_rate_hz if stored is not None else CONTROL_RATE_HZ)
    clock = ControlClock(rate)
    differences = Differences()

    def row(values: Row) -> None:
        differences.add(values)
        on_row(values)

    lined_up = TickRows(row)

    def record(rec: LogRecord) -> None:
        if _is_output(rec):
            on_record(rec)
            lined_up.recorded(rec.value)
        elif _is_input(rec):
            on_record(rec)
        # else: a type the pipeline does not read on that topic (a user's bag): neither
        # replayed nor copied

    def output(msg: object) -> None:
        on_output(_topic_of(msg), msg)
        lined_up.replayed(msg)

    ticks = _recorded_ticks(reader)
    plant = _RecordPlant(reader.messages(set(INPUT_TOPICS) | set(OUTPUT_TOPICS)), record)
    system = GuideRobotSystem(system_config, output)
    hooks = LoopHooks(on_step=lambda step: lined_up.tick(step.t))
    # a live run skips the ticks it fell behind on: replay at the ticks it ran
    duration = ticks[-1] if ticks else _last_input_tick(reader, clock)
    steps = run_closed_loop(
        plant, system, duration, clock, hooks, ticks=ticks or None, keep_records=keep_steps
    )
    plant.drain()
    lined_up.close()
    return _Replayed(reader, system_config, rate, steps, plant.inputs, lined_up.ticks, differences)


def _recorded_ticks(reader: LogReader) -> list[float]:
    """Bag times of the recorded wheel commands (the ticks the run ran), increasing."""
    topic = DEFAULT_TOPICS[WheelCommand][0]
    return sorted(
        {rec.t for rec in reader.messages({topic}) if isinstance(rec.value, WheelCommand)}
    )


def _last_input_tick(reader: LogReader, clock: ControlClock) -> float:
    """The first tick at or after the log's last input (a user's bag records no ticks)."""
    last = 0.0
    for rec in reader.messages(set(INPUT_TOPICS)):
        if _is_input(rec):
            last = rec.t
    k = 1
    while clock.tick(k) < last:
        k += 1
    return clock.tick(k)


def replay_log(
    log_path: str | Path,
    system_config: SystemConfig | None = None,
    remap: Mapping[str, str] | None = None,
    control_rate_hz: float | None = None,
    *,
    mode: DriveMode | None = None,
) -> ReplayResult:
    """Run a fresh system on the inputs of a log and line its outputs up with the log's.

    Everything is kept in memory (about 0.3 MB per second of a guide-dog log, traced with
    ``tracemalloc``): for a long log use :func:`replay_to`, which writes as it goes. The
    inputs are delivered at their bag times (:class:`LogPlant`); the ticks run to the last
    recorded wheel command, or for a bag without outputs to the first tick at or after its
    last input.

    Args:
        log_path: the bag directory (or its ``.mcap``).
        system_config: configuration to replay with; None = the one stored in the log.
        remap: file topic → our topic (a user's bag).
        control_rate_hz: control rate; None = the log's (20 Hz when it stores none).
        mode: drive mode override (a what-if replay in another mode).

    Raises:
        LogFormatError: no log, not a log, or no configuration given nor stored.
        ConfigurationError: the configuration is invalid for the mode.
    """
    recorded: list[LogRecord] = []
    replayed: list[tuple[str, object]] = []
    rows: list[Row] = []

    def on_record(rec: LogRecord) -> None:
        if _is_output(rec):
            recorded.append(rec)

    run = _replay(
        LogReader(log_path, remap),
        system_config,
        control_rate_hz,
        mode,
        on_record=on_record,
        on_output=lambda topic, msg: replayed.append((topic, msg)),
        on_row=rows.append,
        keep_steps=True,
    )
    return ReplayResult(
        log=run.reader.path,
        config=run.config,
        control_rate_hz=run.rate_hz,
        steps=tuple(run.steps),
        inputs=run.inputs,
        recorded=tuple(recorded),
        replayed=tuple(replayed),
        times=np.array([s.t for s in run.steps], dtype=np.float64),
        columns=_columns(rows),
        truncated=run.reader.truncated,
        problem=run.reader.problem,
        remap=dict(remap or {}),
        differences=run.differences,
    )


def replay_to(
    log_path: str | Path,
    out_dir: str | Path,
    system_config: SystemConfig | None = None,
    remap: Mapping[str, str] | None = None,
    control_rate_hz: float | None = None,
    *,
    mode: DriveMode | None = None,
) -> ReplaySummary:
    """Replay a log as :func:`replay_log` does, writing ``OUT/log`` and ``OUT/outputs.csv``
    as it goes (:class:`~intelligent_lead.runtime.replay_files.ReplayFiles`).

    Memory does not grow with the log: records are copied, outputs written and ticks
    compared as the loop passes them; what is kept is the tick times (8 bytes a tick)
    and a window of :data:`~intelligent_lead.runtime.replay_files.ROW_WINDOW` rows.

    Raises:
        LogFormatError: as :func:`replay_log`, or ``OUT/log`` exists already.
        ConfigurationError: the configuration is invalid for the mode.
        OutputError: ``OUT`` cannot be written.
    """
    reader = LogReader(log_path, remap)
    with ReplayFiles(out_dir, reader.metadata()) as files:
        run = _replay(
            reader,
            system_config,
            control_rate_hz,
            mode,
            on_record=files.recorded,
            on_output=files.replayed,
            on_row=files.row,
            keep_steps=False,
        )
    return ReplaySummary(
        log=run.reader.path,
        config=run.config,
        control_rate_hz=run.rate_hz,
        ticks=run.ticks,
        inputs=run.inputs,
        differences=run.differences,
        bag=files.bag,
        table=files.table,
        truncated=run.reader.truncated,
        problem=run.reader.problem,
    )


def _topic_of(msg: object) -> str:
    if isinstance(msg, HistogramRecord):
        return "/vfh"
    if isinstance(msg, NamedValuesRecord):
        return "/truth"
    return DEFAULT_TOPICS[type(msg)][0]


def _columns(rows: Iterable[Row]) -> dict[str, NDArray[np.float64]]:
    """The rows as ``recorded_<name>``, ``replayed_<name>``, ``has_recorded_<name>``."""
    rows = list(rows)
    columns: dict[str, NDArray[np.float64]] = {}
    for name in COMPARED_NAMES:
        columns[f"recorded_{name}"] = np.array(
            [rec.get(name, math.nan) for _, rec, _ in rows], dtype=np.float64
        )
        columns[f"replayed_{name}"] = np.array(
            [rep.get(name, math.nan) for _, _, rep in rows], dtype=np.float64
        )
        columns[f"has_recorded_{name}"] = np.array(
            [1.0 if name in rec else 0.0 for _, rec, _ in rows], dtype=np.float64
        )
    return columns


def write_replay(result: ReplayResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write a kept replay as :func:`replay_to` writes one: ``OUT/log`` and ``OUT/outputs.csv``.

    The bag holds the recorded inputs and outputs on their topics and the replayed
    outputs under :data:`REPLAY_PREFIX`, merged by time (recorded first at equal times);
    the CSV has one row per tick with ``t`` and ``recorded_<name>``, ``replayed_<name>``
    for each name of :data:`COMPARED_FIELDS`.

    Returns:
        (bag path, CSV path).

    Raises:
        LogFormatError: ``OUT/log`` exists already.
    """
    reader = LogReader(result.log, result.remap)
    records = (
        rec
        for rec in reader.messages(set(INPUT_TOPICS) | set(OUTPUT_TOPICS))
        if _is_input(rec) or _is_output(rec)
    )
    with ReplayFiles(out_dir, reader.metadata()) as files:
        merged = heapq.merge(
            ((rec.t, 0, n, rec) for n, rec in enumerate(records)),
            ((float(msg.t), 1, n, (topic, msg)) for n, (topic, msg) in enumerate(result.replayed)),  # type: ignore[attr-defined]
            key=lambda entry: entry[:3],
        )
        for _, source, _, item in merged:
            if source == 0:
                files.recorded(typing.cast(LogRecord, item))
            else:
                topic, msg = typing.cast(tuple[str, object], item)
                files.replayed(topic, msg)
        for i, tick in enumerate(result.times.tolist()):
            recorded = {}
            replayed = {}
            for name in COMPARED_NAMES:
                if result.columns[f"has_recorded_{name}"][i] > 0.5:
                    recorded[name] = float(result.columns[f"recorded_{name}"][i])
                value = float(result.columns[f"replayed_{name}"][i])
                if not math.isnan(value):
                    replayed[name] = value
            files.row((tick, recorded, replayed))
    return files.bag, files.table


def summarise_log(reader: LogReader) -> LogInfo:
    """Topics, types, counts, rates and largest gaps of a log, by the messages' own stamps.

    Unlike :meth:`LogReader.info` (bag times, which for our inputs are the control ticks
    that delivered them), rates and gaps here are those of the sensors: a 100 Hz IMU
    shows a 10 ms gap, not the 50 ms tick. Records without a stamp (``/metadata``,
    unknown types) use their bag time. A cut-short log is summarised up to the cut.

    Streams the log with constant memory per topic (count, first, last, largest gap):
    the largest gap is the largest step forward of the topic's newest stamp, which is the
    largest gap between consecutive stamps when the topic is in time order (as recorded
    sensor streams are); a stamp older than the newest one is counted in
    ``TopicSummary.out_of_order`` instead.
    """
    stats: dict[tuple[str, str], StampStats] = {}
    for rec in reader.messages():
        t = getattr(rec.value, "t", None)
        stamp = float(t) if isinstance(t, float | int) else rec.t
        key = (rec.topic, rec.msgtype)
        entry = stats.get(key)
        if entry is None:
            stats[key] = StampStats(stamp)
        else:
            entry.add(stamp)
    topics = [
        TopicSummary.from_stats(topic, msgtype, st)
        for (topic, msgtype), st in sorted(stats.items())
    ]
    return LogInfo(
        path=reader.path,
        topics=tuple(topics),
        start=min((s.first for s in topics), default=0.0),
        end=max((s.last for s in topics), default=0.0),
        truncated=reader.truncated,
        problem=reader.problem,
        message_count=sum(s.count for s in topics),
    )
