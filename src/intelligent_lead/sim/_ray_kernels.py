"""Compiled ray casting of :class:`~intelligent_lead.sim.world.World`'s segments and cylinders.

A laser scan casts 1,081 rays at 40 Hz against every wall, box side and cylinder. As
broadcast ``(shapes, rays)`` numpy arrays that is some thirty passes over small arrays per
scan; one compiled loop over rays and shapes does the same arithmetic without them.
Per ray ``o + s·d`` (planar distance ``s``, height ``z0 + slope·s``):

* segment ``a + u·e``: ``s = (a−o)×e / d×e``, ``u = (a−o)×d / d×e``; a hit for ``s ≥ 0`` and
  ``0 ≤ u ≤ 1`` (a ray parallel to the segment never hits it);
* circle of centre ``c``, radius ``r``: ``s = −b ∓ √(b² − (|f|² − r²))`` with ``f = o − c``,
  ``b = f·d``, the nearer root ahead of the origin (from inside a cylinder: the far one);
* in 3-D (``three_d``) a hit counts only where the ray's height is in ``[0, height]``.

The loops run the same floating-point operations as the numpy version (the fallback and
the reference, :func:`_cast_shapes_np`), so the two agree exactly. Compiled with numba on
first use (see :mod:`intelligent_lead._jit`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel, read_only

__all__ = ["cast_shapes"]

FloatArray = NDArray[np.float64]


def _cast_shapes(
    ox: FloatArray,
    oy: FloatArray,
    angles: FloatArray,
    three_d: bool,
    z0: float,
    slopes: FloatArray,
    seg_a: FloatArray,
    seg_e: FloatArray,
    seg_h: FloatArray,
    cyl_c: FloatArray,
    cyl_r2: FloatArray,
    cyl_h: FloatArray,
    out: FloatArray,
) -> None:
    n = angles.shape[0]
    shared = ox.shape[0] == 1
    for i in range(n):
        dx = math.cos(angles[i])
        dy = math.sin(angles[i])
        k = 0 if shared else i
        x0, y0 = ox[k], oy[k]
        slope = slopes[i] if three_d else 0.0
        best = math.inf
        for j in range(seg_a.shape[0]):
            ex, ey = seg_e[j, 0], seg_e[j, 1]
            den = dx * ey - dy * ex
            if den == 0.0:
                continue  # parallel: u is ±inf or NaN, never in [0, 1]
            inv = 1.0 / den
            ax = seg_a[j, 0] - x0
            ay = seg_a[j, 1] - y0
            t = (ax * ey - ay * ex) * inv
            u = (ax * dy - ay * dx) * inv
            if t >= 0 and u >= 0 and u <= 1:
                if three_d:
                    z = z0 + slope * t
                    if not (z >= 0 and z <= seg_h[j]):
                        continue
                if t < best:
                    best = t
        for j in range(cyl_c.shape[0]):
            fx = x0 - cyl_c[j, 0]
            fy = y0 - cyl_c[j, 1]
            bb = fx * dx + fy * dy
            disc = bb * bb - (fx * fx + fy * fy - cyl_r2[j])
            if not disc >= 0:
                continue
            root = math.sqrt(disc)
            t = -bb - root
            if not t >= 0:
                t = -bb + root
            if not t >= 0:
                continue
            if three_d:
                z = z0 + slope * t
                if not (z >= 0 and z <= cyl_h[j]):
                    continue
            if t < best:
                best = t
        out[i] = best


def _cast_shapes_np(
    ox: FloatArray,
    oy: FloatArray,
    angles: FloatArray,
    three_d: bool,
    z0: float,
    slopes: FloatArray,
    seg_a: FloatArray,
    seg_e: FloatArray,
    seg_h: FloatArray,
    cyl_c: FloatArray,
    cyl_r2: FloatArray,
    cyl_h: FloatArray,
    out: FloatArray,
) -> None:
    # Layout (shapes M, rays N): reducing over the short leading axis is elementwise.
    n = angles.shape[0]
    dx = np.cos(angles)[None, :]
    dy = np.sin(angles)[None, :]
    x0 = ox[None, :]
    y0 = oy[None, :]
    slope = slopes.reshape(1, n) if three_d else np.zeros((1, n))
    best = np.full(n, np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if seg_a.shape[0]:
            ax = seg_a[:, 0:1] - x0
            ay = seg_a[:, 1:2] - y0
            ex = seg_e[:, 0:1]
            ey = seg_e[:, 1:2]
            inv = 1.0 / (dx * ey - dy * ex)
            t = (ax * ey - ay * ex) * inv
            u = (ax * dy - ay * dx) * inv
            ok = (t >= 0) & (u >= 0) & (u <= 1)
            if three_d:
                z = z0 + slope * t
                ok &= (z >= 0) & (z <= seg_h[:, None])
            best = np.minimum(best, np.where(ok, t, np.inf).min(axis=0))
        if cyl_c.shape[0]:
            fx = x0 - cyl_c[:, 0:1]
            fy = y0 - cyl_c[:, 1:2]
            bb = fx * dx + fy * dy
            disc = bb * bb - (fx * fx + fy * fy - cyl_r2[:, None])
            root = np.sqrt(disc)
            t_in = -bb - root
            t = np.where(t_in >= 0, t_in, -bb + root)
            ok = (disc >= 0) & (t >= 0)
            if three_d:
                z = z0 + slope * t
                ok &= (z >= 0) & (z <= cyl_h[:, None])
            best = np.minimum(best, np.where(ok, t, np.inf).min(axis=0))
    out[:] = best


def _example() -> list[tuple[object, ...]]:
    """The argument types :meth:`World.ray_cast` passes (the world's arrays read-only)."""
    shapes = [read_only(np.zeros(s)) for s in ((1, 2), (1, 2), (1,), (1, 2), (1,), (1,))]
    rays = (np.zeros(1), np.zeros(1), np.zeros(2))
    return [(*rays, True, 0.3, np.zeros(2), *shapes, np.empty(2))]


cast_shapes = Kernel(_cast_shapes, _cast_shapes_np, examples=_example)
"""``cast_shapes(ox, oy, angles, three_d, z0, slopes, seg_a, seg_e, seg_h, cyl_c, cyl_r2,
cyl_h, out)``: the planar distance of each ray (N,) to the nearest segment or cylinder hit
(``inf`` for none) into ``out``; origins ``ox, oy`` (1,) shared by all rays or (N,)."""
