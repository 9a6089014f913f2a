"""The lead EKF's time update as one compiled kernel (numba on first use, numpy otherwise).

``propagate(x, P, ω, f, g, dt, var_v, var_g, B)`` is one Euler step of (3.34), (3.38),
(3.39) with ``P⁺ = Φ P Φᵀ + Q_d`` (docs/errata.md E7): the same maths as
:func:`~intelligent_lead.estimation.lead_model.lead_dynamics` and
:func:`~intelligent_lead.estimation.lead_model.lead_jacobian`, with the exact rotation
quaternion of the step. ``ω`` and ``f`` are the compensated IMU inputs (rad/s, m/s²,
``lead_sensor``), ``g`` gravity in N, ``var_v`` the velocity noise density² (accelerometer,
model and base terms), ``var_g`` the gyro's, and ``B`` (3, 6) the base motion's addition to
``∂v'/∂[p, v]`` times ``dt`` (zeros for the thesis's inertial frame). Returns the new state
and the symmetric covariance.

``update(x, P, H, R, e, threshold, reject)`` is the measurement update of the same
filter: innovation, gate (``eᵀ S⁻¹ e`` against ``threshold``: reject, or inflate S to it),
gain, the quaternion's renormalisation and the Joseph-form covariance composed with its
Jacobian ``I − q qᵀ`` (what :func:`~intelligent_lead.estimation.ekf_kernels.innovation`
and :func:`~intelligent_lead.estimation.ekf_kernels.joseph_covariance` do, in one call).

The numpy twins assemble Φ from the same closed forms; a 10-state step costs a few
microseconds compiled instead of about a hundred in numpy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel, read_only
from intelligent_lead.estimation.ekf_kernels import (
    _innovation,
    _joseph_covariance,
    innovation,
    joseph_covariance,
)

__all__ = ["ACCEPTED", "INFLATED", "NOT_POSITIVE_DEFINITE", "REJECTED", "propagate", "update"]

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
) -> tuple[FloatArray, FloatArray]:
    phi, G, x_new, _ = _step_terms(x, w, g, dt)
    for i in range(3):
        x_new[3 + i] += f[i] * dt
        for j in range(6):
            phi[3 + i, j] += B[i, j]
    T = np.empty((10, 10))
    for i in range(10):
        for j in range(10):
            s = 0.0
            for k in range(10):
                s += phi[i, k] * P[k, j]
            T[i, j] = s
    out = np.empty((10, 10))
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
            out[i, j] = s
            out[j, i] = s
    return x_new, out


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
) -> tuple[FloatArray, FloatArray]:
    phi, G, x_new, _ = _step_terms(x, w, g, dt)
    x_new[3:6] += f * dt
    phi[3:6, :6] += B
    out = phi @ P @ phi.T
    out[3:, 3:] += (var_g * dt) * (G @ G.T)
    out[3:6, 3:6] += var_v * dt * np.eye(3)
    return x_new, 0.5 * (out + out.T)


def _example_state() -> tuple[FloatArray, FloatArray]:
    x = np.zeros(10)
    x[6] = 1.0
    return x, np.eye(10)


def _example_propagate() -> list[tuple[object, ...]]:
    # IMU inputs straight from a message (read-only) or compensated for the base (not)
    x, P = _example_state()
    B, z, ro = np.zeros((3, 6)), np.zeros(3), read_only(np.zeros(3))
    return [(x, P, w, w, z, 0.01, 1.0, 1.0, B) for w in (z, ro)]


def _example_update() -> list[tuple[object, ...]]:
    x, P = _example_state()
    return [(x, P, np.eye(10)[:3], np.eye(3), np.zeros(3), math.inf, False)]


propagate = Kernel(_propagate, _propagate_np, helpers=(_step_terms,), examples=_example_propagate)
"""``propagate(x, P, ω, f, g, dt, var_v, var_g, B)`` → ``(x⁺, P⁺)`` (module docstring)."""


ACCEPTED, INFLATED, REJECTED, NOT_POSITIVE_DEFINITE = 0, 1, 2, 3
"""The status :data:`update` returns."""


def _finish(x: FloatArray, K: FloatArray, e: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``x + K e`` with q renormalised, and ``J = I − q qᵀ`` for the Joseph form."""
    x_new = x + K @ e
    q = x_new[6:10]
    nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        x_new[6 + i] = q[i] / nq
    J = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            J[i, j] = (1.0 if i == j else 0.0) - x_new[6 + i] * x_new[6 + j]
    return x_new, J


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


def _update(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray,
    R: FloatArray,
    e: FloatArray,
    threshold: float,
    reject: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, float, float, int]:
    PHt, S, Si, d2 = _innovation(P, H, R, e)
    status, scale, S, Si, R = _gate(S, Si, R, d2, threshold, reject)
    if status >= REJECTED:  # or NOT_POSITIVE_DEFINITE: nothing to apply
        return x, P, S, d2, scale, status
    K = PHt @ Si
    x_new, J = _finish(x, K, e)
    out = _joseph_covariance(P, K, H, R, J, 6)
    for i in range(4):
        for j in range(4):
            out[6 + i, 6 + j] += 1e-12 * x_new[6 + i] * x_new[6 + j]
    return x_new, out, S, d2, scale, status


def _update_np(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray,
    R: FloatArray,
    e: FloatArray,
    threshold: float,
    reject: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, float, float, int]:
    PHt, S, Si, d2 = innovation.numpy(P, H, R, e)
    status, scale, S, Si, R = _gate(S, Si, R, d2, threshold, reject)
    if status >= REJECTED:
        return x, P, S, d2, scale, status
    K = PHt @ Si
    x_new, J = _finish(x, K, e)
    out = joseph_covariance.numpy(P, K, H, R, J, 6)
    q = x_new[6:]
    out[6:, 6:] += 1e-12 * np.outer(q, q)
    return x_new, out, S, d2, scale, status


update = Kernel(
    _update,
    _update_np,
    helpers=(_innovation, _gate, _finish, _joseph_covariance),
    examples=_example_update,
)
"""``update(x, P, H, R, e, threshold, reject)`` → ``(x⁺, P⁺, S, d², scale, status)``;
``threshold`` inf means no gate; on REJECTED and NOT_POSITIVE_DEFINITE x and P come back
unchanged (module docstring)."""
