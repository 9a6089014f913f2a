"""Generic small-matrix EKF kernels (compiled with numba on first use, numpy otherwise).

The three steps every filter of the package repeats (thesis §3.3 standard steps, digest
§7), in one call each so that a 10-state cycle costs a few microseconds instead of a
dozen numpy calls:

* :func:`predict_covariance` — ``P⁺ = Φ P Φᵀ + G diag(q_c) Gᵀ dt``: the discrete time
  update with a noise-input matrix ``G`` (n × k) and white-noise densities ``q_c`` (k,);
* :func:`innovation` — ``Hᵀ`` products, ``S = H P Hᵀ + R``, ``S⁻¹`` (Cholesky, with its
  positive-definiteness test) and the squared Mahalanobis distance ``eᵀ S⁻¹ e``;
* :func:`joseph_covariance` — the Joseph-form covariance
  ``P⁺ = L P Lᵀ + (M K) R (M K)ᵀ`` with ``L = M (I − K H)``, where ``M`` is the identity
  except for a square block ``J`` on rows ``j0 …`` (the Jacobian of a constraint applied
  to the posterior mean, e.g. ``I − q qᵀ`` of a quaternion's renormalisation; an empty
  ``J`` gives the plain Joseph form).

Results are symmetric (the compiled loops compute the upper triangle and mirror it; the
numpy versions average the matrix with its transpose).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel

__all__ = ["innovation", "joseph_covariance", "predict_covariance"]

FloatArray = NDArray[np.float64]


# ---------------------------------------------------------------- checks
def _covariance_ok(P: FloatArray) -> bool:
    """The cheap per-step test of :func:`~intelligent_lead.estimation.ekf.
    quick_check_covariance`: a positive diagonal and finite entries."""
    n = P.shape[0]
    total = 0.0
    ok = True
    for i in range(n):
        if not P[i, i] > 0.0:
            ok = False
        for j in range(n):
            total += P[i, j]
    return ok and math.isfinite(total)


# ---------------------------------------------------------------- predict
def _predict_covariance(
    Phi: FloatArray, P: FloatArray, G: FloatArray, qc: FloatArray, dt: float
) -> FloatArray:
    n = P.shape[0]
    k = G.shape[1]
    T = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 0.0
            for m in range(n):
                s += Phi[i, m] * P[m, j]
            T[i, j] = s
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for m in range(n):
                s += T[i, m] * Phi[j, m]
            for m in range(k):
                s += G[i, m] * (qc[m] * dt) * G[j, m]
            out[i, j] = s
            out[j, i] = s
    return out


def _predict_covariance_np(
    Phi: FloatArray, P: FloatArray, G: FloatArray, qc: FloatArray, dt: float
) -> FloatArray:
    out = Phi @ P @ Phi.T + (G * (qc * dt)) @ G.T
    return 0.5 * (out + out.T)


predict_covariance = Kernel(
    _predict_covariance,
    _predict_covariance_np,
    examples=lambda: [(np.eye(10), np.eye(10), np.zeros((10, 6)), np.ones(6), 0.01)],
)
"""``predict_covariance(Φ, P, G, q_c, dt)`` → ``Φ P Φᵀ + G diag(q_c) Gᵀ dt`` (n, n)."""


# ---------------------------------------------------------------- innovation
def _innovation(
    P: FloatArray, H: FloatArray, R: FloatArray, e: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    n = P.shape[0]
    m = H.shape[0]
    PHt = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            s = 0.0
            for k in range(n):
                s += P[i, k] * H[j, k]
            PHt[i, j] = s
    S = np.empty((m, m))
    for i in range(m):
        for j in range(i, m):
            s = R[i, j]
            for k in range(n):
                s += H[i, k] * PHt[k, j]
            S[i, j] = s
            S[j, i] = s
    # Cholesky S = L Lᵀ; a non-positive pivot means S is not positive definite.
    L = np.zeros((m, m))
    for j in range(m):
        s = S[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return PHt, S, np.full((m, m), np.nan), math.nan
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    # L⁻¹ by forward substitution, then S⁻¹ = L⁻ᵀ L⁻¹.
    Li = np.zeros((m, m))
    for c in range(m):
        for i in range(c, m):
            s = 1.0 if i == c else 0.0
            for k in range(c, i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s / L[i, i]
    Si = np.empty((m, m))
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(j, m):
                s += Li[k, i] * Li[k, j]
            Si[i, j] = s
            Si[j, i] = s
    d2 = 0.0
    for i in range(m):
        s = 0.0
        for j in range(m):
            s += Si[i, j] * e[j]
        d2 += e[i] * s
    return PHt, S, Si, d2


def _innovation_np(
    P: FloatArray, H: FloatArray, R: FloatArray, e: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    PHt = P @ H.T
    S = H @ PHt + R
    S = 0.5 * (S + S.T)
    try:
        L = np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        return PHt, S, np.full(S.shape, np.nan), math.nan
    Li = np.linalg.inv(L)
    Si = Li.T @ Li
    return PHt, S, Si, float(e @ Si @ e)


innovation = Kernel(
    _innovation,
    _innovation_np,
    examples=lambda: [(np.eye(10), np.eye(10)[:3], np.eye(3), np.zeros(3))],
)
"""``innovation(P, H, R, e)`` → ``(P Hᵀ, S, S⁻¹, eᵀ S⁻¹ e)``; ``S⁻¹`` NaN and the distance
NaN when ``S`` is not positive definite (the caller raises)."""


# ---------------------------------------------------------------- Joseph form
def _joseph_covariance(
    P: FloatArray, K: FloatArray, H: FloatArray, R: FloatArray, J: FloatArray, j0: int
) -> FloatArray:
    n = P.shape[0]
    m = H.shape[0]
    b = J.shape[0]
    L = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 1.0 if i == j else 0.0
            for k in range(m):
                s -= K[i, k] * H[k, j]
            L[i, j] = s
    MK = K.copy()
    if b > 0:
        blk = L[j0 : j0 + b].copy()
        kb = K[j0 : j0 + b].copy()
        for i in range(b):
            for j in range(n):
                s = 0.0
                for k in range(b):
                    s += J[i, k] * blk[k, j]
                L[j0 + i, j] = s
            for j in range(m):
                s = 0.0
                for k in range(b):
                    s += J[i, k] * kb[k, j]
                MK[j0 + i, j] = s
    LP = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += L[i, k] * P[k, j]
            LP[i, j] = s
    MKR = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            s = 0.0
            for k in range(m):
                s += MK[i, k] * R[k, j]
            MKR[i, j] = s
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(n):
                s += LP[i, k] * L[j, k]
            for k in range(m):
                s += MKR[i, k] * MK[j, k]
            out[i, j] = s
            out[j, i] = s
    return out


def _joseph_covariance_np(
    P: FloatArray, K: FloatArray, H: FloatArray, R: FloatArray, J: FloatArray, j0: int
) -> FloatArray:
    n = P.shape[0]
    L = np.eye(n) - K @ H
    MK = K.copy()
    b = J.shape[0]
    if b:
        L[j0 : j0 + b] = J @ L[j0 : j0 + b]
        MK[j0 : j0 + b] = J @ K[j0 : j0 + b]
    out = L @ P @ L.T + MK @ R @ MK.T
    return 0.5 * (out + out.T)


joseph_covariance = Kernel(
    _joseph_covariance,
    _joseph_covariance_np,
    examples=lambda: [(np.eye(10), np.zeros((10, 3)), np.eye(10)[:3], np.eye(3), np.eye(4), 6)],
)
"""``joseph_covariance(P, K, H, R, J, j0)`` → ``L P Lᵀ + (M K) R (M K)ᵀ``,
``L = M (I − K H)``, ``M`` = identity with the block ``J`` on rows ``j0 … j0 + len(J)``
(``J`` of shape (0, 0): the plain Joseph form)."""
