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
outputs are lined up with the recorded ones tick by tick (:class:`ReplayResult`).

A user's bag works too: ``remap`` renames its topics to ours (e.g.
``{"/my/imu": "/lead/imu"}``) and the standard types (``sensor_msgs/Imu``, ``LaserScan``,
``JointState``) are converted by :mod:`intelligent_lead.io.ros_convert`; the configuration
then comes from the caller.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import types
import typing
from collections.abc import Iterable, Mapping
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
    LEAD_OUTPUT_VALUES,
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
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord, SystemConfig

__all__ = [
    "COMPARED_FIELDS",
    "INPUT_TOPICS",
    "OUTPUT_TOPICS",
    "REPLAY_PREFIX",
    "RUN_METADATA_KEY",
    "LogPlant",
    "ReplayResult",
    "RunMetadata",
    "RunRecorder",
    "config_from_json",
    "config_to_json",
    "dataclass_from_json",
    "read_run_metadata",
    "replay_log",
    "scenario_system_config",
    "summarise_log",
    "write_replay",
    "write_run_metadata",
]

T = TypeVar("T")

RUN_METADATA_KEY = "intelligent_lead.run"
"""Key of the run metadata (JSON) in a log's custom data and ``/metadata`` topic."""

REPLAY_PREFIX = "/replay"
"""Replayed outputs are written under this prefix (``/replay/lead/output`` …)."""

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

COMPARED_FIELDS: tuple[tuple[str, type, str], ...] = (
    *((name, LeadOutput, name) for name in LEAD_OUTPUT_VALUES[:5]),
    ("linear", VelocityCommand, "linear"),
    ("angular", VelocityCommand, "angular"),
    ("wheel_left", WheelCommand, "left"),
    ("wheel_right", WheelCommand, "right"),
)
"""(column name, output class, attribute) compared tick by tick."""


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

    Args:
        inputs: (bag time s, message) in bag order.
    """

    def __init__(self, inputs: Iterable[tuple[float, InputMessage]]) -> None:
        self._inputs = list(inputs)
        self._next = 0
        self.commands: list[WheelCommand] = []

    def advance(self, until: float) -> list[InputMessage]:
        """Inputs received up to ``until`` (s)."""
        out: list[InputMessage] = []
        inputs = self._inputs
        while self._next < len(inputs) and inputs[self._next][0] <= until:
            out.append(inputs[self._next][1])
            self._next += 1
        return out

    def apply(self, command: WheelCommand) -> None:
        """Keep ``command`` (for inspection)."""
        self.commands.append(command)

    @property
    def last_time(self) -> float:
        """Bag time of the last input, s (0 if none)."""
        return self._inputs[-1][0] if self._inputs else 0.0


# ---------------------------------------------------------------------------- replay
@dataclass(frozen=True)
class ReplayResult:
    """Replayed outputs next to the recorded ones.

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
            name of :data:`COMPARED_FIELDS` (NaN where the output is absent).
        truncated: the log was cut short.
        problem: where and why it was cut ("" if complete).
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

    def difference(self, name: str) -> float:
        """Largest |recorded − replayed| of column ``name`` over the ticks both have.

        NaN in both counts as equal; NaN in one only counts as ``inf``. 0.0 when the
        recording has no value of it (nothing to compare).
        """
        rec = self.columns[f"recorded_{name}"]
        rep = self.columns[f"replayed_{name}"]
        both_nan = np.isnan(rec) & np.isnan(rep)
        one_nan = np.isnan(rec) ^ np.isnan(rep)
        with np.errstate(invalid="ignore"):
            diff = np.where(both_nan, 0.0, np.abs(rec - rep))
        diff = np.where(one_nan, math.inf, diff)[self._has_recorded(name)]
        return float(diff.max()) if diff.size else 0.0

    def _has_recorded(self, name: str) -> NDArray[np.bool_]:
        return self.columns[f"has_recorded_{name}"] > 0.5

    @property
    def compared(self) -> tuple[str, ...]:
        """Names of :data:`COMPARED_FIELDS` the recording has values of."""
        return tuple(
            name for name, _, _ in COMPARED_FIELDS if bool(np.any(self._has_recorded(name)))
        )

    @property
    def max_difference(self) -> float:
        """Largest difference over every compared column (0.0 if none)."""
        return max((self.difference(n) for n in self.compared), default=0.0)


def replay_log(
    log_path: str | Path,
    system_config: SystemConfig | None = None,
    remap: Mapping[str, str] | None = None,
    control_rate_hz: float | None = None,
    *,
    mode: DriveMode | None = None,
) -> ReplayResult:
    """Run a fresh system on the inputs of a log and line its outputs up with the log's.

    The inputs are delivered at their bag times (:class:`LogPlant`); the ticks run to the
    last recorded wheel command, or for a bag without outputs to the first tick at or
    after its last input.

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
    reader = LogReader(log_path, remap)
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

    inputs: list[tuple[float, InputMessage]] = []
    recorded: list[LogRecord] = []
    for rec in reader.messages(set(INPUT_TOPICS) | set(OUTPUT_TOPICS)):
        if rec.topic in INPUT_TOPICS:
            if isinstance(rec.value, INPUT_TOPICS[rec.topic]):
                inputs.append((rec.t, typing.cast(InputMessage, rec.value)))
        elif isinstance(rec.value, OUTPUT_TOPICS[rec.topic]):
            recorded.append(rec)

    replayed: list[tuple[str, object]] = []

    def sink(msg: object) -> None:
        replayed.append((_topic_of(msg), msg))

    system = GuideRobotSystem(system_config, sink)
    plant = LogPlant(inputs)
    ticks = [r.t for r in recorded if isinstance(r.value, WheelCommand)]
    if ticks:
        duration = max(ticks)
    else:  # a user's bag: up to the first tick at or after the last input
        k = 1
        while clock.tick(k) < plant.last_time:
            k += 1
        duration = clock.tick(k)
    # a live run skips the ticks it fell behind on: replay at the ticks it ran
    steps = run_closed_loop(
        plant, system, duration, clock, ticks=sorted(set(ticks)) if ticks else None
    )
    times = np.array([s.t for s in steps], dtype=np.float64)
    columns = _columns(times, recorded, replayed)
    return ReplayResult(
        log=reader.path,
        config=system_config,
        control_rate_hz=rate,
        steps=tuple(steps),
        inputs=len(inputs),
        recorded=tuple(recorded),
        replayed=tuple(replayed),
        times=times,
        columns=columns,
        truncated=reader.truncated,
        problem=reader.problem,
    )


def _topic_of(msg: object) -> str:
    if isinstance(msg, HistogramRecord):
        return "/vfh"
    if isinstance(msg, NamedValuesRecord):
        return "/truth"
    return DEFAULT_TOPICS[type(msg)][0]


def _tick_key(t: float) -> int:
    return round(t * 1e9)


def _columns(
    times: NDArray[np.float64],
    recorded: Iterable[LogRecord],
    replayed: Iterable[tuple[str, object]],
) -> dict[str, NDArray[np.float64]]:
    index = {_tick_key(float(t)): i for i, t in enumerate(times)}
    columns: dict[str, NDArray[np.float64]] = {}
    for name, _, _ in COMPARED_FIELDS:
        columns[f"recorded_{name}"] = np.full(times.size, np.nan)
        columns[f"replayed_{name}"] = np.full(times.size, np.nan)
        columns[f"has_recorded_{name}"] = np.zeros(times.size)
    for which, values in (
        ("recorded", [r.value for r in recorded]),
        ("replayed", [m for _, m in replayed]),
    ):
        for msg in values:
            for name, cls, attr in COMPARED_FIELDS:
                if not isinstance(msg, cls):
                    continue
                i = index.get(_tick_key(float(msg.t)))  # type: ignore[attr-defined]
                if i is None:
                    continue
                columns[f"{which}_{name}"][i] = float(getattr(msg, attr))
                if which == "recorded":
                    columns[f"has_recorded_{name}"][i] = 1.0
    return columns


def write_replay(result: ReplayResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write the replay next to the recording: ``OUT/log`` (bag) and ``OUT/outputs.csv``.

    The bag holds the recorded inputs and outputs on their topics and the replayed
    outputs under :data:`REPLAY_PREFIX`; the CSV has one row per tick with ``t`` and
    ``recorded_<name>``, ``replayed_<name>`` for each name of :data:`COMPARED_FIELDS`.

    Returns:
        (bag path, CSV path).

    Raises:
        LogFormatError: ``OUT/log`` exists already.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / "log"
    reader = LogReader(result.log)
    metadata = reader.metadata()
    # Both streams merged by bag time, recorded before replayed at equal times.
    entries: list[tuple[float, int, int, str, object]] = []
    for n, rec in enumerate(reader.messages(set(INPUT_TOPICS) | set(OUTPUT_TOPICS))):
        entries.append((rec.t, 0, n, rec.topic, rec.value))
    for n, (topic, msg) in enumerate(result.replayed):
        t = float(msg.t)  # type: ignore[attr-defined]  # every output has t
        entries.append((t, 1, n, REPLAY_PREFIX + topic, msg))
    entries.sort(key=lambda e: e[:3])
    with LogWriter(bag) as writer:
        for key, text in metadata.items():
            writer.set_metadata(key, text)
        for log_time, _, _, topic, value in entries:
            writer.write(value, topic, log_time=log_time)
    csv_path = out / "outputs.csv"
    names = [name for name, _, _ in COMPARED_FIELDS]
    header = ["t"] + [f"{which}_{col}" for col in names for which in ("recorded", "replayed")]
    from intelligent_lead.atomic import atomic_write

    with atomic_write(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for i, tick in enumerate(result.times):
            row = [repr(float(tick))]
            for col in names:
                for which in ("recorded", "replayed"):
                    v = float(result.columns[f"{which}_{col}"][i])
                    row.append("" if math.isnan(v) else repr(v))
            w.writerow(row)
    return bag, csv_path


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
