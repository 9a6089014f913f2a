"""The link-angle version of the lead (thesis §2.4, (2.16)–(2.17)).

Each link k carries an AHRS giving its attitude quaternion ``Q_k`` (scalar first) in the
navigation (here: the lead's base) frame; link k points along its body x axis with length
``d_k``. The chain end is

    ``P = p_0 + Σ_k C_b^n(Q_k) [d_k, 0, 0]ᵀ``   (2.16).

**Erratum** (docs/errata.md E2): the source writes ``C_b^i`` in (2.16) but prints ``C_i^b`` in
(2.17); the sum needs the body→navigation matrix, the *transpose* of (2.17), which is what
:func:`~intelligent_lead.geometry.quaternion.quat_rotate` applies.

With spherical joints (three for the thesis's 9-axis version) the chain is a
redundant arm whose joint rates are the *relative* angular velocities ``ω_j`` of link j
with respect to link j−1 (navigation frame); :func:`spherical_chain_jacobian` maps them
to the end's velocity and angular velocity, for the measure of manipulability (3.46).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.geometry.quaternion import quat_normalize, quat_rotate, quat_rotate_jacobian
from intelligent_lead.geometry.rotations import skew

__all__ = [
    "link_chain_end",
    "link_chain_end_jacobian",
    "link_chain_points",
    "spherical_chain_jacobian",
]

FloatArray = NDArray[np.float64]


def _inputs(
    quaternions: ArrayLike, lengths: ArrayLike, origin: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    q = np.asarray(quaternions, dtype=np.float64)
    d = np.asarray(lengths, dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)
    if q.ndim < 2 or q.shape[-1] != 4:
        raise InvalidInputError(f"quaternions must have shape (..., K, 4), got {q.shape}")
    if d.shape != (q.shape[-2],):
        raise InvalidInputError(f"lengths must have shape ({q.shape[-2]},), got {d.shape}")
    if o.shape != (3,):
        raise InvalidInputError(f"origin must have shape (3,), got {o.shape}")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(o)) and np.all(d >= 0)):
        raise InvalidInputError("lengths must be finite and non-negative, origin finite")
    return quat_normalize(q), d, o


def _link_vectors(q: FloatArray, d: FloatArray) -> FloatArray:
    """``C_b^n(Q_k) [d_k, 0, 0]ᵀ`` for every link, shape (..., K, 3)."""
    body = np.zeros((d.size, 3))
    body[:, 0] = d
    return quat_rotate(q, body)  # transpose of (2.17), the erratum of (2.16)


def link_chain_points(
    quaternions: ArrayLike, lengths: ArrayLike, origin: ArrayLike = (0.0, 0.0, 0.0)
) -> FloatArray:
    """Joint points of the link-angle chain: ``p_0, p_0 + r_1, …, P`` (m), (..., K+1, 3).

    Args:
        quaternions: link attitudes ``Q_k`` (body → navigation), shape (..., K, 4).
        lengths: link lengths ``d_k`` in m, shape (K,).
        origin: ``p_0``, the first joint in the navigation frame, m.
    """
    q, d, o = _inputs(quaternions, lengths, origin)
    r = _link_vectors(q, d)
    first = np.broadcast_to(o, (*r.shape[:-2], 1, 3))
    return np.concatenate([first, o + np.cumsum(r, axis=-2)], axis=-2)


def link_chain_end(
    quaternions: ArrayLike, lengths: ArrayLike, origin: ArrayLike = (0.0, 0.0, 0.0)
) -> FloatArray:
    """Chain end ``P = p_0 + Σ_k C_b^n(Q_k) [d_k, 0, 0]ᵀ`` (thesis (2.16)), m, (..., 3).

    Args:
        quaternions: link attitudes ``Q_k`` (body → navigation), shape (..., K, 4).
        lengths: link lengths ``d_k`` in m, shape (K,).
        origin: ``p_0``, the first joint in the navigation frame, m.
    """
    q, d, o = _inputs(quaternions, lengths, origin)
    out: FloatArray = o + np.sum(_link_vectors(q, d), axis=-2)  # (2.16)
    return out


def link_chain_end_jacobian(quaternions: ArrayLike, lengths: ArrayLike) -> FloatArray:
    """``∂P/∂[Q_1, …, Q_K]`` of (2.16) w.r.t. the quaternion components, (..., 3, 4K).

    Block k is ``∂(C_b^n(Q_k) [d_k, 0, 0]ᵀ)/∂Q_k`` — the measurement Jacobian of an EKF
    whose state holds the K link quaternions (unnormalised derivative, as (3.42)).
    """
    q = np.asarray(quaternions, dtype=np.float64)
    _inputs(q, lengths, (0.0, 0.0, 0.0))
    d = np.asarray(lengths, dtype=np.float64)
    body = np.zeros((d.size, 3))
    body[:, 0] = d
    blocks = quat_rotate_jacobian(q, body)  # (..., K, 3, 4)
    return np.concatenate(list(np.moveaxis(blocks, -3, 0)), axis=-1)


def spherical_chain_jacobian(quaternions: ArrayLike, lengths: ArrayLike) -> FloatArray:
    """Jacobian of a chain of K spherical joints, (..., 6, 3K) (9-axis for K = 3).

    ``[v; ω_end] = J [ω_1; …; ω_K]`` where ``ω_j`` is the angular velocity of link j
    relative to link j−1 (rad/s, navigation frame): joint j turns links j…K about point
    ``p_{j−1}``, so its linear block is ``−S(P − p_{j−1})`` and its angular block ``I``.
    Its manipulability (3.46) is ``manipulability(J)`` (or of ``J[:3]`` for position).

    Args:
        quaternions: link attitudes ``Q_k``, shape (..., K, 4).
        lengths: link lengths ``d_k`` in m, shape (K,).
    """
    points = link_chain_points(quaternions, lengths)
    k = points.shape[-2] - 1
    arm = points[..., -1:, :] - points[..., :-1, :]  # P − p_{j−1}, (..., K, 3)
    linear = -skew(arm)  # (..., K, 3, 3)
    angular = np.broadcast_to(np.eye(3), linear.shape)
    blocks = np.concatenate([linear, angular], axis=-2)  # (..., K, 6, 3)
    return np.concatenate([blocks[..., j, :, :] for j in range(k)], axis=-1)
