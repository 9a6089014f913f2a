"""Inverse kinematics of a redundant serial chain near a previous configuration.

Damped least squares with Levenberg–Marquardt damping (Wampler; Nakamura, *Advanced
Robotics: Redundancy and Optimization*, thesis ref. [24]): each step is

    ``Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e + (I − J⁺_λ J) k (q_prev − q)``,

with ``e`` the task error (position in m; optionally the orientation error as a rotation
vector in rad), ``λ`` adapted per step (halved after a step that lowers ``|e|``,
quadrupled and the step rejected otherwise) and the second term pulling the redundant
(8-joint, 5-dimensional null space for a position target) configuration toward the
previous one, so that a sequence of targets gives a continuous joint trajectory. No
joint limits (the lead's joints turn freely).

Used by the simulator at the encoders' 250 Hz to turn a simulated handle position into
joint angles; warm-started from the previous solution it converges in a few iterations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import InvalidInputError, OutOfReachError
from intelligent_lead.geometry.quaternion import quat_to_rotation_vector
from intelligent_lead.geometry.rotations import dcm_to_quat
from intelligent_lead.kinematics._ik_kernels import _spd3_solve, dls_position
from intelligent_lead.kinematics.dh import (
    DHChain,
    DHConvention,
    _check_q,
    _frames,
    _jacobian_from_frames,
    chain_reach,
)

__all__ = ["IKResult", "solve_ik"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class IKResult:
    """Outcome of :func:`solve_ik`.

    Attributes:
        q: joint values (rad / m), shape (n,).
        converged: whether the errors fell below the tolerances.
        position_error: ``|p_target − p(q)|`` in m.
        orientation_error: angle (rad) of ``R_target R(q)ᵀ``; None without an orientation
            target (a position target, or ``position_only``).
        iterations: damped-least-squares steps taken (accepted and rejected).
        tool_pose: the tool's pose at ``q``, 4×4 in the base frame (= ``forward_kinematics``
            of ``q``), or None when not given.
    """

    q: FloatArray
    converged: bool
    position_error: float
    orientation_error: float | None
    iterations: int
    tool_pose: FloatArray | None = None


_DAMPING = 1e-2
_NULLSPACE_GAIN = 0.1
_MAX_STEP = 0.5
"""Defaults of :func:`solve_ik`'s damping, null-space gain and step limit."""


@lru_cache(maxsize=16)
def _eye(n: int) -> FloatArray:
    out = np.eye(n)
    out.setflags(write=False)
    return out


def _solve_spd3(a: FloatArray, shift: float, b: FloatArray) -> FloatArray:
    """``(a + shift I)⁻¹ b`` for a symmetric positive semi-definite 3 × 3 ``a``, shift > 0.

    Cofactors in plain floats (LAPACK's call overhead dominates at this size): the compiled
    solve's own helper.
    """
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = a.tolist()
    return np.array(_spd3_solve(a00, a01, a02, a11, a12, a22, shift, *b.tolist()))


def _parse_target(target: ArrayLike) -> tuple[FloatArray, FloatArray | None]:
    t = np.asarray(target, dtype=np.float64)
    if not all_finite(t):
        raise InvalidInputError("IK target has a NaN or an infinity")
    if t.shape == (3,):
        return t, None
    if t.shape == (4, 4):
        r = t[:3, :3]
        if np.max(np.abs(r @ r.T - np.eye(3))) > 1e-6 or np.linalg.det(r) < 0:
            raise InvalidInputError("IK target's rotation block is not a proper rotation")
        return t[:3, 3].copy(), r.copy()
    raise InvalidInputError(f"IK target must be a (3,) position or a 4×4 pose, got {t.shape}")


def _check_reach(chain: DHChain, p_target: FloatArray) -> None:
    reach = chain_reach(chain)
    offset = p_target - chain.base[:3, 3]
    distance = math.sqrt(float(offset.dot(offset)))
    if distance > reach:
        raise OutOfReachError(
            f"target {np.array2string(p_target, precision=4)} m is {distance:.4f} m from the "
            f"first joint, beyond the chain's total length {reach:.4f} m"
        )


def _solve_revolute_position(
    chain: DHChain,
    p_target: FloatArray,
    q_start: FloatArray,
    *,
    max_iter: int,
    tol: float,
    damping: float = _DAMPING,
    nullspace_gain: float = _NULLSPACE_GAIN,
    max_step: float = _MAX_STEP,
    raise_on_failure: bool = True,
) -> IKResult:
    """:func:`solve_ik` of a position target on an all-revolute chain, the whole solve in
    one compiled call; the target (3,), ``q_start`` (n,) and the parameters are taken as
    checked (the simulator's lead calls this at 250 Hz on values it computed itself)."""
    _check_reach(chain, p_target)
    q_out = np.empty(chain.n_joints)
    tool_pose = np.empty((4, 4))
    pos, iters, ok = dls_position(
        chain._theta,
        chain._lk0,
        chain._lkc,
        chain._lks,
        chain.base,
        chain.tool,
        0 if chain.convention is DHConvention.STANDARD else 1,
        p_target,
        q_start,
        max_iter,
        tol,
        damping,
        nullspace_gain,
        max_step,
        q_out,
        tool_pose,
    )
    if not ok and raise_on_failure:
        raise OutOfReachError(
            f"inverse kinematics did not converge in {iters} steps: position error "
            f"{pos:.3g} m (target {np.array2string(p_target, precision=4)} m likely "
            "outside the workspace)"
        )
    return IKResult(
        q=q_out,
        converged=bool(ok),
        position_error=float(pos),
        orientation_error=None,
        iterations=int(iters),
        tool_pose=tool_pose,
    )


def solve_ik(
    chain: DHChain,
    target: ArrayLike,
    q0: ArrayLike,
    *,
    position_only: bool = False,
    max_iter: int = 100,
    tol: float = 1e-6,
    orientation_tol: float = 1e-6,
    damping: float = _DAMPING,
    nullspace_gain: float = _NULLSPACE_GAIN,
    max_step: float = _MAX_STEP,
    raise_on_failure: bool = True,
) -> IKResult:
    """Joint values that put the chain's tool at ``target``, starting from ``q0``.

    Args:
        chain: the chain (lengths in m).
        target: tool position (3,) in m in the chain's base frame, or a 4×4 pose
            (position and orientation of the tool frame in the base frame).
        q0: starting (previous) configuration, shape (n,); the null-space term pulls the
            solution toward it.
        position_only: ignore the orientation of a 4×4 target.
        max_iter: largest number of steps.
        tol: position tolerance, m.
        orientation_tol: orientation tolerance, rad.
        damping: initial damping λ (m); adapted per step within [1e-6, 1e3].
        nullspace_gain: gain k (per step, 0..1) of the pull toward ``q0``.
        max_step: largest joint step norm per iteration, rad.
        raise_on_failure: raise :class:`OutOfReachError` when not converged; otherwise
            return the best configuration with ``converged=False``.

    Returns:
        an :class:`IKResult`.

    Raises:
        OutOfReachError: the target is farther from the first joint than the chain's total
            length (:func:`~intelligent_lead.kinematics.dh.chain_reach`), or the iteration
            did not converge (and ``raise_on_failure``).
        InvalidInputError: malformed target or ``q0``.
    """
    p_target, r_target = _parse_target(target)
    if position_only:
        r_target = None
    q_start = _check_q(chain, q0)
    if q_start.shape != (chain.n_joints,):
        raise InvalidInputError(f"q0 must have shape ({chain.n_joints},), got {q_start.shape}")
    if max_iter < 1 or not (tol > 0 and orientation_tol > 0 and damping > 0 and max_step > 0):
        raise InvalidInputError("max_iter, tolerances, damping and max_step must be positive")
    if r_target is None and chain._all_revolute:
        return _solve_revolute_position(
            chain,
            p_target,
            q_start,
            max_iter=max_iter,
            tol=tol,
            damping=damping,
            nullspace_gain=nullspace_gain,
            max_step=max_step,
            raise_on_failure=raise_on_failure,
        )
    _check_reach(chain, p_target)

    m = 3 if r_target is None else 6
    eye_m = _eye(m)
    eye_n = _eye(chain.n_joints)

    def evaluate(q: FloatArray) -> tuple[FloatArray, FloatArray, float, float]:
        frames = _frames(chain, q)
        end = frames[chain.n_joints] @ chain.tool
        e_p = p_target - end[:3, 3]
        if r_target is None:
            return frames, e_p, math.sqrt(float(e_p.dot(e_p))), 0.0
        # Rotation vector (base frame) of R_err = R_target Rᵀ; dcm_to_quat takes C_n^b = R_errᵀ.
        e_o = quat_to_rotation_vector(dcm_to_quat(end[:3, :3] @ r_target.T))
        return (
            frames,
            np.concatenate([e_p, e_o]),
            float(np.linalg.norm(e_p)),
            float(np.linalg.norm(e_o)),
        )

    q = q_start.copy()
    frames, e, pos_err, ori_err = evaluate(q)
    cost = float(e @ e)
    lam = damping
    gain = nullspace_gain
    iterations = 0
    converged = pos_err < tol and ori_err < orientation_tol
    while not converged and iterations < max_iter:
        iterations += 1
        jac = _jacobian_from_frames(chain, frames)[:m]
        if m == 3:
            # position target: the same step with 3 × 3 solves in closed form, and the
            # projector applied to the pull vector instead of being formed
            jjt = jac @ jac.T
            dq = jac.T @ _solve_spd3(jjt, lam * lam, e)
            if gain > 0.0:
                pull = gain * (q_start - q)
                dq = dq + (pull - jac.T @ _solve_spd3(jjt, 1e-9, jac @ pull))
        else:
            a = jac @ jac.T + (lam * lam) * eye_m
            dq = jac.T @ np.linalg.solve(a, e)
            if gain > 0.0:
                # Projector of the (lightly regularised, λ-independent) pseudo-inverse, so
                # that the pull stays in the null space however large λ grows.
                projector = eye_n - jac.T @ np.linalg.solve(jac @ jac.T + 1e-9 * eye_m, jac)
                dq = dq + projector @ (gain * (q_start - q))
        norm = math.sqrt(float(dq.dot(dq)))
        if norm > max_step:
            dq *= max_step / norm
        q_new = q + dq
        frames_new, e_new, pos_new, ori_new = evaluate(q_new)
        cost_new = float(e_new @ e_new)
        if cost_new < cost:
            q, frames, e, pos_err, ori_err, cost = (
                q_new,
                frames_new,
                e_new,
                pos_new,
                ori_new,
                cost_new,
            )
            lam = max(lam * 0.5, 1e-6)
            converged = pos_err < tol and ori_err < orientation_tol
        else:
            lam = min(lam * 4.0, 1e3)
            gain *= 0.5  # a rejected step: the pull may be what raised the error
    if not converged and raise_on_failure:
        raise OutOfReachError(
            f"inverse kinematics did not converge in {iterations} steps: position error "
            f"{pos_err:.3g} m, orientation error {ori_err:.3g} rad (target "
            f"{np.array2string(p_target, precision=4)} m likely outside the workspace)"
        )
    return IKResult(
        q=q,
        converged=converged,
        position_error=pos_err,
        orientation_error=None if r_target is None else ori_err,
        iterations=iterations,
        tool_pose=frames[chain.n_joints] @ chain.tool,  # as forward_kinematics multiplies
    )
