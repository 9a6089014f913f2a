"""The simulated room: walls, cylinders, rotated boxes and an optional occupancy grid.

Thesis §5 (thesis ch. 5): a 6 m × 6 m room with 0.5 m cylinders and clutter (chairs, desks).
Everything is in the ``world`` frame (origin at the room corner on the floor, z up).

The hot path is :meth:`World.ray_cast`, called by the laser model for 1,081 beams at
40 Hz: analytic ray–segment (walls and box sides) and ray–circle intersections in one
compiled loop over rays and shapes (:mod:`~intelligent_lead.sim._ray_kernels`, whose numpy
fallback broadcasts every ray against every shape), the box tops and the floor vectorised. Shapes
have a height: a ray that rises or falls (a tilted scan plane) only hits a shape where its
height ``z(s) = z0 + slope·s`` lies in ``[0, height]``; it lands on the *top* of a cylinder
or box when it descends into it from above. The floor ``z = 0`` is a separate obstacle
plane, hit at ``s = z0 / (−slope)``.

An occupancy grid is ray cast by sphere tracing through a precomputed signed Euclidean
distance field (scipy's exact EDT): each step advances by the clearance at the current
point, so the error of a hit is at most half a cell. Grid obstacles are treated as tall
(no height limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import InvalidInputError
from intelligent_lead.sim._ray_kernels import cast_shapes

__all__ = [
    "DEFAULT_BOX_HEIGHT",
    "DEFAULT_CYLINDER_HEIGHT",
    "DEFAULT_WALL_HEIGHT",
    "Box",
    "Cylinder",
    "GridMap",
    "Wall",
    "World",
]

FloatArray = NDArray[np.float64]

DEFAULT_WALL_HEIGHT = 2.5
"""m: room walls (above any laser ray of interest)."""
DEFAULT_CYLINDER_HEIGHT = 0.8
"""m: the experiments' cylindrical obstacles."""
DEFAULT_BOX_HEIGHT = 0.75
"""m: desk height (chairs and desks of the clutter)."""

_EPS = 1e-12
_SPHERE_TRACE_STEPS = 256
_EXACT_SEARCH_CELLS = 16
"""Cells searched each way for the exact grid clearance of one point."""
_RECENT_POINTS = 4
"""Points whose clearance :meth:`World._clearance_one` remembers."""


@dataclass(frozen=True, slots=True)
class Wall:
    """A thin wall segment from (x0, y0) to (x1, y1), m, world frame."""

    x0: float
    y0: float
    x1: float
    y1: float
    height: float = DEFAULT_WALL_HEIGHT

    def __post_init__(self) -> None:
        _check_finite("wall", (self.x0, self.y0, self.x1, self.y1, self.height))
        if math.hypot(self.x1 - self.x0, self.y1 - self.y0) <= 0.0:
            raise InvalidInputError(f"wall has zero length: {self}")
        if self.height <= 0:
            raise InvalidInputError(f"wall height must be positive: {self}")


@dataclass(frozen=True, slots=True)
class Cylinder:
    """A vertical cylinder standing on the floor: centre (x, y), radius and height, m."""

    x: float
    y: float
    radius: float
    height: float = DEFAULT_CYLINDER_HEIGHT

    def __post_init__(self) -> None:
        _check_finite("cylinder", (self.x, self.y, self.radius, self.height))
        if self.radius <= 0 or self.height <= 0:
            raise InvalidInputError(f"cylinder radius and height must be positive: {self}")


@dataclass(frozen=True, slots=True)
class Box:
    """A box standing on the floor: centre (x, y), sides (m) and yaw (rad, CCW)."""

    x: float
    y: float
    size_x: float
    size_y: float
    yaw: float = 0.0
    height: float = DEFAULT_BOX_HEIGHT

    def __post_init__(self) -> None:
        _check_finite("box", (self.x, self.y, self.size_x, self.size_y, self.yaw, self.height))
        if self.size_x <= 0 or self.size_y <= 0 or self.height <= 0:
            raise InvalidInputError(f"box sizes and height must be positive: {self}")


class GridMap(Protocol):
    """What the world needs of an occupancy grid (``navigation.occupancy.OccupancyGrid``).

    ``data`` is indexed ``[row = y, col = x]``; a non-zero cell is occupied (unknown cells
    count as occupied: the conservative choice). ``origin`` is (x, y, yaw) of cell (0, 0)'s
    outer corner in the world frame.
    """

    @property
    def data(self) -> NDArray[np.generic]: ...

    @property
    def resolution(self) -> float: ...

    @property
    def origin(self) -> tuple[float, float, float]: ...


def _check_finite(name: str, values: tuple[float, ...]) -> None:
    if not all(math.isfinite(float(v)) for v in values):
        raise InvalidInputError(f"{name} has a non-finite value: {values}")


class World:
    """Static obstacles of a scenario with vectorised ray casting and clearance.

    Args:
        walls: thin wall segments.
        cylinders: vertical cylinders.
        boxes: rotated boxes.
        grid: an optional occupancy grid (tall obstacles).
        bounds: (x_min, y_min, x_max, y_max) of the region of interest, m; defaults to the
            bounding box of all shapes.
    """

    def __init__(
        self,
        walls: tuple[Wall, ...] = (),
        cylinders: tuple[Cylinder, ...] = (),
        boxes: tuple[Box, ...] = (),
        grid: GridMap | None = None,
        bounds: tuple[float, float, float, float] | None = None,
    ) -> None:
        self.walls = tuple(walls)
        self.cylinders = tuple(cylinders)
        self.boxes = tuple(boxes)
        self.grid = grid
        w = np.array([[s.x0, s.y0, s.x1, s.y1, s.height] for s in self.walls]).reshape(-1, 5)
        self._seg_a = w[:, 0:2].copy()
        self._seg_e = (w[:, 2:4] - w[:, 0:2]).copy()
        self._seg_h = w[:, 4].copy()
        c = np.array([[s.x, s.y, s.radius, s.height] for s in self.cylinders]).reshape(-1, 4)
        self._cyl_c = c[:, 0:2].copy()
        self._cyl_r2 = c[:, 2] ** 2
        self._cyl_r = c[:, 2].copy()
        self._cyl_h = c[:, 3].copy()
        b = np.array(
            [[s.x, s.y, s.size_x / 2, s.size_y / 2, s.yaw, s.height] for s in self.boxes]
        ).reshape(-1, 6)
        self._box_c = b[:, 0:2].copy()
        self._box_half = b[:, 2:4].copy()
        self._box_cos = np.cos(b[:, 4])
        self._box_sin = np.sin(b[:, 4])
        self._box_h = b[:, 5].copy()
        # Ray casting treats box sides as height-limited segments (4 per box) beside the
        # walls; top faces are checked only when the ray origin is above some top.
        box_a: list[tuple[float, float]] = []
        box_e: list[tuple[float, float]] = []
        box_h: list[float] = []
        for bx in self.boxes:
            hx, hy = bx.size_x / 2, bx.size_y / 2
            ca, sa = math.cos(bx.yaw), math.sin(bx.yaw)
            pts = [
                (bx.x + ca * u - sa * v, bx.y + sa * u + ca * v)
                for u, v in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
            ]
            for k in range(4):
                (x0, y0), (x1, y1) = pts[k], pts[(k + 1) % 4]
                box_a.append((x0, y0))
                box_e.append((x1 - x0, y1 - y0))
                box_h.append(bx.height)
        self._rs_a = np.vstack([self._seg_a, np.array(box_a).reshape(-1, 2)])
        self._rs_e = np.vstack([self._seg_e, np.array(box_e).reshape(-1, 2)])
        self._rs_h = np.concatenate([self._seg_h, np.array(box_h, dtype=np.float64)])
        # The world does not change; read-only shapes are also what the compiled ray cast
        # is compiled for before the first scan (warm_up), so no scan compiles another.
        for arr in (self._rs_a, self._rs_e, self._rs_h, self._cyl_c, self._cyl_r2, self._cyl_h):
            arr.flags.writeable = False
        tops = np.concatenate([self._cyl_h, self._box_h])
        self._top_min = float(tops.min()) if tops.size else math.inf
        self._sdf: FloatArray | None = None
        self._occ: NDArray[np.bool_] | None = None
        self._grid_tf: tuple[float, float, float, float, float] | None = None
        if grid is not None:
            self._prepare_grid(grid)
        self.bounds = bounds if bounds is not None else self._default_bounds()
        # plain-float copies for the one-point clearance (called several times per tick)
        self._seg_list = [
            (ax, ay, ex, ey, ex * ex + ey * ey)
            for (ax, ay), (ex, ey) in zip(self._seg_a.tolist(), self._seg_e.tolist(), strict=True)
        ]
        self._cyl_list = [
            (cx, cy, r)
            for (cx, cy), r in zip(self._cyl_c.tolist(), self._cyl_r.tolist(), strict=True)
        ]
        self._box_list = [
            (cx, cy, ca, sa, hx, hy)
            for (cx, cy), ca, sa, (hx, hy) in zip(
                self._box_c.tolist(),
                self._box_cos.tolist(),
                self._box_sin.tolist(),
                self._box_half.tolist(),
                strict=True,
            )
        ]
        # the world is static: the clearances of the last few points looked up, for the
        # points asked twice a tick (the user's walk, then the collision check)
        self._recent: dict[tuple[float, float], float] = {}

    @classmethod
    def from_occupancy(
        cls, grid: GridMap, bounds: tuple[float, float, float, float] | None = None
    ) -> World:
        """A world made only of an occupancy grid (e.g. a ROS map_server map)."""
        return cls(grid=grid, bounds=bounds)

    # ------------------------------------------------------------------ set-up
    def _prepare_grid(self, grid: GridMap) -> None:
        data = np.asarray(grid.data)
        if data.ndim != 2 or data.size == 0:
            raise InvalidInputError(f"grid data must be a non-empty 2-D array, got {data.shape}")
        res = float(grid.resolution)
        if not (math.isfinite(res) and res > 0):
            raise InvalidInputError(f"grid resolution must be positive, got {res}")
        occ = data != 0
        # Signed distance from each cell centre to the nearest occupied (free → +) or free
        # (occupied → −) cell boundary, m; half a cell moves centre distances to boundaries.
        outside = ndimage.distance_transform_edt(~occ) * res - 0.5 * res
        inside = ndimage.distance_transform_edt(occ) * res - 0.5 * res
        sdf = np.where(occ, -inside, outside).astype(np.float64)
        self._sdf = sdf
        self._occ = occ
        ox, oy, oyaw = (float(v) for v in grid.origin)
        self._grid_tf = (ox, oy, math.cos(oyaw), math.sin(oyaw), res)

    def _default_bounds(self) -> tuple[float, float, float, float]:
        xs: list[float] = []
        ys: list[float] = []
        for s in self.walls:
            xs += [s.x0, s.x1]
            ys += [s.y0, s.y1]
        for c in self.cylinders:
            xs += [c.x - c.radius, c.x + c.radius]
            ys += [c.y - c.radius, c.y + c.radius]
        for b in self.boxes:
            r = math.hypot(b.size_x, b.size_y) / 2
            xs += [b.x - r, b.x + r]
            ys += [b.y - r, b.y + r]
        if self._sdf is not None and self._grid_tf is not None:
            ox, oy, ca, sa, res = self._grid_tf
            rows, cols = self._sdf.shape
            for u, v in ((0, 0), (cols * res, 0), (0, rows * res), (cols * res, rows * res)):
                xs.append(ox + ca * u - sa * v)
                ys.append(oy + sa * u + ca * v)
        if not xs:
            return (0.0, 0.0, 0.0, 0.0)
        return (min(xs), min(ys), max(xs), max(ys))

    # ------------------------------------------------------------------ queries
    def ray_cast(
        self,
        origins: FloatArray,
        angles: FloatArray,
        max_range: float | FloatArray,
        *,
        origin_height: float | None = None,
        slopes: FloatArray | None = None,
    ) -> FloatArray:
        """Planar distance along each ray to the first surface hit, m (``inf`` for none).

        A ray starting inside a solid reports the distance to the solid's boundary.

        Args:
            origins: (N, 2) ray origins, or (2,) for one origin shared by all rays (the
                fast path of a laser scan), world frame, m.
            angles: (N,) ray headings, rad, CCW from world x.
            max_range: planar range limit (scalar or (N,)), m; farther hits → ``inf``.
            origin_height: z of the ray origins above the floor, m. ``None`` = a flat 2-D
                cast where every shape is hit whatever its height and the floor is ignored.
            slopes: (N,) dz/ds of each ray (tan of its elevation); needs ``origin_height``.

        Returns:
            (N,) planar distances s ≥ 0 (the slant range is ``s·sqrt(1 + slope²)``).
        """
        ang = np.asarray(angles, dtype=np.float64).reshape(-1)
        n = ang.size
        org_in = np.asarray(origins, dtype=np.float64)
        # One shared origin keeps every origin-only term at shape (M,) instead of (N, M).
        org = org_in.reshape(1, 2) if org_in.shape == (2,) else org_in.reshape(n, 2)
        if not (all_finite(org) and all_finite(ang)):
            raise InvalidInputError("ray origins and angles must be finite")
        three_d = origin_height is not None
        z0 = float(origin_height) if origin_height is not None else 0.0
        slope1 = np.zeros(n) if slopes is None else np.asarray(slopes, dtype=np.float64).reshape(n)
        best = np.empty(n)
        ox, oy = org[:, 0].copy(), org[:, 1].copy()
        cast_shapes(
            ox,
            oy,
            ang,
            three_d,
            z0,
            slope1,
            self._rs_a,
            self._rs_e,
            self._rs_h,
            self._cyl_c,
            self._cyl_r2,
            self._cyl_h,
            best,
        )
        if three_d and self._top_min < z0:
            slope = slope1.reshape(1, n)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                tops = self._top_hits(
                    ox[None, :], oy[None, :], np.cos(ang)[None, :], np.sin(ang)[None, :], z0, slope
                )
            best = np.minimum(best, tops)

        if self._sdf is not None:
            best = np.minimum(best, self._sphere_trace(org, ang, float(np.max(max_range))))

        if three_d:
            s1 = slope1
            falling = s1 < 0
            floor = np.full(n, np.inf)
            floor[falling] = z0 / -s1[falling]
            best = np.minimum(best, floor)
        return np.where(best <= max_range, best, np.inf)

    def _top_hits(
        self,
        ox: FloatArray,
        oy: FloatArray,
        dx: FloatArray,
        dy: FloatArray,
        z0: float,
        slope: FloatArray,
    ) -> FloatArray:
        """Descending rays landing on the top faces of cylinders and boxes, (N,)."""
        n = dx.shape[1]
        best = np.full(n, np.inf)
        if self._cyl_c.shape[0]:
            t = (self._cyl_h[:, None] - z0) / slope
            px = ox + t * dx - self._cyl_c[:, 0:1]
            py = oy + t * dy - self._cyl_c[:, 1:2]
            ok = (slope < 0) & (t >= 0) & (px * px + py * py <= self._cyl_r2[:, None])
            best = np.minimum(best, np.where(ok, t, np.inf).min(axis=0))
        if self._box_c.shape[0]:
            t = (self._box_h[:, None] - z0) / slope
            rx = ox + t * dx - self._box_c[:, 0:1]
            ry = oy + t * dy - self._box_c[:, 1:2]
            ca = self._box_cos[:, None]
            sa = self._box_sin[:, None]
            ok = (slope < 0) & (t >= 0)
            ok &= np.abs(ca * rx + sa * ry) <= self._box_half[:, 0:1]
            ok &= np.abs(-sa * rx + ca * ry) <= self._box_half[:, 1:2]
            best = np.minimum(best, np.where(ok, t, np.inf).min(axis=0))
        return best

    def _sphere_trace(self, org: FloatArray, ang: FloatArray, max_range: float) -> FloatArray:
        limit = float(max_range) if math.isfinite(float(max_range)) else 1e3
        dx = np.cos(ang)
        dy = np.sin(ang)
        t = np.zeros(ang.size)
        res = self._grid_tf[4] if self._grid_tf is not None else 1.0
        done = np.zeros(ang.size, dtype=bool)
        hit = np.zeros(ang.size, dtype=bool)
        for _ in range(_SPHERE_TRACE_STEPS):
            px = org[:, 0] + t * dx
            py = org[:, 1] + t * dy
            d = self._grid_clearance(np.stack([px, py], axis=1), outside=np.inf)
            newly = ~done & (d <= 0.0)
            hit |= newly
            done |= newly | (t > limit) | ~np.isfinite(d)
            if np.all(done):
                break
            t = np.where(done, t, t + np.maximum(d, 0.25 * res))
        return np.where(hit, t, np.inf)

    def _grid_clearance(self, points: FloatArray, outside: float) -> FloatArray:
        """Signed clearance to the grid's obstacles, m; ``outside`` beyond the grid."""
        if self._sdf is None or self._grid_tf is None:
            return np.full(points.shape[0], np.inf)
        ox, oy, ca, sa, res = self._grid_tf
        rx = points[:, 0] - ox
        ry = points[:, 1] - oy
        col = np.floor((ca * rx + sa * ry) / res).astype(np.int64)
        row = np.floor((-sa * rx + ca * ry) / res).astype(np.int64)
        rows, cols = self._sdf.shape
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        vals = self._sdf[np.clip(row, 0, rows - 1), np.clip(col, 0, cols - 1)]
        return np.where(inside, vals, outside)

    def clearance(self, points: FloatArray) -> FloatArray:
        """Distance from each point to the nearest obstacle surface, m (negative inside).

        Args:
            points: (N, 2) or (2,) world positions, m.

        Returns:
            (N,) signed distances; walls are thin (never negative); ``inf`` in an empty
            world. Grid clearance is the lookup of the point's cell (off by up to
            ``resolution/√2``); :meth:`clearance_at` is exact near a grid's obstacles.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if pts.shape[0] == 1 and self._sdf is None:
            return np.array((self._clearance_one(*pts[0].tolist()),))
        return self._clearance_many(pts)

    def _clearance_point(self, x: float, y: float) -> float:
        """:meth:`clearance` of the one point ``(x, y)``, m (floats where it can)."""
        if self._sdf is None:
            return self._clearance_one(x, y)
        return float(self._clearance_many(np.array(((x, y),)))[0])

    def _clearance_many(self, pts: FloatArray) -> FloatArray:
        """:meth:`clearance` of (N, 2) points by arrays."""
        best = self._shape_clearance(pts)
        if self._sdf is not None:
            best = np.minimum(best, self._grid_clearance(pts, outside=np.inf))
        return best

    def _shape_clearance(self, pts: FloatArray) -> FloatArray:
        """:meth:`clearance` of (N, 2) points to the walls, cylinders and boxes only."""
        if not all_finite(pts):
            raise InvalidInputError("clearance points must be finite")
        px = pts[:, 0:1]
        py = pts[:, 1:2]
        best = np.full(pts.shape[0], np.inf)
        if self._seg_a.shape[0]:
            ex = self._seg_e[:, 0]
            ey = self._seg_e[:, 1]
            wx = px - self._seg_a[:, 0]
            wy = py - self._seg_a[:, 1]
            u = np.clip((wx * ex + wy * ey) / (ex * ex + ey * ey), 0.0, 1.0)
            best = np.minimum(best, np.hypot(wx - u * ex, wy - u * ey).min(axis=1))
        if self._cyl_c.shape[0]:
            d = np.hypot(px - self._cyl_c[:, 0], py - self._cyl_c[:, 1]) - self._cyl_r
            best = np.minimum(best, d.min(axis=1))
        if self._box_c.shape[0]:
            rx = px - self._box_c[:, 0]
            ry = py - self._box_c[:, 1]
            qx = np.abs(self._box_cos * rx + self._box_sin * ry) - self._box_half[:, 0]
            qy = np.abs(-self._box_sin * rx + self._box_cos * ry) - self._box_half[:, 1]
            out = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
            d = out + np.minimum(np.maximum(qx, qy), 0.0)
            best = np.minimum(best, d.min(axis=1))
        return best

    def clearance_at(self, x: float, y: float) -> float:
        """:meth:`clearance` of one point (m), without building arrays where it can.

        Near a grid's obstacles the grid part is exact: the distance from the point
        itself (not its cell's centre) to the nearest occupied cell's square (see
        :meth:`_grid_clearance_exact`); the collision checks score a robot by it.
        """
        if self._sdf is None:
            return self._clearance_one(x, y)
        return min(self._clearance_one(x, y), self._grid_clearance_exact(x, y))

    def _grid_clearance_exact(self, x: float, y: float) -> float:
        """Distance from ``(x, y)`` to the nearest occupied cell (a square), m.

        The cell lookup of :meth:`_grid_clearance` scores the cell's centre (off by up to
        ``resolution/√2`` from the point). The point's exact distance is at most that
        value plus ``resolution/√2``, so every square that can be nearer lies within
        ``⌈value/resolution + 1.75⌉`` cells; those are searched when that is at most
        ``_EXACT_SEARCH_CELLS`` (farther from obstacles the lookup stands). Inside an
        occupied cell, and outside the grid, the lookup's value is returned.
        """
        assert self._sdf is not None
        assert self._occ is not None
        assert self._grid_tf is not None
        ox, oy, ca, sa, res = self._grid_tf
        rx, ry = x - ox, y - oy
        u = ca * rx + sa * ry
        v = -sa * rx + ca * ry
        col, row = math.floor(u / res), math.floor(v / res)
        rows, cols = self._sdf.shape
        if not (0 <= row < rows and 0 <= col < cols):
            return math.inf
        approx = float(self._sdf[row, col])
        if approx <= 0.0:
            return approx
        k = math.ceil(approx / res + 1.75)
        if k > _EXACT_SEARCH_CELLS:
            return approx
        r0, c0 = max(0, row - k), max(0, col - k)
        rr, cc = np.nonzero(self._occ[r0 : row + k + 1, c0 : col + k + 1])
        if rr.size == 0:
            return approx
        qx = np.maximum(np.abs(u - (cc + c0 + 0.5) * res) - 0.5 * res, 0.0)
        qy = np.maximum(np.abs(v - (rr + r0 + 0.5) * res) - 0.5 * res, 0.0)
        return float(np.hypot(qx, qy).min())

    def _clearance_one(self, px: float, py: float) -> float:
        """:meth:`clearance` of one point to the walls, cylinders and boxes, in floats
        (math.hypot, where the arrays take numpy's: the two differ by an ulp at most)."""
        if not (math.isfinite(px) and math.isfinite(py)):
            raise InvalidInputError("clearance points must be finite")
        key = (px, py)
        best = self._recent.get(key)
        if best is not None:
            return best
        best = math.inf
        for ax, ay, ex, ey, ee in self._seg_list:
            wx = px - ax
            wy = py - ay
            u = min(max((wx * ex + wy * ey) / ee, 0.0), 1.0)
            d = math.hypot(wx - u * ex, wy - u * ey)
            if d < best:
                best = d
        for cx, cy, r in self._cyl_list:
            d = math.hypot(px - cx, py - cy) - r
            if d < best:
                best = d
        for cx, cy, ca, sa, hx, hy in self._box_list:
            rx = px - cx
            ry = py - cy
            qx = abs(ca * rx + sa * ry) - hx
            qy = abs(-sa * rx + ca * ry) - hy
            d = math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0)
            if d < best:
                best = d
        if len(self._recent) >= _RECENT_POINTS:
            self._recent.clear()
        self._recent[key] = best
        return best

    def collides(self, point: FloatArray | tuple[float, float], radius: float) -> bool:
        """True when a disc of ``radius`` (m) at ``point`` (world, m) touches an obstacle."""
        return bool(self.clearance(np.asarray(point, dtype=np.float64))[0] < radius)
