"""Compiled position-only inverse kinematics of an all-revolute D-H chain.

The simulator solves the lead's IK at the encoders' 250 Hz (see
:mod:`intelligent_lead.kinematics.ik` for the method): each damped-least-squares step is
a few 3 × n and 3 × 3 products, where numpy's per-call overhead (≈ 1 µs a call, some
twenty calls a step) costs far more than the arithmetic. :data:`dls_position` runs the
whole solve in one call: the forward kinematics of thesis (2.7) (the frames of
:mod:`~intelligent_lead.kinematics._fk_kernels`), the Jacobian's linear rows
``z_i × (p − o_i)``, the step

    ``Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e + (I − J⁺ J) k (q₀ − q)``

with the 3 × 3 systems solved by cofactors, the step-length limit and the
Levenberg–Marquardt accept/reject of λ. Compiled with numba on first use (see
:mod:`intelligent_lead._jit`); the numpy version is the fallback and the reference. The
two agree to rounding (the sums run in another order).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel, read_only
from intelligent_lead.kinematics._fk_kernels import (
    _affine_product,
    _revolute_frames,
    _revolute_frames_np,
    _revolute_jacobian,
)

__all__ = ["dls_position"]

FloatArray = NDArray[np.float64]


def _spd3_solve(
    a00: float,
    a01: float,
    a02: float,
    a11: float,
    a12: float,
    a22: float,
    shift: float,
    b0: float,
    b1: float,
    b2: float,
) -> tuple[float, float, float]:
    """``(A + shift I)⁻¹ b`` for a symmetric 3 × 3 ``A`` (upper triangle) by cofactors."""
    a00 += shift
    a11 += shift
    a22 += shift
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    r = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    return (
        (c00 * b0 + c01 * b1 + c02 * b2) * r,
        (c01 * b0 + c11 * b1 + c12 * b2) * r,
        (c02 * b0 + c12 * b1 + c22 * b2) * r,
    )


def _dls_position(
    theta0: FloatArray,
    k0: FloatArray,
    kc: FloatArray,
    ks: FloatArray,
    base: FloatArray,
    tool: FloatArray,
    axis0: int,
    p_target: FloatArray,
    q_start: FloatArray,
    max_iter: int,
    tol: float,
    damping: float,
    nullspace_gain: float,
    max_step: float,
    q: FloatArray,
    T: FloatArray,
) -> tuple[float, int, bool]:
    n = q_start.shape[0]
    for i in range(n):
        q[i] = q_start[i]
    frames = _revolute_frames(theta0, q, k0, kc, ks, base)
    _affine_product(frames[n], tool, T)  # (2.7); the tool is rigid
    e0, e1, e2 = p_target[0] - T[0, 3], p_target[1] - T[1, 3], p_target[2] - T[2, 3]
    cost = e0 * e0 + e1 * e1 + e2 * e2
    pos_err = math.sqrt(cost)
    lam = damping
    gain = nullspace_gain
    iterations = 0
    converged = pos_err < tol
    J = np.empty((6, n))
    dq = np.empty(n)
    pull = np.empty(n)
    q_new = np.empty(n)
    T_new = np.empty((4, 4))
    while not converged and iterations < max_iter:
        iterations += 1
        _revolute_jacobian(frames, T, axis0, J)  # the linear rows 0-2 are used
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        for i in range(n):
            j0, j1, j2 = J[0, i], J[1, i], J[2, i]
            a00 += j0 * j0
            a01 += j0 * j1
            a02 += j0 * j2
            a11 += j1 * j1
            a12 += j1 * j2
            a22 += j2 * j2
        y0, y1, y2 = _spd3_solve(a00, a01, a02, a11, a12, a22, lam * lam, e0, e1, e2)
        for i in range(n):
            dq[i] = J[0, i] * y0 + J[1, i] * y1 + J[2, i] * y2
        if gain > 0.0:
            # the pull toward q₀ projected on the null space: pull − J⁺ J pull
            b0 = b1 = b2 = 0.0
            for i in range(n):
                pull[i] = gain * (q_start[i] - q[i])
                b0 += J[0, i] * pull[i]
                b1 += J[1, i] * pull[i]
                b2 += J[2, i] * pull[i]
            z0, z1, z2 = _spd3_solve(a00, a01, a02, a11, a12, a22, 1e-9, b0, b1, b2)
            for i in range(n):
                dq[i] += pull[i] - (J[0, i] * z0 + J[1, i] * z1 + J[2, i] * z2)
        norm2 = 0.0
        for i in range(n):
            norm2 += dq[i] * dq[i]
        norm = math.sqrt(norm2)
        scale = max_step / norm if norm > max_step else 1.0
        for i in range(n):
            q_new[i] = q[i] + dq[i] * scale
        frames_new = _revolute_frames(theta0, q_new, k0, kc, ks, base)
        _affine_product(frames_new[n], tool, T_new)
        f0 = p_target[0] - T_new[0, 3]
        f1 = p_target[1] - T_new[1, 3]
        f2 = p_target[2] - T_new[2, 3]
        cost_new = f0 * f0 + f1 * f1 + f2 * f2
        if cost_new < cost:
            for i in range(n):
                q[i] = q_new[i]
            for r in range(4):
                for c in range(4):
                    T[r, c] = T_new[r, c]
            frames = frames_new
            e0, e1, e2, cost = f0, f1, f2, cost_new
            pos_err = math.sqrt(cost)
            lam = max(lam * 0.5, 1e-6)
            converged = pos_err < tol
        else:
            lam = min(lam * 4.0, 1e3)
            gain *= 0.5  # a rejected step: the pull may be what raised the error
    return pos_err, iterations, converged


def _dls_position_np(
    theta0: FloatArray,
    k0: FloatArray,
    kc: FloatArray,
    ks: FloatArray,
    base: FloatArray,
    tool: FloatArray,
    axis0: int,
    p_target: FloatArray,
    q_start: FloatArray,
    max_iter: int,
    tol: float,
    damping: float,
    nullspace_gain: float,
    max_step: float,
    q: FloatArray,
    T: FloatArray,
) -> tuple[float, int, bool]:
    n = q_start.shape[0]

    def evaluate(qv: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        frames = _revolute_frames_np(theta0, qv, k0, kc, ks, base)
        end = frames[n] @ tool  # (2.7)
        err = p_target - end[:3, 3]
        return frames, end, err, float(err @ err)

    qc = q_start.copy()
    frames, end, e, cost = evaluate(qc)
    pos_err = math.sqrt(cost)
    lam, gain, iterations = damping, nullspace_gain, 0
    converged = pos_err < tol
    while not converged and iterations < max_iter:
        iterations += 1
        axes = frames[axis0 : axis0 + n]
        jac = np.cross(axes[:, :3, 2], end[:3, 3] - axes[:, :3, 3]).T  # linear rows (3, n)
        (a00, a01, a02), (_, a11, a12), (_, _, a22) = (jac @ jac.T).tolist()
        upper = (a00, a01, a02, a11, a12, a22)
        dq = jac.T @ np.array(_spd3_solve(*upper, lam * lam, *e.tolist()))
        if gain > 0.0:
            pull = gain * (q_start - qc)
            z = _spd3_solve(*upper, 1e-9, *(jac @ pull).tolist())
            dq = dq + (pull - jac.T @ np.array(z))
        norm = float(np.linalg.norm(dq))
        if norm > max_step:
            dq = dq * (max_step / norm)
        q_new = qc + dq
        frames_new, end_new, e_new, cost_new = evaluate(q_new)
        if cost_new < cost:
            qc, frames, end, e, cost = q_new, frames_new, end_new, e_new, cost_new
            pos_err = math.sqrt(cost)
            lam = max(lam * 0.5, 1e-6)
            converged = pos_err < tol
        else:
            lam = min(lam * 4.0, 1e3)
            gain *= 0.5
    q[:] = qc
    T[:] = end
    return pos_err, iterations, converged


def _example() -> list[tuple[object, ...]]:
    """The argument types :class:`~intelligent_lead.kinematics.dh.DHChain` passes."""
    k = [read_only(np.zeros((2, 4, 4))) for _ in range(3)]
    eye = read_only(np.eye(4))
    chain = (read_only(np.zeros(2)), *k, eye, eye)
    solve = (1, 1e-6, 1e-2, 0.1, 0.5)  # max_iter, tol, damping, nullspace_gain, max_step
    return [(*chain, 0, np.zeros(3), np.zeros(2), *solve, np.empty(2), np.empty((4, 4)))]


dls_position = Kernel(
    _dls_position,
    _dls_position_np,
    helpers=(_affine_product, _revolute_frames, _revolute_jacobian, _spd3_solve),
    examples=_example,
)
"""``dls_position(θ₀, K0, Kc, Ks, base, tool, axis0, p, q₀, max_iter, tol, λ₀, k, max_step,
q, T)`` → ``(|e|, iterations, converged)``: the damped-least-squares solve of
:func:`~intelligent_lead.kinematics.ik.solve_ik` for a position target ``p`` (3,) from
``q₀`` (n,), writing the joint values into ``q`` (n,) and the tool pose into ``T`` (4, 4);
``axis0`` 0 for the standard convention, 1 for the modified."""
