"""Rotation matrices, roll/pitch/yaw and their conversions (thesis §2.1–2.2, §2.4).

The attitude convention is the thesis's **NASA standard airplane** (README *Conventions*):
roll/pitch/yaw ``(φ, θ, ψ)`` about x/y/z give

    ``C_n^b = Rx(φ) Ry(θ) Rz(ψ)``   (thesis (2.1), passive basic matrices),

which maps navigation-frame vectors into the body frame; ``C_b^n = (C_n^b)ᵀ`` (3.5). It is
singular at ``θ = ±90°`` (gimbal lock). The quaternion form is thesis (2.17) and the
quaternion→Euler formulas are those of thesis Fig. 2.3. The other conventions of
thesis Tables 2.1–2.2 are in :mod:`intelligent_lead.geometry.conventions`.

Correspondence with SciPy (``scipy.spatial.transform.Rotation``; its quaternions are
scalar-last):

* ``euler_to_dcm(φ, θ, ψ) == Rotation.from_euler('ZYX', [ψ, θ, φ]).as_matrix().T``;
* ``quat_to_dcm(q) == Rotation.from_quat([q1, q2, q3, q0]).as_matrix().T``.

``rot_x``, ``rot_y``, ``rot_z`` are **active** rotations (they turn a vector by ``+angle``
counter-clockwise about the axis); the passive basic matrices of (2.1) are their
transposes. Every function broadcasts over leading axes; angles are radians.

Errata followed (docs/errata.md E13): the source prints some
matrices garbled; the closed forms are used and tested entry by entry.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import InvalidInputError, SingularityError

__all__ = [
    "GIMBAL_LOCK_TOLERANCE",
    "dcm_to_euler",
    "dcm_to_quat",
    "euler_rate_matrix",
    "euler_to_dcm",
    "euler_to_quat",
    "quat_to_dcm",
    "quat_to_euler",
    "quat_to_euler_jacobian",
    "rot_x",
    "rot_y",
    "rot_z",
    "skew",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]

GIMBAL_LOCK_TOLERANCE = 1e-9
"""``|cos θ|`` below which roll and yaw are not separable (θ = ±90°)."""

_ORTHONORMAL_TOLERANCE = 1e-6
"""Largest ``|C Cᵀ − I|`` entry accepted for a rotation matrix given as input."""


def _angles(x: ArrayLike, name: str) -> FloatArray:
    a = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} has a NaN or an infinity")
    return a


def _as_dcm(c: ArrayLike, name: str = "dcm") -> FloatArray:
    """A float64 (..., 3, 3) array that is a proper rotation (orthonormal, det +1)."""
    m = np.asarray(c, dtype=np.float64)
    if m.ndim < 2 or m.shape[-2:] != (3, 3):
        raise InvalidInputError(f"{name} must have shape (..., 3, 3), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise InvalidInputError(f"{name} has a NaN or an infinity")
    gram = m @ np.swapaxes(m, -1, -2)
    if np.any(np.abs(gram - np.eye(3)) > _ORTHONORMAL_TOLERANCE):
        raise InvalidInputError(f"{name} is not orthonormal")
    if np.any(np.linalg.det(m) < 0.0):
        raise InvalidInputError(f"{name} is a reflection (determinant −1)")
    return m


def _as_quat(q: ArrayLike) -> FloatArray:
    a = np.asarray(q, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 4:
        raise InvalidInputError(f"q must have 4 entries in its last axis, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError("q has a NaN or an infinity")
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise InvalidInputError("a quaternion of zero norm carries no rotation")
    out: FloatArray = a / n
    return out


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Wrap angles (rad) into ``(−π, π]``; shape kept."""
    a = _angles(angle, "angle")
    out: FloatArray = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return out


def rot_x(angle: ArrayLike) -> FloatArray:
    """Active rotation by ``angle`` (rad) about x: ``[[1,0,0],[0,c,−s],[0,s,c]]``, (..., 3, 3)."""
    a = _angles(angle, "angle")
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2
    )


def rot_y(angle: ArrayLike) -> FloatArray:
    """Active rotation by ``angle`` (rad) about y: ``[[c,0,s],[0,1,0],[−s,0,c]]``, (..., 3, 3)."""
    a = _angles(angle, "angle")
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


def rot_z(angle: ArrayLike) -> FloatArray:
    """Active rotation by ``angle`` (rad) about z: ``[[c,−s,0],[s,c,0],[0,0,1]]``, (..., 3, 3)."""
    a = _angles(angle, "angle")
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def skew(v: ArrayLike) -> FloatArray:
    """Skew-symmetric matrix ``S(v)`` with ``S(v) w = v × w`` (thesis (3.10)).

    Args:
        v: vector, shape (..., 3).

    Returns:
        ``[[0, −v3, v2], [v3, 0, −v1], [−v2, v1, 0]]``, shape (..., 3, 3).
    """
    a = np.asarray(v, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise InvalidInputError(f"v must have 3 entries in its last axis, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError("v has a NaN or an infinity")
    x, y, w = a[..., 0], a[..., 1], a[..., 2]
    z = np.zeros_like(x)
    return np.stack(  # (3.10)
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def euler_to_dcm(roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> FloatArray:
    """``C_n^b`` of NASA-standard-airplane roll/pitch/yaw (thesis (2.1)).

    Args:
        roll: φ in rad (about x).
        pitch: θ in rad (about y); singular for the inverse at ±π/2.
        yaw: ψ in rad (about z).

    Returns:
        ``C_n^b = Rx(φ) Ry(θ) Rz(ψ)`` (passive factors), shape broadcast(...) + (3, 3).
        It maps navigation-frame vectors into the body frame.
    """
    if type(roll) is float and type(pitch) is float and type(yaw) is float:
        return _euler_to_dcm_one(roll, pitch, yaw)
    f = _angles(roll, "roll")
    t = _angles(pitch, "pitch")
    p = _angles(yaw, "yaw")
    f, t, p = np.broadcast_arrays(f, t, p)
    cf, sf = np.cos(f), np.sin(f)
    ct, st = np.cos(t), np.sin(t)
    cp, sp = np.cos(p), np.sin(p)
    return np.stack(  # (2.1)
        [
            np.stack([ct * cp, ct * sp, -st], -1),
            np.stack([sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct], -1),
            np.stack([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct], -1),
        ],
        -2,
    )


def _euler_to_dcm_one(roll: float, pitch: float, yaw: float) -> FloatArray:
    """:func:`euler_to_dcm` of three floats: the same operations in plain floats."""
    if not (math.isfinite(roll) and math.isfinite(pitch) and math.isfinite(yaw)):
        raise InvalidInputError("roll, pitch or yaw has a NaN or an infinity")
    angles = np.array((roll, pitch, yaw))
    cf, ct, cp = np.cos(angles).tolist()
    sf, st, sp = np.sin(angles).tolist()
    return np.array(  # (2.1)
        (
            (ct * cp, ct * sp, -st),
            (sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct),
            (cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct),
        )
    )


def dcm_to_euler(dcm: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Roll/pitch/yaw of ``C_n^b`` (inverse of (2.1); the atan2 forms of (2.9)).

    ``φ = atan2(C[1,2], C[2,2])``, ``θ = atan2(−C[0,2], √(C[1,2]² + C[2,2]²))``,
    ``ψ = atan2(C[0,1], C[0,0])`` (0-based). At gimbal lock (``cos θ`` below
    :data:`GIMBAL_LOCK_TOLERANCE`) only ``ψ ∓ φ`` is defined: the function returns
    ``φ = 0`` and ``ψ = atan2(−C[1,0], C[1,1])``, a triple that reproduces the matrix.

    Args:
        dcm: ``C_n^b``, shape (..., 3, 3), a proper rotation.

    Returns:
        ``(roll, pitch, yaw)`` in rad: roll, yaw in (−π, π], pitch in [−π/2, π/2].
    """
    c = _as_dcm(dcm)
    cos_t = np.hypot(c[..., 1, 2], c[..., 2, 2])
    pitch = np.arctan2(-c[..., 0, 2], cos_t)
    locked = cos_t < GIMBAL_LOCK_TOLERANCE
    roll = np.where(locked, 0.0, np.arctan2(c[..., 1, 2], c[..., 2, 2]))
    yaw = np.where(
        locked,
        np.arctan2(-c[..., 1, 0], c[..., 1, 1]),
        np.arctan2(c[..., 0, 1], c[..., 0, 0]),
    )
    return wrap_angle(roll), pitch, wrap_angle(yaw)


def quat_to_dcm(q: ArrayLike) -> FloatArray:
    """``C_n^b(q)`` of an attitude quaternion (thesis (2.17) = (3.45)).

    Args:
        q: attitude quaternion (scalar first) of frame b in frame n, shape (..., 4);
            normalised here.

    Returns:
        ``C_n^b``, shape (..., 3, 3); its transpose is :func:`~intelligent_lead.geometry.
        quaternion.quat_rotate`'s ``C_b^n``.
    """
    a = _as_quat(q)
    q0, q1, q2, q3 = np.moveaxis(a, -1, 0)
    return np.stack(  # (2.17)
        [
            np.stack(
                [1 - 2 * (q2 * q2 + q3 * q3), 2 * (q0 * q3 + q1 * q2), 2 * (q1 * q3 - q0 * q2)],
                -1,
            ),
            np.stack(
                [2 * (q1 * q2 - q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q0 * q1 + q2 * q3)],
                -1,
            ),
            np.stack(
                [2 * (q0 * q2 + q1 * q3), 2 * (q2 * q3 - q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)],
                -1,
            ),
        ],
        -2,
    )


def dcm_to_quat(dcm: ArrayLike) -> FloatArray:
    """Attitude quaternion of ``C_n^b`` (inverse of (2.17)), with ``q0 ≥ 0``.

    Shepperd's method: the largest of ``4q0², 4q1², 4q2², 4q3²`` (from the trace and the
    diagonal) picks the well-conditioned formula, so it is accurate for every rotation.

    Args:
        dcm: ``C_n^b``, shape (..., 3, 3), a proper rotation.

    Returns:
        unit quaternion, shape (..., 4).
    """
    c = _as_dcm(dcm)
    if c.shape == (3, 3):
        return _dcm_to_quat_one(c)
    # (2.17): C[1,2]−C[2,1] = 4q0q1, C[2,0]−C[0,2] = 4q0q2, C[0,1]−C[1,0] = 4q0q3,
    # C[0,1]+C[1,0] = 4q1q2, C[0,2]+C[2,0] = 4q1q3, C[1,2]+C[2,1] = 4q2q3.
    d0, d1, d2 = c[..., 0, 0], c[..., 1, 1], c[..., 2, 2]
    sq = np.stack(
        [1 + d0 + d1 + d2, 1 + d0 - d1 - d2, 1 - d0 + d1 - d2, 1 - d0 - d1 + d2], -1
    )  # 4 q_i²
    pick = np.argmax(sq, axis=-1)
    a01, a10 = c[..., 0, 1], c[..., 1, 0]
    a02, a20 = c[..., 0, 2], c[..., 2, 0]
    a12, a21 = c[..., 1, 2], c[..., 2, 1]
    cand = np.stack(
        [
            np.stack([sq[..., 0], a12 - a21, a20 - a02, a01 - a10], -1),
            np.stack([a12 - a21, sq[..., 1], a01 + a10, a02 + a20], -1),
            np.stack([a20 - a02, a01 + a10, sq[..., 2], a12 + a21], -1),
            np.stack([a01 - a10, a02 + a20, a12 + a21, sq[..., 3]], -1),
        ],
        -2,
    )  # row i = 4 q_i · q
    row = np.take_along_axis(cand, pick[..., None, None], axis=-2)[..., 0, :]
    q = row / np.linalg.norm(row, axis=-1, keepdims=True)
    out: FloatArray = np.where(q[..., :1] < 0.0, -q, q)
    return out


def _dcm_to_quat_one(c: FloatArray) -> FloatArray:
    """Unit quaternion (``q0 ≥ 0``) of a proper rotation ``C_n^b`` (3, 3), inverse of (2.17).

    Shepperd's method: the same operations, in the same order, as :func:`dcm_to_quat` on
    one unchecked matrix, in plain floats (the filters' hot path).
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = c.tolist()
    sq = (
        1 + a00 + a11 + a22,
        1 + a00 - a11 - a22,
        1 - a00 + a11 - a22,
        1 - a00 - a11 + a22,
    )  # 4 q_i²
    pick = sq.index(max(sq))
    if pick == 0:
        row = (sq[0], a12 - a21, a20 - a02, a01 - a10)
    elif pick == 1:
        row = (a12 - a21, sq[1], a01 + a10, a02 + a20)
    elif pick == 2:
        row = (a20 - a02, a01 + a10, sq[2], a12 + a21)
    else:
        row = (a01 - a10, a02 + a20, a12 + a21, sq[3])
    r0, r1, r2, r3 = row
    n = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)  # numpy's norm sums in this order
    if r0 / n < 0.0:
        n = -n
    return np.array((r0 / n, r1 / n, r2 / n, r3 / n))


def quat_to_euler(q: ArrayLike) -> FloatArray:
    """Roll/pitch/yaw of an attitude quaternion (thesis Fig. 2.3), shape (..., 3).

    ``φ = atan2(2(q0q1+q2q3), 1−2(q1²+q2²))``, ``θ = asin(2(q0q2−q1q3))`` (evaluated as
    an atan2 for accuracy near ±90°), ``ψ = atan2(2(q0q3+q1q2), 1−2(q2²+q3²))``; gimbal
    lock is handled as in :func:`dcm_to_euler`.

    Args:
        q: attitude quaternion, shape (..., 4); normalised here.

    Returns:
        ``[roll, pitch, yaw]`` in rad, shape (..., 3).
    """
    roll, pitch, yaw = dcm_to_euler(quat_to_dcm(q))
    return np.stack([roll, pitch, yaw], axis=-1)


def euler_to_quat(roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> FloatArray:
    """Attitude quaternion of NASA-airplane roll/pitch/yaw: ``q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)``.

    Consistent with (2.1) and (2.17): ``quat_to_dcm(euler_to_quat(φ, θ, ψ)) ==
    euler_to_dcm(φ, θ, ψ)``. The sign is chosen so that ``q0 ≥ 0``.

    Args:
        roll: φ in rad.
        pitch: θ in rad.
        yaw: ψ in rad.

    Returns:
        unit quaternion, shape broadcast(...) + (4,).
    """
    f = 0.5 * _angles(roll, "roll")
    t = 0.5 * _angles(pitch, "pitch")
    p = 0.5 * _angles(yaw, "yaw")
    f, t, p = np.broadcast_arrays(f, t, p)
    cf, sf = np.cos(f), np.sin(f)
    ct, st = np.cos(t), np.sin(t)
    cp, sp = np.cos(p), np.sin(p)
    q = np.stack(
        [
            cf * ct * cp + sf * st * sp,
            sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp,
        ],
        -1,
    )
    out: FloatArray = np.where(q[..., :1] < 0.0, -q, q)
    return out


def euler_rate_matrix(
    roll: ArrayLike, pitch: ArrayLike, *, tol: float = GIMBAL_LOCK_TOLERANCE
) -> FloatArray:
    """Matrix ``R`` with ``[φ', θ', ψ']ᵀ = R [p, q, r]ᵀ`` (thesis (2.2)).

    ``R = [[1, sφ tθ, cφ tθ], [0, cφ, −sφ], [0, sφ/cθ, cφ/cθ]]``.

    Args:
        roll: φ in rad.
        pitch: θ in rad.
        tol: smallest ``|cos θ|`` accepted.

    Returns:
        ``R``, shape broadcast(...) + (3, 3).

    Raises:
        SingularityError: some ``|cos θ| < tol`` (θ = ±90°, where (2.2) is undefined).
    """
    f = _angles(roll, "roll")
    t = _angles(pitch, "pitch")
    f, t = np.broadcast_arrays(f, t)
    ct = np.cos(t)
    if np.any(np.abs(ct) < tol):
        raise SingularityError(
            "Euler-rate matrix (2.2) is singular at pitch = ±90° (|cos θ| < "
            f"{tol:g}); use quaternion kinematics (2.6) there"
        )
    cf, sf, st = np.cos(f), np.sin(f), np.sin(t)
    tt = st / ct
    o, z = np.ones_like(f), np.zeros_like(f)
    return np.stack(  # (2.2)
        [
            np.stack([o, sf * tt, cf * tt], -1),
            np.stack([z, cf, -sf], -1),
            np.stack([z, sf / ct, cf / ct], -1),
        ],
        -2,
    )


def quat_to_euler_jacobian(q: ArrayLike) -> FloatArray:
    """``∂(φ, θ, ψ)/∂q`` of :func:`quat_to_euler` (thesis (2.10)–(2.11)), shape (..., 3, 4).

    With ``D = C_n^b(q)`` (0-based) and ``q`` taken as given (no normalisation in the
    derivative, as in the thesis's AHRS output matrix):
    ``C_r = 2/(D12² + D22²)``, ``C_p = −1/√(1 − D02²)``, ``C_y = 2/(D00² + D01²)``;
    ``∂φ/∂q = C_r [q1 D22, q0 D22 + 2 q1 D12, q3 D22 + 2 q2 D12, q2 D22]``,
    ``∂θ/∂q = C_p [−2q2, 2q3, −2q0, 2q1]``,
    ``∂ψ/∂q = C_y [q3 D00, q2 D00, q1 D00 + 2 q2 D01, q0 D00 + 2 q3 D01]``.

    Args:
        q: unit attitude quaternion, shape (..., 4).

    Raises:
        SingularityError: at gimbal lock (θ = ±90°), where the derivatives are unbounded.
    """
    a = np.asarray(q, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 4 or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"q must be finite with 4 entries in its last axis, {a.shape}")
    q0, q1, q2, q3 = np.moveaxis(a, -1, 0)
    d00 = 1 - 2 * (q2 * q2 + q3 * q3)
    d01 = 2 * (q0 * q3 + q1 * q2)
    d02 = 2 * (q1 * q3 - q0 * q2)
    d12 = 2 * (q0 * q1 + q2 * q3)
    d22 = 1 - 2 * (q1 * q1 + q2 * q2)
    den_r = d12 * d12 + d22 * d22
    den_y = d00 * d00 + d01 * d01
    den_p = 1.0 - d02 * d02
    tiny = GIMBAL_LOCK_TOLERANCE**2
    if np.any(den_r < tiny) or np.any(den_y < tiny) or np.any(den_p < tiny):
        raise SingularityError("∂(φ,θ,ψ)/∂q (2.10) is unbounded at pitch = ±90°")
    cr = 2.0 / den_r  # (2.11)
    cp = -1.0 / np.sqrt(den_p)
    cy = 2.0 / den_y
    return np.stack(  # (2.10)
        [
            np.stack(
                [
                    cr * q1 * d22,
                    cr * (q0 * d22 + 2 * q1 * d12),
                    cr * (q3 * d22 + 2 * q2 * d12),
                    cr * q2 * d22,
                ],
                -1,
            ),
            np.stack([cp * -2 * q2, cp * 2 * q3, cp * -2 * q0, cp * 2 * q1], -1),
            np.stack(
                [
                    cy * q3 * d00,
                    cy * q2 * d00,
                    cy * (q1 * d00 + 2 * q2 * d01),
                    cy * (q0 * d00 + 2 * q3 * d01),
                ],
                -1,
            ),
        ],
        -2,
    )
