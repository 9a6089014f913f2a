"""Compiled time update of the GPS/INS error-state EKF (the loops of one IMU sample).

:meth:`GpsInsFilter.predict_imu <intelligent_lead.estimation.gps_ins.GpsInsFilter.predict_imu>`
runs, per IMU sample, the strapdown step of :func:`~intelligent_lead.estimation.gps_ins.mechanise`
(thesis (3.21)–(3.28)), the error-state matrix F of (3.32) at the state before it, the noise
input G, ``Φ = I + F dt + ½ (F dt)²``, ``Q_d = ½ (Φ G Q_c Gᵀ Φᵀ + G Q_c Gᵀ) dt`` and
``P⁺ = Φ P Φᵀ + Q_d`` (the last through the generic ``predict_covariance`` loops of
:mod:`.ekf_kernels`). Written with numpy's small-array calls that is about a millisecond
a sample (a one-hour 100 Hz log took a quarter of an hour); these loops do the same
arithmetic on scalars. The numpy version (``gps_ins._predict_step_np``, built from the
public functions) is the fallback and the reference the tests compare against.

Gravity and its partials come in as numbers (the caller evaluates the configured normal
gravity model at the state's latitude and height); the longitude is wrapped by the caller
(``math.remainder``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.estimation.ekf_kernels import _covariance_ok, _predict_covariance

__all__ = ["HELPERS", "predict_step_loops"]

FloatArray = NDArray[np.float64]

N = 15
"""Error-state dimension: δr (φ, λ, h), δv (NED), ψ, δb_a, δb_g."""


def _dcm_bn(q: FloatArray, out: FloatArray) -> None:
    """``C_b^n`` of ``q`` (normalised), the transpose of thesis (2.17)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q0, q1, q2, q3 = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    out[0, 0] = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    out[1, 0] = 2.0 * (q0 * q3 + q1 * q2)
    out[2, 0] = 2.0 * (q1 * q3 - q0 * q2)
    out[0, 1] = 2.0 * (q1 * q2 - q0 * q3)
    out[1, 1] = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    out[2, 1] = 2.0 * (q0 * q1 + q2 * q3)
    out[0, 2] = 2.0 * (q0 * q2 + q1 * q3)
    out[1, 2] = 2.0 * (q2 * q3 - q0 * q1)
    out[2, 2] = 1.0 - 2.0 * (q1 * q1 + q2 * q2)


def _rotation_quat(r0: float, r1: float, r2: float, out: FloatArray) -> None:
    """``exp(½ r) = [cos(|r|/2), sin(|r|/2) r/|r|]`` (the identity for r = 0)."""
    half = 0.5 * math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    s = 0.5 * math.sin(half) / half if half > 1e-8 else 0.5 * (1.0 - half * half / 6.0)
    out[0] = math.cos(half)
    out[1] = s * r0
    out[2] = s * r1
    out[3] = s * r2


def _quat_product(p: FloatArray, q: FloatArray, out: FloatArray) -> None:
    """Hamilton product ``p ⊗ q`` (thesis (2.4))."""
    a0, a1, a2, a3 = p[0], p[1], p[2], p[3]
    b0, b1, b2, b3 = q[0], q[1], q[2], q[3]
    out[0] = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    out[1] = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    out[2] = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    out[3] = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0


def _radii(lat: float, a: float, e2: float) -> tuple[float, float]:
    """Meridian and transverse radii ``R_φ, R_λ`` at ``lat``, m."""
    s = math.sin(lat)
    w = 1.0 - e2 * s * s
    re = a / math.sqrt(w)
    return re * (1.0 - e2) / w, re


def _set_skew(F: FloatArray, r: int, c: int, x: float, y: float, z: float, sign: float) -> None:
    """``F[r:r+3, c:c+3] = sign · S([x, y, z])`` (thesis (3.10))."""
    F[r, c] = 0.0
    F[r, c + 1] = -sign * z
    F[r, c + 2] = sign * y
    F[r + 1, c] = sign * z
    F[r + 1, c + 1] = 0.0
    F[r + 1, c + 2] = -sign * x
    F[r + 2, c] = -sign * y
    F[r + 2, c + 1] = sign * x
    F[r + 2, c + 2] = 0.0


def predict_step_loops(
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
    """One IMU sample's time update, with the white-noise densities ``qc`` (12,) of
    ``[w_a, w_g, w_ba, w_bg]`` (``Q_c`` = diag(qc)); False when ``P⁺`` is not finite with a
    positive diagonal (nothing else is checked per sample). ``gm`` (the ellipsoid's GM) and
    ``model`` (the gravity model's index in ``GravityModel``) are the numpy twin's: here
    gravity comes in as ``gamma``."""
    e2 = f * (2.0 - f)
    lat, lon, h = llh[0], llh[1], llh[2]
    v0, v1, v2 = v[0], v[1], v[2]
    rn, re = _radii(lat, a, e2)
    ren, rnn = re + h, rn + h
    s, c = math.sin(lat), math.cos(lat)
    tan = math.tan(lat)
    cbn = np.empty((3, 3))
    _dcm_bn(q, cbn)
    # earth and transport rates (3.22) and their partials
    wie0, wie2 = om * c, -om * s
    wen0, wen1, wen2 = v1 / ren, -v0 / rnn, -v1 * tan / ren
    w = 1.0 - e2 * s * s
    drn = 3.0 * rn * e2 * s * c / w
    dre = re * e2 * s * c / w
    sec2 = 1.0 / (c * c)
    # ∂(2ω_ie + ω_en)/∂φ and ∂ω_en/∂h (the only non-zero columns), ∂ω_en/∂v
    den_lat0 = -v1 * dre / (ren * ren)
    den_lat1 = v0 * drn / (rnn * rnn)
    den_lat2 = -v1 * sec2 / ren + v1 * tan * dre / (ren * ren)
    den_h0, den_h1, den_h2 = -v1 / (ren * ren), v0 / (rnn * rnn), v1 * tan / (ren * ren)
    dcor_lat0, dcor_lat1, dcor_lat2 = 2.0 * -om * s + den_lat0, den_lat1, 2.0 * -om * c + den_lat2
    fb0, fb1, fb2 = accel[0] - ba[0], accel[1] - ba[1], accel[2] - ba[2]
    fn0 = cbn[0, 0] * fb0 + cbn[0, 1] * fb1 + cbn[0, 2] * fb2
    fn1 = cbn[1, 0] * fb0 + cbn[1, 1] * fb1 + cbn[1, 2] * fb2
    fn2 = cbn[2, 0] * fb0 + cbn[2, 1] * fb1 + cbn[2, 2] * fb2

    # F (3.32) with the bias states (gps_ins.error_state_matrix)
    F = np.zeros((N, N))
    F[0, 0] = -v0 * drn / (rnn * rnn)
    F[0, 2] = -v0 / (rnn * rnn)
    F[1, 0] = v1 * tan / (ren * c) - v1 * dre / (ren * ren * c)
    F[1, 2] = -v1 / (ren * ren * c)
    F[0, 3] = 1.0 / rnn
    F[1, 4] = 1.0 / (ren * c)
    F[2, 5] = -1.0
    # F_vr = −(∂(2ω_ie + ω_en)/∂r) × v, plus gravity's partials
    F[3, 0] = -(dcor_lat1 * v2 - dcor_lat2 * v1)
    F[4, 0] = -(dcor_lat2 * v0 - dcor_lat0 * v2)
    F[5, 0] = -(dcor_lat0 * v1 - dcor_lat1 * v0) + dg_dlat
    F[3, 2] = -(den_h1 * v2 - den_h2 * v1)
    F[4, 2] = -(den_h2 * v0 - den_h0 * v2)
    F[5, 2] = -(den_h0 * v1 - den_h1 * v0) + dg_dh
    # F_vv = −S(2ω_ie + ω_en) − (∂ω_en/∂v) × v
    _set_skew(F, 3, 3, 2.0 * wie0 + wen0, wen1, 2.0 * wie2 + wen2, -1.0)
    inv_ren, inv_rnn, tan_ren = 1.0 / ren, 1.0 / rnn, tan / ren
    # columns of ∂ω_en/∂v: [0, −1/rnn, 0], [1/ren, 0, −tan/ren], [0, 0, 0]
    F[3, 3] -= -inv_rnn * v2
    F[5, 3] -= inv_rnn * v0
    F[3, 4] -= tan_ren * v1
    F[4, 4] -= (-tan_ren) * v0 - inv_ren * v2
    F[5, 4] -= inv_ren * v1
    _set_skew(F, 3, 6, fn0, fn1, fn2, -1.0)
    # F_ρr = −(∂ω_ie/∂r + ∂ω_en/∂r), F_ρv = −∂ω_en/∂v, F_ρρ = −S(ω_in)
    F[6, 0] = -(-om * s + den_lat0)
    F[7, 0] = -den_lat1
    F[8, 0] = -(-om * c + den_lat2)
    F[6, 2] = -den_h0
    F[7, 2] = -den_h1
    F[8, 2] = -den_h2
    F[6, 4] = -inv_ren
    F[7, 3] = inv_rnn
    F[8, 4] = tan_ren
    _set_skew(F, 6, 6, wie0 + wen0, wen1, wie2 + wen2, -1.0)
    for i in range(3):
        for j in range(3):
            F[3 + i, 9 + j] = -cbn[i, j]
            F[6 + i, 12 + j] = -cbn[i, j]

    # Φ = I + F dt + ½ (F dt)²
    Phi = np.empty((N, N))
    for i in range(N):
        for j in range(N):
            acc = 0.0
            for k in range(N):
                acc += F[i, k] * F[k, j]
            Phi[i, j] = F[i, j] * dt + 0.5 * acc * dt * dt
        Phi[i, i] += 1.0
    # G maps [w_a, w_g, w_ba, w_bg] by −C_b^n, −C_b^n, I, I onto rows 3, 6, 9, 12
    G = np.zeros((N, 12))
    for i in range(3):
        for j in range(3):
            G[3 + i, j] = -cbn[i, j]
            G[6 + i, 3 + j] = -cbn[i, j]
        G[9 + i, 6 + i] = 1.0
        G[12 + i, 9 + i] = 1.0
    # P⁺ = Φ P Φᵀ + Q_d = Φ (P + ½ G Q_c Gᵀ dt) Φᵀ + ½ G Q_c Gᵀ dt
    half = np.empty(12)
    for k in range(12):
        half[k] = 0.5 * qc[k]
    M = np.empty((N, N))
    for i in range(N):
        for j in range(N):
            acc = 0.0
            for k in range(12):
                acc += G[i, k] * half[k] * G[j, k]
            M[i, j] = P[i, j] + acc * dt
    P_out[:, :] = _predict_covariance(Phi, M, G, half, dt)
    ok = _covariance_ok(P_out)

    # strapdown step (gps_ins.mechanise)
    wib0, wib1, wib2 = gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2]
    dq = np.empty(4)
    q_body = np.empty(4)
    _rotation_quat(wib0 * dt, wib1 * dt, wib2 * dt, dq)
    _quat_product(q, dq, q_body)  # (2.6), exact for a constant rate
    win0, win1, win2 = wie0 + wen0, wen1, wie2 + wen2
    _rotation_quat(-win0 * dt, -win1 * dt, -win2 * dt, dq)
    _quat_product(dq, q_body, q_out)
    nq = math.sqrt(q_out[0] ** 2 + q_out[1] ** 2 + q_out[2] ** 2 + q_out[3] ** 2)
    for i in range(4):
        q_out[i] /= nq
    q_mid = np.empty(4)
    for i in range(4):
        q_mid[i] = q[i] + q_out[i]
    _dcm_bn(q_mid, cbn)
    fm0 = cbn[0, 0] * fb0 + cbn[0, 1] * fb1 + cbn[0, 2] * fb2
    fm1 = cbn[1, 0] * fb0 + cbn[1, 1] * fb1 + cbn[1, 2] * fb2
    fm2 = cbn[2, 0] * fb0 + cbn[2, 1] * fb1 + cbn[2, 2] * fb2
    c0, c1, c2 = wen0 + 2.0 * wie0, wen1, wen2 + 2.0 * wie2
    a0 = fm0 - (c1 * v2 - c2 * v1)  # (3.26)
    a1 = fm1 - (c2 * v0 - c0 * v2)
    a2 = fm2 - (c0 * v1 - c1 * v0) + gamma
    v_out[0] = v0 + a0 * dt
    v_out[1] = v1 + a1 * dt
    v_out[2] = v2 + a2 * dt
    m0, m1, m2 = 0.5 * (v0 + v_out[0]), 0.5 * (v1 + v_out[1]), 0.5 * (v2 + v_out[2])
    h_new = h - m2 * dt  # (3.21)
    h_mid = 0.5 * (h + h_new)
    lat_new = lat + m0 / (rn + h_mid) * dt  # (3.21)
    lat_mid = 0.5 * (lat + lat_new)
    _, re_mid = _radii(lat_mid, a, e2)
    llh_out[0] = lat_new
    llh_out[1] = lon + m1 / ((re_mid + h_mid) * math.cos(lat_mid)) * dt  # (3.21)
    llh_out[2] = h_new
    return ok


HELPERS = (
    _dcm_bn,
    _rotation_quat,
    _quat_product,
    _radii,
    _set_skew,
    _predict_covariance,
    _covariance_ok,
)
"""The functions :func:`predict_step_loops` calls, for :class:`~intelligent_lead._jit.Kernel`."""
