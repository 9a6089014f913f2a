"""Robot pose tracking from wheel odometry and ceiling-landmark fixes.

A three-state EKF on ``(x, y, yaw)`` in the world frame: wheel odometry drives the time
update (unicycle model), landmark fixes (StarGazer-like) the measurement update. The
localiser is known to jump at landmark hand-overs and to return outright wrong fixes (the
thesis's event "E1", §4.3): a chi-square gate rejects those, and every rejection is
counted. If the fixes keep disagreeing with the belief (the belief is what is wrong, e.g.
after a wheel slip) the tracker re-initialises from a run of mutually consistent fixes.

The pose's age is reported so that the controller can stop on a stale pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.estimation.ekf import (
    Gate,
    GaussianState,
    UpdateReason,
    UpdateReport,
    predict,
    update,
)
from intelligent_lead.geometry.rotations import wrap_angle
from intelligent_lead.messages import Frame, LandmarkFix, Pose2D, WheelOdometry

__all__ = ["LocalisationConfig", "LocalisationStats", "PoseTracker"]

_TWO_PI = 2.0 * math.pi
_Q_FLOOR = np.eye(3) * 1e-12
"""Added to the odometry's process noise (keeps P positive definite when stopped)."""


def _wrap(angle: float) -> float:
    """:func:`~intelligent_lead.geometry.rotations.wrap_angle` of one float, in Python
    floats: its ``π − mod(π − a, 2π)`` with Python's ``%``, numpy's ``mod`` (same bits)."""
    if not math.isfinite(angle):
        return float(wrap_angle(angle))  # raises InvalidInputError as before
    return math.pi - (math.pi - angle) % _TWO_PI


@dataclass(frozen=True, slots=True)
class LocalisationConfig:
    """Noise and gating of the pose tracker.

    Attributes:
        wheel_base: distance between the wheels' contact points, m.
        wheel_speed_noise: 1-σ of a measured wheel rim speed, m/s (includes slip).
        landmark_position_std: 1-σ of a fix's position, m.
        landmark_yaw_std: 1-σ of a fix's heading, rad.
        gate_probability: chi-square gate on fixes (3-DOF).
        reinit_after: consecutive rejected but mutually consistent fixes that reset the belief.
        reinit_tolerance: position agreement between those fixes, m.
        max_odometry_gap: longer gaps between odometry samples are not integrated (s).
    """

    wheel_base: float = 0.5
    wheel_speed_noise: float = 0.02
    landmark_position_std: float = 0.02
    landmark_yaw_std: float = math.radians(1.0)
    gate_probability: float = 0.999
    reinit_after: int = 8
    reinit_tolerance: float = 0.1
    max_odometry_gap: float = 0.5

    def __post_init__(self) -> None:
        for name in (
            "wheel_base",
            "wheel_speed_noise",
            "landmark_position_std",
            "landmark_yaw_std",
        ):
            if not getattr(self, name) > 0:
                raise ConfigurationError(f"{name} must be positive")


@dataclass(slots=True)
class LocalisationStats:
    """Counters of the pose tracker."""

    odometry: int = 0
    fixes_accepted: int = 0
    fixes_rejected: int = 0
    reinitialisations: int = 0
    odometry_gaps: int = 0
    rejected_times: list[float] = field(default_factory=list)


class PoseTracker:
    """EKF pose tracker; feed :class:`WheelOdometry` and :class:`LandmarkFix` in time order."""

    def __init__(self, config: LocalisationConfig | None = None) -> None:
        self.config = config or LocalisationConfig()
        self._state: GaussianState | None = None
        self._t: float | None = None
        self._last_fix_t = -math.inf
        self._last_odom: WheelOdometry | None = None
        self._rejected_run: list[LandmarkFix] = []
        self.stats = LocalisationStats()

    @property
    def initialized(self) -> bool:
        """True once a landmark fix has been accepted."""
        return self._state is not None

    @property
    def last_fix_time(self) -> float:
        """Time of the last accepted landmark fix (−inf before the first)."""
        return self._last_fix_t

    def pose(self, t: float) -> Pose2D | None:
        """Current pose estimate stamped ``t`` (None before the first fix)."""
        if self._state is None:
            return None
        x, y, yaw = self._state.x
        return Pose2D(t=t, x=float(x), y=float(y), yaw=float(yaw), frame=Frame.WORLD)

    def covariance(self) -> np.ndarray:
        """3×3 covariance of (x, y, yaw), or NaNs before the first fix."""
        if self._state is None:
            return np.full((3, 3), np.nan)
        return np.array(self._state.P)

    def handle_odometry(self, odom: WheelOdometry) -> None:
        """Time update with the unicycle model driven by measured wheel speeds."""
        self.stats.odometry += 1
        prev, self._last_odom = self._last_odom, odom
        if self._state is None or prev is None or self._t is None:
            self._t = odom.t
            return
        dt = odom.t - self._t
        if dt <= 0:
            return
        self._t = odom.t
        if odom.t - prev.t > self.config.max_odometry_gap:
            self.stats.odometry_gaps += 1
            return
        # Mid-point speeds of the interval (wheel speeds are sampled, not integrated).
        v_l = 0.5 * (prev.left + odom.left)
        v_r = 0.5 * (prev.right + odom.right)
        b = self.config.wheel_base
        v, w = 0.5 * (v_l + v_r), (v_r - v_l) / b
        x, y, yaw = self._state.x.tolist()
        mid = yaw + 0.5 * w * dt
        new = np.array(
            [x + v * dt * math.cos(mid), y + v * dt * math.sin(mid), _wrap(yaw + w * dt)]
        )
        Phi = np.array(
            [
                [1.0, 0.0, -v * dt * math.sin(mid)],
                [0.0, 1.0, v * dt * math.cos(mid)],
                [0.0, 0.0, 1.0],
            ]
        )
        # Wheel-speed noise mapped to (v, w), then to the pose increment.
        s2 = self.config.wheel_speed_noise**2
        Q_vw = np.array([[0.5 * s2, 0.0], [0.0, 2.0 * s2 / b**2]])
        G = np.array([[dt * math.cos(mid), 0.0], [dt * math.sin(mid), 0.0], [0.0, dt]])
        Q = G @ Q_vw @ G.T + _Q_FLOOR
        self._state = predict(self._state, new, Phi, Q)

    def handle_fix(self, fix: LandmarkFix) -> UpdateReport | None:
        """Measurement update with a landmark fix; gated, counted. None when it initialised."""
        cfg = self.config
        z = np.array([fix.x, fix.y, fix.yaw])
        R = np.diag(
            [cfg.landmark_position_std**2, cfg.landmark_position_std**2, cfg.landmark_yaw_std**2]
        )
        if self._state is None:
            self._reset(z, R, fix.t)
            return None
        H = np.eye(3)
        new, report = update(
            self._state,
            z,
            self._state.x,
            H,
            R,
            gate=Gate(cfg.gate_probability),
            wrap=(2,),
            name="landmark",
        )
        if report.accepted:
            x, y, yaw = new.x.tolist()
            self._state = GaussianState(np.array([x, y, _wrap(yaw)]), new.P)
            self._last_fix_t = fix.t
            self.stats.fixes_accepted += 1
            self._rejected_run.clear()
            return report
        self.stats.fixes_rejected += 1
        self.stats.rejected_times.append(fix.t)
        self._rejected_run.append(fix)
        if self._consistent_run():
            self.stats.reinitialisations += 1
            self._reset(z, R, fix.t)
            return UpdateReport(
                True,
                report.innovation,
                report.innovation_cov,
                report.mahalanobis2,
                UpdateReason.ACCEPTED,
                "landmark_reinit",
            )
        return report

    def _consistent_run(self) -> bool:
        run = self._rejected_run
        if len(run) < self.config.reinit_after:
            return False
        tail = run[-self.config.reinit_after :]
        xs = np.array([[f.x, f.y] for f in tail])
        return bool(np.all(np.linalg.norm(xs - xs[-1], axis=1) < self.config.reinit_tolerance))

    def _reset(self, z: np.ndarray, R: np.ndarray, t: float) -> None:
        self._state = GaussianState(z, R)
        self._t = t if self._t is None else max(self._t, t)
        self._last_fix_t = t
        self._rejected_run.clear()
        self.stats.fixes_accepted += 1
