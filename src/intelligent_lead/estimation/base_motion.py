"""The robot base's motion for the lead EKF, from wheel odometry and a base gyro.

The lead EKF's frame N is the lead base on a flat floor: it moves with the robot. A
differential-drive robot's axle point has forward speed ``v`` and yaw rate ``ω``
(odometry; a base gyro measures ``ω`` better). In N's axes (x right, y forward, z up):
``Ω = [0, 0, ω]``, the axle's acceleration ``a_A = [−ω v, v̇, 0]`` (the centripetal
``Ω × v`` points left, −x, when turning left) and N's origin, ``r_o`` from the axle,
accelerates by ``a_0 = a_A + Ω̇ × r_o + Ω × (Ω × r_o)`` (rigid body). ``v̇`` and ``ω̇`` are the
least-squares slopes of the readings over the last ``window`` seconds (differentiating
single noisy readings would inject their noise into the filter).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.estimation.lead_model import BaseMotion

__all__ = ["BaseMotionConfig", "BaseMotionEstimator"]

FloatArray = NDArray[np.float64]
_SUM = np.add.reduce


@dataclass(frozen=True, slots=True)
class BaseMotionConfig:
    """Parameters of :class:`BaseMotionEstimator`.

    Attributes:
        lead_base_offset: N's origin from the axle point in N's axes, m.
        window: slope window for ``v̇`` and ``ω̇``, s.
        gyro_timeout: a base-gyro rate older than this (s) is ignored for the odometry's.
    """

    lead_base_offset: tuple[float, float, float] = (0.0, -0.35, 0.3)
    window: float = 0.2
    gyro_timeout: float = 0.1

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in self.lead_base_offset):
            raise ConfigurationError("lead_base_offset must be finite")
        if not (self.window > 0 and self.gyro_timeout > 0):
            raise ConfigurationError("window and gyro_timeout must be positive")


class _Slope:
    """Latest value and least-squares slope of a scalar stream over a time window."""

    def __init__(self, window: float) -> None:
        self._window = window
        # times and values apart: a slope then converts two flat sequences of floats
        self._t: deque[float] = deque()
        self._v: deque[float] = deque()

    def __deepcopy__(self, memo: dict[int, object]) -> _Slope:
        # the readings are floats (immutable): new deques of the same floats
        other = _Slope.__new__(_Slope)
        other._window = self._window
        other._t = deque(self._t)
        other._v = deque(self._v)
        memo[id(self)] = other
        return other

    def add(self, t: float, value: float) -> None:
        times = self._t
        if times and t < times[-1]:
            raise TimestampError(f"base motion reading went back in time: {t}")
        times.append(t)
        self._v.append(value)
        while times[0] < t - self._window:
            times.popleft()
            self._v.popleft()

    @property
    def empty(self) -> bool:
        return not self._t

    @property
    def last(self) -> tuple[float, float]:
        return self._t[-1], self._v[-1]

    def slope(self) -> float:
        n = len(self._t)
        if n < 3:
            return 0.0
        times, values = np.array(self._t), np.array(self._v)
        # np.add.reduce(a) / n is ndarray.mean's arithmetic without its Python wrapper
        t = times - _SUM(times) / n
        den = float(t @ t)
        return 0.0 if den <= 0 else float(t @ (values - _SUM(values) / n)) / den


class BaseMotionEstimator:
    """:class:`BaseMotion` of the lead EKF's frame from odometry and a base gyro."""

    def __init__(self, config: BaseMotionConfig | None = None) -> None:
        self._cfg = config if config is not None else BaseMotionConfig()
        self._offset = np.array(self._cfg.lead_base_offset, dtype=np.float64)
        self._offset.setflags(write=False)  # shared by copies
        self._speed = _Slope(self._cfg.window)
        self._odo_rate = _Slope(self._cfg.window)
        self._gyro = _Slope(self._cfg.window)
        self._readings = 0  # counts the readings: motion() depends on nothing else but t
        self._cached: tuple[tuple[int, bool], BaseMotion] | None = None

    def __deepcopy__(self, memo: dict[int, object]) -> BaseMotionEstimator:
        """A copy sharing the immutable parts (the configuration, the offset).

        The lead pipeline checkpoints the estimator with the filter many times a second;
        a generic ``deepcopy`` would walk the configuration and every reading's tuple.
        """
        other = BaseMotionEstimator.__new__(BaseMotionEstimator)
        other._cfg = self._cfg
        other._offset = self._offset
        # the streams are this estimator's own: copied directly, not through deepcopy
        other._speed = self._speed.__deepcopy__(memo)
        other._odo_rate = self._odo_rate.__deepcopy__(memo)
        other._gyro = self._gyro.__deepcopy__(memo)
        other._readings = self._readings
        other._cached = self._cached  # (key, BaseMotion): immutable
        memo[id(self)] = other
        return other

    @staticmethod
    def _check(t: float, *values: float) -> None:
        if not all(math.isfinite(float(v)) for v in (t, *values)):
            raise InvalidInputError("base motion readings must be finite")

    def add_odometry(self, t: float, speed: float, yaw_rate: float) -> None:
        """Axle forward speed (m/s) and yaw rate (rad/s) of the wheel odometry at ``t``."""
        self._check(t, speed, yaw_rate)
        self._readings += 1
        self._speed.add(float(t), float(speed))
        self._odo_rate.add(float(t), float(yaw_rate))

    def add_wheels(self, t: float, left: float, right: float, track: float) -> None:
        """Wheel rim speeds (m/s) of a differential drive with wheel ``track`` (m)."""
        if not (math.isfinite(track) and track > 0):
            raise InvalidInputError("track must be positive")
        self.add_odometry(t, 0.5 * (left + right), (right - left) / track)

    def add_gyro(self, t: float, yaw_rate: ArrayLike) -> None:
        """Base gyro: yaw rate (rad/s), or a (3,) rate in N's axes (its z is used)."""
        w = np.asarray(yaw_rate, dtype=np.float64).reshape(-1)
        z = float(w[-1]) if w.size in (1, 3) else math.nan
        self._check(t, z)
        self._readings += 1
        self._gyro.add(float(t), z)

    @property
    def ready(self) -> bool:
        """True once an odometry or gyro reading has arrived."""
        return not (self._speed.empty and self._gyro.empty)

    def motion(self, t: float) -> BaseMotion:
        """The frame's motion at ``t`` (still before any reading).

        It depends on ``t`` only through the gyro's timeout: between readings the same
        value is returned (the IMU asks at twice the odometry's rate).
        """
        if self._speed.empty and self._gyro.empty:
            return BaseMotion.still()
        use_gyro = not self._gyro.empty and float(t) - self._gyro.last[0] <= self._cfg.gyro_timeout
        key = (self._readings, use_gyro)
        if self._cached is not None and self._cached[0] == key:
            return self._cached[1]
        rate_src = self._gyro if use_gyro else self._odo_rate
        w = rate_src.last[1] if not rate_src.empty else 0.0
        wdot = rate_src.slope() if not rate_src.empty else 0.0
        v = self._speed.last[1] if not self._speed.empty else 0.0
        vdot = self._speed.slope() if not self._speed.empty else 0.0
        r0, r1, _ = self._offset.tolist()
        # rigid body: a_0 = a_A + Ω̇ × r_o + Ω × (Ω × r_o), with Ω = [0, 0, ω], a_A = [−ω v, v̇, 0]
        a0x = -w * v + (-wdot * r1 - w * w * r0)
        a0y = vdot + (wdot * r0 - w * w * r1)
        omega = np.array([0.0, 0.0, w])
        omega_dot = np.array([0.0, 0.0, wdot])
        a0 = np.array([a0x, a0y, 0.0])
        if math.isfinite(w + wdot + a0x + a0y):  # a finite sum: all four finite
            motion = BaseMotion._of_finite(omega, omega_dot, a0)
        else:
            motion = BaseMotion(omega, omega_dot, a0)  # raises InvalidInputError
        self._cached = (key, motion)
        return motion
