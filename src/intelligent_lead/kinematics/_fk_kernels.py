"""Compiled forward kinematics of one configuration of an all-revolute D-H chain.

``A_i = K0_i + cos θ_i Kc_i + sin θ_i Ks_i`` (the affine form :class:`~intelligent_lead.
kinematics.dh.DHChain` precomputes) and ``T_i = base A_1 ⋯ A_i`` (thesis (2.7)), in one
call: 4 × 4 products of an 8-joint chain cost a few hundred nanoseconds compiled against
≈ 1 µs of numpy overhead each. Compiled with numba on first use (see
:mod:`intelligent_lead._jit`); the numpy version is the fallback and the reference.

:data:`revolute_wrist` adds what the lead EKF needs of the same call: the tool pose
``T = T_n tool`` (2.7), the geometric Jacobian with columns ``[z_i × (p − o_i); z_i]`` about
the joint axes (frames ``T_0 … T_{n−1}`` for the standard convention, ``T_1 … T_n`` for the
modified one) and ``det(J_v J_vᵀ)``, the square of the MOM (3.46).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel, read_only

__all__ = ["revolute_frames", "revolute_jacobian", "revolute_wrist"]

FloatArray = NDArray[np.float64]


def _revolute_frames(
    theta0: FloatArray,
    q: FloatArray,
    k0: FloatArray,
    kc: FloatArray,
    ks: FloatArray,
    base: FloatArray,
) -> FloatArray:
    # Rigid transforms (base and every A_i end in the row [0, 0, 0, 1]): the products
    # skip that row's exact zeros and one, which leaves every sum as the full product's.
    n = q.shape[0]
    out = np.empty((n + 1, 4, 4))
    out[0] = base
    A = np.empty((3, 4))
    for i in range(n):
        th = theta0[i] + q[i]
        c = math.cos(th)
        s = math.sin(th)
        for r in range(3):
            for col in range(4):
                A[r, col] = k0[i, r, col] + c * kc[i, r, col] + s * ks[i, r, col]
        _affine_product(out[i], A, out[i + 1])
    return out


def _affine_product(L: FloatArray, A: FloatArray, out: FloatArray) -> None:
    """``out = L [A; 0 0 0 1]`` for a rigid ``L`` (4, 4) and the top rows ``A`` (3, 4)."""
    for r in range(3):
        o0, o1, o2 = L[r, 0], L[r, 1], L[r, 2]
        for col in range(3):
            out[r, col] = o0 * A[0, col] + o1 * A[1, col] + o2 * A[2, col]
        out[r, 3] = o0 * A[0, 3] + o1 * A[1, 3] + o2 * A[2, 3] + L[r, 3]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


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


def _chain_example() -> tuple[FloatArray, ...]:
    """A chain's (read-only) constants and a joint vector, as :class:`DHChain` passes them."""
    k = [read_only(np.zeros((2, 4, 4))) for _ in range(3)]
    return read_only(np.zeros(2)), np.zeros(2), *k, read_only(np.eye(4))


revolute_frames = Kernel(
    _revolute_frames,
    _revolute_frames_np,
    helpers=(_affine_product,),
    examples=lambda: [_chain_example()],
)
"""``revolute_frames(θ₀, q, K0, Kc, Ks, base)`` → ``[T_0, …, T_n]`` (n+1, 4, 4), (2.7)."""


def _revolute_jacobian(frames: FloatArray, end: FloatArray, axis0: int, J: FloatArray) -> None:
    # element-wise products and differences only: the same operations as the numpy twin
    n = J.shape[1]
    px, py, pz = end[0, 3], end[1, 3], end[2, 3]
    for i in range(n):
        f = frames[axis0 + i]
        zx, zy, zz = f[0, 2], f[1, 2], f[2, 2]
        dx, dy, dz = px - f[0, 3], py - f[1, 3], pz - f[2, 3]
        J[0, i] = zy * dz - zz * dy
        J[1, i] = zz * dx - zx * dz
        J[2, i] = zx * dy - zy * dx
        J[3, i], J[4, i], J[5, i] = zx, zy, zz


def _revolute_jacobian_np(frames: FloatArray, end: FloatArray, axis0: int, J: FloatArray) -> None:
    n = J.shape[1]
    ax = frames[axis0 : axis0 + n]
    zx, zy, zz = ax[:, 0, 2], ax[:, 1, 2], ax[:, 2, 2]
    dx, dy, dz = end[0, 3] - ax[:, 0, 3], end[1, 3] - ax[:, 1, 3], end[2, 3] - ax[:, 2, 3]
    J[0] = zy * dz - zz * dy
    J[1] = zz * dx - zx * dz
    J[2] = zx * dy - zy * dx
    J[3:] = ax[:, :3, 2].T


revolute_jacobian = Kernel(
    _revolute_jacobian,
    _revolute_jacobian_np,
    examples=lambda: [(np.zeros((3, 4, 4)), np.eye(4), 0, np.empty((6, 2)))],
)
"""``revolute_jacobian(frames, T, axis0, J)``: the geometric Jacobian ``[z_i × (p − o_i);
z_i]`` (6, n) into ``J`` from the link frames (n+1, 4, 4) and the tool pose ``T`` (the
tool point ``p``); ``axis0`` 0 for the standard convention, 1 for the modified. Only
element-wise arithmetic, so both implementations give the same bits."""


def _revolute_wrist(
    theta0: FloatArray,
    q: FloatArray,
    k0: FloatArray,
    kc: FloatArray,
    ks: FloatArray,
    base: FloatArray,
    tool: FloatArray,
    axis0: int,
    T: FloatArray,
    J: FloatArray,
) -> float:
    frames = _revolute_frames(theta0, q, k0, kc, ks, base)
    n = q.shape[0]
    _affine_product(frames[n], tool, T)  # (2.7); the tool is rigid
    _revolute_jacobian(frames, T, axis0, J)
    M = np.empty((3, 3))
    for r in range(3):
        for col in range(3):
            acc = 0.0
            for m in range(n):
                acc += J[r, m] * J[col, m]
            M[r, col] = acc
    det: float = (
        M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
        - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
        + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0])
    )
    return det


def _revolute_wrist_np(
    theta0: FloatArray,
    q: FloatArray,
    k0: FloatArray,
    kc: FloatArray,
    ks: FloatArray,
    base: FloatArray,
    tool: FloatArray,
    axis0: int,
    T: FloatArray,
    J: FloatArray,
) -> float:
    frames = _revolute_frames_np(theta0, q, k0, kc, ks, base)
    n = q.shape[0]
    T[:] = frames[n] @ tool
    axes = frames[axis0 : axis0 + n]
    z = axes[:, :3, 2]
    J[:] = np.vstack((np.cross(z, T[:3, 3] - axes[:, :3, 3]).T, z.T))
    Jv = J[:3]
    return float(np.linalg.det(Jv @ Jv.T))


revolute_wrist = Kernel(
    _revolute_wrist,
    _revolute_wrist_np,
    helpers=(_affine_product, _revolute_frames, _revolute_jacobian),
    examples=lambda: [
        (*_chain_example(), read_only(np.eye(4)), 0, np.empty((4, 4)), np.empty((6, 2)))
    ],
)
"""``revolute_wrist(θ₀, q, K0, Kc, Ks, base, tool, axis0, T, J)`` → ``det(J_v J_vᵀ)``,
writing the tool pose into ``T`` (4, 4) and the Jacobian into ``J`` (6, n) (module
docstring); ``axis0`` 0 for the standard convention, 1 for the modified."""
