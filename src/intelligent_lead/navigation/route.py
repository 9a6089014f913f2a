"""Routes through the via points on a known map: VFH+ is local and needs a global guide.

The thesis drives VFH+ straight at each via point. VFH+ alone can be trapped, and with a
user walking 0.8 m behind a large in-place turn loses the user from the skeleton camera's
57° view (the thesis's own remark on sharp turns). When the room's map is known the legs
between consecutive via points are planned on the inflated grid (A*, line-of-sight
simplified: :func:`intelligent_lead.navigation.planner.plan_path`); the robot passes the
planned corners within a loose radius and reaches each via point within the tight one.
VFH+ still makes every steering decision against the live laser scan.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt

from intelligent_lead.errors import InvalidInputError, NoPathError
from intelligent_lead.messages import Pose2D
from intelligent_lead.navigation.occupancy import CellState, OccupancyGrid
from intelligent_lead.navigation.planner import astar_cells, line_of_sight

__all__ = ["RoutePoint", "RouteTracker", "plan_leg", "plan_route", "rasterize"]


@dataclass(frozen=True, slots=True)
class RoutePoint:
    """One point to pass: world (x, y) m, reach radius m, and its via-point index or None."""

    x: float
    y: float
    radius: float
    via: int | None


def rasterize(
    clearance: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    bounds: tuple[float, float, float, float],
    resolution: float = 0.05,
) -> OccupancyGrid:
    """An occupancy grid of a world given its signed clearance function (m).

    Args:
        clearance: distance from (N, 2) world points to the nearest obstacle, negative inside.
        bounds: (x_min, y_min, x_max, y_max) of the area, m.
        resolution: cell size, m.
    """
    x0, y0, x1, y1 = bounds
    nx = max(1, math.ceil((x1 - x0) / resolution))
    ny = max(1, math.ceil((y1 - y0) / resolution))
    xs = x0 + (np.arange(nx) + 0.5) * resolution
    ys = y0 + (np.arange(ny) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    # A wall is a segment of no thickness: a cell is occupied when any part of it may
    # touch an obstacle (clearance of its centre below half its diagonal).
    free = clearance(np.column_stack([gx.ravel(), gy.ravel()])).reshape(ny, nx) > (
        resolution * math.sqrt(0.5)
    )
    data = np.where(free, CellState.FREE, CellState.OCCUPIED).astype(np.uint8)
    return OccupancyGrid(data=data, resolution=resolution, origin=(x0, y0, 0.0))


def plan_leg(
    grid: OccupancyGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    inflation: float,
    body_radius: float,
) -> list[tuple[float, float]]:
    """Corners of a shortest path from ``start`` to ``goal`` (both excluded), world m.

    Cells nearer than ``inflation`` to an obstacle are avoided, except close to the leg's
    ends (a via point 0.5 m from a wall must stay reachable); nearer than ``body_radius``
    is never allowed.

    Raises:
        NoPathError: no such path.
    """
    distance = distance_transform_edt(~grid.occupied) * grid.resolution
    centres = grid.cell_to_world(np.argwhere(np.ones(grid.shape, dtype=bool)).astype(np.float64))
    centres = centres.reshape(grid.shape[0], grid.shape[1], 2)
    relief = np.zeros(grid.shape, dtype=bool)
    for end in (start, goal):
        relief |= np.hypot(centres[..., 0] - end[0], centres[..., 1] - end[1]) < inflation
    blocked = (distance < body_radius) | ((distance < inflation) & ~relief)
    s = tuple(int(v) for v in grid.world_to_cell(np.asarray(start, dtype=np.float64)))
    g = tuple(int(v) for v in grid.world_to_cell(np.asarray(goal, dtype=np.float64)))
    cells = astar_cells(blocked, (s[0], s[1]), (g[0], g[1]))
    keep: list[tuple[int, int]] = []
    i = 0
    while i < len(cells) - 1:
        j = len(cells) - 1
        while j > i + 1 and not line_of_sight(blocked, cells[i], cells[j]):
            j -= 1
        if j < len(cells) - 1:
            keep.append(cells[j])
        i = j
    if not keep:
        return []
    world = grid.cell_to_world(np.asarray(keep, dtype=np.float64).reshape(-1, 2))
    return [(float(x), float(y)) for x, y in world]


def _length(
    start: tuple[float, float], corners: list[tuple[float, float]], goal: tuple[float, float]
) -> float:
    pts = [start, *corners, goal]
    return sum(math.dist(a, b) for a, b in itertools.pairwise(pts))


def _best_leg(
    grid: OccupancyGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    inflation: float,
    body_radius: float,
    detour: float = 1.3,
) -> list[tuple[float, float]]:
    """The leg with the widest clearance whose length is within ``detour`` × the shortest.

    Wide clearance keeps the corners out of VFH+'s enlarged obstacles; a passage narrower
    than that is still taken when going around would be much longer.
    """
    margins = np.linspace(inflation, body_radius + 0.05, 5)
    legs: list[tuple[float, list[tuple[float, float]]]] = []
    for margin in margins:
        try:
            corners = plan_leg(grid, start, goal, float(margin), body_radius)
        except NoPathError:
            continue
        legs.append((_length(start, corners, goal), corners))
    if not legs:
        raise NoPathError(f"no path from {start} to {goal} for a {body_radius} m robot")
    shortest = min(length for length, _ in legs)
    return next(corners for length, corners in legs if length <= detour * shortest)


def plan_route(
    grid: OccupancyGrid,
    start: tuple[float, float],
    via_points: Sequence[tuple[float, float]],
    inflation: float,
    *,
    body_radius: float = 0.4,
    via_radius: float = 0.15,
    corner_radius: float = 0.35,
    laps: int = 1,
) -> tuple[RoutePoint, ...]:
    """The points to pass from ``start`` through ``via_points`` (``laps`` times).

    Args:
        grid: the known map.
        start: where the robot is, world m.
        via_points: the targets, world m.
        inflation: preferred clearance of the path from obstacles, m.
        body_radius: the robot's radius, m (hard limit).
        via_radius: reach radius of the via points, m.
        corner_radius: reach radius of the planned corners, m.
        laps: passes through the via points.

    Raises:
        NoPathError: a leg has no path.
    """
    if not via_points or laps < 1:
        raise InvalidInputError("a route needs at least one via point and one lap")
    out: list[RoutePoint] = []
    here = (float(start[0]), float(start[1]))
    for _ in range(laps):
        for k, via in enumerate(via_points):
            target = (float(via[0]), float(via[1]))
            leg = _best_leg(grid, here, target, inflation, body_radius)
            out.extend(RoutePoint(x, y, corner_radius, None) for x, y in leg)
            out.append(RoutePoint(target[0], target[1], via_radius, k))
            here = target
    return tuple(out)


class RouteTracker:
    """Follows a planned route; same interface as ``navigation.waypoints.WaypointTracker``.

    ``index`` counts reached *via points*; ``reached`` lists (via index, time) pairs.
    """

    def __init__(self, route: Sequence[RoutePoint]) -> None:
        if not route:
            raise InvalidInputError("empty route")
        self.route = tuple(route)
        self._i = 0
        self._reached: list[tuple[int, float]] = []

    @property
    def index(self) -> int:
        """Via points reached so far (all laps)."""
        return len(self._reached)

    @property
    def finished(self) -> bool:
        """True once the last point was reached."""
        return self._i >= len(self.route)

    @property
    def current(self) -> tuple[float, float] | None:
        """The point to steer to, or None when finished."""
        if self.finished:
            return None
        p = self.route[self._i]
        return (p.x, p.y)

    @property
    def reached(self) -> tuple[tuple[int, float], ...]:
        """(via index, time s) for every reached via point."""
        return tuple(self._reached)

    def update(self, pose: Pose2D) -> tuple[float, float] | None:
        """Advance past every point within its radius of ``pose``; the current target."""
        while not self.finished:
            p = self.route[self._i]
            if math.hypot(p.x - pose.x, p.y - pose.y) > p.radius:
                break
            if p.via is not None:
                self._reached.append((p.via, pose.t))
            self._i += 1
        return self.current
