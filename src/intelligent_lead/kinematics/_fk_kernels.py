"""Compiled forward kinematics of one configuration of an all-revolute D-H chain.

``A_i = K0_i + cos θ_i Kc_i + sin θ_i Ks_i`` (the affine form :class:`~intelligent_lead.
kinematics.dh.DHChain` precomputes) and ``T_i = base A_1 ⋯ A_i`` (thesis (2.7)), in one
call: 4 × 4 products of an 8-joint chain cost a few hundred nanoseconds compiled against
≈ 1 µs of numpy overhead each. Compiled with numba on first use (see
:mod:`intelligent_lead._jit`); the numpy version is the fallback and the reference.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel

__all__ = ["revolute_frames"]

FloatArray = NDArray[np.float64]


def _revolute_frames(
    theta0: FloatArray,
    q: FloatArray,
    k0: FloatArray,
    kc: FloatArray,
    ks: FloatArray,
    base: FloatArray,
) -> FloatArray:
    n = q.shape[0]
    out = np.empty((n + 1, 4, 4))
    out[0] = base
    A = np.empty((4, 4))
    for i in range(n):
        th = theta0[i] + q[i]
        c = math.cos(th)
        s = math.sin(th)
        for r in range(4):
            for col in range(4):
                A[r, col] = k0[i, r, col] + c * kc[i, r, col] + s * ks[i, r, col]
        for r in range(4):
            for col in range(4):
                acc = 0.0
                for m in range(4):
                    acc += out[i, r, m] * A[m, col]
                out[i + 1, r, col] = acc
    return out


def _revolute_frames_np(
    theta0: FloatArray,
    q: FloatArray,
    k0: FloatArray,
    kc: FloatArray,
    ks: FloatArray,
    base: FloatArray,
) -> FloatArray:
    th = theta0 + q
    links = k0 + np.cos(th)[:, None, None] * kc + np.sin(th)[:, None, None] * ks
    out = np.empty((q.shape[0] + 1, 4, 4))
    out[0] = base
    for i in range(q.shape[0]):
        np.matmul(out[i], links[i], out=out[i + 1])
    return out


revolute_frames = Kernel(_revolute_frames, _revolute_frames_np)
"""``revolute_frames(θ₀, q, K0, Kc, Ks, base)`` → ``[T_0, …, T_n]`` (n+1, 4, 4), (2.7)."""
