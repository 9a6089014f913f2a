"""The lead EKF's time and measurement updates as compiled kernels (numba on first use,
numpy otherwise).

``propagate(x, P, ω, f, g, dt, var_v, var_g, B, x_out, P_out)`` is one Euler step of
(3.34), (3.38), (3.39) with ``P⁺ = Φ P Φᵀ + Q_d`` (docs/errata.md E7): the same maths as
:func:`~intelligent_lead.estimation.lead_model.lead_dynamics` and
:func:`~intelligent_lead.estimation.lead_model.lead_jacobian`, with the exact rotation
quaternion of the step. ``ω`` and ``f`` are the compensated IMU inputs (rad/s, m/s²,
``lead_sensor``), ``g`` gravity in N, ``var_v`` the velocity noise density² (accelerometer,
model and base terms), ``var_g`` the gyro's, and ``B`` (3, 6) the base motion's addition to
``∂v'/∂[p, v]`` times ``dt`` (zeros for the thesis's inertial frame).

``update(x, P, H, R, e, threshold, reject, defer, x_out, P_out, S_out)`` is the
measurement update of the same filter: innovation, gate (``eᵀ S⁻¹ e`` against
``threshold``: reject, or inflate S to it), gain, the quaternion's renormalisation and the
Joseph-form covariance composed with its Jacobian ``I − q qᵀ``.
``fk_innovation`` forms the forward-kinematics measurement's innovation and R.

The kernels write into arrays the caller allocates and return only scalars: handing a
new array back from compiled code costs more (≈ 1.5 µs each) than a 10-state step's
arithmetic. The numpy twins assemble Φ from the same closed forms.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel, read_only
from intelligent_lead.estimation.ekf_kernels import (
    _covariance_ok,
    _innovation,
    innovation,
    joseph_covariance,
)

__all__ = [
    "ACCEPTED",
    "DEFERRED",
    "INFLATED",
    "NOT_POSITIVE_DEFINITE",
    "POSTERIOR_NOT_POSITIVE",
    "REJECTED",
    "fk_innovation",
    "propagate",
    "track_still",
    "update",
]

FloatArray = NDArray[np.float64]


def _step_terms(
    x: FloatArray, w: FloatArray, g: FloatArray, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Φ (10, 10), G (7, 3) of the gyro noise, the new state (10,) and δq (4,)."""
    p0, p1, p2 = x[0], x[1], x[2]
    v0, v1, v2 = x[3], x[4], x[5]
    q0, q1, q2, q3 = x[6], x[7], x[8], x[9]
    w0, w1, w2 = w[0], w[1], w[2]
    g0, g1, g2 = g[0], g[1], g[2]
    # C_n^b(q), (2.17) = (3.45)
    c00 = 1 - 2 * (q2 * q2 + q3 * q3)
    c01 = 2 * (q0 * q3 + q1 * q2)
    c02 = 2 * (q1 * q3 - q0 * q2)
    c10 = 2 * (q1 * q2 - q0 * q3)
    c11 = 1 - 2 * (q1 * q1 + q3 * q3)
    c12 = 2 * (q0 * q1 + q2 * q3)
    c20 = 2 * (q0 * q2 + q1 * q3)
    c21 = 2 * (q2 * q3 - q0 * q1)
    c22 = 1 - 2 * (q1 * q1 + q2 * q2)
    # exact rotation quaternion of the step
    wn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    half = 0.5 * wn * dt
    if half < 1e-8:
        d0, sh = 1.0, 0.5 * dt
    else:
        d0, sh = math.cos(half), math.sin(half) / wn
    d1, d2, d3 = sh * w0, sh * w1, sh * w2
    t = 2.0 * dt  # ∂(C_b^n v)/∂q and ∂(C_n^b g)/∂q (3.44) carry a 2; times dt
    dv = q1 * v0 + q2 * v1 + q3 * v2
    dg = -q1 * g0 - q2 * g1 - q3 * g2
    phi = np.zeros((10, 10))
    for i in range(10):
        phi[i, i] = 1.0
    # (3.42): p rows, ∂p'/∂v = C_b^n dt, ∂p'/∂q = ∂(C_b^n v)/∂q dt
    phi[0, 3], phi[0, 4], phi[0, 5] = c00 * dt, c10 * dt, c20 * dt
    phi[1, 3], phi[1, 4], phi[1, 5] = c01 * dt, c11 * dt, c21 * dt
    phi[2, 3], phi[2, 4], phi[2, 5] = c02 * dt, c12 * dt, c22 * dt
    phi[0, 6] = t * (q0 * v0 + q2 * v2 - q3 * v1)
    phi[0, 7] = t * dv
    phi[0, 8] = t * (q1 * v1 - v0 * q2 + q0 * v2)
    phi[0, 9] = t * (q1 * v2 - v0 * q3 - q0 * v1)
    phi[1, 6] = t * (q0 * v1 + q3 * v0 - q1 * v2)
    phi[1, 7] = t * (q2 * v0 - v1 * q1 - q0 * v2)
    phi[1, 8] = t * dv
    phi[1, 9] = t * (q2 * v2 - v1 * q3 + q0 * v0)
    phi[2, 6] = t * (q0 * v2 + q1 * v1 - q2 * v0)
    phi[2, 7] = t * (q3 * v0 - v2 * q1 + q0 * v1)
    phi[2, 8] = t * (q3 * v1 - v2 * q2 - q0 * v0)
    phi[2, 9] = t * dv
    # v rows: −S(ω) dt and ∂(C_n^b g)/∂q dt
    phi[3, 4], phi[3, 5] = w2 * dt, -w1 * dt
    phi[4, 3], phi[4, 5] = -w2 * dt, w0 * dt
    phi[5, 3], phi[5, 4] = w1 * dt, -w0 * dt
    phi[3, 6] = t * (q0 * g0 - q2 * g2 + q3 * g1)
    phi[3, 7] = -t * dg
    phi[3, 8] = -t * (-q1 * g1 + g0 * q2 + q0 * g2)
    phi[3, 9] = -t * (-q1 * g2 + g0 * q3 - q0 * g1)
    phi[4, 6] = t * (q0 * g1 - q3 * g0 + q1 * g2)
    phi[4, 7] = -t * (-q2 * g0 + g1 * q1 - q0 * g2)
    phi[4, 8] = -t * dg
    phi[4, 9] = -t * (-q2 * g2 + g1 * q3 + q0 * g0)
    phi[5, 6] = t * (q0 * g2 - q1 * g1 + q2 * g0)
    phi[5, 7] = -t * (-q3 * g0 + g2 * q1 + q0 * g1)
    phi[5, 8] = -t * (-q3 * g1 + g2 * q2 - q0 * g0)
    phi[5, 9] = -t * dg
    # exact ∂(q ⊗ δq)/∂q = R(δq): the ½Ω(ω) block of (3.42) integrated over the step
    phi[6, 6], phi[6, 7], phi[6, 8], phi[6, 9] = d0, -d1, -d2, -d3
    phi[7, 6], phi[7, 7], phi[7, 8], phi[7, 9] = d1, d0, d3, -d2
    phi[8, 6], phi[8, 7], phi[8, 8], phi[8, 9] = d2, -d3, d0, d1
    phi[9, 6], phi[9, 7], phi[9, 8], phi[9, 9] = d3, d2, -d1, d0
    # gyro noise enters v' (via −ω × v) and q' (via ½ Ξ(q))
    G = np.zeros((7, 3))
    G[0, 1], G[0, 2] = -v2, v1
    G[1, 0], G[1, 2] = v2, -v0
    G[2, 0], G[2, 1] = -v1, v0
    G[3, 0], G[3, 1], G[3, 2] = -0.5 * q1, -0.5 * q2, -0.5 * q3
    G[4, 0], G[4, 1], G[4, 2] = 0.5 * q0, -0.5 * q3, 0.5 * q2
    G[5, 0], G[5, 1], G[5, 2] = 0.5 * q3, 0.5 * q0, -0.5 * q1
    G[6, 0], G[6, 1], G[6, 2] = -0.5 * q2, 0.5 * q1, 0.5 * q0
    # (3.34): p' = C_b^n v; (3.38): v' = f + C_n^b g_n − ω × v (f added by the caller)
    # (3.39): q ⊗ δq = R(δq) q, renormalised
    n0 = d0 * q0 - d1 * q1 - d2 * q2 - d3 * q3
    n1 = d1 * q0 + d0 * q1 + d3 * q2 - d2 * q3
    n2 = d2 * q0 - d3 * q1 + d0 * q2 + d1 * q3
    n3 = d3 * q0 + d2 * q1 - d1 * q2 + d0 * q3
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    if n0 < 0:
        nn = -nn
    x_new = np.empty(10)
    x_new[0] = p0 + (c00 * v0 + c10 * v1 + c20 * v2) * dt
    x_new[1] = p1 + (c01 * v0 + c11 * v1 + c21 * v2) * dt
    x_new[2] = p2 + (c02 * v0 + c12 * v1 + c22 * v2) * dt
    x_new[3] = v0 + ((c00 * g0 + c01 * g1 + c02 * g2) - (w1 * v2 - w2 * v1)) * dt
    x_new[4] = v1 + ((c10 * g0 + c11 * g1 + c12 * g2) - (w2 * v0 - w0 * v2)) * dt
    x_new[5] = v2 + ((c20 * g0 + c21 * g1 + c22 * g2) - (w0 * v1 - w1 * v0)) * dt
    x_new[6] = n0 / nn
    x_new[7] = n1 / nn
    x_new[8] = n2 / nn
    x_new[9] = n3 / nn
    dq = np.empty(4)
    dq[0], dq[1], dq[2], dq[3] = d0, d1, d2, d3
    return phi, G, x_new, dq


def _propagate(
    x: FloatArray,
    P: FloatArray,
    w: FloatArray,
    f: FloatArray,
    g: FloatArray,
    dt: float,
    var_v: float,
    var_g: float,
    B: FloatArray,
    x_out: FloatArray,
    P_out: FloatArray,
) -> bool:
    phi, G, x_new, _ = _step_terms(x, w, g, dt)
    for i in range(10):
        x_out[i] = x_new[i]
    for i in range(3):
        x_out[3 + i] += f[i] * dt
        for j in range(6):
            phi[3 + i, j] += B[i, j]
    T = np.empty((10, 10))
    for i in range(10):
        for j in range(10):
            s = 0.0
            for k in range(10):
                s += phi[i, k] * P[k, j]
            T[i, j] = s
    qg = var_g * dt
    for i in range(10):
        for j in range(i, 10):
            s = 0.0
            for k in range(10):
                s += T[i, k] * phi[j, k]
            if i >= 3 and j >= 3:
                s += qg * (G[i - 3, 0] * G[j - 3, 0] + G[i - 3, 1] * G[j - 3, 1]
                           + G[i - 3, 2] * G[j - 3, 2])  # fmt: skip
            if i == j and 3 <= i < 6:
                s += var_v * dt
            P_out[i, j] = s
            P_out[j, i] = s
    return _covariance_ok(P_out)


def _propagate_np(
    x: FloatArray,
    P: FloatArray,
    w: FloatArray,
    f: FloatArray,
    g: FloatArray,
    dt: float,
    var_v: float,
    var_g: float,
    B: FloatArray,
    x_out: FloatArray,
    P_out: FloatArray,
) -> bool:
    phi, G, x_new, _ = _step_terms(x, w, g, dt)
    x_new[3:6] += f * dt
    phi[3:6, :6] += B
    out = phi @ P @ phi.T
    out[3:, 3:] += (var_g * dt) * (G @ G.T)
    out[3:6, 3:6] += var_v * dt * np.eye(3)
    x_out[:] = x_new
    P_out[:] = 0.5 * (out + out.T)
    d = P_out.diagonal()
    return bool(min(d.tolist()) > 0.0 and math.isfinite(float(P_out.sum())))


def _example_state() -> tuple[FloatArray, FloatArray]:
    x = np.zeros(10)
    x[6] = 1.0
    return x, np.eye(10)


def _example_propagate() -> list[tuple[object, ...]]:
    # IMU inputs straight from a message (read-only) or compensated for the base (not)
    x, P = _example_state()
    B, z, ro = np.zeros((3, 6)), np.zeros(3), read_only(np.zeros(3))
    outs = (np.empty(10), np.empty((10, 10)))
    return [(x, P, w, w, z, 0.01, 1.0, 1.0, B, *outs) for w in (z, ro)]


def _example_update() -> list[tuple[object, ...]]:
    x, P = _example_state()
    outs = (np.empty(10), np.empty((10, 10)), np.empty((3, 3)))
    return [(x, P, np.eye(10)[:3], np.eye(3), np.zeros(3), math.inf, False, False, *outs)]


def _example_fk_innovation() -> list[tuple[object, ...]]:
    x, _ = _example_state()
    T, J = np.eye(4), np.ones((6, 8))
    return [(T, J, x, 1e-6, 1e-6, 1e-6, np.empty(m), np.empty((m, m))) for m in (3, 7)]


propagate = Kernel(
    _propagate,
    _propagate_np,
    helpers=(_step_terms, _covariance_ok),
    examples=_example_propagate,
)
"""``propagate(x, P, ω, f, g, dt, var_v, var_g, B, x_out, P_out)`` writes ``x⁺`` and
``P⁺`` (module docstring) into ``x_out`` and ``P_out``; returns whether ``P⁺`` passes the
cheap covariance test (a positive diagonal, finite entries)."""


ACCEPTED, INFLATED, REJECTED, NOT_POSITIVE_DEFINITE, DEFERRED, POSTERIOR_NOT_POSITIVE = range(6)
"""The status :data:`update` returns."""


def _gate(
    S: FloatArray, Si: FloatArray, R: FloatArray, d2: float, threshold: float, reject: bool
) -> tuple[int, float, FloatArray, FloatArray, FloatArray]:
    """Status, scale and the (inflated) S, S⁻¹, R of a gated innovation."""
    if not math.isfinite(d2):
        return NOT_POSITIVE_DEFINITE, 1.0, S, Si, R
    if d2 <= threshold:
        return ACCEPTED, 1.0, S, Si, R
    if reject:
        return REJECTED, 1.0, S, Si, R
    scale = d2 / threshold  # S → κ S; R grows by what S does
    return INFLATED, scale, scale * S, Si / scale, R + (scale - 1.0) * S


def _posterior(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray,
    R: FloatArray,
    e: FloatArray,
    PHt: FloatArray,
    Si: FloatArray,
    x_out: FloatArray,
    P_out: FloatArray,
) -> None:
    """Gain, ``x + K e`` with q renormalised, and the Joseph form composed with the
    renormalisation's Jacobian ``M = diag(I, I − q qᵀ)``:
    ``P⁺ = M [(I − K H) P (I − K H)ᵀ + K R Kᵀ] Mᵀ + 10⁻¹² q qᵀ`` (q block), in loops
    that use the shape of the product: ``(I − K H) P = P − K (H P)``."""
    n = P.shape[0]
    m = H.shape[0]
    K = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            s = 0.0
            for k in range(m):
                s += PHt[i, k] * Si[k, j]
            K[i, j] = s
    for i in range(n):
        s = x[i]
        for k in range(m):
            s += K[i, k] * e[k]
        x_out[i] = s
    a, b, c, d = x_out[6], x_out[7], x_out[8], x_out[9]
    nq = math.sqrt(a * a + b * b + c * c + d * d)
    for i in range(6, 10):
        x_out[i] /= nq
    HP = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += H[i, k] * P[k, j]
            HP[i, j] = s
    A = np.empty((n, n))  # (I − K H) P
    for i in range(n):
        for j in range(n):
            s = P[i, j]
            for k in range(m):
                s -= K[i, k] * HP[k, j]
            A[i, j] = s
    AHt = np.empty((n, m))
    KR = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            s = 0.0
            r = 0.0
            for k in range(n):
                s += A[i, k] * H[j, k]
            for k in range(m):
                r += K[i, k] * R[k, j]
            AHt[i, j] = s
            KR[i, j] = r
    for i in range(n):
        for j in range(i, n):
            s = A[i, j]
            for k in range(m):
                s += (KR[i, k] - AHt[i, k]) * K[j, k]
            P_out[i, j] = s
            P_out[j, i] = s
    # M P⁺ Mᵀ with M's block I − q qᵀ on rows and columns 6…9
    q0, q1, q2, q3 = x_out[6], x_out[7], x_out[8], x_out[9]
    for j in range(n):  # rows: Y[6:, j] = P[6:, j] − q (qᵀ P[6:, j])
        t = q0 * P_out[6, j] + q1 * P_out[7, j] + q2 * P_out[8, j] + q3 * P_out[9, j]
        P_out[6, j] -= q0 * t
        P_out[7, j] -= q1 * t
        P_out[8, j] -= q2 * t
        P_out[9, j] -= q3 * t
    for i in range(n):  # columns, the same
        t = q0 * P_out[i, 6] + q1 * P_out[i, 7] + q2 * P_out[i, 8] + q3 * P_out[i, 9]
        P_out[i, 6] -= q0 * t
        P_out[i, 7] -= q1 * t
        P_out[i, 8] -= q2 * t
        P_out[i, 9] -= q3 * t
    for i in range(6, 10):
        for j in range(i, 10):
            s = 0.5 * (P_out[i, j] + P_out[j, i]) + 1e-12 * x_out[i] * x_out[j]
            P_out[i, j] = s
            P_out[j, i] = s


def _posterior_np(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray,
    R: FloatArray,
    e: FloatArray,
    PHt: FloatArray,
    Si: FloatArray,
    x_out: FloatArray,
    P_out: FloatArray,
) -> None:
    K = PHt @ Si
    x_new = x + K @ e
    x_new[6:] /= math.sqrt(float(x_new[6:] @ x_new[6:]))
    q = x_new[6:]
    J = np.eye(4) - np.outer(q, q)
    out = joseph_covariance.numpy(P, K, H, R, J, 6)
    out[6:, 6:] += 1e-12 * np.outer(q, q)
    x_out[:] = x_new
    P_out[:] = out


def _update(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray,
    R: FloatArray,
    e: FloatArray,
    threshold: float,
    reject: bool,
    defer: bool,
    x_out: FloatArray,
    P_out: FloatArray,
    S_out: FloatArray,
) -> tuple[float, float, int]:
    PHt, S, Si, d2 = _innovation(P, H, R, e)
    status, scale, S, Si, R = _gate(S, Si, R, d2, threshold, reject)
    S_out[:, :] = S
    if defer and INFLATED <= status <= REJECTED:  # the gate failed
        return d2, scale, DEFERRED
    if status >= REJECTED:  # or NOT_POSITIVE_DEFINITE: nothing to apply
        return d2, scale, status
    _posterior(x, P, H, R, e, PHt, Si, x_out, P_out)
    if not _covariance_ok(P_out):
        return d2, scale, POSTERIOR_NOT_POSITIVE
    return d2, scale, status


def _update_np(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray,
    R: FloatArray,
    e: FloatArray,
    threshold: float,
    reject: bool,
    defer: bool,
    x_out: FloatArray,
    P_out: FloatArray,
    S_out: FloatArray,
) -> tuple[float, float, int]:
    PHt, S, Si, d2 = innovation.numpy(P, H, R, e)
    status, scale, S, Si, R = _gate(S, Si, R, d2, threshold, reject)
    S_out[:] = S
    if defer and status in (INFLATED, REJECTED):
        return d2, scale, DEFERRED
    if status >= REJECTED:
        return d2, scale, status
    _posterior_np(x, P, H, R, e, PHt, Si, x_out, P_out)
    if not (min(P_out.diagonal().tolist()) > 0.0 and math.isfinite(float(P_out.sum()))):
        return d2, scale, POSTERIOR_NOT_POSITIVE
    return d2, scale, status


update = Kernel(
    _update,
    _update_np,
    helpers=(_innovation, _gate, _posterior, _covariance_ok),
    examples=_example_update,
)
"""``update(x, P, H, R, e, threshold, reject, defer, x_out, P_out, S_out)`` →
``(d², scale, status)``; writes ``x⁺``, ``P⁺`` into ``x_out``, ``P_out`` (only when the
update is applied: ACCEPTED, INFLATED, or POSTERIOR_NOT_POSITIVE when ``P⁺`` fails the
cheap test) and the innovation covariance S actually used into ``S_out``. ``threshold``
inf means no gate; with ``defer`` an innovation beyond the threshold is applied to
nothing and comes back DEFERRED (the caller looks for a faulty joint first)."""


def _fk_innovation(
    T: FloatArray,
    J: FloatArray,
    x: FloatArray,
    var_theta: float,
    floor_p2: float,
    floor_q2: float,
    e_out: FloatArray,
    R_out: FloatArray,
) -> None:
    n = J.shape[1]
    for i in range(3):
        e_out[i] = T[i, 3] - x[i]
        for j in range(3):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            R_out[i, j] = var_theta * s + (floor_p2 if i == j else 0.0)
    if e_out.shape[0] == 3:
        return
    for i in range(3, 7):
        for j in range(7):
            R_out[i, j] = 0.0
            R_out[j, i] = 0.0
    q0, q1, q2, q3 = x[6], x[7], x[8], x[9]
    # the FK attitude, C_n^b = (T's rotation)ᵀ, by Shepperd's method (rotations.dcm_to_quat)
    a00, a01, a02 = T[0, 0], T[1, 0], T[2, 0]
    a10, a11, a12 = T[0, 1], T[1, 1], T[2, 1]
    a20, a21, a22 = T[0, 2], T[1, 2], T[2, 2]
    s0 = 1 + a00 + a11 + a22
    s1 = 1 + a00 - a11 - a22
    s2 = 1 - a00 + a11 - a22
    s3 = 1 - a00 - a11 + a22
    big = max(s0, s1, s2, s3)
    if s0 == big:
        r0, r1, r2, r3 = s0, a12 - a21, a20 - a02, a01 - a10
    elif s1 == big:
        r0, r1, r2, r3 = a12 - a21, s1, a01 + a10, a02 + a20
    elif s2 == big:
        r0, r1, r2, r3 = a20 - a02, a01 + a10, s2, a12 + a21
    else:
        r0, r1, r2, r3 = a01 - a10, a02 + a20, a12 + a21, s3
    nr = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
    if r0 / nr < 0.0:
        nr = -nr
    f0, f1, f2, f3 = r0 / nr, r1 / nr, r2 / nr, r3 / nr
    if f0 * q0 + f1 * q1 + f2 * q2 + f3 * q3 < 0:
        f0, f1, f2, f3 = -f0, -f1, -f2, -f3
    d0, d1, d2, d3 = f0 - q0, f1 - q1, f2 - q2, f3 - q3
    # only the tangent part is information: the norm direction is second order
    qd = q0 * d0 + q1 * d1 + q2 * d2 + q3 * d3
    e_out[3], e_out[4], e_out[5], e_out[6] = d0 - qd * q0, d1 - qd * q1, d2 - qd * q2, d3 - qd * q3
    # R_q = G S_w Gᵀ + 10⁻¹⁰ q qᵀ, G = ½ Ξ(q) C_n^b(q), S_w = σ² J_ω J_ωᵀ + floor² I
    Sw = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(n):
                s += J[3 + i, k] * J[3 + j, k]
            Sw[i, j] = var_theta * s + (floor_q2 if i == j else 0.0)
    G = _half_xi_dcm(q0, q1, q2, q3)
    GS = np.empty((4, 3))
    for i in range(4):
        for j in range(3):
            GS[i, j] = G[i, 0] * Sw[0, j] + G[i, 1] * Sw[1, j] + G[i, 2] * Sw[2, j]
    q = (q0, q1, q2, q3)
    for i in range(4):
        for j in range(4):
            s = GS[i, 0] * G[j, 0] + GS[i, 1] * G[j, 1] + GS[i, 2] * G[j, 2]
            R_out[3 + i, 3 + j] = s + 1e-10 * (q[i] * q[j])


def _half_xi_dcm(q0: float, q1: float, q2: float, q3: float) -> FloatArray:
    """``½ Ξ(q) C_n^b(q)`` (4, 3), compiled here and plain Python behind
    :func:`~intelligent_lead.estimation.lead_model.half_xi_dcm`; the rows of ½ Ξ(q) are
    [−q1, −q2, −q3], [q0, −q3, q2], [q3, q0, −q1], [−q2, q1, q0]."""
    c00 = 1 - 2 * (q2 * q2 + q3 * q3)  # C_n^b, (2.17)
    c01 = 2 * (q0 * q3 + q1 * q2)
    c02 = 2 * (q1 * q3 - q0 * q2)
    c10 = 2 * (q1 * q2 - q0 * q3)
    c11 = 1 - 2 * (q1 * q1 + q3 * q3)
    c12 = 2 * (q0 * q1 + q2 * q3)
    c20 = 2 * (q0 * q2 + q1 * q3)
    c21 = 2 * (q2 * q3 - q0 * q1)
    c22 = 1 - 2 * (q1 * q1 + q2 * q2)
    h0, h1, h2, h3 = 0.5 * q0, 0.5 * q1, 0.5 * q2, 0.5 * q3
    G = np.empty((4, 3))
    G[0, 0] = -h1 * c00 - h2 * c10 - h3 * c20
    G[0, 1] = -h1 * c01 - h2 * c11 - h3 * c21
    G[0, 2] = -h1 * c02 - h2 * c12 - h3 * c22
    G[1, 0] = h0 * c00 - h3 * c10 + h2 * c20
    G[1, 1] = h0 * c01 - h3 * c11 + h2 * c21
    G[1, 2] = h0 * c02 - h3 * c12 + h2 * c22
    G[2, 0] = h3 * c00 + h0 * c10 - h1 * c20
    G[2, 1] = h3 * c01 + h0 * c11 - h1 * c21
    G[2, 2] = h3 * c02 + h0 * c12 - h1 * c22
    G[3, 0] = -h2 * c00 + h1 * c10 + h0 * c20
    G[3, 1] = -h2 * c01 + h1 * c11 + h0 * c21
    G[3, 2] = -h2 * c02 + h1 * c12 + h0 * c22
    return G


def _fk_innovation_np(
    T: FloatArray,
    J: FloatArray,
    x: FloatArray,
    var_theta: float,
    floor_p2: float,
    floor_q2: float,
    e_out: FloatArray,
    R_out: FloatArray,
) -> None:
    from intelligent_lead.estimation._quat import dcm_to_quat

    Jv = J[:3]
    e_out[:3] = T[:3, 3] - x[:3]
    R_p = var_theta * (Jv @ Jv.T) + floor_p2 * np.eye(3)
    if e_out.shape[0] == 3:
        R_out[:] = R_p
        return
    q = x[6:]
    q_fk = dcm_to_quat(T[:3, :3].T)
    if float(q_fk @ q) < 0:
        q_fk = -q_fk
    dq = q_fk - q
    e_out[3:] = dq - float(q @ dq) * q
    Jw = J[3:]
    S_w = var_theta * (Jw @ Jw.T) + floor_q2 * np.eye(3)
    G = _half_xi_dcm(*q.tolist())
    R_out[:] = 0.0
    R_out[:3, :3] = R_p
    R_out[3:, 3:] = G @ S_w @ G.T + 1e-10 * np.outer(q, q)


fk_innovation = Kernel(
    _fk_innovation,
    _fk_innovation_np,
    helpers=(_half_xi_dcm,),
    examples=_example_fk_innovation,
)
"""``fk_innovation(T, J, x, σ_θ², floor_p², floor_q², e_out, R_out)``: the FK update's
innovation and R at the pose ``T`` and Jacobian ``J`` (lead EKF module docstring,
measurement (a); docs/errata.md E9): with ``len(e_out)`` 3 the position
``e = p_FK − p``, ``R = σ_θ² J_v J_vᵀ + floor_p² I``; with 7 also the attitude's tangent
error ``e_q = δq − (qᵀ δq) q``, ``δq = q_FK − q`` (``q_FK`` on q's side), and
``R_q = G (σ_θ² J_ω J_ωᵀ + floor_q² I) Gᵀ + 10⁻¹⁰ q qᵀ``, ``G = ½ Ξ(q) C_n^b(q)``."""


def _track_still(
    theta: FloatArray,
    last: FloatArray,
    still_since: FloatArray,
    turned: FloatArray,
    evidence: FloatArray,
    t: float,
) -> int:
    n_still = 0
    for j in range(theta.shape[0]):
        if abs(theta[j] - last[j]) > 1e-12:
            still_since[j] = t
            turned[j] = 0.0
            evidence[0, j] = 0.0
            evidence[1, j] = 0.0
        elif still_since[j] < t:
            n_still += 1
    return n_still


def _track_still_np(
    theta: FloatArray,
    last: FloatArray,
    still_since: FloatArray,
    turned: FloatArray,
    evidence: FloatArray,
    t: float,
) -> int:
    moved = np.abs(theta - last) > 1e-12
    still_since[moved] = t
    turned[moved] = 0.0
    evidence[:, moved] = 0.0
    return int(np.count_nonzero(still_since < t))


def _example_track_still() -> list[tuple[object, ...]]:
    z = np.zeros(8)
    return [(th, z, z.copy(), z.copy(), np.zeros((2, 8)), 0.0) for th in (z, read_only(z.copy()))]


track_still = Kernel(_track_still, _track_still_np, examples=_example_track_still)
"""``track_still(θ, θ_last, still_since, turned, evidence, t)`` → the number of joints
whose reading has not changed since before ``t``: a joint that moved (by more than
10⁻¹² rad) gets ``still_since = t`` and its rotation and evidence reset, in place (the
lead EKF's stuck-encoder clock)."""


def _cross3(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float) -> FloatArray:
    out = np.empty(3)
    out[0] = a1 * b2 - a2 * b1
    out[1] = a2 * b0 - a0 * b2
    out[2] = a0 * b1 - a1 * b0
    return out


def _compensate(
    x: FloatArray,
    w: FloatArray,
    f: FloatArray,
    W: FloatArray,
    W_dot: FloatArray,
    a0: FloatArray,
    dt: float,
    w_out: FloatArray,
    f_out: FloatArray,
    B_out: FloatArray,
) -> None:
    q0, q1, q2, q3 = x[6], x[7], x[8], x[9]
    C = np.empty((3, 3))  # C_n^b(q), (2.17) = (3.45)
    C[0, 0] = 1 - 2 * (q2 * q2 + q3 * q3)
    C[0, 1] = 2 * (q0 * q3 + q1 * q2)
    C[0, 2] = 2 * (q1 * q3 - q0 * q2)
    C[1, 0] = 2 * (q1 * q2 - q0 * q3)
    C[1, 1] = 1 - 2 * (q1 * q1 + q3 * q3)
    C[1, 2] = 2 * (q0 * q1 + q2 * q3)
    C[2, 0] = 2 * (q0 * q2 + q1 * q3)
    C[2, 1] = 2 * (q2 * q3 - q0 * q1)
    C[2, 2] = 1 - 2 * (q1 * q1 + q2 * q2)
    r0, r1, r2 = x[0], x[1], x[2]
    vn = np.empty(3)  # ṙ in N: C_b^n v
    for i in range(3):
        vn[i] = C[0, i] * x[3] + C[1, i] * x[4] + C[2, i] * x[5]
    wr = _cross3(W[0], W[1], W[2], r0, r1, r2)
    wwr = _cross3(W[0], W[1], W[2], wr[0], wr[1], wr[2])
    dwr = _cross3(W_dot[0], W_dot[1], W_dot[2], r0, r1, r2)
    wv = _cross3(W[0], W[1], W[2], vn[0], vn[1], vn[2])
    cw = np.empty(3)
    for i in range(3):
        a_i = a0[i] + dwr[i] + wwr[i] + 2.0 * wv[i]  # the frame's acceleration at r
        cw[i] = C[i, 0] * W[0] + C[i, 1] * W[1] + C[i, 2] * W[2]
        wv[i] = a_i  # reused: a_frame
    for i in range(3):
        w_out[i] = w[i] - cw[i]
        f_out[i] = f[i] - (C[i, 0] * wv[0] + C[i, 1] * wv[1] + C[i, 2] * wv[2])
    # M = S(Ω̇) + S(Ω)², S(Ω)² = Ω Ωᵀ − |Ω|² I
    ww = W[0] * W[0] + W[1] * W[1] + W[2] * W[2]
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = W[i] * W[j] - (ww if i == j else 0.0)
    M[0, 1] -= W_dot[2]
    M[0, 2] += W_dot[1]
    M[1, 0] += W_dot[2]
    M[1, 2] -= W_dot[0]
    M[2, 0] -= W_dot[1]
    M[2, 1] += W_dot[0]
    for i in range(3):
        for j in range(3):
            B_out[i, j] = -dt * (C[i, 0] * M[0, j] + C[i, 1] * M[1, j] + C[i, 2] * M[2, j])
    # −2 S(C Ω)
    B_out[0, 3], B_out[0, 4], B_out[0, 5] = 0.0, 2.0 * dt * cw[2], -2.0 * dt * cw[1]
    B_out[1, 3], B_out[1, 4], B_out[1, 5] = -2.0 * dt * cw[2], 0.0, 2.0 * dt * cw[0]
    B_out[2, 3], B_out[2, 4], B_out[2, 5] = 2.0 * dt * cw[1], -2.0 * dt * cw[0], 0.0


def _example_compensate() -> list[tuple[object, ...]]:
    # what the filter passes: a message's (read-only) rates, the base motion's own arrays;
    # any other layout compiles on its first call (each costs about 1.5 s cold)
    x, _ = _example_state()
    z, ro = np.zeros(3), read_only(np.zeros(3))
    return [(x, ro, ro, z, z, z, 0.01, np.empty(3), np.empty(3), np.empty((3, 6)))]
