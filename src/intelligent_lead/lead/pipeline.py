"""The real-time lead pipeline: sensor messages in, :class:`LeadOutput` out (thesis §3.3, §4.1).

Fed :class:`EncoderReading` (250 Hz), :class:`ImuSample` (100 Hz), :class:`SkeletonFrame`
(≈ 30 Hz, joints may be missing), :class:`ForceReading` and :class:`TrimPressed` in any
interleaving, it keeps

- the fused wrist in a wrist estimator (by default the lead EKF of
  :mod:`intelligent_lead.estimation.lead_ekf`): IMU time updates, the serial link's forward
  kinematics as a position update, and the shoulder-range update of thesis §3.3(b) — the
  arm-side shoulder from the skeleton with ``D_SH`` predicted from the *previous* elbow
  angle θ_E (4.2), after which θ_E is re-estimated from that shoulder and the fused wrist;
- the body (shoulders, torso) from the skeleton, with a body model (offsets of the body
  points from the wrist) for skeleton dropouts;
- the trims (4.6), captured at a :class:`TrimPressed`.

With ``kind`` ``link_angle`` the wrist comes instead from the link-angle lead's AHRS units
(:class:`LinkImuSample`, :class:`~intelligent_lead.lead.link_angle_wrist.LinkAngleWrist`);
with ``base_motion`` set, :class:`WheelOdometry` (and a base gyro, an :class:`ImuSample` in
``base_link``) gives the lead EKF the base's motion before each IMU step.

**Ordering.** Messages are logged and applied in canonical order (time; ties: IMU,
encoders, skeleton, force, trim) when an output needs them or when they fall behind the
watermark. One that arrives before messages already applied rolls the state back to the
newest checkpoint before it (a copy kept every ``checkpoint_interval``, and, once messages
have come late, one per output just before the span they come late by); the messages
since are re-applied lazily, at most once per output, so the state never depends on the
arrival order. With ``newest`` the latest message time seen,
a message older than ``newest − reorder_window`` is a *late drop* (counted, never applied,
never an exception). ``output(t)`` uses exactly the arrived messages up to ``t``.

**Freshness.** ``LeadOutput.fresh`` lists the streams that delivered usable data within
their stale limit; for the skeleton that is a frame with the body (shoulders and torso, or
all but one completed from the body model), not merely a frame.

**States.** TRACKING: skeleton body and wrist fresh, commands per the gate of §4.1.
DEGRADED: skeleton body stale (O_D from the wrist plus the last body model, reason
NO_SKELETON) or wrist stale (O_D from the skeleton, reason NO_WRIST); commands 0.
NO_USER: lead released (last force reading detached, reason LEAD_RELEASED) or no body
for ``skeleton_lost`` seconds (reason NO_USER); commands 0 and O_D NaN.
"""

from __future__ import annotations

import bisect
import copy
import itertools
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import (
    ConfigurationError,
    FrameError,
    IntelligentLeadError,
    TimestampError,
)
from intelligent_lead.estimation.base_motion import BaseMotionConfig, BaseMotionEstimator
from intelligent_lead.estimation.ekf import UpdateReport
from intelligent_lead.estimation.lead_ekf import LeadEKF, LeadEKFConfig
from intelligent_lead.kinematics.encoder import counts_to_angles
from intelligent_lead.lead.link_angle_wrist import LinkAngleWrist, LinkAngleWristConfig
from intelligent_lead.lead.outputs import (
    ArmLengths,
    BodyCovariances,
    Handedness,
    OutputConfig,
    OutputValues,
    Trims,
    capture_trims,
    compute_outputs,
    elbow_angle,
    shoulder_wrist_from_elbow,
)
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    Frame,
    GateReason,
    ImuSample,
    InputMessage,
    Joint,
    LeadKind,
    LeadOutput,
    LinkImuSample,
    SkeletonFrame,
    Source,
    TrimPressed,
    UserState,
    WheelOdometry,
    check_time,
)

__all__ = [
    "LeadPipeline",
    "LeadPipelineConfig",
    "LeadPipelineStats",
    "WristEstimator",
]

FloatArray = NDArray[np.float64]

_BODY = (Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.TORSO)
_PRIORITY: dict[type, int] = {
    WheelOdometry: -1,  # the base's motion first: the IMU step at the same time uses it
    ImuSample: 0,
    LinkImuSample: 0,
    EncoderReading: 1,
    SkeletonFrame: 2,
    ForceReading: 3,
    TrimPressed: 4,
}
_SOURCE: dict[type, Source] = {
    WheelOdometry: Source.ODOMETRY,
    ImuSample: Source.IMU,
    LinkImuSample: Source.LINK_IMU,
    EncoderReading: Source.ENCODERS,
    SkeletonFrame: Source.SKELETON,
    ForceReading: Source.FORCE,
    TrimPressed: Source.TRIM,
}
_LeadMessage = (
    WheelOdometry
    | ImuSample
    | LinkImuSample
    | EncoderReading
    | SkeletonFrame
    | ForceReading
    | TrimPressed
)
_Key = tuple[float, float, float]
"""Canonical order of messages: (time, type priority, arrival number)."""
_START: _Key = (-math.inf, -math.inf, -math.inf)


class WristEstimator(Protocol):
    """What the pipeline needs of a wrist filter (:class:`LeadEKF` is the implementation)."""

    @property
    def initialized(self) -> bool:
        """True once the state exists."""

    @property
    def wrist_position(self) -> FloatArray:
        """Wrist p_H, (3,), m, lead_base."""

    @property
    def wrist_covariance(self) -> FloatArray:
        """Covariance of p_H, (3, 3), m²."""

    def predict_imu(self, sample: ImuSample) -> None:
        """Time update to ``sample.t``."""

    def update_joint_angles(self, t: float, joint_angles: FloatArray) -> UpdateReport:
        """Forward-kinematics wrist update (initialises the state on first use)."""

    def update_shoulder_range(
        self,
        t: float,
        shoulder: FloatArray,
        shoulder_cov: FloatArray,
        shoulder_wrist_distance: float,
        distance_std: float,
    ) -> UpdateReport:
        """Range constraint ‖p_H − p_S‖ = D_SH."""


@dataclass(frozen=True, slots=True)
class LeadPipelineConfig:
    """Parameters of :class:`LeadPipeline` (times in s, lengths in m).

    Attributes:
        arms: the user's arm lengths L_UA, L_LA.
        output: handedness, gate threshold, tolerances of the output algorithm.
        trims: initial trims; None → thesis defaults (4.6).
        ekf: configuration of the default wrist estimator (:class:`LeadEKF`); its chain
            and encoder spec also convert counts → angles.
        reorder_window: how long a message may be late and still be applied in order.
        checkpoint_interval: time between state copies kept for re-ordering.
        encoder_stale, imu_stale, force_stale: a stream older than this is not fresh.
        skeleton_stale: a body joint older than this is not fresh → DEGRADED (0.15 s: 4.5
            frames of the 30 Hz camera; the robot slows within 0.5 s of losing the user).
        skeleton_lost: no complete body for this long → NO_USER.
        wrist_coast: the wrist stays usable this long after the last accepted
            forward-kinematics update (IMU-only coasting).
        skeleton_std: 1-σ per axis of the skeleton's joints.
        shoulder_range_update: use the skeleton shoulder as a range update (thesis §3.3(b)).
        complete_missing_joint: when one of the shoulders and torso is not seen, move the
            last full body model rigidly with the two that are (instead of DEGRADED).
        range_std: 1-σ of D_SH predicted from the previous θ_E.
        kind: which lead: the serial link's encoders and handle IMU in the lead EKF
            (``ekf``), or the link-angle lead's AHRS units (``link_angle``).
        link_angle: the link-angle lead's estimator (:class:`LinkAngleWrist`).
        base_motion: the base's motion from :class:`WheelOdometry` (and a base gyro, an
            :class:`ImuSample` in ``base_link``) for the lead EKF
            (:meth:`LeadEKF.set_base_motion`); None ignores odometry (motion unknown).
        wheel_base: the drive's wheel track for that odometry, m.
        fk_update_period: an encoder reading closer than this (s) to the last accepted
            forward-kinematics update only refreshes the stream's freshness; the IMU carries
            the state in between (0: every reading updates, the encoders' 250 Hz). A robot
            commanding at 20 Hz loses nothing by updating about once per tick.
    """

    arms: ArmLengths = field(default_factory=ArmLengths)
    output: OutputConfig = field(default_factory=OutputConfig)
    trims: Trims | None = None
    ekf: LeadEKFConfig = field(default_factory=LeadEKFConfig)
    reorder_window: float = 0.05
    checkpoint_interval: float = 0.05
    encoder_stale: float = 0.05
    imu_stale: float = 0.1
    force_stale: float = 0.5
    skeleton_stale: float = 0.15
    skeleton_lost: float = 2.0
    wrist_coast: float = 0.5
    skeleton_std: float = 0.03
    shoulder_range_update: bool = True
    complete_missing_joint: bool = True
    range_std: float = 0.05
    kind: LeadKind = LeadKind.SERIAL_ENCODER
    link_angle: LinkAngleWristConfig = field(default_factory=LinkAngleWristConfig)
    base_motion: BaseMotionConfig | None = None
    wheel_base: float = 0.56
    fk_update_period: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "wheel_base",
            "encoder_stale",
            "imu_stale",
            "force_stale",
            "skeleton_stale",
            "skeleton_lost",
            "wrist_coast",
            "checkpoint_interval",
            "skeleton_std",
            "range_std",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be positive and finite, got {value!r}")
        for name in ("reorder_window", "fk_update_period"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"{name} must be ≥ 0 and finite, got {value!r}")
        if self.skeleton_lost < self.skeleton_stale:
            raise ConfigurationError("skeleton_lost must be at least skeleton_stale")


@dataclass(frozen=True, slots=True)
class LeadPipelineStats:
    """Counters and timings of a :class:`LeadPipeline` (messages applied in time order).

    Attributes:
        received: messages handed to :meth:`LeadPipeline.handle`, by source.
        processed: messages applied to the committed state, by source.
        ignored: messages of types the pipeline does not use (laser, GPS, ...).
        late_dropped: messages older than the reorder window, by source.
        rejected: messages refused while applied (wrong frame, size, filter error), by source.
        fk_rejected: forward-kinematics updates the estimator did not accept.
        range_accepted, range_rejected: shoulder-range updates.
        trims_applied, trims_rejected: trim presses used / refused (no valid pose).
        rollbacks: out-of-order arrivals that restored a checkpoint.
        reapplied: messages re-applied after a rollback.
        outputs: outputs produced.
        latency_mean, latency_max: output time minus newest input used, s.
        compute_mean, compute_max: wall time of one :meth:`LeadPipeline.output`, s.
    """

    received: dict[Source, int]
    processed: dict[Source, int]
    ignored: int
    late_dropped: dict[Source, int]
    rejected: dict[Source, int]
    fk_rejected: int
    range_accepted: int
    range_rejected: int
    trims_applied: int
    trims_rejected: int
    rollbacks: int
    reapplied: int
    outputs: int
    latency_mean: float
    latency_max: float
    compute_mean: float
    compute_max: float

    @property
    def total_late_dropped(self) -> int:
        """All late drops."""
        return sum(self.late_dropped.values())


class _Core:
    """Everything the messages change; cloned for speculative outputs."""

    def __init__(self, estimator: WristEstimator, trims: Trims) -> None:
        self.estimator = estimator
        self.trims = trims
        self.joints: dict[Joint, tuple[float, FloatArray]] = {}
        self.last_body: dict[Joint, FloatArray] | None = None
        self.last_body_t: float | None = None
        self.body_offsets: dict[Joint, FloatArray] | None = None
        self.attached: bool | None = None
        self.last_t: dict[Source, float] = {}
        self.last_fk_t: float | None = None
        self.theta_e_prev: float | None = None
        self.newest_t: float | None = None
        self.processed: Counter[Source] = Counter()
        self.rejected: Counter[Source] = Counter()
        self.fk_rejected = 0
        self.range_accepted = 0
        self.range_rejected = 0
        self.trims_applied = 0
        self.trims_rejected = 0
        self.base_motion: BaseMotionEstimator | None = None

    def clone(self, keep: dict[int, object]) -> _Core:
        # a checkpoint or a rollback makes one every 50 ms: copy.copy's reduce protocol and
        # Counter's constructor would cost as much as the filter's own copy
        other = _Core.__new__(_Core)
        other.__dict__.update(self.__dict__)
        other.estimator = copy.deepcopy(self.estimator, dict(keep))
        if self.base_motion is not None:
            other.base_motion = copy.deepcopy(self.base_motion, dict(keep))
        other.joints = dict(self.joints)
        other.last_t = dict(self.last_t)
        other.processed = _copy_counter(self.processed)
        other.rejected = _copy_counter(self.rejected)
        return other


def _copy_counter(counter: Counter[Source]) -> Counter[Source]:
    """``Counter(counter)`` without its generic mapping checks."""
    out: Counter[Source] = Counter()
    dict.update(out, counter)
    return out


@dataclass(frozen=True, slots=True)
class _Snapshot:
    """The pipeline's view at one time: state, values, fresh set."""

    state: UserState
    reason: GateReason
    values: OutputValues | None
    user_distance: float
    user_distance_std: float
    fresh: frozenset[Source]
    centroid: FloatArray | None = None
    """The point whose norm is O_D (4.9): the mean of the shoulders and torso, m."""


class LeadPipeline:
    """Sensor messages in any order → :class:`LeadOutput` at the caller's rate.

    Args:
        config: the parameters.
        estimator: the wrist filter; None builds ``LeadEKF(config.ekf)``, or
            ``LinkAngleWrist(config.link_angle)`` for the link-angle lead.
    """

    def __init__(
        self, config: LeadPipelineConfig | None = None, estimator: WristEstimator | None = None
    ) -> None:
        self._config = config if config is not None else LeadPipelineConfig()
        cfg = self._config
        est: WristEstimator
        if estimator is not None:
            est = estimator
        elif cfg.kind is LeadKind.LINK_ANGLE:
            est = LinkAngleWrist(cfg.link_angle)
        else:
            est = LeadEKF(cfg.ekf)
        trims = cfg.trims if cfg.trims is not None else Trims.default(cfg.arms)
        self._joint_cov = np.eye(3) * cfg.skeleton_std**2  # the skeleton's joint noise
        self._joint_cov.flags.writeable = False
        # the body's three covariances, checked once (each output adds the wrist's)
        self._body_cov = BodyCovariances(self._joint_cov, *(self._joint_cov,) * 3)
        self._core = _Core(est, trims)
        if cfg.base_motion is not None and isinstance(est, LeadEKF):
            self._core.base_motion = BaseMotionEstimator(cfg.base_motion)
        # objects a checkpoint copy may share instead of deep-copying (immutable config)
        self._keep: dict[int, object] = {id(cfg): cfg, id(cfg.ekf): cfg.ekf}
        # accepted messages in canonical order since the oldest checkpoint (keys alongside)
        self._log: list[_LeadMessage] = []
        self._keys: list[_Key] = []
        # (key of the last message applied, copy of the core at that point), oldest first
        self._checkpoints: list[tuple[_Key, _Core]] = [(_START, self._core.clone(self._keep))]
        self._applied_key: _Key = _START
        self._high_key: _Key = _START
        self._seq = itertools.count()
        self._rollbacks = 0
        self._reapplied = 0
        # how far before the applied ones a message has arrived (s; None: none has)
        self._late_lag: float | None = None
        self._newest: float | None = None
        self._received: Counter[Source] = Counter()
        self._late: Counter[Source] = Counter()
        self._ignored = 0
        self._outputs = 0
        self._latency_sum = 0.0
        self._latency_max = 0.0
        self._compute_sum = 0.0
        self._compute_max = 0.0
        self._last_output_t: float | None = None
        self._user_centroid: FloatArray | None = None
        arm = Joint.RIGHT_SHOULDER
        if cfg.output.handedness is Handedness.LEFT:
            arm = Joint.LEFT_SHOULDER
        self._arm_joint = arm
        self._angle_table: FloatArray | None = None
        self._fk_period = cfg.fk_update_period
        self._stale = (
            (Source.ENCODERS, cfg.encoder_stale),
            (Source.IMU, cfg.imu_stale),
            (Source.LINK_IMU, cfg.imu_stale),
            (Source.SKELETON, cfg.skeleton_stale),
            (Source.FORCE, cfg.force_stale),
        )
        """(stream, stale limit) of the streams ``LeadOutput.fresh`` can list, s."""

    @property
    def config(self) -> LeadPipelineConfig:
        """The configuration."""
        return self._config

    @property
    def estimator(self) -> WristEstimator:
        """The live wrist estimator (for its own counters)."""
        return self._core.estimator

    @property
    def trims(self) -> Trims:
        """The trims after the messages applied so far."""
        return self._core.trims

    @property
    def user_centroid(self) -> FloatArray | None:
        """At the last output, the point whose norm is O_D (4.9): the mean of the
        shoulders and torso in ``lead_base`` (x right, y forward, z up), m, (3,); None
        without a user (the user's direction from the lead base)."""
        return self._user_centroid

    @property
    def watermark(self) -> float | None:
        """Messages older than this are late drops: newest time seen − reorder window, s."""
        return None if self._newest is None else self._newest - self._config.reorder_window

    @property
    def stats(self) -> LeadPipelineStats:
        """Counters and timings so far."""
        core = self._core
        n = max(self._outputs, 1)
        return LeadPipelineStats(
            received=dict(self._received),
            processed=dict(core.processed),
            ignored=self._ignored,
            late_dropped=dict(self._late),
            rejected=dict(core.rejected),
            fk_rejected=core.fk_rejected,
            range_accepted=core.range_accepted,
            range_rejected=core.range_rejected,
            trims_applied=core.trims_applied,
            trims_rejected=core.trims_rejected,
            rollbacks=self._rollbacks,
            reapplied=self._reapplied,
            outputs=self._outputs,
            latency_mean=self._latency_sum / n,
            latency_max=self._latency_max,
            compute_mean=self._compute_sum / n,
            compute_max=self._compute_max,
        )

    # ------------------------------------------------------------------ input
    def handle(self, msg: InputMessage) -> None:
        """Take one message (any type, any order); never raises for a message's content.

        Messages of unused types are counted as ignored; messages older than the watermark
        are counted as late drops.
        """
        kind = type(msg)
        if kind not in _PRIORITY or (kind is WheelOdometry and self._core.base_motion is None):
            self._ignored += 1
            return
        lead_msg: _LeadMessage = msg  # type: ignore[assignment]
        source = _SOURCE[kind]
        self._received[source] += 1
        mark = self.watermark
        if mark is not None and lead_msg.t < mark:
            self._late[source] += 1
            return
        key: _Key = (lead_msg.t, _PRIORITY[kind], next(self._seq))
        if not self._keys or key > self._keys[-1]:
            self._keys.append(key)
            self._log.append(lead_msg)
        else:
            pos = bisect.bisect_left(self._keys, key)
            self._keys.insert(pos, key)
            self._log.insert(pos, lead_msg)
        if key <= self._applied_key:
            self._rollback(key)
        if self._newest is None or lead_msg.t > self._newest:
            self._newest = lead_msg.t
        mark = self.watermark
        assert mark is not None
        # what is older than the watermark can no longer change: apply it and forget (once
        # an output applied past the watermark, nothing after the applied ones is older)
        if self._applied_key[0] < mark:
            self._advance((mark, -math.inf, -math.inf))
        while len(self._checkpoints) > 1 and self._checkpoints[1][0][0] < mark:
            self._checkpoints.pop(0)
        drop = bisect.bisect_right(self._keys, self._checkpoints[0][0])
        if drop:
            del self._keys[:drop]
            del self._log[:drop]

    def _rollback(self, key: _Key) -> None:
        """A message before the applied ones: go back to the newest checkpoint before it."""
        self._rollbacks += 1
        lag = self._applied_key[0] - key[0]
        self._late_lag = lag if self._late_lag is None else max(self._late_lag, lag)
        k = max(bisect.bisect_left([c[0] for c in self._checkpoints], key) - 1, 0)
        ckey, core = self._checkpoints[k]
        if k > 0:
            # the checkpoint itself becomes the live state, no copy: an arrival later
            # still falls back to the one before it (the oldest stays: the log starts there)
            del self._checkpoints[k:]
            self._core = core
        else:
            del self._checkpoints[k + 1 :]  # taken without this message: no longer valid
            self._core = core.clone(self._keep)
        self._applied_key = ckey

    def _advance(self, limit: _Key) -> None:
        """Apply the logged messages after the applied ones with key < ``limit``."""
        start = bisect.bisect_right(self._keys, self._applied_key)
        stop = bisect.bisect_left(self._keys, limit)
        interval = self._config.checkpoint_interval
        for pos in range(start, stop):
            self._apply(self._core, self._log[pos])
            self._applied_key = self._keys[pos]
            if self._applied_key <= self._high_key:
                self._reapplied += 1
            else:
                self._high_key = self._applied_key
            if self._applied_key[0] - self._checkpoints[-1][0][0] >= interval:
                self._checkpoints.append((self._applied_key, self._core.clone(self._keep)))

    def _checkpoint_before_late(self, limit: _Key) -> None:
        """Before an output applies up to ``limit``: once messages have arrived late (a
        sensor stamping before it delivers), apply up to the span within ``_late_lag`` of
        the newest message to be applied and checkpoint there, so that the next late
        arrival re-applies that span, not the whole interval since the last checkpoint."""
        lag = self._late_lag
        if lag is None:
            return
        start = bisect.bisect_right(self._keys, self._applied_key)
        stop = bisect.bisect_left(self._keys, limit)
        if stop <= start:
            return
        self._advance((self._keys[stop - 1][0] - lag, -math.inf, -math.inf))
        if self._applied_key > self._checkpoints[-1][0]:
            self._checkpoints.append((self._applied_key, self._core.clone(self._keep)))

    def _apply(self, core: _Core, msg: _LeadMessage) -> None:
        source = _SOURCE[type(msg)]
        try:
            if isinstance(msg, ImuSample):
                if msg.frame is Frame.BASE and core.base_motion is not None:
                    core.base_motion.add_gyro(msg.t, msg.angular_velocity)  # the base gyro
                else:
                    if msg.frame is not Frame.LEAD_SENSOR:
                        raise FrameError(f"IMU sample in {msg.frame}, expected lead_sensor")
                    self._set_base_motion(core, msg.t)
                    core.estimator.predict_imu(msg)
            elif isinstance(msg, WheelOdometry):
                if msg.frame is not Frame.BASE or core.base_motion is None:
                    raise FrameError(f"odometry in {msg.frame}, expected base_link")
                core.base_motion.add_wheels(msg.t, msg.left, msg.right, self._config.wheel_base)
            elif isinstance(msg, LinkImuSample):
                if not isinstance(core.estimator, LinkAngleWrist):
                    raise FrameError("link IMU sample, but the lead is not the link-angle lead")
                if core.estimator.update_link_imu(msg):
                    core.last_fk_t = msg.t  # the hand from (2.16) is current
            elif isinstance(msg, EncoderReading):
                if msg.frame is not Frame.LEAD_BASE:
                    raise FrameError(f"encoder reading in {msg.frame}, expected lead_base")
                last_fk = core.last_fk_t
                if last_fk is None or not 0.0 <= msg.t - last_fk < self._fk_period:
                    angles = self._angles_of(msg.counts)
                    report = core.estimator.update_joint_angles(msg.t, angles)
                    if report.accepted:
                        core.last_fk_t = msg.t
                    else:
                        core.fk_rejected += 1
            elif isinstance(msg, SkeletonFrame):
                self._apply_skeleton(core, msg)
            elif isinstance(msg, ForceReading):
                core.attached = msg.attached
                if isinstance(core.estimator, LeadEKF):
                    # thesis §3.4: the force index says whether the lead's base is attached;
                    # while it is not, the FK update is dropped
                    core.estimator.update_attachment(msg.t, msg.force)
            else:
                self._apply_trim(core, msg.t)
        except IntelligentLeadError:
            core.rejected[source] += 1
            return
        core.processed[source] += 1
        core.last_t[source] = msg.t
        if core.newest_t is None or msg.t > core.newest_t:
            core.newest_t = msg.t

    @staticmethod
    def _set_base_motion(core: _Core, t: float) -> None:
        """Give the lead EKF the base's motion from odometry (unknown until it arrives)."""
        bm = core.base_motion
        if bm is not None and bm.ready and isinstance(core.estimator, LeadEKF):
            core.estimator.set_base_motion(bm.motion(t))

    def _angles_of(self, counts: NDArray[np.int64]) -> FloatArray:
        """:func:`counts_to_angles` through a table of one revolution (same values)."""
        c = np.asarray(counts)
        if c.dtype != np.int64:
            return counts_to_angles(c, self._config.ekf.encoder)
        table = self._angle_table
        if table is None:
            spec = self._config.ekf.encoder
            table = counts_to_angles(np.arange(spec.counts_per_rev, dtype=np.int64), spec)
            self._angle_table = table
        out: FloatArray = table[np.mod(c, table.size)]
        return out

    def _wrist_ok(self, core: _Core, t: float) -> bool:
        return (
            core.estimator.initialized
            and core.last_fk_t is not None
            and t - core.last_fk_t <= self._config.wrist_coast
        )

    def _fresh_body(self, core: _Core, t: float) -> dict[Joint, FloatArray] | None:
        out: dict[Joint, FloatArray] = {}
        missing: list[Joint] = []
        for joint in _BODY:
            seen = core.joints.get(joint)
            if seen is None or t - seen[0] > self._config.skeleton_stale:
                missing.append(joint)
            else:
                out[joint] = seen[1]
        if not missing:
            return out
        last = core.last_body
        if len(missing) > 1 or last is None or not self._config.complete_missing_joint:
            return None
        # One body joint out of the camera's view (a shoulder at the edge in a turn): move
        # the last full body model rigidly with the two joints still seen.
        shift = sum((out[j] - last[j] for j in out), np.zeros(3)) / len(out)
        out[missing[0]] = last[missing[0]] + shift
        return out

    def _apply_skeleton(self, core: _Core, msg: SkeletonFrame) -> None:
        if msg.frame is not Frame.LEAD_BASE:
            raise FrameError(f"skeleton in {msg.frame}, expected lead_base")
        cfg = self._config
        for joint in _BODY:
            pos = msg.get(joint)
            if pos is not None:
                core.joints[joint] = (msg.t, pos)
        body = self._fresh_body(core, msg.t)
        wrist_ok = self._wrist_ok(core, msg.t)
        if body is not None:
            core.last_body = body
            core.last_body_t = msg.t
            if wrist_ok:
                wrist = core.estimator.wrist_position
                core.body_offsets = {j: p - wrist for j, p in body.items()}
        shoulder = msg.get(self._arm_joint)
        if shoulder is None or not wrist_ok:
            return
        if cfg.shoulder_range_update and core.theta_e_prev is not None:
            predicted = shoulder_wrist_from_elbow(core.theta_e_prev, cfg.arms)  # (4.2)
            report = core.estimator.update_shoulder_range(
                msg.t, shoulder, self._joint_cov, predicted, cfg.range_std
            )
            if report.accepted:
                core.range_accepted += 1
            else:
                core.range_rejected += 1
        # re-estimate θ_E from this shoulder and the fused wrist (thesis §3.3(b))
        distance = float(np.linalg.norm(core.estimator.wrist_position - shoulder))  # (4.1)
        core.theta_e_prev = elbow_angle(distance, cfg.arms)[0]  # (4.2)

    def _apply_trim(self, core: _Core, t: float) -> None:
        snap = self._snapshot(core, t)
        if snap.state is UserState.TRACKING and snap.values is not None and snap.values.valid:
            core.trims = capture_trims(snap.values)
            core.trims_applied += 1
        else:
            core.trims_rejected += 1

    # ----------------------------------------------------------------- output
    def _snapshot(self, core: _Core, t: float) -> _Snapshot:
        cfg = self._config
        # The skeleton counts as fresh only with a recent body: frames that arrive empty
        # (the user out of view) or without the body joints are not fresh data.
        last_t = core.last_t
        fresh_set: set[Source] = set()
        for source, limit in self._stale:
            seen = core.last_body_t if source is Source.SKELETON else last_t.get(source)
            if seen is not None and t - seen <= limit:
                fresh_set.add(source)
        fresh = frozenset(fresh_set)
        nan = math.nan
        if core.attached is False:
            return _Snapshot(UserState.NO_USER, GateReason.LEAD_RELEASED, None, nan, nan, fresh)
        if core.last_body is None or (
            core.last_body_t is not None and t - core.last_body_t > cfg.skeleton_lost
        ):
            return _Snapshot(UserState.NO_USER, GateReason.NO_USER, None, nan, nan, fresh)
        body = self._fresh_body(core, t)
        wrist_ok = self._wrist_ok(core, t)
        body_var = cfg.skeleton_std**2
        if body is not None and wrist_ok:
            wrist = core.estimator.wrist_position
            cov: BodyCovariances | None
            try:
                cov = BodyCovariances._with_body(core.estimator.wrist_covariance, self._body_cov)
            except IntelligentLeadError:
                cov = None  # a filter covariance that is not PSD: report σ as NaN, go on
            values = compute_outputs(
                wrist,
                body[Joint.LEFT_SHOULDER],
                body[Joint.RIGHT_SHOULDER],
                body[Joint.TORSO],
                cfg.arms,
                core.trims,
                cfg.output,
                cov,
            )
            centre = (
                body[Joint.LEFT_SHOULDER] + body[Joint.RIGHT_SHOULDER] + body[Joint.TORSO]
            ) / 3
            return _Snapshot(
                UserState.TRACKING,
                values.reason,
                values,
                values.user_distance,
                values.user_distance_std,
                fresh,
                centre,
            )
        if body is not None:
            points, reason, var = body, GateReason.NO_WRIST, body_var
        elif wrist_ok and core.body_offsets is not None:
            wrist = core.estimator.wrist_position
            points = {j: wrist + off for j, off in core.body_offsets.items()}
            wrist_var = float(np.trace(core.estimator.wrist_covariance)) / 3.0
            reason, var = GateReason.NO_SKELETON, body_var + wrist_var
        else:
            points, reason, var = core.last_body, GateReason.NO_SKELETON, body_var
        s = points[Joint.LEFT_SHOULDER] + points[Joint.RIGHT_SHOULDER] + points[Joint.TORSO]
        distance = float(np.linalg.norm(s)) / 3.0  # (4.9)
        # each body point adds var per axis along ŝ/3: σ² = 3 · var / 9
        std = math.sqrt(var / 3.0)
        return _Snapshot(UserState.DEGRADED, reason, None, distance, std, fresh, s / 3.0)

    def output(self, t: float) -> LeadOutput:
        """The lead's outputs at time ``t``, from every message up to ``t`` that has arrived.

        Args:
            t: output time, s; non-decreasing from call to call.

        Raises:
            TimestampError: ``t`` is earlier than the previous output's time.
        """
        start = time.perf_counter()
        t = check_time(t)
        if self._last_output_t is not None and t < self._last_output_t:
            raise TimestampError(f"output time {t} is before the previous {self._last_output_t}")
        self._last_output_t = t
        core = self._core
        if self._applied_key[0] > t:
            # applied past t already (t lags the data): replay from a checkpoint up to t
            keys = [c[0] for c in self._checkpoints]
            k = max(bisect.bisect_right(keys, (t, math.inf, math.inf)) - 1, 0)
            ckey, base = self._checkpoints[k]
            core = base.clone(self._keep)
            start = bisect.bisect_right(self._keys, ckey)
            stop = bisect.bisect_right(self._keys, (t, math.inf, math.inf))
            for pos in range(start, stop):
                self._apply(core, self._log[pos])
        else:
            self._checkpoint_before_late((t, math.inf, math.inf))
            self._advance((t, math.inf, math.inf))
            core = self._core
        snap = self._snapshot(core, t)
        self._user_centroid = snap.centroid
        latency = 0.0 if core.newest_t is None else max(t - core.newest_t, 0.0)
        values = snap.values
        gate_open = values is not None and values.gate_open and snap.state is UserState.TRACKING
        out = LeadOutput(
            t=t,
            user_distance=snap.user_distance,
            speed_command=values.speed_command if values is not None and gate_open else 0.0,
            turn_command=values.turn_command if values is not None and gate_open else 0.0,
            gate_open=gate_open,
            reason=snap.reason,
            state=snap.state,
            theta_v=values.theta_v if values is not None else math.nan,
            theta_h=values.theta_h if values is not None else math.nan,
            theta_e=values.theta_e if values is not None else math.nan,
            shoulder_wrist=values.shoulder_wrist if values is not None else math.nan,
            user_distance_std=snap.user_distance_std,
            speed_command_std=values.speed_command_std if values is not None else 0.0,
            turn_command_std=values.turn_command_std if values is not None else 0.0,
            fresh=snap.fresh,
            latency=latency,
        )
        self._outputs += 1
        self._latency_sum += latency
        self._latency_max = max(self._latency_max, latency)
        elapsed = time.perf_counter() - start
        self._compute_sum += elapsed
        self._compute_max = max(self._compute_max, elapsed)
        return out
