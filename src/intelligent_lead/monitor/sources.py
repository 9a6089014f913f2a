"""Where the monitor's frames come from: a live simulation or a recorded log.

Both sources only *read* the pipeline. :class:`LiveSource` runs the closed loop of
``runtime.loop.run_closed_loop`` tick by tick (the simulator as the plant, the
:class:`~intelligent_lead.runtime.system.GuideRobotSystem` as the robot's software), paced
to the wall clock × speed by a background thread, and keeps the frames in a ring buffer.
:class:`ReplaySource` reads a log (:class:`~intelligent_lead.io.bag.LogReader`) once into a
timeline of frames at the control ticks — the recorded inputs, the recorded outputs
(``/lead/output``, ``/robot/pose``, ``/vfh``, ``/safety``, ``/cmd_vel``) and the
simulator's ``/truth`` — and plays it back with play / pause / speed / seek; nothing is
recomputed.

Truth names understood on replay (``/truth``, as :func:`intelligent_lead.sim.truth.truth_values`
writes them): ``robot_x``, ``robot_y``, ``robot_yaw`` (true pose, m and
rad; drawn instead of the estimate when present), ``base_roll``, ``base_pitch``,
``base_heave`` (terrain tilt, rad, and heave, m: the lead base's 3-D pose),
``user_distance`` (true (4.9), m), ``user_x``, ``user_y`` (the user on the map, m); every
other name is served as it is.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.experiments.definitions import system_config_for_scenario
from intelligent_lead.io.bag import LogReader
from intelligent_lead.kinematics.dh import DHChain
from intelligent_lead.kinematics.encoder import EncoderSpec, counts_to_angles
from intelligent_lead.lead.pipeline import LeadPipelineConfig
from intelligent_lead.messages import (
    CONTROL_RATE_HZ,
    EncoderReading,
    HistogramRecord,
    Joint,
    LaserScan,
    LeadOutput,
    NamedValuesRecord,
    Pose2D,
    SafetyEvent,
    SkeletonFrame,
    StopReason,
    VelocityCommand,
)
from intelligent_lead.monitor.buffer import FrameBuffer, Pacer, check_speed
from intelligent_lead.monitor.frames import MonitorFrame, lead_base_pose_from_planar, link_points
from intelligent_lead.monitor.scene import Scene, scene_from_world
from intelligent_lead.runtime.loop import ControlClock
from intelligent_lead.runtime.replay import read_run_metadata
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord, SystemConfig, vfh_record
from intelligent_lead.sim.robot import (
    MOUNT_LASER,
    MOUNT_LEAD_BASE,
    RobotConfig,
    load_robot_config,
    pose_matrix,
)
from intelligent_lead.sim.scenario import Scenario, load_scenario
from intelligent_lead.sim.simulation import Simulation, SimulationConfig, Truth
from intelligent_lead.sim.truth import truth_values

__all__ = [
    "Action",
    "FrameBuilder",
    "FrameOutputs",
    "LiveConfig",
    "LiveSource",
    "MonitorSource",
    "PlaybackStatus",
    "ReplayConfig",
    "ReplaySource",
    "SourceKind",
    "live_system_config",
    "truth_values",
]

FloatArray = NDArray[np.float64]


class SourceKind(StrEnum):
    """Live simulation or recorded log."""

    LIVE = "live"
    REPLAY = "replay"


class Action(StrEnum):
    """Playback controls of ``/api/control``."""

    PLAY = "play"
    PAUSE = "pause"
    SPEED = "speed"
    SEEK = "seek"


@dataclass(frozen=True, slots=True)
class PlaybackStatus:
    """Where playback stands.

    Attributes:
        kind: live or replay.
        name: scenario or log name.
        playing: False while paused.
        speed: × real time.
        t: the current time (newest live frame, or the replay cursor), s.
        t_min, t_max: the times that can be shown, s (NaN before the first frame).
        finished: the run ended (live) or the cursor reached the end (replay).
        can_seek: True for replays.
        error: why a live run stopped early ("" when it did not).
    """

    kind: SourceKind
    name: str
    playing: bool
    speed: float
    t: float
    t_min: float
    t_max: float
    finished: bool
    can_seek: bool
    error: str = ""


class MonitorSource(Protocol):
    """What the server reads; implemented by :class:`LiveSource` and :class:`ReplaySource`."""

    @property
    def scene(self) -> Scene:
        """The static room map."""
        ...

    def status(self) -> PlaybackStatus:
        """Playback state now."""
        ...

    def current(self) -> MonitorFrame | None:
        """The frame at the current time."""
        ...

    def at(self, t: float) -> MonitorFrame | None:
        """The frame at or before ``t`` (s)."""
        ...

    def window(self, since: float, until: float) -> list[MonitorFrame]:
        """Frames with ``since < t <= until`` that have been shown."""
        ...

    def control(self, action: Action, value: float | None = None) -> PlaybackStatus:
        """Apply a playback control; InvalidInputError when it does not apply."""
        ...

    def start(self) -> None:
        """Start producing (a background thread for live sources)."""
        ...

    def stop(self) -> None:
        """Stop producing and join the thread."""
        ...


@dataclass(frozen=True, slots=True)
class FrameOutputs:
    """What the pipeline computed at one tick (the parts of a frame not built from inputs).

    Attributes are those of :class:`~intelligent_lead.monitor.frames.MonitorFrame`.
    """

    robot: Pose2D | None = None
    estimate: Pose2D | None = None
    lead_base_world: FloatArray | None = None
    lead: LeadOutput | None = None
    safety_stop: bool = False
    safety_reasons: frozenset[StopReason] = frozenset()
    histogram: HistogramRecord | None = None
    velocity: VelocityCommand | None = None
    truth: Mapping[str, float] = field(default_factory=dict)
    target: tuple[float, float] | None = None
    wrist_estimate: FloatArray | None = None


class FrameBuilder:
    """Keeps the newest input messages and turns them into frames.

    Args:
        chain: the lead's D-H chain (forward kinematics of the encoders).
        encoder: encoder spec (counts → angles).
        laser_pose_in_base: (x, y, yaw) of the scan plane in base_link, m and rad.
    """

    def __init__(
        self,
        chain: DHChain,
        encoder: EncoderSpec,
        laser_pose_in_base: tuple[float, float, float],
    ) -> None:
        self._chain = chain
        self._encoder = encoder
        self._laser = laser_pose_in_base
        self._encoders: EncoderReading | None = None
        self._link: FloatArray | None = None
        self._skeleton: Mapping[Joint, FloatArray] = {}
        self._scan: LaserScan | None = None

    def handle_input(self, msg: object) -> None:
        """Keep ``msg`` if the monitor draws it (encoders, skeleton, laser); ignore others."""
        if isinstance(msg, EncoderReading):
            if msg.counts.size == self._chain.n_joints:
                self._encoders = msg
                self._link = None
        elif isinstance(msg, SkeletonFrame):
            self._skeleton = dict(msg.joints)
        elif isinstance(msg, LaserScan):
            self._scan = msg

    def _link_points(self) -> FloatArray | None:
        if self._link is None and self._encoders is not None:
            angles = counts_to_angles(self._encoders.counts, self._encoder)
            self._link = link_points(self._chain, angles)
        return self._link

    def frame(self, t: float, outputs: FrameOutputs) -> MonitorFrame:
        """The frame at tick ``t`` (s) from the inputs kept and the pipeline's ``outputs``."""
        o = outputs
        return MonitorFrame(
            t=t,
            robot=o.robot,
            estimate=o.estimate,
            lead_base_world=o.lead_base_world,
            scan=self._scan,
            laser_pose_in_base=self._laser,
            link_lead=self._link_points(),
            skeleton_lead=self._skeleton,
            wrist_estimate=o.wrist_estimate,
            lead=o.lead,
            safety_stop=o.safety_stop,
            safety_reasons=o.safety_reasons,
            histogram=o.histogram,
            velocity=o.velocity,
            truth=o.truth,
            target=o.target,
        )


def _scene_for(scenario: Scenario, name: str) -> Scene:
    return scene_from_world(
        name,
        scenario.description,
        scenario.world,
        robot=scenario.robot,
        waypoints=scenario.waypoints,
        landmarks=tuple((lm.x, lm.y) for lm in scenario.landmarks),
    )


@dataclass(frozen=True, slots=True)
class LiveConfig:
    """A live simulated run for the monitor.

    Attributes:
        scenario: shipped scenario name or TOML path.
        seed: the simulation's master seed.
        speed: initial playback speed, × real time.
        duration: simulated seconds to run; None = the scenario's duration.
        buffer_seconds: how much history the ring buffer keeps, s.
        control_rate_hz: control ticks (one frame each), Hz.
    """

    scenario: str | Path
    seed: int = 1
    speed: float = 1.0
    duration: float | None = None
    buffer_seconds: float = 300.0
    control_rate_hz: float = CONTROL_RATE_HZ

    def __post_init__(self) -> None:
        check_speed(self.speed)
        if not (math.isfinite(self.buffer_seconds) and self.buffer_seconds > 0):
            raise InvalidInputError("buffer_seconds must be positive")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InvalidInputError("duration must be positive")


def live_system_config(scenario: Scenario) -> SystemConfig:
    """The configuration ``ilead monitor --scenario`` runs: the scenario's experiment
    configuration, the robot ``ilead run`` reports on."""
    return system_config_for_scenario(scenario)


class LiveSource:
    """A closed-loop simulation producing frames, paced to the wall clock.

    Args:
        config: the run.
        clock: monotonic wall clock, s (injected for tests).
    """

    def __init__(self, config: LiveConfig, clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config
        self.scenario = load_scenario(config.scenario)
        self.sim = Simulation(SimulationConfig(scenario=self.scenario, seed=config.seed))
        self.system = GuideRobotSystem(live_system_config(self.scenario))
        lead_cfg: LeadPipelineConfig = self.system.config.lead
        self._builder = FrameBuilder(
            lead_cfg.ekf.chain, lead_cfg.ekf.encoder, self.system.config.laser_pose_in_base
        )
        self._clock = ControlClock(config.control_rate_hz)
        self._duration = config.duration or self.scenario.duration
        frames = math.ceil(config.buffer_seconds * config.control_rate_hz)
        self.buffer = FrameBuffer(frames)
        self._scene = _scene_for(self.scenario, self.scenario.name)
        self._pacer = Pacer(config.speed, clock)
        self._k = 0
        self._finished = False
        self._playing = True
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    @property
    def scene(self) -> Scene:
        """The scenario's room map."""
        return self._scene

    @property
    def error(self) -> BaseException | None:
        """The exception that ended the producer thread, if any."""
        return self._error

    def step_once(self) -> MonitorFrame | None:
        """Run one control tick and store its frame; None once the run has ended."""
        with self._lock:
            if self._finished:
                return None
            t = self._clock.tick(self._k + 1)
            if t > self._duration + 1e-12:
                self._finished = True
                return None
            self._k += 1
            for msg in self.sim.advance(t):
                self._builder.handle_input(msg)
                self.system.handle(msg)
            record = self.system.step(t)
            self.sim.apply(record.control.wheels)
            frame = self._builder.frame(t, self._outputs(record, self.sim.truth()))
            self.buffer.append(frame)
            if record.finished:
                self._finished = True
            return frame

    def _outputs(self, record: StepRecord, truth: Truth) -> FrameOutputs:
        estimator = self.system.lead.estimator
        wrist = np.array(estimator.wrist_position) if estimator.initialized else None
        hist = None if record.vfh is None else vfh_record(record.vfh, self.system.config.vfh)
        return FrameOutputs(
            robot=truth.robot,
            estimate=record.pose,
            lead_base_world=self.sim.robot.lead_base_pose_world(),
            lead=record.lead,
            safety_stop=record.safety.stop,
            safety_reasons=record.safety.reasons,
            histogram=hist,
            velocity=record.control.velocity,
            truth=truth_values(truth),
            target=record.target,
            wrist_estimate=wrist,
        )

    # -- the producer thread ------------------------------------------------------------
    def start(self) -> None:
        """Start the paced producer thread."""
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="ilead-monitor-sim", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the producer thread and wait for it."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                if not self._playing:
                    self._wake.wait(0.1)
                    self._wake.clear()
                    continue
                frame = self.step_once()
                if frame is None:
                    return
                wait = self._pacer.delay(frame.t)
                if wait > 0:
                    self._wake.wait(wait)
                    self._wake.clear()
        except BaseException as exc:  # reported by status(); the server keeps serving
            self._error = exc

    # -- reading ------------------------------------------------------------------------
    def status(self) -> PlaybackStatus:
        """Playback state now."""
        span = self.buffer.span()
        latest = self.buffer.latest()
        return PlaybackStatus(
            kind=SourceKind.LIVE,
            name=self.scenario.name,
            playing=self._playing and not self._finished,
            speed=self._pacer.speed,
            t=latest.t if latest is not None else math.nan,
            t_min=span[0] if span else math.nan,
            t_max=span[1] if span else math.nan,
            finished=self._finished or self._error is not None,
            can_seek=False,
            error="" if self._error is None else f"{type(self._error).__name__}: {self._error}",
        )

    def current(self) -> MonitorFrame | None:
        """The newest frame."""
        return self.buffer.latest()

    def at(self, t: float) -> MonitorFrame | None:
        """The buffered frame at or before ``t``."""
        return self.buffer.at(t)

    def window(self, since: float, until: float) -> list[MonitorFrame]:
        """Buffered frames in ``(since, until]``."""
        return self.buffer.window(since, until)

    def control(self, action: Action, value: float | None = None) -> PlaybackStatus:
        """Pause, play or change the speed; a live run cannot seek."""
        latest = self.buffer.latest()
        now_t = latest.t if latest is not None else 0.0
        if action is Action.PAUSE:
            self._playing = False
        elif action is Action.PLAY:
            self._pacer.reanchor(now_t)
            self._playing = True
        elif action is Action.SPEED:
            if value is None:
                raise InvalidInputError("speed needs a value")
            self._pacer.set_speed(value, now_t)
        else:
            raise InvalidInputError("seek works on replays only; a live simulation runs forward")
        self._wake.set()
        return self.status()


@dataclass(frozen=True, slots=True)
class ReplayConfig:
    """A recorded log for the monitor.

    Attributes:
        path: the bag directory or its .mcap file.
        scenario: a scenario whose room map and robot are drawn (None: the scenario named
            in the log's run metadata, else no map and the shipped ``guide_robot``).
        speed: initial playback speed, × real time.
        remap: topic in the file → topic the monitor expects.
        control_rate_hz: frames per second of log time, Hz (None: the rate in the log's
            run metadata, else 20 Hz).
        hold: a recorded output older than this at a tick is not shown, s.
        outputs_prefix: topic prefix of the outputs shown: ``""`` the recorded ones,
            ``"/replay"`` those ``ilead replay`` wrote next to them.
    """

    path: Path
    scenario: str | Path | None = None
    speed: float = 1.0
    remap: Mapping[str, str] = field(default_factory=dict)
    control_rate_hz: float | None = None
    hold: float = 0.25
    outputs_prefix: str = ""

    def __post_init__(self) -> None:
        check_speed(self.speed)


class _ReplayState:
    """Latest recorded values while the timeline is built."""

    def __init__(self) -> None:
        self.lead: LeadOutput | None = None
        self.estimate: Pose2D | None = None
        self.histogram: HistogramRecord | None = None
        self.velocity: VelocityCommand | None = None
        self.active: set[StopReason] = set()
        self.truth: dict[str, float] = {}


_T = TypeVar("_T")


def _fresh(value: _T | None, value_t: float, t: float, hold: float) -> _T | None:
    return value if value is not None and t - value_t <= hold else None


class ReplaySource:
    """Plays a recorded log back; see the module docstring.

    Args:
        config: the log and how to draw it.
        clock: monotonic wall clock, s (injected for tests).
    """

    def __init__(self, config: ReplayConfig, clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config
        self._wall = clock
        self.reader = LogReader(config.path, config.remap)
        meta = read_run_metadata(self.reader)
        self.metadata = meta
        named = config.scenario or (meta.scenario if meta is not None else "") or None
        scenario = load_scenario(named) if named is not None else None
        self._rate = config.control_rate_hz or (meta.control_rate_hz if meta else CONTROL_RATE_HZ)
        pre = config.outputs_prefix.rstrip("/")
        self._topics = {
            "/lead/output": f"{pre}/lead/output",
            "/robot/pose": f"{pre}/robot/pose",
            "/vfh": f"{pre}/vfh",
            "/safety": f"{pre}/safety",
            "/cmd_vel": f"{pre}/cmd_vel",
        }
        robot: RobotConfig = (
            scenario.robot if scenario is not None else load_robot_config("guide_robot")
        )
        mount = robot.mounts[MOUNT_LASER]
        self._lead_mount = robot.mounts[MOUNT_LEAD_BASE].matrix()
        # the recorded configuration (chain, laser mount) when the log carries one
        lead_cfg = meta.config.lead if meta is not None else LeadPipelineConfig()
        laser = (
            meta.config.laser_pose_in_base if meta is not None else (mount.x, mount.y, mount.yaw)
        )
        self._builder = FrameBuilder(lead_cfg.ekf.chain, lead_cfg.ekf.encoder, laser)
        name = Path(config.path).name
        self._scene = (
            _scene_for(scenario, f"{name} ({scenario.name})")
            if scenario is not None
            else scene_from_world(
                name, "recorded log (no scenario: no room map)", None, robot=robot
            )
        )
        self.buffer = FrameBuffer(None)
        self._build()
        span = self.buffer.span()
        if span is None:
            raise InvalidInputError(f"{config.path}: the log holds no messages to show")
        self._t_min, self._t_max = span
        self._speed = config.speed
        self._playing = True
        self._anchor = (self._wall(), self._t_min)

    @property
    def scene(self) -> Scene:
        """The room map (of ``--scenario``, or empty)."""
        return self._scene

    # -- building the timeline ----------------------------------------------------------
    def _build(self) -> None:
        rate = self._rate
        clock = ControlClock(rate)
        state = _ReplayState()
        times: dict[str, float] = {}
        k: int | None = None
        for rec in self.reader.messages():
            if k is None:
                # the first control tick at or after the first message (ticks start at 1)
                k = max(1, math.ceil(rec.t * rate - 1e-9))
            while clock.tick(k) < rec.t:
                self.buffer.append(self._frame(clock.tick(k), state, times))
                k += 1
                if clock.tick(k) < rec.t - 1.0:
                    # a long gap in the log: no frames of nothing
                    k = max(k, math.floor(rec.t * rate))
            self._absorb(rec.topic, rec.value, state, times)
        if k is not None:
            self.buffer.append(self._frame(clock.tick(k), state, times))

    def _absorb(
        self, topic: str, value: object, state: _ReplayState, times: dict[str, float]
    ) -> None:
        t = float(getattr(value, "t", math.nan))
        wanted = self._topics
        if isinstance(value, EncoderReading | SkeletonFrame | LaserScan):
            self._builder.handle_input(value)
        elif isinstance(value, LeadOutput) and topic == wanted["/lead/output"]:
            state.lead = value
        elif isinstance(value, Pose2D) and topic == wanted["/robot/pose"]:
            state.estimate = value
        elif isinstance(value, HistogramRecord) and topic == wanted["/vfh"]:
            state.histogram = value
        elif isinstance(value, VelocityCommand) and topic == wanted["/cmd_vel"]:
            state.velocity = value
        elif isinstance(value, SafetyEvent) and topic == wanted["/safety"]:
            if value.active:
                state.active.add(value.reason)
            else:
                state.active.discard(value.reason)
        elif isinstance(value, NamedValuesRecord) and topic == "/truth":
            state.truth.update({k: float(v) for k, v in value.values.items()})
        else:
            return
        times[type(value).__name__] = t

    def _frame(self, t: float, s: _ReplayState, times: Mapping[str, float]) -> MonitorFrame:
        hold = self.config.hold
        tv = s.truth
        if {"robot_x", "robot_y", "robot_yaw"} <= tv.keys():
            robot: Pose2D | None = Pose2D(
                t=t, x=tv["robot_x"], y=tv["robot_y"], yaw=tv["robot_yaw"]
            )
        else:
            robot = s.estimate
        base = None
        if robot is not None and {"base_roll", "base_pitch", "base_heave"} <= tv.keys():
            # the recorded terrain tilt and heave of the base (experiments' truth)
            tilt = pose_matrix(
                robot.x, robot.y, tv["base_heave"], tv["base_roll"], tv["base_pitch"], robot.yaw
            )
            base = tilt @ self._lead_mount
        elif robot is not None:
            base = lead_base_pose_from_planar(robot, self._lead_mount)
        outputs = FrameOutputs(
            robot=robot,
            estimate=s.estimate,
            lead_base_world=base,
            lead=_fresh(s.lead, times.get("LeadOutput", -math.inf), t, hold),
            safety_stop=bool(s.active),
            safety_reasons=frozenset(s.active),
            histogram=_fresh(s.histogram, times.get("HistogramRecord", -math.inf), t, hold),
            velocity=_fresh(s.velocity, times.get("VelocityCommand", -math.inf), t, hold),
            truth=dict(tv),
        )
        return self._builder.frame(t, outputs)

    # -- playback -----------------------------------------------------------------------
    def _cursor(self) -> float:
        wall0, t0 = self._anchor
        if not self._playing:
            return t0
        return min(self._t_max, t0 + (self._wall() - wall0) * self._speed)

    def status(self) -> PlaybackStatus:
        """Playback state now."""
        t = self._cursor()
        finished = t >= self._t_max
        return PlaybackStatus(
            kind=SourceKind.REPLAY,
            name=self._scene.name,
            playing=self._playing and not finished,
            speed=self._speed,
            t=t,
            t_min=self._t_min,
            t_max=self._t_max,
            finished=finished,
            can_seek=True,
        )

    def current(self) -> MonitorFrame | None:
        """The frame at the playback cursor."""
        return self.buffer.at(self._cursor())

    def at(self, t: float) -> MonitorFrame | None:
        """The frame at or before ``t`` anywhere in the log."""
        return self.buffer.at(t)

    def window(self, since: float, until: float) -> list[MonitorFrame]:
        """Frames in ``(since, until]``, never beyond the cursor."""
        return self.buffer.window(since, min(until, self._cursor()))

    def control(self, action: Action, value: float | None = None) -> PlaybackStatus:
        """Play, pause, change speed or seek (``value``: × real time, or log time s)."""
        now = self._cursor()
        if action is Action.PAUSE:
            self._anchor = (self._wall(), now)
            self._playing = False
        elif action is Action.PLAY:
            start = self._t_min if now >= self._t_max else now
            self._anchor = (self._wall(), start)
            self._playing = True
        elif action is Action.SPEED:
            if value is None:
                raise InvalidInputError("speed needs a value")
            self._speed = check_speed(value)
            self._anchor = (self._wall(), now)
        else:
            if value is None or not math.isfinite(value):
                raise InvalidInputError("seek needs a finite time, s")
            self._anchor = (self._wall(), min(max(value, self._t_min), self._t_max))
        return self.status()

    def start(self) -> None:
        """Nothing to start: the timeline was built on construction."""

    def stop(self) -> None:
        """Nothing to stop."""
