"""Homogeneous transforms ``T = [[R, p], [0, 1]]`` (thesis §2.3, (2.7)–(2.8)).

``T_b^a`` maps points of frame b into frame a: ``x_a = R x_b + p``, with ``R`` the active
rotation of frame b's axes in frame a (columns = b's axes expressed in a) and ``p`` the
origin of b in a, in metres. All functions broadcast over leading axes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import InvalidInputError

__all__ = ["invert_transform", "make_transform", "transform_points"]

FloatArray = NDArray[np.float64]


def _as_transform(t: ArrayLike) -> FloatArray:
    m = np.asarray(t, dtype=np.float64)
    if m.ndim < 2 or m.shape[-2:] != (4, 4):
        raise InvalidInputError(f"a homogeneous transform has shape (..., 4, 4), got {m.shape}")
    if not all_finite(m):
        raise InvalidInputError("transform has a NaN or an infinity")
    return m


def make_transform(rotation: ArrayLike, position: ArrayLike) -> FloatArray:
    """Build ``T = [[R, p], [0, 0, 0, 1]]``.

    Args:
        rotation: ``R``, shape (..., 3, 3).
        position: ``p`` in metres, shape (..., 3).

    Returns:
        ``T``, shape broadcast(...) + (4, 4).
    """
    r = np.asarray(rotation, dtype=np.float64)
    p = np.asarray(position, dtype=np.float64)
    if r.ndim < 2 or r.shape[-2:] != (3, 3):
        raise InvalidInputError(f"rotation must have shape (..., 3, 3), got {r.shape}")
    if p.ndim == 0 or p.shape[-1] != 3:
        raise InvalidInputError(f"position must have shape (..., 3), got {p.shape}")
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(p))):
        raise InvalidInputError("rotation or position has a NaN or an infinity")
    lead = np.broadcast_shapes(r.shape[:-2], p.shape[:-1])
    t = np.zeros((*lead, 4, 4))
    t[..., :3, :3] = r
    t[..., :3, 3] = p
    t[..., 3, 3] = 1.0
    return t


def invert_transform(transform: ArrayLike) -> FloatArray:
    """Inverse of a rigid transform: ``[[Rᵀ, −Rᵀ p], [0, 1]]`` (no general matrix inverse).

    Args:
        transform: ``T_b^a``, shape (..., 4, 4), with an orthonormal rotation block.

    Returns:
        ``T_a^b``, shape (..., 4, 4).
    """
    t = _as_transform(transform)
    if t.shape == (4, 4) and t.flags.c_contiguous:
        # one transform (the simulator's truth at every control tick) in floats: the sums
        # in the einsum's order on this layout, without its set-up
        (r00, r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z), _ = t.tolist()
        return np.array(
            (
                (r00, r10, r20, -(r00 * x + r10 * y + r20 * z)),
                (r01, r11, r21, -(r01 * x + r11 * y + r21 * z)),
                (r02, r12, r22, -(r02 * x + r12 * y + r22 * z)),
                (0.0, 0.0, 0.0, 1.0),
            )
        )
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    return make_transform(rt, -np.einsum("...ij,...j->...i", rt, t[..., :3, 3]))


def transform_points(transform: ArrayLike, points: ArrayLike) -> FloatArray:
    """Apply ``T_b^a`` to points of frame b: ``R x + p``.

    Args:
        transform: ``T_b^a``, shape (..., 4, 4).
        points: points in frame b, metres, shape (..., 3).

    Returns:
        the points in frame a, shape broadcast(...) + (3,).
    """
    t = _as_transform(transform)
    x = np.asarray(points, dtype=np.float64)
    if x.ndim == 0 or x.shape[-1] != 3:
        raise InvalidInputError(f"points must have shape (..., 3), got {x.shape}")
    out: FloatArray = np.einsum("...ij,...j->...i", t[..., :3, :3], x) + t[..., :3, 3]
    return out
