"""Named, composable fault injection for the closed-loop simulator.

A run's faults are a list of frozen :class:`FaultSpec` values (kind, start, duration,
parameters). A :class:`FaultInjector` built from that list and a seed turns them into what
the simulator already accepts:

* sensor-stream faults become one ``SimulationConfig.message_filter`` (:meth:`FaultInjector.
  filter`): messages are dropped, emptied or altered while their timestamp lies in a fault's
  window ``[start, start + duration)``;
* user faults become :class:`~intelligent_lead.sim.user.ScheduledEvent` values
  (:meth:`FaultInjector.events`): the lead released (LET_GO), a stumble (STUMBLE) and the user
  walking faster than the speed limit (OVER_SPEED);
* a slipping wheel is a plant wrapper (:class:`FaultyPlant`): while the fault is active the
  wheel's ground speed is ``factor`` times its rim speed. The wrapper scales that wheel's
  command by ``factor`` (so the ground moves at ``factor ×`` the command) and divides the
  wheel's odometry reading by ``factor`` (so the encoder still reports the spinning rim):
  the pipeline sees a wheel that turns as commanded while the robot moves less, which is
  what slip is. Servo lag and rim-speed limits act on the scaled command, a second-order
  difference from a plant-side slip model.

Every fault is deterministic for a seed: each spec gets its own generator spawned from one
:class:`numpy.random.SeedSequence`, in list order. The injector records, per fault, when it
first and last changed a message and how many it changed (:meth:`FaultInjector.activity`), so
experiments can measure stop latency from the fault's onset.

Faults (:class:`FaultKind`) and their parameters (defaults in brackets):

=====================  ======================================================================
skeleton_dropout       skeleton frames are not delivered; ``probability`` per frame [1.0]
user_out_of_view       skeleton frames arrive with no joints (the tracker sees nobody)
landmark_jump          fixes displaced by ``magnitude`` m [0.5] in a random direction drawn
                       at onset, heading by ``yaw`` rad [0.0]
landmark_dropout       fixes are not delivered; ``probability`` per fix [1.0]
laser_spurious         a ``fraction`` [0.05] of beams return a short range drawn uniformly in
                       [``min_range``, ``max_range``] m [0.15, 1.0]
laser_missing          the scanner is covered, dazzled or failed: a ``fraction`` [1.0] of beams
                       return an error reading (a range below ``range_min``, as a Hokuyo
                       reports its error codes), not a clean no-echo (``inf`` is free space)
imu_bias_step          a constant bias added: ``gyro_x/y/z`` rad/s [0, 0, 0.05], ``accel_x/y/z``
                       m/s² [0.5, 0, 0]
imu_saturation         gyro clipped to ±``gyro_range`` rad/s [0.5], accelerometer to
                       ±``accel_range`` m/s² [9.0]
encoder_glitch         joint ``joint`` [1] reads ``counts`` [200] counts more (mod a turn)
encoder_stuck          joint ``joint`` [1] keeps the count it had at onset
lead_released          the user lets go of the handle (UserEvent.LET_GO)
user_stumble           the user stumbles (UserEvent.STUMBLE)
user_over_speed        the user walks faster than the limit (UserEvent.OVER_SPEED)
stream_stall           source ``source`` [skeleton] (a messages.Source value) stops sending
wheel_slip             wheel ``wheel`` [left] moves the ground at ``factor`` [0.5] × rim speed
=====================  ======================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from types import MappingProxyType
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    GpsFix,
    ImuSample,
    InputMessage,
    LandmarkFix,
    LaserScan,
    SkeletonFrame,
    Source,
    TrimPressed,
    WheelCommand,
    WheelOdometry,
)
from intelligent_lead.sim.user import ScheduledEvent, UserEvent

__all__ = [
    "SLOWING_FAULTS",
    "STOPPING_FAULTS",
    "FaultActivity",
    "FaultInjector",
    "FaultKind",
    "FaultResponse",
    "FaultSpec",
    "FaultyPlant",
    "ParamValue",
    "SupportsPlant",
    "expected_response",
    "fault_defaults",
    "message_source",
]

ParamValue = float | str
"""A fault parameter: a number (SI units) or a name (a source, a wheel)."""


class FaultKind(StrEnum):
    """Named faults; see the module docstring for what each does."""

    SKELETON_DROPOUT = "skeleton_dropout"
    USER_OUT_OF_VIEW = "user_out_of_view"
    LANDMARK_JUMP = "landmark_jump"
    LANDMARK_DROPOUT = "landmark_dropout"
    LASER_SPURIOUS = "laser_spurious"
    LASER_MISSING = "laser_missing"
    IMU_BIAS_STEP = "imu_bias_step"
    IMU_SATURATION = "imu_saturation"
    ENCODER_GLITCH = "encoder_glitch"
    ENCODER_STUCK = "encoder_stuck"
    LEAD_RELEASED = "lead_released"
    USER_STUMBLE = "user_stumble"
    USER_OVER_SPEED = "user_over_speed"
    STREAM_STALL = "stream_stall"
    WHEEL_SLIP = "wheel_slip"


class FaultResponse(StrEnum):
    """What the robot must do after a fault's onset (see :func:`expected_response`)."""

    STOP = "stop"
    """Stop: true forward speed below 0.05 m/s within the latency target."""
    SLOW = "slow"
    """Slow down to the degraded speed (0.3 m/s) within the latency target, stop only if
    the fault outlasts the pipeline's own timeout (the skeleton: ``skeleton_lost``)."""
    NONE = "none"
    """Drive on (the estimators absorb the fault); no collision allowed."""


STOPPING_FAULTS = frozenset(
    {
        FaultKind.LEAD_RELEASED,
        FaultKind.STREAM_STALL,
        FaultKind.USER_OVER_SPEED,
        FaultKind.LASER_MISSING,
    }
)
"""Fault kinds after which the robot must stop (for a stalled stream: see
:func:`expected_response`, a stalled skeleton or landmark camera only slows it)."""

SLOWING_FAULTS = frozenset({FaultKind.USER_OUT_OF_VIEW})
"""Fault kinds after which the robot must slow down (the user out of view: the lead
pipeline turns DEGRADED and the robot drives at the degraded speed on the wrist and the
last body model; NO_USER, and a stop, only after ``skeleton_lost``)."""

_SLOW_SOURCES = frozenset({Source.SKELETON, Source.LANDMARK})
_IGNORED_SOURCES = frozenset({Source.FORCE, Source.TRIM, Source.GPS})


def expected_response(spec: FaultSpec) -> FaultResponse:
    """The robot's intended response to ``spec`` (what the robustness study measures).

    * STOP: lead released, the user over the speed limit, a blind laser (``laser_missing``
      with ``fraction`` ≥ 0.9), a stalled encoder, IMU, laser or odometry stream.
    * SLOW: the user out of view, a stalled skeleton (or a skeleton dropout with
      probability 1: the same thing), a stalled landmark camera or a landmark dropout with
      probability 1 (the pose is dead-reckoned at the slow speed; SENSOR_STALE stops the
      robot after the landmark's 1 s max age).
    * NONE: everything else (a partial dropout, jumps, noise, bias, slip, stumble).
    """
    kind = spec.kind
    if kind is FaultKind.STREAM_STALL:
        source = Source(str(spec.params.get("source", Source.SKELETON.value)))
        if source in _SLOW_SOURCES:
            return FaultResponse.SLOW
        if source in _IGNORED_SOURCES:
            return FaultResponse.NONE
        return FaultResponse.STOP
    if kind is FaultKind.LASER_MISSING:
        fraction = float(spec.params.get("fraction", 1.0))
        return FaultResponse.STOP if fraction >= 0.9 else FaultResponse.NONE
    if kind in (FaultKind.SKELETON_DROPOUT, FaultKind.LANDMARK_DROPOUT):
        probability = float(spec.params.get("probability", 1.0))
        return FaultResponse.SLOW if probability >= 1.0 else FaultResponse.NONE
    if kind in STOPPING_FAULTS:
        return FaultResponse.STOP
    if kind in SLOWING_FAULTS:
        return FaultResponse.SLOW
    return FaultResponse.NONE


_DEFAULTS: dict[FaultKind, dict[str, ParamValue]] = {
    FaultKind.SKELETON_DROPOUT: {"probability": 1.0},
    FaultKind.USER_OUT_OF_VIEW: {},
    FaultKind.LANDMARK_JUMP: {"magnitude": 0.5, "yaw": 0.0},
    FaultKind.LANDMARK_DROPOUT: {"probability": 1.0},
    FaultKind.LASER_SPURIOUS: {"fraction": 0.05, "min_range": 0.15, "max_range": 1.0},
    FaultKind.LASER_MISSING: {"fraction": 1.0},
    FaultKind.IMU_BIAS_STEP: {
        "gyro_x": 0.0,
        "gyro_y": 0.0,
        "gyro_z": 0.05,
        "accel_x": 0.5,
        "accel_y": 0.0,
        "accel_z": 0.0,
    },
    FaultKind.IMU_SATURATION: {"gyro_range": 0.5, "accel_range": 9.0},
    FaultKind.ENCODER_GLITCH: {"joint": 1.0, "counts": 200.0},
    FaultKind.ENCODER_STUCK: {"joint": 1.0},
    FaultKind.LEAD_RELEASED: {},
    FaultKind.USER_STUMBLE: {},
    FaultKind.USER_OVER_SPEED: {},
    FaultKind.STREAM_STALL: {"source": Source.SKELETON.value},
    FaultKind.WHEEL_SLIP: {"wheel": "left", "factor": 0.5},
}
_NAMED = {"source", "wheel"}
_USER_EVENTS = {
    FaultKind.LEAD_RELEASED: UserEvent.LET_GO,
    FaultKind.USER_STUMBLE: UserEvent.STUMBLE,
    FaultKind.USER_OVER_SPEED: UserEvent.OVER_SPEED,
}


def fault_defaults(kind: FaultKind) -> Mapping[str, ParamValue]:
    """The parameters of ``kind`` with their default values (read-only)."""
    return MappingProxyType(dict(_DEFAULTS[kind]))


def message_source(msg: InputMessage) -> Source:
    """The :class:`~intelligent_lead.messages.Source` stream a message belongs to."""
    return _SOURCES[type(msg)]


_SOURCES: dict[type, Source] = {
    EncoderReading: Source.ENCODERS,
    ImuSample: Source.IMU,
    SkeletonFrame: Source.SKELETON,
    ForceReading: Source.FORCE,
    TrimPressed: Source.TRIM,
    LaserScan: Source.LASER,
    LandmarkFix: Source.LANDMARK,
    WheelOdometry: Source.ODOMETRY,
    GpsFix: Source.GPS,
}


@dataclass(frozen=True, slots=True)
class FaultSpec:
    """One fault active on ``[start, start + duration)`` of simulated time.

    Attributes:
        kind: which fault.
        start: onset, s.
        duration: how long it lasts, s (> 0).
        params: overrides of the kind's defaults (:func:`fault_defaults`); unknown names are
            a :class:`~intelligent_lead.errors.ConfigurationError`. After construction it
            holds every parameter of the kind (defaults filled in).
    """

    kind: FaultKind
    start: float
    duration: float
    params: Mapping[str, ParamValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        kind = FaultKind(self.kind)
        object.__setattr__(self, "kind", kind)
        if not (math.isfinite(self.start) and self.start >= 0):
            raise ConfigurationError(f"fault start must be finite and ≥ 0, got {self.start}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ConfigurationError(f"fault duration must be positive, got {self.duration}")
        defaults = _DEFAULTS[kind]
        unknown = set(self.params) - set(defaults)
        if unknown:
            raise ConfigurationError(
                f"fault {kind.value} has no parameters {sorted(unknown)}; "
                f"it takes {sorted(defaults)}"
            )
        merged: dict[str, ParamValue] = dict(defaults)
        for name, value in self.params.items():
            if name in _NAMED:
                merged[name] = str(value)
            else:
                if isinstance(value, str | bool):
                    raise ConfigurationError(f"fault parameter {name} must be a number")
                number = float(value)
                if not math.isfinite(number):
                    raise ConfigurationError(f"fault parameter {name} must be finite")
                merged[name] = number
        _check_params(kind, merged)
        object.__setattr__(self, "params", MappingProxyType(merged))

    def __hash__(self) -> int:
        return hash((self.kind, self.start, self.duration, tuple(sorted(self.params.items()))))

    def __reduce__(
        self,
    ) -> tuple[type[FaultSpec], tuple[FaultKind, float, float, dict[str, ParamValue]]]:
        # a mapping proxy does not pickle; rebuild from a plain dict (process pools, Ray)
        return (FaultSpec, (self.kind, self.start, self.duration, dict(self.params)))

    @property
    def end(self) -> float:
        """End of the window, s."""
        return self.start + self.duration

    def active(self, t: float) -> bool:
        """True when ``t`` (s) lies in the fault's window."""
        return self.start <= t < self.end

    def number(self, name: str) -> float:
        """A numeric parameter."""
        value = self.params[name]
        assert not isinstance(value, str)
        return float(value)

    def to_dict(self) -> dict[str, object]:
        """Plain-data form (for JSON and TOML)."""
        return {
            "kind": self.kind.value,
            "start": self.start,
            "duration": self.duration,
            "params": dict(self.params),
        }

    @classmethod
    def from_dict(cls, raw: Mapping[str, object]) -> FaultSpec:
        """Inverse of :meth:`to_dict`; raises ConfigurationError on bad data."""
        unknown = set(raw) - {"kind", "start", "duration", "params"}
        if unknown:
            raise ConfigurationError(f"unknown fault keys {sorted(unknown)}")
        try:
            kind = FaultKind(str(raw["kind"]))
        except (KeyError, ValueError):
            raise ConfigurationError(
                f"fault needs a kind, one of {[k.value for k in FaultKind]}, got {raw}"
            ) from None
        params = raw.get("params", {})
        if not isinstance(params, Mapping):
            raise ConfigurationError("fault params must be a table")
        start, duration = raw.get("start"), raw.get("duration")
        if not isinstance(start, int | float) or not isinstance(duration, int | float):
            raise ConfigurationError("fault start and duration must be numbers")
        return cls(kind, float(start), float(duration), dict(params))


def _check_params(kind: FaultKind, p: Mapping[str, ParamValue]) -> None:
    def num(name: str) -> float:
        v = p[name]
        assert not isinstance(v, str)
        return float(v)

    for name in ("probability", "fraction"):
        if name in p and not 0.0 <= num(name) <= 1.0:
            raise ConfigurationError(f"{kind.value}: {name} must lie in [0, 1]")
    if kind is FaultKind.LASER_SPURIOUS and not 0.0 <= num("min_range") <= num("max_range"):
        raise ConfigurationError("laser_spurious: need 0 ≤ min_range ≤ max_range")
    if kind is FaultKind.IMU_SATURATION and not (num("gyro_range") > 0 and num("accel_range") > 0):
        raise ConfigurationError("imu_saturation: ranges must be positive")
    if "joint" in p:
        joint = num("joint")
        if joint != int(joint) or joint < 0:
            raise ConfigurationError(f"{kind.value}: joint must be a non-negative integer")
    if kind is FaultKind.ENCODER_GLITCH and num("counts") != int(num("counts")):
        raise ConfigurationError("encoder_glitch: counts must be an integer")
    if kind is FaultKind.STREAM_STALL:
        try:
            Source(str(p["source"]))
        except ValueError:
            raise ConfigurationError(
                f"stream_stall: source must be one of {[s.value for s in Source]}"
            ) from None
    if kind is FaultKind.WHEEL_SLIP:
        if p["wheel"] not in ("left", "right"):
            raise ConfigurationError("wheel_slip: wheel must be 'left' or 'right'")
        if not 0.0 < num("factor") <= 2.0:
            raise ConfigurationError("wheel_slip: factor must lie in (0, 2]")


@dataclass(frozen=True, slots=True)
class FaultActivity:
    """What one fault did during a run.

    Attributes:
        kind: the fault.
        start, end: its window, s.
        first_effect: time of the first message it changed or dropped, s (None if none;
            for user events and wheel slip, the window's start once the run reached it).
        last_effect: time of the last message it changed or dropped, s (None if none).
        affected: number of messages (or wheel commands) it changed or dropped.
    """

    kind: FaultKind
    start: float
    end: float
    first_effect: float | None
    last_effect: float | None
    affected: int


@dataclass(slots=True)
class _State:
    rng: np.random.Generator
    first: float | None = None
    last: float | None = None
    affected: int = 0
    held: NDArray[np.int64] | None = None
    offset: tuple[float, float] | None = None

    def mark(self, t: float) -> None:
        if self.first is None:
            self.first = t
        self.last = t
        self.affected += 1


class FaultInjector:
    """Turns a list of :class:`FaultSpec` into a message filter, user events and a plant wrap.

    Args:
        faults: the run's faults, applied in list order to each message.
        seed: seeds the faults' random draws (one spawned generator per fault).
        counts_per_rev: the encoders' counts per turn (glitches wrap modulo it).
    """

    def __init__(
        self, faults: Sequence[FaultSpec], seed: int = 0, counts_per_rev: int = 4096
    ) -> None:
        if counts_per_rev < 1:
            raise ConfigurationError("counts_per_rev must be ≥ 1")
        self.faults = tuple(faults)
        self._counts_per_rev = int(counts_per_rev)
        seeds = np.random.SeedSequence(seed).spawn(max(1, len(self.faults)))
        self._state = [_State(np.random.default_rng(s)) for s in seeds[: len(self.faults)]]
        self._slips = [
            (f, s) for f, s in zip(self.faults, self._state, strict=True) if f.kind is _SLIP
        ]

    # ------------------------------------------------------------------ hooks
    def events(self) -> tuple[ScheduledEvent, ...]:
        """The user events of the user faults (for ``SimulationConfig.events``)."""
        return tuple(
            ScheduledEvent(f.start, f.duration, _USER_EVENTS[f.kind])
            for f in self.faults
            if f.kind in _USER_EVENTS
        )

    def filter(self, msg: InputMessage) -> InputMessage | None:
        """The message filter (``SimulationConfig.message_filter``): None drops."""
        out: InputMessage | None = msg
        for spec, state in zip(self.faults, self._state, strict=True):
            if out is None:
                break
            if not spec.active(out.t):
                continue
            out = self._apply(spec, state, out)
        return out

    def command(self, command: WheelCommand, t: float) -> WheelCommand:
        """The wheel command the plant receives at time ``t`` (wheel slip)."""
        left, right = command.left, command.right
        for spec, state in self._slips:
            if spec.active(t):
                k = spec.number("factor")
                if spec.params["wheel"] == "left":
                    left *= k
                else:
                    right *= k
                state.mark(t)
        if left == command.left and right == command.right:
            return command
        return replace(command, left=left, right=right)

    def note_time(self, t: float) -> None:
        """Record that the run reached ``t`` (s): user faults whose window began are noted."""
        for spec, state in zip(self.faults, self._state, strict=True):
            if spec.kind in _USER_EVENTS and spec.active(t) and state.first is None:
                state.first = t
                state.last = t
                state.affected = 1
            elif spec.kind in _USER_EVENTS and spec.active(t):
                state.last = t

    def activity(self) -> tuple[FaultActivity, ...]:
        """Per fault, in list order: what it did so far."""
        return tuple(
            FaultActivity(f.kind, f.start, f.end, s.first, s.last, s.affected)
            for f, s in zip(self.faults, self._state, strict=True)
        )

    # ------------------------------------------------------------------ faults
    def _apply(self, spec: FaultSpec, state: _State, msg: InputMessage) -> InputMessage | None:
        kind = spec.kind
        t = msg.t
        if kind is FaultKind.STREAM_STALL:
            if message_source(msg) is Source(str(spec.params["source"])):
                state.mark(t)
                return None
            return msg
        if isinstance(msg, SkeletonFrame):
            if kind is FaultKind.SKELETON_DROPOUT:
                if state.rng.random() < spec.number("probability"):
                    state.mark(t)
                    return None
            elif kind is FaultKind.USER_OUT_OF_VIEW:
                state.mark(t)
                return SkeletonFrame(t=t, joints={}, frame=msg.frame, user_id=msg.user_id)
            return msg
        if isinstance(msg, LandmarkFix):
            if kind is FaultKind.LANDMARK_DROPOUT:
                if state.rng.random() < spec.number("probability"):
                    state.mark(t)
                    return None
            elif kind is FaultKind.LANDMARK_JUMP:
                if state.offset is None:
                    angle = float(state.rng.uniform(-math.pi, math.pi))
                    m = spec.number("magnitude")
                    state.offset = (m * math.cos(angle), m * math.sin(angle))
                state.mark(t)
                dx, dy = state.offset
                yaw = math.remainder(msg.yaw + spec.number("yaw"), 2.0 * math.pi)
                return replace(msg, x=msg.x + dx, y=msg.y + dy, yaw=yaw)
            return msg
        if isinstance(msg, LaserScan):
            return self._laser(spec, state, msg)
        if isinstance(msg, ImuSample):
            return self._imu(spec, state, msg)
        if isinstance(msg, EncoderReading):
            return self._encoders(spec, state, msg)
        if isinstance(msg, WheelOdometry) and kind is _SLIP:
            k = spec.number("factor")
            state.mark(t)
            if spec.params["wheel"] == "left":
                return replace(msg, left=msg.left / k)
            return replace(msg, right=msg.right / k)
        return msg

    def _laser(self, spec: FaultSpec, state: _State, msg: LaserScan) -> LaserScan:
        if spec.kind not in (FaultKind.LASER_SPURIOUS, FaultKind.LASER_MISSING):
            return msg
        ranges = np.array(msg.ranges, dtype=np.float64)
        hit = state.rng.random(ranges.size) < spec.number("fraction")
        if spec.kind is FaultKind.LASER_MISSING:
            # a covered window echoes at a few millimetres, below the scanner's minimum:
            # it reports error codes there, never "no echo" (which is open space)
            ranges[hit] = state.rng.uniform(0.0, msg.range_min, int(hit.sum()))
        else:
            lo, hi = spec.number("min_range"), spec.number("max_range")
            ranges[hit] = state.rng.uniform(lo, hi, int(hit.sum()))
            # a spurious echo cannot be nearer than the scanner's own minimum range
            ranges[hit] = np.maximum(ranges[hit], msg.range_min)
        if not hit.any():
            return msg
        state.mark(msg.t)
        return replace(msg, ranges=ranges.astype(np.float32).astype(np.float64))

    def _imu(self, spec: FaultSpec, state: _State, msg: ImuSample) -> ImuSample:
        if spec.kind is FaultKind.IMU_BIAS_STEP:
            gyro = np.array([spec.number(f"gyro_{a}") for a in "xyz"])
            accel = np.array([spec.number(f"accel_{a}") for a in "xyz"])
            state.mark(msg.t)
            return replace(
                msg,
                angular_velocity=msg.angular_velocity + gyro,
                specific_force=msg.specific_force + accel,
            )
        if spec.kind is FaultKind.IMU_SATURATION:
            g, a = spec.number("gyro_range"), spec.number("accel_range")
            gyro = np.clip(msg.angular_velocity, -g, g)
            accel = np.clip(msg.specific_force, -a, a)
            state.mark(msg.t)
            return replace(msg, angular_velocity=gyro, specific_force=accel)
        return msg

    def _encoders(self, spec: FaultSpec, state: _State, msg: EncoderReading) -> EncoderReading:
        if spec.kind not in (FaultKind.ENCODER_GLITCH, FaultKind.ENCODER_STUCK):
            return msg
        joint = int(spec.number("joint"))
        if joint >= msg.counts.size:
            raise ConfigurationError(
                f"{spec.kind.value}: joint {joint} but the reading has {msg.counts.size} joints"
            )
        counts = np.array(msg.counts, dtype=np.int64)
        if spec.kind is FaultKind.ENCODER_GLITCH:
            counts[joint] = (counts[joint] + int(spec.number("counts"))) % self._counts_per_rev
        else:
            if state.held is None:
                state.held = np.array(msg.counts, dtype=np.int64)
            counts[joint] = int(state.held[joint])
        state.mark(msg.t)
        return replace(msg, counts=counts)


_SLIP = FaultKind.WHEEL_SLIP


class SupportsPlant(Protocol):
    """What :class:`FaultyPlant` wraps: the shape of ``runtime.loop.Plant``."""

    def advance(self, until: float) -> list[InputMessage]:
        """Produce every sensor message stamped up to ``until`` (s)."""
        ...

    def apply(self, command: WheelCommand) -> None:
        """Hold the wheel set-points until the next call."""
        ...


class FaultyPlant:
    """A plant (``advance``/``apply``) whose wheel commands pass the injector (wheel slip).

    Sensor faults stay in the simulator's message filter; this wrapper only applies
    :meth:`FaultInjector.command` and notes the time for the user faults' activity.

    Args:
        plant: the simulator (or anything with ``advance(until)`` and ``apply(command)``).
        injector: the run's injector.
    """

    def __init__(self, plant: SupportsPlant, injector: FaultInjector) -> None:
        self._plant = plant
        self._injector = injector
        self._t = 0.0

    def advance(self, until: float) -> list[InputMessage]:
        """Advance the wrapped plant to ``until`` (s)."""
        out = self._plant.advance(until)
        self._t = until
        self._injector.note_time(until)
        return out

    def apply(self, command: WheelCommand) -> None:
        """Hand the (slipped) command to the wrapped plant."""
        self._plant.apply(self._injector.command(command, self._t))
