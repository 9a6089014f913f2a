"""Loosely coupled GPS/INS: NED strapdown mechanisation and an error-state EKF.

Thesis §3.2; the derivation of the system matrix is in ``docs/gps-ins.md``.

*Mechanisation* (total state, :class:`InsState`): geodetic position ``[φ, λ, h]`` (rad,
rad, m), NED velocity (m/s), attitude quaternion ``q`` of the body (FRD) in NED so that
``quat_rotate(q, v) = C_b^n v``, accelerometer and gyro biases (body frame). One step
integrates, with the earth rate and transport rate of (3.22),

- ``C_b^n' = C_b^n [ω_ib^b ×] − [ω_in^n ×] C_b^n`` (quaternion form of (3.15)),
- ``v^n' = C_b^n f^b − (2 ω_ie^n + ω_en^n) × v^n + g^n`` (3.26)–(3.28) (no drag term),
- ``φ' = v_N/(R_φ+h)``, ``λ' = v_E/((R_λ+h) cos φ)``, ``h' = −v_D`` (3.21)/(3.24),

with ``g^n = [0, 0, γ(φ, h)]`` from :mod:`intelligent_lead.geometry.geodesy` (Somigliana
by default, thesis (3.23) on request).

*Filter*: an error-state (indirect) EKF with 15 states
``δx = [δφ, δλ, δh, δv_N, δv_E, δv_D, ψ_N, ψ_E, ψ_D, δb_a (3), δb_g (3)]`` defined as
*true − estimate*, the attitude error by ``C_b^n,true = (I + [ψ×]) C_b^n,est``. Its system
matrix is thesis (3.32) ``F = [[F_rr, F_rv, 0], [F_vr, F_vv, −S(f^n)], [F_ρr, F_ρv,
−S(ω_in^n)]]`` extended by the bias columns, derived from (3.21)–(3.30) including the
derivatives of the radii of curvature (the source's blocks are garbled; docs/errata.md E6) and
checked against finite differences in the tests. Time update: ``Φ = I + F dt + ½(F dt)²``
(docs/errata.md E7: never ``A P Aᵀ``), ``P = Φ P Φᵀ + Q_d``, with the mechanisation in one
compiled call per IMU sample (:mod:`._gps_ins_kernel`; its numpy twin is built from this
module's functions); measurement update in Joseph form via
:func:`intelligent_lead.estimation.ekf.update` (with its optional chi-square gate). After
each accepted GPS update the error is added to the nominal state and reset to zero.

*Measurement* (3.33): ``z = [(R_φ+h)(φ_INS − φ_GPS), (R_λ+h) cos φ (λ_INS − λ_GPS),
h_INS − h_GPS]`` in metres, and ``v_INS − v_GPS`` when the fix has a velocity; since
``δx`` is true − estimate, ``z = H δx + noise`` with ``H = −[diag(R_φ+h, (R_λ+h) cos φ,
1), I]`` on ``[δr, δv]``. A fix whose DOP is above
``max_dop`` is skipped and counted (thesis §3.2 quality rule). The GPS antenna is taken
to be at the IMU (no lever arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead._jit import Kernel
from intelligent_lead.errors import InvalidInputError, NotPositiveDefiniteError, TimestampError
from intelligent_lead.estimation._gps_ins_kernel import HELPERS, predict_step_loops
from intelligent_lead.estimation.ekf import (
    FilterStats,
    Gate,
    GaussianState,
    UpdateCounter,
    UpdateReason,
    UpdateReport,
    update,
)
from intelligent_lead.estimation.quality import QualityIndex, QualityPolicy, Sense
from intelligent_lead.geometry.geodesy import (
    WGS84,
    Ellipsoid,
    GravityModel,
    normal_gravity,
)
from intelligent_lead.geometry.quaternion import (
    quat_from_rotation_vector,
    quat_integrate,
    quat_multiply,
    quat_normalize,
)
from intelligent_lead.geometry.rotations import euler_to_quat, quat_to_dcm
from intelligent_lead.messages import GpsFix

__all__ = [
    "ERROR_STATE_DIM",
    "GpsInsConfig",
    "GpsInsFilter",
    "ImuNoise",
    "InsState",
    "align_static",
    "earth_rate_ned",
    "error_state_matrix",
    "llh_rate",
    "mechanise",
    "navigation_rate_jacobians",
    "noise_input_matrix",
    "position_error_scale",
    "transport_rate_ned",
]

FloatArray = NDArray[np.float64]

ERROR_STATE_DIM = 15
_R, _V, _A, _BA, _BG = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    # 3-vector cross product; np.cross costs ~20 µs of axis handling per call.
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _skew(v: FloatArray) -> FloatArray:
    # S(v) of thesis (3.10), as geometry.rotations.skew, without its batching overhead.
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _vec3(name: str, value: ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not all_finite(arr):
        raise InvalidInputError(f"{name} must be a finite (3,) vector, got {arr!r}")
    return arr


@dataclass(frozen=True, slots=True, eq=False)
class InsState:
    """Total (nominal) navigation state.

    Attributes:
        llh: ``[φ, λ, h]`` latitude rad, longitude rad, height above the ellipsoid m.
        velocity: NED velocity ``[v_N, v_E, v_D]``, m/s.
        attitude: quaternion of the body (FRD) in NED, scalar first (``C_b^n(q)``).
        accel_bias: accelerometer bias, body frame, m/s².
        gyro_bias: gyro bias, body frame, rad/s.
    """

    llh: FloatArray
    velocity: FloatArray
    attitude: FloatArray
    accel_bias: FloatArray = field(default_factory=lambda: np.zeros(3))
    gyro_bias: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        llh = _vec3("llh", self.llh)
        if abs(llh[0]) >= math.pi / 2:
            raise InvalidInputError(f"latitude must be inside (−π/2, π/2), got {llh[0]}")
        q = np.asarray(self.attitude, dtype=np.float64)
        norm = math.sqrt(float(q @ q)) if q.shape == (4,) and all_finite(q) else 0.0
        if not norm >= 1e-9:
            raise InvalidInputError(f"attitude must be a finite non-zero (4,) quaternion: {q}")
        object.__setattr__(self, "llh", llh)
        object.__setattr__(self, "velocity", _vec3("velocity", self.velocity))
        object.__setattr__(self, "attitude", q / norm)  # as quat_normalize
        object.__setattr__(self, "accel_bias", _vec3("accel_bias", self.accel_bias))
        object.__setattr__(self, "gyro_bias", _vec3("gyro_bias", self.gyro_bias))

    @property
    def body_to_ned(self) -> FloatArray:
        """``C_b^n`` (3, 3)."""
        return np.asarray(quat_to_dcm(self.attitude).T, dtype=np.float64)


def earth_rate_ned(lat: float, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """Earth rate in NED, ``ω_ie^n = ω_ie [cos φ, 0, −sin φ]`` (thesis (3.22)), rad/s."""
    w = ellipsoid.angular_rate
    return np.array([w * math.cos(lat), 0.0, -w * math.sin(lat)])  # (3.22)


def _radii(lat: float, ellipsoid: Ellipsoid) -> tuple[float, float]:
    # R_φ, R_λ as geodesy.meridian_radius / transverse_radius, scalar and unchecked (hot path).
    e2 = ellipsoid.eccentricity_squared
    s = math.sin(lat)
    w = 1.0 - e2 * s * s
    re = ellipsoid.semimajor_axis / math.sqrt(w)
    return re * (1.0 - e2) / w, re


def transport_rate_ned(
    llh: ArrayLike, velocity: ArrayLike, ellipsoid: Ellipsoid = WGS84
) -> FloatArray:
    """Transport rate ``ω_en^n`` of the NED frame over the ellipsoid (thesis (3.22)), rad/s.

    ``ω_en^n = [v_E/(R_λ+h), −v_N/(R_φ+h), −v_E tan φ/(R_λ+h)]``.
    """
    lat, _, h = _vec3("llh", llh)
    v = _vec3("velocity", velocity)
    rn, re = _radii(lat, ellipsoid)
    return np.array(  # (3.22)
        [v[1] / (re + h), -v[0] / (rn + h), -v[1] * math.tan(lat) / (re + h)]
    )


def llh_rate(llh: ArrayLike, velocity: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """Geodetic position rate (thesis (3.21)/(3.24)): ``[φ', λ', h']`` in rad/s, rad/s, m/s."""
    lat, _, h = _vec3("llh", llh)
    v = _vec3("velocity", velocity)
    rn, re = _radii(lat, ellipsoid)
    return np.array(  # (3.21)
        [v[0] / (rn + h), v[1] / ((re + h) * math.cos(lat)), -v[2]]
    )


def position_error_scale(llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """``diag(R_φ+h, (R_λ+h) cos φ, 1)``: maps ``[δφ, δλ, δh]`` to metres N, E, up (3.33)."""
    lat, _, h = _vec3("llh", llh)
    rn, re = _radii(lat, ellipsoid)
    return np.diag([rn + h, (re + h) * math.cos(lat), 1.0])  # (3.33)


def mechanise(
    state: InsState,
    gyro: ArrayLike,
    accel: ArrayLike,
    dt: float,
    ellipsoid: Ellipsoid = WGS84,
    gravity_model: GravityModel = GravityModel.SOMIGLIANA,
) -> InsState:
    """One strapdown step in NED (thesis (3.21)–(3.28)); biases are held constant.

    Attitude: the body rate ``ω_ib^b − b_g`` turns the body (exact step of (3.15)), then the
    navigation frame turns by ``ω_in^n dt``. Velocity: (3.26) with the specific force
    rotated by the mid-step attitude. Position: (3.21) with the mean of old and new
    velocity.

    Args:
        state: state at t.
        gyro: measured angular rate ω_ib^b, rad/s, body FRD.
        accel: measured specific force f^b, m/s², body FRD.
        dt: step, s (> 0).
        ellipsoid: reference ellipsoid (radii, earth rate, gravity).
        gravity_model: normal-gravity model.

    Returns:
        The state at t + dt.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise InvalidInputError(f"dt must be positive and finite, got {dt}")
    w_ib = _vec3("gyro", gyro) - state.gyro_bias
    f_b = _vec3("accel", accel) - state.accel_bias
    lat, lon, h = state.llh
    v = state.velocity
    w_ie = earth_rate_ned(lat, ellipsoid)
    w_en = transport_rate_ned(state.llh, v, ellipsoid)
    w_in = w_ie + w_en
    q_body = quat_integrate(state.attitude, w_ib, dt)
    q_new = quat_normalize(quat_multiply(quat_from_rotation_vector(-w_in * dt), q_body))
    q_mid = quat_normalize(state.attitude + q_new)
    f_n = quat_to_dcm(q_mid).T @ f_b
    g_n = np.array([0.0, 0.0, float(normal_gravity(lat, h, ellipsoid, gravity_model))])
    v_dot = f_n - _cross(w_en + 2.0 * w_ie, v) + g_n  # (3.26)
    v_new = v + v_dot * dt
    v_mean = 0.5 * (v + v_new)
    rn, _ = _radii(lat, ellipsoid)
    h_new = h - v_mean[2] * dt  # (3.21)
    h_mid = 0.5 * (h + h_new)
    lat_new = lat + v_mean[0] / (rn + h_mid) * dt  # (3.21)
    lat_mid = 0.5 * (lat + lat_new)
    _, re_mid = _radii(lat_mid, ellipsoid)
    lon_new = lon + v_mean[1] / ((re_mid + h_mid) * math.cos(lat_mid)) * dt  # (3.21)
    lon_new = math.remainder(lon_new, 2.0 * math.pi)
    return replace(state, llh=np.array([lat_new, lon_new, h_new]), velocity=v_new, attitude=q_new)


def _gravity_partials(lat: float, h: float, ellipsoid: Ellipsoid) -> tuple[float, float]:
    # ∂γ/∂φ and ∂γ/∂h of the Somigliana + free-air form (geodesy.somigliana_gravity).
    return _somigliana(lat, h, ellipsoid)[1:]


def _somigliana(lat: float, h: float, ellipsoid: Ellipsoid) -> tuple[float, float, float]:
    """γ, ∂γ/∂φ and ∂γ/∂h of geodesy.somigliana_gravity at one point, in scalars."""
    a, b, f = ellipsoid.semimajor_axis, ellipsoid.semiminor_axis, ellipsoid.flattening
    e2, m = ellipsoid.eccentricity_squared, ellipsoid.gravity_ratio
    ge, gp = ellipsoid.equatorial_gravity, ellipsoid.polar_gravity
    k = (b * gp - a * ge) / (a * ge)
    s2 = math.sin(lat) ** 2
    ds2 = math.sin(2.0 * lat)
    w = 1.0 - e2 * s2
    g0 = ge * (1.0 + k * s2) / math.sqrt(w)
    dg0 = ge * (k / math.sqrt(w) + 0.5 * e2 * (1.0 + k * s2) / w**1.5) * ds2
    factor = 1.0 - 2.0 / a * (1.0 + f + m - 2.0 * f * s2) * h + 3.0 / (a * a) * h * h
    dfactor_dlat = 4.0 * f / a * h * ds2
    dfactor_dh = -2.0 / a * (1.0 + f + m - 2.0 * f * s2) + 6.0 * h / (a * a)
    return g0 * factor, dg0 * factor + g0 * dfactor_dlat, g0 * dfactor_dh


def navigation_rate_jacobians(
    llh: ArrayLike, velocity: ArrayLike, ellipsoid: Ellipsoid = WGS84
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Partials of the earth and transport rates (3.22) w.r.t. ``[φ, λ, h]`` and velocity.

    Returns:
        ``(∂ω_ie/∂r, ∂ω_en/∂r, ∂ω_en/∂v, [R_φ', R_λ'])`` — (3, 3), (3, 3), (3, 3) and the
        latitude derivatives of the radii (m/rad), used by :func:`error_state_matrix`.
    """
    lat, _, h = _vec3("llh", llh)
    v = _vec3("velocity", velocity)
    rn, re = _radii(lat, ellipsoid)
    e2 = ellipsoid.eccentricity_squared
    s, c = math.sin(lat), math.cos(lat)
    w = 1.0 - e2 * s * s
    drn = 3.0 * rn * e2 * s * c / w
    dre = re * e2 * s * c / w
    om = ellipsoid.angular_rate
    tan, sec2 = math.tan(lat), 1.0 / (c * c)
    d_ie = np.zeros((3, 3))
    d_ie[:, 0] = [-om * s, 0.0, -om * c]
    ren, rnn = re + h, rn + h
    d_en = np.zeros((3, 3))
    d_en[:, 0] = [
        -v[1] * dre / ren**2,
        v[0] * drn / rnn**2,
        -v[1] * sec2 / ren + v[1] * tan * dre / ren**2,
    ]
    d_en[:, 2] = [-v[1] / ren**2, v[0] / rnn**2, v[1] * tan / ren**2]
    d_en_v = np.array([[0.0, 1.0 / ren, 0.0], [-1.0 / rnn, 0.0, 0.0], [0.0, -tan / ren, 0.0]])
    return d_ie, d_en, d_en_v, np.array([drn, dre])


def error_state_matrix(
    state: InsState, gyro: ArrayLike, accel: ArrayLike, ellipsoid: Ellipsoid = WGS84
) -> FloatArray:
    """Continuous error-state system matrix F (15, 15): thesis (3.32) with bias states.

    Blocks (derivation in ``docs/gps-ins.md``; δx = true − estimate, ψ by
    ``C_true = (I + [ψ×]) C_est``): F_rr, F_rv from (3.21)/(3.25); F_vr, F_vv from
    (3.26)/(3.29) including gravity's partials (Somigliana form); F_vρ = −S(f^n);
    F_ρr, F_ρv from (3.31); F_ρρ = −S(ω_in^n); F_v,ba = −C_b^n; F_ρ,bg = −C_b^n.
    Biases are random walks (zero rows).

    Args:
        state: nominal state (its biases are removed from the measurements).
        gyro: measured ω_ib^b, rad/s.
        accel: measured f^b, m/s².
        ellipsoid: reference ellipsoid.
    """
    _vec3("gyro", gyro)
    return _error_state_matrix(state, state.body_to_ned, _vec3("accel", accel), ellipsoid)


def _error_state_matrix(
    state: InsState, cbn: FloatArray, accel: FloatArray, ellipsoid: Ellipsoid
) -> FloatArray:
    lat, _, h = state.llh
    v = state.velocity
    rn, re = _radii(lat, ellipsoid)
    ren, rnn, c = re + h, rn + h, math.cos(lat)
    d_ie, d_en, d_en_v, (drn, dre) = navigation_rate_jacobians(state.llh, v, ellipsoid)
    w_ie = earth_rate_ned(lat, ellipsoid)
    w_en = transport_rate_ned(state.llh, v, ellipsoid)
    f_n = cbn @ (accel - state.accel_bias)
    F = np.zeros((ERROR_STATE_DIM, ERROR_STATE_DIM))
    # F_rr, F_rv: (3.21), (3.25)
    F[0, 0] = -v[0] * drn / rnn**2
    F[0, 2] = -v[0] / rnn**2
    F[1, 0] = v[1] * math.tan(lat) / (ren * c) - v[1] * dre / (ren**2 * c)
    F[1, 2] = -v[1] / (ren**2 * c)
    F[0, 3] = 1.0 / rnn
    F[1, 4] = 1.0 / (ren * c)
    F[2, 5] = -1.0
    # F_vr, F_vv: (3.26)–(3.29)
    dg_dlat, dg_dh = _gravity_partials(lat, h, ellipsoid)
    d_cor = 2.0 * d_ie + d_en
    for j in range(3):
        F[_V, j] = -_cross(d_cor[:, j], v)
    F[5, 0] += dg_dlat
    F[5, 2] += dg_dh
    F[_V, _V] = -_skew(2.0 * w_ie + w_en)
    for j in range(3):
        F[_V, 3 + j] -= _cross(d_en_v[:, j], v)
    F[_V, _A] = -_skew(f_n)  # (3.32)
    F[_V, _BA] = -cbn
    # F_ρr, F_ρv, F_ρρ: (3.30), (3.31)
    F[_A, _R] = -(d_ie + d_en)
    F[_A, _V] = -d_en_v
    F[_A, _A] = -_skew(w_ie + w_en)  # (3.32)
    F[_A, _BG] = -cbn
    return F


def noise_input_matrix(state: InsState) -> FloatArray:
    """G (15, 12) mapping ``[w_a, w_g, w_ba, w_bg]`` (body) into the error-state rates."""
    return _noise_input(state.body_to_ned)


def _noise_input(cbn: FloatArray) -> FloatArray:
    G = np.zeros((ERROR_STATE_DIM, 12))
    G[_V, 0:3] = -cbn
    G[_A, 3:6] = -cbn
    G[_BA, 6:9] = np.eye(3)
    G[_BG, 9:12] = np.eye(3)
    return G


def _predict_step_np(
    llh: FloatArray,
    v: FloatArray,
    q: FloatArray,
    ba: FloatArray,
    bg: FloatArray,
    P: FloatArray,
    qc: FloatArray,
    gyro: FloatArray,
    accel: FloatArray,
    dt: float,
    a: float,
    f: float,
    gm: float,
    om: float,
    model: int,
    gamma: float,
    dg_dlat: float,
    dg_dh: float,
    llh_out: FloatArray,
    v_out: FloatArray,
    q_out: FloatArray,
    P_out: FloatArray,
) -> bool:
    """The time update of one IMU sample from this module's functions (the compiled
    loops' twin): the ellipsoid from its constants, gravity by ``model`` (an index into
    :class:`GravityModel`) inside :func:`mechanise`, so ``gamma`` and ``dg_*`` (the loops'
    gravity and :func:`_gravity_partials`) are recomputed here."""
    ell = Ellipsoid(a, f, gm, om)
    state = InsState(llh, v, q, ba, bg)
    cbn = state.body_to_ned
    F = _error_state_matrix(state, cbn, accel, ell)
    G = _noise_input(cbn)
    Fdt = F * dt
    Phi = np.eye(ERROR_STATE_DIM) + Fdt + 0.5 * Fdt @ Fdt
    GQG = (G * qc) @ G.T  # G diag(q_c) Gᵀ
    Qd = 0.5 * (Phi @ GQG @ Phi.T + GQG) * dt
    Pn = Phi @ P @ Phi.T + Qd
    P_out[:] = 0.5 * (Pn + Pn.T)
    new = mechanise(state, gyro, accel, dt, ell, list(GravityModel)[model])
    llh_out[:] = new.llh
    v_out[:] = new.velocity
    q_out[:] = new.attitude
    d = P_out.diagonal()
    return bool(min(d.tolist()) > 0.0 and math.isfinite(float(P_out.sum())))


_predict_step = Kernel(predict_step_loops, _predict_step_np, helpers=HELPERS)
"""One IMU sample's mechanisation and covariance step (compiled on the first sample of
a run: ``ilead gps-ins`` only, so no other command compiles it)."""


@dataclass(frozen=True, slots=True)
class ImuNoise:
    """IMU error model (white noise densities, bias random walks, initial bias spread).

    Attributes:
        accel_noise_density: velocity random walk, m/s²/√Hz.
        gyro_noise_density: angle random walk, rad/s/√Hz.
        accel_bias_walk: accelerometer bias random walk, m/s²/√s.
        gyro_bias_walk: gyro bias random walk, rad/s/√s.
        accel_bias_std: initial accelerometer bias standard deviation, m/s².
        gyro_bias_std: initial gyro bias standard deviation, rad/s.
    """

    accel_noise_density: float = 0.005
    gyro_noise_density: float = 3.0e-5
    accel_bias_walk: float = 1.0e-5
    gyro_bias_walk: float = 1.0e-7
    accel_bias_std: float = 0.01
    gyro_bias_std: float = 5.0e-5

    def __post_init__(self) -> None:
        for name in ImuNoise.__slots__:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"ImuNoise.{name} must be positive, got {value}")

    def spectral_density(self) -> FloatArray:
        """Q_c (12, 12) for :func:`noise_input_matrix`'s inputs."""
        d = [self.accel_noise_density] * 3 + [self.gyro_noise_density] * 3
        d += [self.accel_bias_walk] * 3 + [self.gyro_bias_walk] * 3
        return np.diag(np.square(d))


@dataclass(frozen=True, slots=True)
class GpsInsConfig:
    """Parameters of :class:`GpsInsFilter`.

    Attributes:
        imu: IMU noise model.
        position_std: GPS position noise [north, east, up], m.
        velocity_std: GPS velocity noise per NED axis, m/s.
        max_dop: a fix with DOP above this is skipped (thesis §3.2), dimensionless: the
            gate at the extreme only.
        dop_full_trust: up to this DOP the fix has its nominal noise; above it the position
            and velocity variances are multiplied by ``(DOP / dop_full_trust)²`` (§3.4: the
            index as a weight; a satellite geometry's DOP scales the error's σ linearly).
        gate: optional chi-square innovation gate.
        initial_position_std: [north, east, up], m.
        initial_velocity_std: m/s per axis.
        initial_attitude_std: [roll-ish ψ_N, ψ_E, yaw ψ_D], rad.
        gravity_model: normal gravity of the mechanisation.
        ellipsoid: reference ellipsoid.
    """

    imu: ImuNoise = ImuNoise()
    position_std: tuple[float, float, float] = (1.5, 1.5, 3.0)
    velocity_std: float = 0.1
    max_dop: float = 20.0
    dop_full_trust: float = 2.0
    gate: Gate | None = None
    initial_position_std: tuple[float, float, float] = (3.0, 3.0, 5.0)
    initial_velocity_std: float = 0.5
    initial_attitude_std: tuple[float, float, float] = (0.01, 0.01, 0.05)
    gravity_model: GravityModel = GravityModel.SOMIGLIANA
    ellipsoid: Ellipsoid = WGS84

    def __post_init__(self) -> None:
        values = (
            *self.position_std,
            self.velocity_std,
            self.max_dop,
            self.dop_full_trust,
            *self.initial_position_std,
            self.initial_velocity_std,
            *self.initial_attitude_std,
        )
        if not all(math.isfinite(x) and x > 0 for x in values):
            raise InvalidInputError(f"GpsInsConfig standard deviations must be positive: {self}")
        if self.dop_full_trust > self.max_dop:
            raise InvalidInputError("dop_full_trust must not exceed max_dop")

    def dop_policy(self) -> QualityPolicy:
        """The DOP index as §3.4 uses it: weight from ``dop_full_trust``, drop above ``max_dop``."""
        return QualityPolicy(
            QualityIndex.GPS_DOP, Sense.LOWER_IS_BETTER, self.max_dop, self.dop_full_trust
        )

    def initial_covariance(self, llh: ArrayLike) -> FloatArray:
        """P0 (15, 15) in the error-state units (rad, rad, m, m/s, rad, m/s², rad/s)."""
        scale = np.diag(position_error_scale(llh, self.ellipsoid))
        pos = np.asarray(self.initial_position_std) / scale
        d = np.concatenate(
            [
                pos,
                [self.initial_velocity_std] * 3,
                self.initial_attitude_std,
                [self.imu.accel_bias_std] * 3,
                [self.imu.gyro_bias_std] * 3,
            ]
        )
        return np.diag(np.square(d))


def align_static(
    gyro: ArrayLike,
    accel: ArrayLike,
    fix: GpsFix,
    yaw: float = 0.0,
) -> InsState:
    """Initial state from a static interval and a GPS fix (accelerometer levelling).

    Roll and pitch from the mean specific force by thesis (2.13)
    (``φ = atan2(−f_y, −f_z)``, ``θ = atan(f_x/√(f_y²+f_z²))``), yaw given (magnetometer,
    a known heading, or 0 with a large initial yaw variance); position from the fix,
    velocity from the fix or zero. The gyro samples are only checked (a 0.01 °/h gyro is
    needed for gyrocompassing, which a MEMS handle IMU is not).

    Args:
        gyro: (N, 3) body rates of the static interval, rad/s.
        accel: (N, 3) specific forces of the static interval, m/s².
        fix: the first GPS fix.
        yaw: initial heading, rad.
    """
    f = np.asarray(accel, dtype=np.float64)
    w = np.asarray(gyro, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0 or w.shape != f.shape:
        raise InvalidInputError(f"need (N, 3) gyro and accel samples, got {w.shape}, {f.shape}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(w)) and math.isfinite(yaw)):
        raise InvalidInputError("alignment samples and yaw must be finite")
    fm = f.mean(axis=0)
    if np.linalg.norm(fm) < 1.0:
        raise InvalidInputError(f"no gravity in the alignment samples (|f| = {np.linalg.norm(fm)})")
    roll = math.atan2(-fm[1], -fm[2])  # (2.13)
    pitch = math.atan(fm[0] / math.hypot(fm[1], fm[2]))  # (2.13)
    v = np.zeros(3) if fix.velocity_ned is None else fix.velocity_ned
    return InsState(
        llh=np.array([fix.latitude, fix.longitude, fix.height]),
        velocity=v,
        attitude=euler_to_quat(roll, pitch, yaw),
    )


class GpsInsFilter:
    """Error-state EKF over :func:`mechanise` (thesis §3.2); see the module docstring.

    Args:
        config: filter parameters.
        initial: initial nominal state.
        t0: its time, s.
        P0: initial error covariance (15, 15); default ``config.initial_covariance``.
    """

    def __init__(
        self,
        config: GpsInsConfig,
        initial: InsState,
        t0: float,
        P0: ArrayLike | None = None,
    ) -> None:
        if not math.isfinite(t0):
            raise InvalidInputError(f"t0 must be finite, got {t0}")
        self._config = config
        self._state = initial
        self._t = float(t0)
        P = config.initial_covariance(initial.llh) if P0 is None else P0
        belief = GaussianState(np.zeros(ERROR_STATE_DIM), np.asarray(P, dtype=np.float64))
        self._P = np.array(belief.P)  # the time update's working copy
        self._belief: GaussianState | None = belief  # built again only when asked for
        self._counter = UpdateCounter()
        # the white-noise densities (Q_c is diagonal): the time update's qc
        self._qc = np.array(config.imu.spectral_density().diagonal(), dtype=np.float64)

    @property
    def t(self) -> float:
        """Time of the estimate, s."""
        return self._t

    @property
    def state(self) -> InsState:
        """Nominal (corrected) navigation state."""
        return self._state

    @property
    def covariance(self) -> FloatArray:
        """Error covariance P (15, 15) in the error-state units."""
        return self._gaussian().P

    def _gaussian(self) -> GaussianState:
        """The error belief (zero mean, P), checked symmetric positive definite."""
        if self._belief is None:
            self._belief = GaussianState(np.zeros(ERROR_STATE_DIM), self._P)
        return self._belief

    @property
    def position_std(self) -> FloatArray:
        """Position standard deviations [north, east, down], m."""
        scale = np.diag(position_error_scale(self._state.llh, self._config.ellipsoid))
        return np.sqrt(self._P.diagonal()[_R]) * scale

    @property
    def stats(self) -> FilterStats:
        """Counters of predictions and GPS updates (accepted, gated, DOP-skipped)."""
        return self._counter.snapshot()

    def predict_imu(self, t: float, gyro: ArrayLike, accel: ArrayLike) -> None:
        """Time update to ``t`` with the IMU sample held over ``(self.t, t]``.

        Φ = I + F dt + ½ (F dt)², Q_d = ½ (Φ G Q_c Gᵀ Φᵀ + G Q_c Gᵀ) dt (trapezoid).

        Raises:
            TimestampError: ``t`` is not after the filter's time.
        """
        if not (math.isfinite(t) and t > self._t):
            raise TimestampError(f"IMU time {t} is not after the filter's time {self._t}")
        dt = t - self._t
        cfg = self._config
        ell = cfg.ellipsoid
        st = self._state
        # own C-ordered float copies: one compiled signature, whatever the caller passes
        w, f = np.array(_vec3("gyro", gyro)), np.array(_vec3("accel", accel))
        lat, _, h = st.llh.tolist()
        gamma, dg_dlat, dg_dh = _somigliana(lat, h, ell)
        if cfg.gravity_model is not GravityModel.SOMIGLIANA:
            gamma = float(normal_gravity(lat, h, ell, cfg.gravity_model))
        llh, v, q = np.empty(3), np.empty(3), np.empty(4)
        P = np.empty((ERROR_STATE_DIM, ERROR_STATE_DIM))
        ok = _predict_step(
            *(np.array(x, dtype=np.float64) for x in (st.llh, st.velocity, st.attitude)),
            *(np.array(x, dtype=np.float64) for x in (st.accel_bias, st.gyro_bias)),
            self._P, self._qc, w, f, dt,
            ell.semimajor_axis, ell.flattening, ell.gravitational_constant, ell.angular_rate,
            list(GravityModel).index(cfg.gravity_model), gamma, dg_dlat, dg_dh, llh, v, q, P,
        )  # fmt: skip
        if not ok:  # the state is left at t
            raise NotPositiveDefiniteError(
                f"GPS/INS covariance lost positive definiteness at t = {t} "
                f"(diagonal {np.array2string(P.diagonal(), precision=3)})"
            )
        llh[1] = math.remainder(llh[1], 2.0 * math.pi)
        self._state = replace(st, llh=llh, velocity=v, attitude=q)
        self._P = P
        self._belief = None
        self._t = float(t)
        self._counter.predictions += 1

    def update_gps(self, fix: GpsFix) -> UpdateReport:
        """GPS position (and velocity) update (3.33); DOP gate first.

        A fix older than the filter's time is dropped (``OUT_OF_ORDER``); one with DOP
        above ``max_dop`` is skipped (``QUALITY``). Both are counted, neither changes the
        state. Between ``dop_full_trust`` and ``max_dop`` the fix's R is multiplied by
        ``(DOP / dop_full_trust)²`` (:meth:`GpsInsConfig.dop_policy`). The GPS fix is
        applied at the filter's current time (call it after predicting to the fix's time).
        """
        cfg = self._config
        m = 6 if fix.velocity_ned is not None else 3
        name = "gps"
        if fix.t < self._t - 1e-9:
            report = UpdateReport.dropped(UpdateReason.OUT_OF_ORDER, m, name)
            self._counter.record(report)
            return report
        r_scale = 1.0
        if fix.dop is not None:
            decision = cfg.dop_policy().evaluate(fix.dop)
            if not decision.use:
                report = UpdateReport.dropped(UpdateReason.QUALITY, m, name)
                self._counter.record(report)
                return report
            r_scale = decision.r_scale
        st = self._state
        scale = position_error_scale(st.llh, cfg.ellipsoid)
        dlon = math.remainder(st.llh[1] - fix.longitude, 2.0 * math.pi)
        diff = np.array([st.llh[0] - fix.latitude, dlon, st.llh[2] - fix.height])
        z_pos = scale @ diff  # (3.33)
        H = np.zeros((m, ERROR_STATE_DIM))
        H[0:3, _R] = -scale
        r_diag = list(np.square(cfg.position_std))
        z = z_pos
        if fix.velocity_ned is not None:
            z = np.concatenate([z_pos, st.velocity - fix.velocity_ned])  # (3.33)
            H[3:6, _V] = -np.eye(3)
            r_diag += [cfg.velocity_std**2] * 3
        new, report = update(
            self._gaussian(), z, np.zeros(m), H, r_scale * np.diag(r_diag), gate=cfg.gate, name=name
        )
        self._counter.record(report)
        if report.accepted:
            self._state = _inject(st, new.x)
            self._belief = GaussianState(np.zeros(ERROR_STATE_DIM), new.P)
            self._P = np.array(self._belief.P)
        return report


def _inject(state: InsState, dx: FloatArray) -> InsState:
    """Add the estimated error to the nominal state (δx = true − estimate)."""
    q = quat_normalize(quat_multiply(quat_from_rotation_vector(dx[_A]), state.attitude))
    llh = state.llh + dx[_R]
    llh[1] = math.remainder(llh[1], 2.0 * math.pi)
    return InsState(
        llh=llh,
        velocity=state.velocity + dx[_V],
        attitude=q,
        accel_bias=state.accel_bias + dx[_BA],
        gyro_bias=state.gyro_bias + dx[_BG],
    )
