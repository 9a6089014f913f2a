"""Xsens MTi-like handle IMU (thesis §1, §3.3).

The IMU sits at the lead's sensor frame S (the handle, last frame of thesis Table 2.4) and
samples at 100 Hz. From the handle's true pose trajectory in ``world`` (z up, gravity
``g_w = [0, 0, −9.80665]`` m/s²) it reports

* specific force ``f_S = C_w^S (a_w − g_w)`` (so a handle at rest reads ``C_w^S [0, 0, +g]``,
  the sign of thesis (2.12) with z up), and
* body angular velocity ``ω_S`` (rad/s),

plus white noise, a turn-on bias and a bias random walk (the bias drift that breaks an
AHRS without bias estimation), and per-axis saturation. Optional real-world effects, off
by default so that existing experiments keep their numbers: **vibration** of the drive
train reaching the handle (a sinusoid of ``vibration_frequency_hz`` on the accelerometer
and gyro, random phase per axis), and **magnetic disturbance near the robot's motors**
(an extra field ``magnetic_disturbance_world`` present for the last
``magnetic_disturbance_duration`` seconds of every ``magnetic_disturbance_period``, as when
the handle passes close to the drive motors).

Default noise values are those of the Xsens MTi (legacy series, the thesis's unit), from
*MTi and MTx User Manual and Technical Documentation* (Xsens, doc. MT0100P, rev. N):
full scales ±300 °/s (the MTi default) and ±50 m/s² (5 g, default), §4.4 amendment table
(checked); rate-of-turn noise density 0.05 °/s/√Hz, acceleration noise density
0.002 m/s²/√Hz and magnetometer noise 0.5 mGauss from the manual's table 1 (standard
configuration, values as quoted in the task brief, not re-read here). The bias terms
(turn-on bias 0.2 °/s and 0.01 m/s² 1σ, random walks 0.002 °/s/√s and 0.0005 m/s²/√s)
are assumed, of the order of the manual's in-run bias stability figures. A white-noise
density N at sample rate f_s becomes a per-sample 1σ of ``N · √f_s``; a random walk K
becomes a step of ``K · √Δt``.

The true rates come either analytically (:class:`ImuTruth`) or by finite differences of
consecutive poses (:class:`PoseDifferentiator`): central second differences of position
and the mean of the two neighbouring rotation increments, both centred on the *middle*
pose, so each pose pushed yields the truth of the previous one (one-sample latency, the
sample stamped with its true time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import Frame, ImuSample, check_time, check_vector

__all__ = [
    "GRAVITY_WORLD",
    "ImuConfig",
    "ImuModel",
    "ImuStats",
    "ImuTruth",
    "PoseDifferentiator",
    "rotation_log",
]

FloatArray = NDArray[np.float64]

STANDARD_GRAVITY = 9.80665
GRAVITY_WORLD = np.array([0.0, 0.0, -STANDARD_GRAVITY])
"""Gravity in ``world`` (z up), m/s²."""


def rotation_log(rotation: FloatArray) -> FloatArray:
    """Rotation vector (axis · angle, rad) of a rotation matrix, angle in [0, π).

    Args:
        rotation: (3, 3) proper rotation matrix.
    """
    vee = 0.5 * np.array(
        [
            rotation[2, 1] - rotation[1, 2],
            rotation[0, 2] - rotation[2, 0],
            rotation[1, 0] - rotation[0, 1],
        ]
    )
    sin_angle = math.sqrt(float(vee.dot(vee)))
    cos_angle = 0.5 * (float(rotation[0, 0] + rotation[1, 1] + rotation[2, 2]) - 1.0)
    angle = math.atan2(sin_angle, cos_angle)
    if sin_angle < 1e-12:
        out: FloatArray = vee  # angle ≈ sin(angle) at small angles
        return out
    result: FloatArray = vee * (angle / sin_angle)
    return result


@dataclass(frozen=True, slots=True, eq=False)
class ImuTruth:
    """The true kinematics of the sensor frame at one instant.

    Attributes:
        t: time, s.
        rotation: ``C_S^w`` (3, 3): sensor-frame vectors → world (columns = S axes in world).
        acceleration_world: linear acceleration of the sensor origin, world, m/s².
        angular_velocity_body: ω of S relative to world, in S, rad/s.
    """

    t: float
    rotation: FloatArray
    acceleration_world: FloatArray
    angular_velocity_body: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        rot = np.asarray(self.rotation, dtype=np.float64)
        if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
            raise InvalidInputError("rotation must be a finite 3x3 matrix")
        if float(np.max(np.abs(rot.T @ rot - np.eye(3)))) > 1e-6:
            raise InvalidInputError("rotation must be orthonormal")
        object.__setattr__(self, "rotation", rot)
        object.__setattr__(
            self,
            "acceleration_world",
            check_vector("acceleration_world", self.acceleration_world, 3),
        )
        object.__setattr__(
            self,
            "angular_velocity_body",
            check_vector("angular_velocity_body", self.angular_velocity_body, 3),
        )

    def specific_force_body(self) -> FloatArray:
        """``f_S = C_w^S (a_w − g_w)``, m/s² (thesis (2.12) generalised to motion)."""
        out: FloatArray = self.rotation.T @ (self.acceleration_world - GRAVITY_WORLD)  # (2.12)
        return out


def _trusted_truth(
    t: float, rotation: FloatArray, acceleration: FloatArray, omega: FloatArray
) -> ImuTruth:
    """An :class:`ImuTruth` of values derived from checked poses, without re-validation.

    The differentiator makes one per IMU sample; its inputs were checked by ``push``.
    """
    acceleration.flags.writeable = False  # as ImuTruth's own checks leave them
    omega.flags.writeable = False
    truth: ImuTruth = object.__new__(ImuTruth)
    object.__setattr__(truth, "t", t)
    object.__setattr__(truth, "rotation", rotation)
    object.__setattr__(truth, "acceleration_world", acceleration)
    object.__setattr__(truth, "angular_velocity_body", omega)
    return truth


class PoseDifferentiator:
    """Turns a stream of sensor poses (world, 4×4) into :class:`ImuTruth` by differences.

    Poses must come at a constant step for second-order accuracy; with unequal steps the
    three-point formulas for unequal spacing are used.
    """

    def __init__(self) -> None:
        """Start with an empty history."""
        self._history: list[tuple[float, FloatArray]] = []

    def push(self, t: float, pose_world: FloatArray) -> ImuTruth | None:
        """Add the pose at ``t`` (s); return the truth at the previous pose's time.

        Returns None until three poses have been pushed.

        Raises:
            TimestampError: ``t`` not after the previous pose's time.
            InvalidInputError: not a finite 4×4 pose.
        """
        t = check_time(t)
        tf = np.asarray(pose_world, dtype=np.float64)
        if tf.shape != (4, 4) or not all_finite(tf):
            raise InvalidInputError("pose_world must be a finite 4x4 transform")
        if self._history and t <= self._history[-1][0]:
            raise TimestampError(f"pose time must increase: {t} <= {self._history[-1][0]}")
        self._history.append((t, tf.copy()))
        if len(self._history) > 3:
            self._history.pop(0)
        if len(self._history) < 3:
            return None
        (t0, p0), (t1, p1), (t2, p2) = self._history
        h0, h1 = t1 - t0, t2 - t1
        # three-point second derivative for unequal steps (central difference if equal)
        accel = (
            2.0 * (h0 * p2[:3, 3] - (h0 + h1) * p1[:3, 3] + h1 * p0[:3, 3]) / (h0 * h1 * (h0 + h1))
        )
        w_before = rotation_log(p0[:3, :3].T @ p1[:3, :3]) / h0
        w_after = rotation_log(p1[:3, :3].T @ p2[:3, :3]) / h1
        omega = (h1 * w_before + h0 * w_after) / (h0 + h1)
        return _trusted_truth(t1, p1[:3, :3], accel, omega)


@dataclass(frozen=True, slots=True)
class ImuConfig:
    """IMU parameters (defaults and sources in the module docstring).

    Attributes:
        rate_hz: samples per second.
        gyro_noise_density: rad/s/√Hz.
        accel_noise_density: m/s²/√Hz.
        gyro_bias_std: turn-on bias 1σ per axis, rad/s.
        accel_bias_std: turn-on bias 1σ per axis, m/s².
        gyro_bias_walk: bias random walk, rad/s/√s.
        accel_bias_walk: bias random walk, m/s²/√s.
        gyro_range: saturation, ± rad/s.
        accel_range: saturation, ± m/s².
        magnetic_field_world: Earth field in world (any unit), or None for no magnetometer.
        magnetometer_noise_std: 1σ per axis, same unit as the field.
        vibration_frequency_hz: drive-train vibration frequency, Hz (0: no vibration).
        vibration_accel_amplitude: its amplitude on the accelerometer, m/s².
        vibration_gyro_amplitude: its amplitude on the gyro, rad/s.
        magnetic_disturbance_world: extra field near the motors (world, the field's unit),
            or None.
        magnetic_disturbance_period: s between the starts of two disturbances.
        magnetic_disturbance_duration: s each disturbance lasts (the last part of each
            period, so the first one starts at ``period − duration``).
    """

    rate_hz: float = 100.0
    gyro_noise_density: float = math.radians(0.05)
    accel_noise_density: float = 0.002
    gyro_bias_std: float = math.radians(0.2)
    accel_bias_std: float = 0.01
    gyro_bias_walk: float = math.radians(0.002)
    accel_bias_walk: float = 0.0005
    gyro_range: float = math.radians(300.0)
    accel_range: float = 50.0
    magnetic_field_world: tuple[float, float, float] | None = None
    magnetometer_noise_std: float = 0.0005
    vibration_frequency_hz: float = 0.0
    vibration_accel_amplitude: float = 0.0
    vibration_gyro_amplitude: float = 0.0
    magnetic_disturbance_world: tuple[float, float, float] | None = None
    magnetic_disturbance_period: float = 60.0
    magnetic_disturbance_duration: float = 10.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ConfigurationError("rate_hz must be positive")
        nonneg = (
            self.gyro_noise_density,
            self.accel_noise_density,
            self.gyro_bias_std,
            self.accel_bias_std,
            self.gyro_bias_walk,
            self.accel_bias_walk,
            self.magnetometer_noise_std,
            self.vibration_frequency_hz,
            self.vibration_accel_amplitude,
            self.vibration_gyro_amplitude,
        )
        if not all(math.isfinite(v) and v >= 0 for v in nonneg):
            raise ConfigurationError("noise and bias parameters must be finite and ≥ 0")
        if not (self.gyro_range > 0 and self.accel_range > 0):
            raise ConfigurationError("saturation ranges must be positive")
        if self.magnetic_field_world is not None and not all(
            math.isfinite(v) for v in self.magnetic_field_world
        ):
            raise ConfigurationError("magnetic_field_world must be finite")
        if self.magnetic_disturbance_world is not None and not all(
            math.isfinite(v) for v in self.magnetic_disturbance_world
        ):
            raise ConfigurationError("magnetic_disturbance_world must be finite")
        if not (
            self.magnetic_disturbance_period > 0
            and 0 <= self.magnetic_disturbance_duration <= self.magnetic_disturbance_period
        ):
            raise ConfigurationError(
                "need 0 ≤ magnetic_disturbance_duration ≤ magnetic_disturbance_period, period > 0"
            )

    @property
    def gyro_noise_std(self) -> float:
        """Per-sample gyro white noise 1σ, rad/s (density · √rate)."""
        return self.gyro_noise_density * math.sqrt(self.rate_hz)

    @property
    def accel_noise_std(self) -> float:
        """Per-sample accelerometer white noise 1σ, m/s²."""
        return self.accel_noise_density * math.sqrt(self.rate_hz)


@dataclass(frozen=True, slots=True)
class ImuStats:
    """Counters: samples made and samples with a saturated gyro / accelerometer axis."""

    samples: int = 0
    gyro_saturated: int = 0
    accel_saturated: int = 0


class ImuModel:
    """Handle IMU: truth → noisy, biased, saturated :class:`ImuSample` in ``lead_sensor``."""

    def __init__(self, config: ImuConfig, rng: np.random.Generator) -> None:
        """Create the IMU; the turn-on biases are drawn here.

        Args:
            config: parameters.
            rng: noise and bias draws.
        """
        self.config = config
        self._rng = rng
        self._gyro_bias = config.gyro_bias_std * rng.standard_normal(3)
        self._accel_bias = config.accel_bias_std * rng.standard_normal(3)
        self._last_t: float | None = None
        self._differentiator = PoseDifferentiator()
        self._samples = 0
        self._gyro_saturated = 0
        self._accel_saturated = 0
        vibrating = config.vibration_frequency_hz > 0
        # phases drawn only when vibration is on, so the default draws stay as they were
        self._phase = rng.uniform(0.0, 2.0 * math.pi, 6) if vibrating else np.zeros(6)

    @property
    def rate_hz(self) -> float:
        """Samples per second."""
        return self.config.rate_hz

    @property
    def gyro_bias(self) -> FloatArray:
        """Current gyro bias, rad/s."""
        return self._gyro_bias.copy()

    @property
    def accel_bias(self) -> FloatArray:
        """Current accelerometer bias, m/s²."""
        return self._accel_bias.copy()

    @property
    def stats(self) -> ImuStats:
        """A snapshot of the counters."""
        return ImuStats(self._samples, self._gyro_saturated, self._accel_saturated)

    def measure(self, truth: ImuTruth) -> ImuSample:
        """The sample for the true kinematics ``truth`` (stamped ``truth.t``).

        Raises:
            TimestampError: ``truth.t`` earlier than the previous sample.
        """
        cfg = self.config
        if self._last_t is not None:
            if truth.t < self._last_t:
                raise TimestampError(f"IMU time went backwards: {truth.t} < {self._last_t}")
            elapsed = truth.t - self._last_t
            self._gyro_bias = self._gyro_bias + cfg.gyro_bias_walk * math.sqrt(
                elapsed
            ) * self._rng.standard_normal(3)
            self._accel_bias = self._accel_bias + cfg.accel_bias_walk * math.sqrt(
                elapsed
            ) * self._rng.standard_normal(3)
        self._last_t = truth.t
        gyro = (
            truth.angular_velocity_body
            + self._gyro_bias
            + cfg.gyro_noise_std * self._rng.standard_normal(3)
        )
        accel = (
            truth.specific_force_body()
            + self._accel_bias
            + cfg.accel_noise_std * self._rng.standard_normal(3)
        )
        if cfg.vibration_frequency_hz > 0:
            arg = 2.0 * math.pi * cfg.vibration_frequency_hz * truth.t + self._phase
            wave = np.sin(arg)
            accel = accel + cfg.vibration_accel_amplitude * wave[:3]
            gyro = gyro + cfg.vibration_gyro_amplitude * wave[3:]
        # the largest magnitude decides (a NaN compares false either way)
        if np.abs(gyro).max() > cfg.gyro_range:
            self._gyro_saturated += 1
        if np.abs(accel).max() > cfg.accel_range:
            self._accel_saturated += 1
        # np.clip, without its per-call overhead
        gyro = np.minimum(np.maximum(gyro, -cfg.gyro_range), cfg.gyro_range)
        accel = np.minimum(np.maximum(accel, -cfg.accel_range), cfg.accel_range)
        magnetic = None
        if cfg.magnetic_field_world is not None:
            field_world = np.asarray(cfg.magnetic_field_world, dtype=np.float64)
            if cfg.magnetic_disturbance_world is not None and (
                truth.t % cfg.magnetic_disturbance_period
                >= cfg.magnetic_disturbance_period - cfg.magnetic_disturbance_duration
            ):
                field_world = field_world + np.asarray(cfg.magnetic_disturbance_world)
            magnetic = truth.rotation.T @ field_world + (
                cfg.magnetometer_noise_std * self._rng.standard_normal(3)
            )
        self._samples += 1
        return ImuSample(
            t=truth.t,
            angular_velocity=gyro,
            specific_force=accel,
            magnetic_field=magnetic,
            frame=Frame.LEAD_SENSOR,
        )

    def measure_pose(self, t: float, sensor_pose_world: FloatArray) -> ImuSample | None:
        """Push the sensor pose at ``t`` and return the sample for the previous pose.

        Call at :attr:`rate_hz`; returns None for the first two poses.

        Args:
            t: time, s.
            sensor_pose_world: ``T_world_S`` 4×4 (handle / lead_sensor frame).
        """
        truth = self._differentiator.push(t, sensor_pose_world)
        return None if truth is None else self.measure(truth)
