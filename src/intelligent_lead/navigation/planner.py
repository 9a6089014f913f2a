"""A* path planning on an inflated occupancy grid (8-connected) with path simplification.

The grid is inflated by the robot radius (:func:`~intelligent_lead.navigation.occupancy.inflate`)
so the robot is a point. Diagonal moves must not cut an obstacle corner. The cell path is
simplified to the cells where a straight line of sight on the inflated grid ends, and the
exact start and goal replace the first and last cell centres.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError, NoPathError
from intelligent_lead.navigation.occupancy import OccupancyGrid, inflate

__all__ = ["astar_cells", "line_of_sight", "plan_path", "simplify_cells"]

_SQRT2 = math.sqrt(2.0)
_MOVES = (
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, _SQRT2),
    (1, -1, _SQRT2),
    (-1, 1, _SQRT2),
    (-1, -1, _SQRT2),
)


def astar_cells(
    blocked: NDArray[np.bool_],
    start: tuple[int, int],
    goal: tuple[int, int],
    cost: NDArray[np.float64] | None = None,
) -> list[tuple[int, int]]:
    """Cheapest 8-connected (row, col) path, octile heuristic; raises NoPathError.

    A step into cell ``n`` costs its length (1 or √2 cells) times ``1 + cost[n]``;
    ``cost`` (≥ 0, the grid's shape) defaults to 0: the shortest path. The heuristic
    never overestimates, so the path is optimal for the cost.
    """
    rows, cols = blocked.shape
    if cost is not None and (cost.shape != blocked.shape or bool(np.any(cost < 0))):
        raise InvalidInputError("cost must be ≥ 0 with the grid's shape")
    extra = cost.tolist() if cost is not None else None
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols):
            raise InvalidInputError(f"{name} cell {(r, c)} is outside the grid")
        if blocked[r, c]:
            raise NoPathError(f"{name} cell {(r, c)} is inside an (inflated) obstacle")

    def h(r: int, c: int) -> float:
        dr, dc = abs(r - goal[0]), abs(c - goal[1])
        return (dr + dc) + (_SQRT2 - 2.0) * min(dr, dc)

    g = {start: 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    heap = [(h(*start), 0.0, start)]
    closed: set[tuple[int, int]] = set()
    while heap:
        _, g_cost, node = heapq.heappop(heap)
        if node in closed:
            continue
        if node == goal:
            path = [node]
            while path[-1] in parent:
                path.append(parent[path[-1]])
            return path[::-1]
        closed.add(node)
        r, c = node
        for dr, dc, step in _MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or blocked[nr, nc]:
                continue
            if dr and dc and (blocked[r + dr, c] or blocked[r, c + dc]):
                continue  # no corner cutting
            new = g_cost + step * (1.0 + extra[nr][nc]) if extra is not None else g_cost + step
            if new < g.get((nr, nc), math.inf):
                g[(nr, nc)] = new
                parent[(nr, nc)] = node
                heapq.heappush(heap, (new + h(nr, nc), new, (nr, nc)))
    raise NoPathError(f"no path from cell {start} to cell {goal}")


def line_of_sight(blocked: NDArray[np.bool_], a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True when the straight segment between two cell centres crosses no blocked cell
    (sampled at a quarter cell)."""
    steps = max(1, math.ceil(4 * max(abs(b[0] - a[0]), abs(b[1] - a[1]))))
    s = np.linspace(0.0, 1.0, steps + 1)
    r = np.rint(a[0] + s * (b[0] - a[0])).astype(np.int64)
    c = np.rint(a[1] + s * (b[1] - a[1])).astype(np.int64)
    return not bool(blocked[r, c].any())


def simplify_cells(
    blocked: NDArray[np.bool_], cells: list[tuple[int, int]]
) -> list[tuple[int, int]]:
    """The cells of ``cells`` where a straight line of sight on ``blocked`` ends (first and
    last kept): each kept cell sees the next one."""
    keep = [cells[0]]
    i = 0
    while i < len(cells) - 1:
        j = len(cells) - 1
        while j > i + 1 and not line_of_sight(blocked, cells[i], cells[j]):
            j -= 1
        keep.append(cells[j])
        i = j
    return keep


def plan_path(
    grid: OccupancyGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    robot_radius: float,
) -> list[tuple[float, float]]:
    """Waypoints (world x, y in m) from ``start`` to ``goal`` avoiding obstacles grown by
    ``robot_radius`` (m). The first point is ``start``, the last ``goal``.

    Raises:
        InvalidInputError: start or goal outside the grid.
        NoPathError: start/goal inside an inflated obstacle, or no path exists.
    """
    blocked = inflate(grid, robot_radius).occupied
    s = tuple(int(v) for v in grid.world_to_cell(np.asarray(start, dtype=np.float64)))
    g = tuple(int(v) for v in grid.world_to_cell(np.asarray(goal, dtype=np.float64)))
    cells = astar_cells(blocked, (s[0], s[1]), (g[0], g[1]))
    keep = simplify_cells(blocked, cells)
    centres = grid.cell_to_world(np.asarray(keep[1:-1], dtype=np.float64).reshape(-1, 2))
    out = [(float(start[0]), float(start[1]))]
    out.extend((float(x), float(y)) for x, y in centres)
    if len(keep) > 1 or out[0] != (float(goal[0]), float(goal[1])):
        out.append((float(goal[0]), float(goal[1])))
    return out
