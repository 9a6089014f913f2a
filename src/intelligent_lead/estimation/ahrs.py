"""Quaternion EKF attitude and heading reference system (thesis §2.4, Fig. 2.7).

State ``q`` (optionally ``[q, b_g]`` with a gyro bias b_g, rad/s). Time update from the
gyro with the quaternion kinematics (2.6), integrated exactly for a constant rate over the
step; covariance with ``Φ = ∂q⁺/∂q`` (the discrete transition, docs/errata.md E7).
Measurement: Euler angles "S2E" from the accelerometer (2.12–2.13) and the magnetometer's
tilt-compensated yaw (**erratum of (2.15)** followed: ``ψ = atan2(−Y, X)`` instead of the
acos form), output matrix ∂(φ, θ, ψ)/∂q (2.10–2.11). The yaw innovation is wrapped to
(−π, π]. With no magnetometer (or in accelerometer-only mode) only roll and pitch are
measured. Accelerometer updates are skipped and counted (``DYNAMIC``) when ``|f|`` is far
from g, because the specific force is then no gravity reference.

Frames: the navigation frame is NED (default) or ENU; the output is always the attitude of
the body in that frame, ``C_n^b(q)`` of (2.17), and roll/pitch/yaw are the NASA-airplane
angles of ``C_n^b = Rx(φ) Ry(θ) Rz(ψ)`` (2.1). The magnetometer reading is used for its
direction only (any unit); magnetic north is taken as the reference unless a declination
is configured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.estimation import _quat
from intelligent_lead.estimation.ekf import (
    FilterStats,
    GaussianState,
    UpdateCounter,
    UpdateReason,
    quick_check_covariance,
    small_inverse,
)
from intelligent_lead.messages import Frame

__all__ = [
    "AHRSConfig",
    "AttitudeEstimate",
    "QuaternionAHRS",
    "accel_to_roll_pitch",
    "mag_to_yaw",
]

FloatArray = NDArray[np.float64]

STANDARD_GRAVITY = 9.80665
"""m/s²."""

_DIAG = {m: np.diag_indices(m) for m in (1, 2, 3)}


@dataclass(frozen=True, slots=True)
class AHRSConfig:
    """Parameters of :class:`QuaternionAHRS`.

    Attributes:
        frame: navigation frame, ``Frame.NED`` or ``Frame.ENU``.
        gyro_noise: gyro white noise, standard deviation per sample, rad/s.
        accel_noise: accelerometer white noise, standard deviation per sample, m/s².
        mag_noise: magnetometer noise, standard deviation per sample of the *normalised*
            field (dimensionless).
        estimate_bias: add the gyro bias (rad/s, body) to the state.
        bias_walk: gyro-bias random walk, rad/s/√s (only with ``estimate_bias``).
        initial_bias_std: 1-σ of the initial bias, rad/s.
        align_samples: number of first samples averaged for the initial attitude.
        use_magnetometer: False = accelerometer-only mode (roll/pitch measured, yaw free).
        dynamic_threshold: skip the accelerometer when ``| |f| − g | > threshold``, m/s².
        gravity: magnitude of gravity, m/s².
        declination: magnetic declination, rad, east of true north positive.
        initial_attitude_std: 1-σ of the initial roll/pitch/yaw from the alignment, rad.
    """

    frame: Frame = Frame.NED
    gyro_noise: float = 0.01
    accel_noise: float = 0.05
    mag_noise: float = 0.01
    estimate_bias: bool = False
    bias_walk: float = 1e-4
    initial_bias_std: float = 0.02
    align_samples: int = 10
    use_magnetometer: bool = True
    dynamic_threshold: float = 1.0
    gravity: float = STANDARD_GRAVITY
    declination: float = 0.0
    initial_attitude_std: float = 0.1

    def __post_init__(self) -> None:
        if self.frame not in (Frame.NED, Frame.ENU):
            raise ConfigurationError(f"AHRS frame must be ned or enu, got {self.frame}")
        positive = {
            "gyro_noise": self.gyro_noise,
            "accel_noise": self.accel_noise,
            "mag_noise": self.mag_noise,
            "bias_walk": self.bias_walk,
            "initial_bias_std": self.initial_bias_std,
            "dynamic_threshold": self.dynamic_threshold,
            "gravity": self.gravity,
            "initial_attitude_std": self.initial_attitude_std,
        }
        for key, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{key} must be positive and finite, got {value}")
        if self.align_samples < 1:
            raise ConfigurationError(f"align_samples must be ≥ 1, got {self.align_samples}")
        if not math.isfinite(self.declination):
            raise ConfigurationError("declination must be finite")


@dataclass(frozen=True, slots=True, eq=False)
class AttitudeEstimate:
    """Attitude of the body in the navigation frame at time ``t``.

    Attributes:
        t: time, s.
        q: quaternion (4,), scalar first, ``C_n^b(q)`` of (2.17).
        euler: roll, pitch, yaw (3,), rad, NASA-airplane angles of ``C_n^b``.
        gyro_bias: estimated gyro bias (3,), rad/s (zeros without bias estimation).
        aligned: False while the initial alignment is still averaging.
        frame: the navigation frame.
    """

    t: float
    q: FloatArray
    euler: FloatArray
    gyro_bias: FloatArray
    aligned: bool
    frame: Frame


def accel_to_roll_pitch(specific_force: ArrayLike, frame: Frame = Frame.NED) -> tuple[float, float]:
    """Roll and pitch from a specific force at rest, thesis (2.12–2.13).

    NED: ``f^b = C_n^b [0, 0, −g] = [g sθ, −g sφ cθ, −g cφ cθ]`` (2.12), hence
    ``φ = atan2(−f_y, −f_z)``, ``θ = atan(f_x / √(f_y² + f_z²))`` (2.13). ENU: gravity
    points along −z, so ``f^b = C_n^b [0, 0, g]`` and both signs flip.

    Args:
        specific_force: accelerometer reading (3,), body frame, m/s² (any scale).
        frame: navigation frame.

    Returns:
        ``(roll, pitch)``, rad.
    """
    fx, fy, fz = np.asarray(specific_force, dtype=np.float64)
    sign = -1.0 if frame is Frame.NED else 1.0
    roll = math.atan2(sign * fy, sign * fz)  # (2.13)
    pitch = math.atan2(-sign * fx, math.hypot(fy, fz))  # (2.13)
    return roll, pitch


def mag_to_yaw(
    magnetic_field: ArrayLike, roll: float, pitch: float, frame: Frame = Frame.NED
) -> float:
    """Tilt-compensated yaw from a magnetometer reading (thesis (2.14–2.15), with erratum).

    ``X = h_x cθ + h_y sφ sθ + h_z cφ sθ``, ``Y = h_y cφ − h_z sφ`` are the horizontal
    field components in the levelled frame; NED: ``ψ = atan2(−Y, X)``; ENU (yaw counted
    from east, counter-clockwise): ``ψ = atan2(X, Y)``.

    Args:
        magnetic_field: body-frame reading (3,), any unit.
        roll, pitch: current roll and pitch, rad.
        frame: navigation frame.

    Returns:
        yaw relative to magnetic north, rad, in (−π, π].
    """
    hx, hy, hz = np.asarray(magnetic_field, dtype=np.float64)
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    X = hx * cp + hy * sr * sp + hz * cr * sp  # (2.15) erratum
    Y = hy * cr - hz * sr
    if frame is Frame.NED:
        return math.atan2(-Y, X)  # (2.15) erratum
    return math.atan2(X, Y)


class QuaternionAHRS:
    """Quaternion EKF AHRS (thesis Fig. 2.7). Feed samples in time order with :meth:`step`.

    Args:
        config: filter parameters.
    """

    def __init__(self, config: AHRSConfig | None = None) -> None:
        self._cfg = config if config is not None else AHRSConfig()
        self._n = 7 if self._cfg.estimate_bias else 4
        self._x = np.zeros(self._n)
        self._x[0] = 1.0
        self._P = np.eye(self._n)
        self._t: float | None = None
        self._aligned = False
        self._acc_sum = np.zeros(3)
        self._mag_sum = np.zeros(3)
        self._n_align = 0
        self._n_mag = 0
        self._counter = UpdateCounter()
        self._gyro_var = self._cfg.gyro_noise**2
        self._sign = -1.0 if self._cfg.frame is Frame.NED else 1.0
        self._declination = self._cfg.declination * (1.0 if self._cfg.frame is Frame.NED else -1.0)
        self._eye = np.eye(self._n)
        self._bias_diag = (np.arange(4, 7), np.arange(4, 7))

    @property
    def config(self) -> AHRSConfig:
        """The filter's parameters."""
        return self._cfg

    @property
    def t(self) -> float | None:
        """Time of the last sample, s (None before the first)."""
        return self._t

    @property
    def aligned(self) -> bool:
        """True once the initial alignment is done and the EKF runs."""
        return self._aligned

    @property
    def state(self) -> GaussianState:
        """The EKF belief: ``[q]`` or ``[q, b_g]`` and its covariance."""
        return GaussianState(self._x, self._P)

    @property
    def stats(self) -> FilterStats:
        """Counters: predictions, accepted/rejected updates by name ("accel", "mag") and reason."""
        return self._counter.snapshot()

    def estimate(self) -> AttitudeEstimate:
        """The current attitude."""
        q = self._x[:4].copy()
        euler, _, _ = _quat.euler_and_jacobian(q)
        bias = self._x[4:7].copy() if self._cfg.estimate_bias else np.zeros(3)
        t = math.nan if self._t is None else self._t
        return AttitudeEstimate(t, q, euler, bias, self._aligned, self._cfg.frame)

    def _validate(
        self, t: float, gyro: ArrayLike, accel: ArrayLike, mag: ArrayLike | None
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        if not math.isfinite(t):
            raise InvalidInputError(f"time must be finite, got {t}")
        if self._t is not None and t <= self._t:
            raise TimestampError(f"sample time {t} s is not after the previous one, {self._t} s")
        try:
            arr = np.array((gyro, accel) if mag is None else (gyro, accel, mag), dtype=np.float64)
        except ValueError:
            arr = np.empty(0)
        if arr.shape[1:] != (3,) or not math.isfinite(float(arr.sum())):
            raise InvalidInputError(
                f"gyro, accel (and mag) must be finite (3,) vectors, got {gyro!r}, {accel!r}, "
                f"{mag!r}"
            )
        if mag is not None and not float(arr[2] @ arr[2]) > 0:
            raise InvalidInputError("magnetic field must be non-zero")
        return arr[0], arr[1], (arr[2] if mag is not None else None)

    def step(
        self, t: float, gyro: ArrayLike, accel: ArrayLike, mag: ArrayLike | None = None
    ) -> AttitudeEstimate:
        """Process one IMU sample (:meth:`update`) and return the attitude after it."""
        self.update(t, gyro, accel, mag)
        return self.estimate()

    def update(
        self, t: float, gyro: ArrayLike, accel: ArrayLike, mag: ArrayLike | None = None
    ) -> None:
        """Process one IMU sample: time update from the gyro, then the measurement update.

        During the first ``align_samples`` samples the attitude is the alignment's average.

        Args:
            t: sample time, s (strictly increasing).
            gyro: angular velocity (3,), body frame, rad/s.
            accel: specific force (3,), body frame, m/s².
            mag: magnetic field (3,), body frame, any unit, or None.

        Raises:
            InvalidInputError: non-finite or mis-shaped input (state untouched).
            TimestampError: ``t`` not after the previous sample (state untouched).
        """
        w, f, h = self._validate(float(t), gyro, accel, mag)
        if not self._aligned:
            self._align(float(t), f, h)
            return
        assert self._t is not None
        dt = float(t) - self._t
        self._predict(w, dt)
        self._t = float(t)
        self._measure(f, h)

    def _align(self, t: float, f: FloatArray, h: FloatArray | None) -> None:
        cfg = self._cfg
        self._acc_sum += f
        self._n_align += 1
        if h is not None:
            self._mag_sum += h / math.sqrt(float(h @ h))
            self._n_mag += 1
        self._t = t
        roll, pitch = accel_to_roll_pitch(self._acc_sum, cfg.frame)
        yaw = 0.0
        use_mag = cfg.use_magnetometer and self._n_mag > 0
        if use_mag:
            yaw = self._mag_yaw(self._mag_sum, roll, pitch)
        self._x[:4] = _quat.euler_to_quat(roll, pitch, yaw)
        if self._n_align >= cfg.align_samples:
            self._aligned = True
            # Covariance of q from the Euler 1-σ: P_q = G Σ_e Gᵀ, G = ∂q/∂(φ,θ,ψ) (numeric).
            G = np.empty((4, 3))
            eps = 1e-6
            for i in range(3):
                d = np.zeros(3)
                d[i] = eps
                e = np.array([roll, pitch, yaw])
                G[:, i] = (_quat.euler_to_quat(*(e + d)) - _quat.euler_to_quat(*(e - d))) / (
                    2 * eps
                )
            q = self._x[:4]
            s2 = cfg.initial_attitude_std**2
            s2_yaw = s2 if use_mag else math.pi**2  # yaw unknown without a magnetometer
            Pq = G @ np.diag([s2, s2, s2_yaw]) @ G.T + 1e-10 * np.outer(q, q)
            self._P = np.zeros((self._n, self._n))
            self._P[:4, :4] = 0.5 * (Pq + Pq.T) + 1e-12 * np.eye(4)
            if cfg.estimate_bias:
                self._P[4:, 4:] = cfg.initial_bias_std**2 * np.eye(3)

    def _mag_yaw(self, h: FloatArray, roll: float, pitch: float) -> float:
        return mag_to_yaw(h, roll, pitch, self._cfg.frame) + self._declination

    def _predict(self, w: FloatArray, dt: float) -> None:
        """Gyro time update (2.6), exact for constant rate; ``P = Φ P Φᵀ + Q_d``.

        ``q⁺ = q ⊗ δq(ω dt)`` so ``Φ_qq = R(δq)``; with bias states ``ω = ω_m − b`` and
        ``Φ_qb = −½ dt Ξ(q)``; ``Q_d = σ_g² G Gᵀ`` with ``G = ½ dt Ξ(q)``.
        """
        cfg = self._cfg
        q = self._x[:4]
        omega = w - self._x[4:7] if cfg.estimate_bias else w
        Rdq = _quat.right_matrix(_quat.delta_quat(omega, dt))
        G = (0.5 * dt) * _quat.xi(q)
        if cfg.estimate_bias:
            Phi = self._eye.copy()
            Phi[:4, :4] = Rdq
            Phi[:4, 4:] = -G
            P = Phi @ self._P @ Phi.T
            P[self._bias_diag] += cfg.bias_walk**2 * dt
        else:
            P = Rdq @ self._P @ Rdq.T
        P[:4, :4] += self._gyro_var * (G @ G.T)
        self._x[:4] = _quat.normalize(Rdq @ q)  # (2.6)
        self._P = P  # symmetrised and checked after the measurement update
        self._counter.predictions += 1

    def _measure(self, f: FloatArray, h: FloatArray | None) -> None:
        """Euler-angle measurement update (2.10–2.15), Joseph form, then renormalise q."""
        cfg = self._cfg
        angles, Hq, abs_d02 = _quat.euler_and_jacobian(self._x[:4])
        if abs_d02 > 0.999:
            self._counter.drop("accel", UpdateReason.SINGULAR)
            self._P = quick_check_covariance(0.5 * (self._P + self._P.T))
            return
        fx, fy, fz = f.tolist()
        fnorm = math.sqrt(fx * fx + fy * fy + fz * fz)
        use_acc = abs(fnorm - cfg.gravity) <= cfg.dynamic_threshold
        if not use_acc:
            self._counter.drop("accel", UpdateReason.DYNAMIC)
        rows: list[int] = []
        z: list[float] = []
        r: list[float] = []
        ang = angles.tolist()
        if use_acc:
            sg = self._sign
            roll = math.atan2(sg * fy, sg * fz)  # (2.13)
            pitch = math.atan2(-sg * fx, math.hypot(fy, fz))  # (2.13)
            sa = cfg.accel_noise / fnorm
            rows += [0, 1]
            z += [roll, pitch]
            r += [sa * sa, sa * sa]
        else:
            roll, pitch = ang[0], ang[1]
        mag_used = False
        if h is not None and cfg.use_magnetometer:
            hx, hy, hz = h.tolist()
            hn = math.sqrt(hx * hx + hy * hy + hz * hz)
            sr, cr = math.sin(roll), math.cos(roll)
            sp, cp = math.sin(pitch), math.cos(pitch)
            X = (hx * cp + hy * sr * sp + hz * cr * sp) / hn  # (2.15) erratum
            Y = (hy * cr - hz * sr) / hn
            horiz = math.hypot(X, Y)
            if horiz < 0.05:
                self._counter.drop("mag", UpdateReason.SINGULAR)
            else:
                yaw = math.atan2(-Y, X) if cfg.frame is Frame.NED else math.atan2(X, Y)
                rows.append(2)
                z.append(yaw + self._declination)
                sm = cfg.mag_noise / horiz
                r.append(sm * sm)
                mag_used = True
        if not rows:
            self._P = quick_check_covariance(0.5 * (self._P + self._P.T))
            return
        two_pi = 2.0 * math.pi
        e = np.array(
            [(zi - ang[i] + math.pi) % two_pi - math.pi for zi, i in zip(z, rows, strict=True)]
        )  # the yaw innovation takes the short way round
        H = Hq if len(rows) == 3 else Hq[rows]
        rv = np.array(r)
        P = self._P
        PHt = P[:, :4] @ H.T
        S = H @ PHt[:4]
        S[_DIAG[len(rows)]] += rv
        K = PHt @ small_inverse(S)
        x = self._x + K @ e
        q = _quat.normalize(x[:4])
        x[:4] = q
        # Joseph form P = (I − K H) P (I − K H)ᵀ + K R Kᵀ, composed with the projection
        # J = I − q qᵀ onto the unit sphere's tangent (the renormalisation's Jacobian).
        I_KH = self._eye.copy()
        I_KH[:, :4] -= K @ H
        Jq = self._eye.copy()
        qq = q[:, None] * q[None, :]
        Jq[:4, :4] -= qq
        L = Jq @ I_KH
        JK = Jq @ K
        P = L @ P @ L.T + (JK * rv) @ JK.T
        P[:4, :4] += 1e-12 * qq
        self._x = x
        self._P = quick_check_covariance(0.5 * (P + P.T))
        if use_acc:
            self._counter.record_accept("accel")
        if mag_used:
            self._counter.record_accept("mag")
