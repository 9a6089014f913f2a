"""Global planning with fallbacks on a known map, and the progress watch that replans.

What a navigation run needs around plain A* (:mod:`~intelligent_lead.navigation.planner`):

* **Margin ladder.** The map's free cells are kept where the robot disc, grown by each of
  ``margins`` in turn (widest first), clears every obstacle cell's square
  (:func:`~intelligent_lead.navigation.occupancy.inflate_footprint`); the first that gives
  a path wins. Wide margins keep the waypoints clear of VFH+'s enlarged obstacles where
  the map allows; the narrowest (margin 0) still passes a gap the robot fits through and
  refuses one it does not: every cell of the path holds the footprint clear of the
  obstacles.
* **Clearance cost.** On the winning inflation, A* adds a cost to cells nearer than
  ``preferred_clearance`` to an obstacle (:func:`clearance_cost`), so in a field of
  obstacles the path runs down the middle of the gaps instead of grazing the inflation's
  edge. Each step costs ``length × (1 + cost)`` with ``cost ≥ 0``, so the octile
  heuristic stays admissible.
* **Endpoint substitution.** A start or goal inside the inflated obstacles is replaced,
  for planning only, by the nearest cell free in the inflated map within ``within`` m
  that is in straight line of sight of it on the bare map (a goal behind a wall is
  never replaced by a point on the near side).
* **Progress watch.** :class:`ProgressWatch` reports when the distance still to go along
  the plan has not shrunk by ``progress`` m for ``stall_time`` s: the caller then runs a
  recovery (see :mod:`~intelligent_lead.navigation.recovery`) and replans from the pose.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from intelligent_lead.errors import ConfigurationError, NoPathError
from intelligent_lead.navigation.occupancy import OccupancyGrid, inflate_footprint
from intelligent_lead.navigation.planner import astar_cells, line_of_sight, simplify_cells

__all__ = [
    "PlannedPath",
    "ProgressWatch",
    "clearance_cost",
    "geodesic_distance",
    "nearest_free",
    "plan_with_fallbacks",
    "remaining_distance",
]

Point = tuple[float, float]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PlannedPath:
    """A plan from the robot to the goal.

    Attributes:
        waypoints: line-of-sight simplified points after the start, ending at the goal
            (world, m).
        dense: every cell centre of the A* path, from the (substituted) start to the goal
            (world, m; the exact goal last): the polyline a path follower tracks.
        margin: clearance beyond the robot radius the map was inflated by, m.
    """

    waypoints: tuple[Point, ...]
    dense: tuple[Point, ...]
    margin: float

    @property
    def length(self) -> float:
        """Length of the dense polyline, m."""
        return sum(math.dist(a, b) for a, b in itertools.pairwise(self.dense))


def nearest_free(
    grid: OccupancyGrid, blocked: NDArray[np.bool_], point: Point, within: float
) -> Point:
    """The centre of the cell free in ``blocked`` (the inflated map) nearest to ``point``,
    within ``within`` m and in straight line of sight of it on the bare map; ``point``
    itself when its cell is free.

    Raises:
        NoPathError: no such cell.
    """
    rc = grid.world_to_cell(np.array(point))
    if not bool(grid.contains(rc)):
        raise NoPathError(f"{point} is outside the map")
    r0, c0 = int(rc[0]), int(rc[1])
    if not blocked[r0, c0]:
        return point
    n = math.ceil(within / grid.resolution)
    rows = np.arange(max(0, r0 - n), min(blocked.shape[0], r0 + n + 1))
    cols = np.arange(max(0, c0 - n), min(blocked.shape[1], c0 + n + 1))
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    centres = grid.cell_to_world(np.stack([rr, cc], axis=-1))
    d = np.hypot(centres[..., 0] - point[0], centres[..., 1] - point[1])
    d = np.where(blocked[rr, cc] | (d > within), np.inf, d)
    occupied = grid.occupied
    for flat in np.argsort(d, axis=None):
        i, j = np.unravel_index(int(flat), d.shape)
        if not math.isfinite(float(d[i, j])):
            break
        if line_of_sight(occupied, (r0, c0), (int(rr[i, j]), int(cc[i, j]))):
            return (float(centres[i, j, 0]), float(centres[i, j, 1]))
    raise NoPathError(f"no reachable point within {within} m of {point} for the robot")


def clearance_cost(
    grid: OccupancyGrid, robot_radius: float, preferred_clearance: float, weight: float
) -> FloatArray:
    """Per-cell cost ``weight × max(0, 1 − (d − r)/c)`` with ``d`` the distance from the
    cell centre to the nearest obstacle cell centre, ``r`` the robot radius and ``c`` the
    preferred clearance (m): 0 from ``c`` beyond the radius on, ``weight`` at contact.
    """
    if not (math.isfinite(preferred_clearance) and preferred_clearance > 0):
        raise ConfigurationError(f"preferred clearance must be positive, got {preferred_clearance}")
    if not (math.isfinite(weight) and weight >= 0):
        raise ConfigurationError(f"clearance weight must be ≥ 0, got {weight}")
    occ = grid.occupied
    if not occ.any():
        return np.zeros(occ.shape, dtype=np.float64)
    d = ndimage.distance_transform_edt(~occ) * grid.resolution
    excess = np.clip(1.0 - (d - robot_radius) / preferred_clearance, 0.0, 1.0)
    out: FloatArray = np.asarray(weight * excess, dtype=np.float64)
    return out


def plan_with_fallbacks(
    grid: OccupancyGrid,
    start: Point,
    goal: Point,
    robot_radius: float,
    margins: Sequence[float],
    *,
    start_within: float,
    goal_within: float,
    preferred_clearance: float = 0.3,
    clearance_weight: float = 2.0,
) -> PlannedPath:
    """A path keeping the widest of ``margins`` beyond ``robot_radius`` that gives one (see
    the module docstring).

    Args:
        grid: the known map (world frame).
        start, goal: world (x, y), m.
        robot_radius: footprint radius, m.
        margins: clearances beyond the radius to try in turn, m (widest first).
        start_within, goal_within: how far a blocked start / goal may be moved, m.
        preferred_clearance, clearance_weight: the clearance cost (see
            :func:`clearance_cost`; weight 0 = shortest path).

    Raises:
        NoPathError: no margin gives a path.
    """
    if not margins:
        raise ConfigurationError("need at least one planning margin")
    error: NoPathError | None = None
    cost = (
        clearance_cost(grid, robot_radius, preferred_clearance, clearance_weight)
        if clearance_weight > 0
        else None
    )
    for margin in margins:
        blocked = inflate_footprint(grid, robot_radius + margin).occupied
        try:
            s = nearest_free(grid, blocked, start, start_within)
            g = nearest_free(grid, blocked, goal, goal_within)
            rs = tuple(int(v) for v in grid.world_to_cell(np.asarray(s)))
            rg = tuple(int(v) for v in grid.world_to_cell(np.asarray(g)))
            # a failed A* explores the whole free space: check connectivity first
            labels, _ = ndimage.label(~blocked, structure=np.ones((3, 3)))
            if labels[rs[0], rs[1]] == 0 or labels[rs[0], rs[1]] != labels[rg[0], rg[1]]:
                raise NoPathError(f"no path from {s} to {g} with margin {margin} m")
            cells = astar_cells(blocked, (rs[0], rs[1]), (rg[0], rg[1]), cost=cost)
        except NoPathError as exc:
            error = exc
            continue
        keep = simplify_cells(blocked, cells)
        centres = grid.cell_to_world(np.asarray(cells, dtype=np.float64).reshape(-1, 2))
        dense = [(float(start[0]), float(start[1]))]
        dense.extend((float(x), float(y)) for x, y in centres[1:-1])
        dense.append((float(g[0]), float(g[1])))
        mids = grid.cell_to_world(np.asarray(keep[1:-1], dtype=np.float64).reshape(-1, 2))
        waypoints = [(float(x), float(y)) for x, y in mids]
        waypoints.append((float(g[0]), float(g[1])))
        return PlannedPath(tuple(waypoints), tuple(dense), float(margin))
    assert error is not None
    raise error


def geodesic_distance(
    blocked: NDArray[np.bool_], goal: tuple[int, int], resolution: float
) -> FloatArray:
    """Shortest 8-connected distance (m) from every free cell of ``blocked`` to the cell
    ``goal``, ``inf`` where unreachable or blocked (Dijkstra; the plan-independent
    "distance to go" of a run's progress)."""
    rows, cols = blocked.shape
    free = ~blocked
    index = np.arange(rows * cols).reshape(rows, cols)
    src: list[NDArray[np.int64]] = []
    dst: list[NDArray[np.int64]] = []
    weight: list[FloatArray] = []
    # each neighbour pair once: (here, there) slices for right, down and both diagonals
    pairs = (
        ((slice(None), slice(None, -1)), (slice(None), slice(1, None)), 1.0),
        ((slice(None, -1), slice(None)), (slice(1, None), slice(None)), 1.0),
        ((slice(None, -1), slice(None, -1)), (slice(1, None), slice(1, None)), math.sqrt(2)),
        ((slice(None, -1), slice(1, None)), (slice(1, None), slice(None, -1)), math.sqrt(2)),
    )
    for here, there, w in pairs:
        ok = free[here] & free[there]
        src.append(index[here][ok])
        dst.append(index[there][ok])
        weight.append(np.full(int(ok.sum()), w * resolution))
    graph = sparse.coo_matrix(
        (np.concatenate(weight), (np.concatenate(src), np.concatenate(dst))),
        shape=(rows * cols, rows * cols),
    ).tocsr()
    r, c = goal
    if not (0 <= r < rows and 0 <= c < cols) or blocked[r, c]:
        return np.full((rows, cols), np.inf)
    dist = csgraph.dijkstra(graph, directed=False, indices=int(index[r, c]))
    out: FloatArray = np.asarray(dist, dtype=np.float64).reshape(rows, cols)
    return out


def remaining_distance(position: Point, points: Sequence[Point]) -> float:
    """Distance from ``position`` through ``points`` in order, m (0 for no points)."""
    if not points:
        return 0.0
    total = math.dist(position, points[0])
    return total + sum(math.dist(a, b) for a, b in itertools.pairwise(points))


class ProgressWatch:
    """Reports a stall: the distance to go has not shrunk by ``progress`` m for
    ``stall_time`` s.

    Args:
        stall_time: s.
        progress: m.
    """

    def __init__(self, stall_time: float, progress: float) -> None:
        if not (math.isfinite(stall_time) and stall_time > 0):
            raise ConfigurationError(f"stall_time must be positive, got {stall_time}")
        if not (math.isfinite(progress) and progress > 0):
            raise ConfigurationError(f"progress must be positive, got {progress}")
        self.stall_time = stall_time
        self.progress = progress
        self._best = math.inf
        self._best_t: float | None = None

    def reset(self, t: float) -> None:
        """Start a new watch at ``t`` (after a replan: the distance to go changed)."""
        self._best = math.inf
        self._best_t = t

    def update(self, t: float, remaining: float) -> bool:
        """Fold in the distance to go at ``t``; True when stalled for ``stall_time``."""
        if self._best_t is None:
            self._best_t = t
        if remaining < self._best - self.progress:
            self._best, self._best_t = remaining, t
            return False
        return t - self._best_t >= self.stall_time
