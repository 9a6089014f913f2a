"""A* path planning on an inflated occupancy grid (8-connected) with path simplification.

The grid is inflated by the robot radius (:func:`~intelligent_lead.navigation.occupancy.inflate`)
so the robot is a point. Diagonal moves must not cut an obstacle corner. The cell path is
simplified to the cells where a straight line of sight on the inflated grid ends, and the
exact start and goal replace the first and last cell centres.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError, NoPathError
from intelligent_lead.navigation._astar_kernel import astar
from intelligent_lead.navigation.occupancy import OccupancyGrid, inflate

__all__ = ["astar_cells", "line_of_sight", "plan_path", "simplify_cells"]


def astar_cells(
    blocked: NDArray[np.bool_],
    start: tuple[int, int],
    goal: tuple[int, int],
    cost: NDArray[np.float64] | None = None,
) -> list[tuple[int, int]]:
    """Cheapest 8-connected (row, col) path, octile heuristic; raises NoPathError.

    A step into cell ``n`` costs its length (1 or √2 cells) times ``1 + cost[n]``;
    ``cost`` (≥ 0, the grid's shape) defaults to 0: the shortest path. The heuristic
    never overestimates, so the path is optimal for the cost. Ties between equally cheap
    paths go the same way on every run (the search is :mod:`._astar_kernel`'s).
    """
    occupied = np.array(blocked, dtype=np.bool_, order="C")  # own copy: one compiled layout
    rows, cols = occupied.shape
    if cost is None:
        extra = np.zeros((rows, cols))
    else:
        extra = np.array(cost, dtype=np.float64, order="C")
        if extra.shape != occupied.shape or not bool((extra >= 0).all()):
            raise InvalidInputError("cost must be ≥ 0 with the grid's shape")
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols):
            raise InvalidInputError(f"{name} cell {(r, c)} is outside the grid")
        if occupied[r, c]:
            raise NoPathError(f"{name} cell {(r, c)} is inside an (inflated) obstacle")
    path = astar(occupied, int(start[0]), int(start[1]), int(goal[0]), int(goal[1]), extra)
    if not path.shape[0]:
        raise NoPathError(f"no path from cell {start} to cell {goal}")
    return [(r, c) for r, c in path.tolist()]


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
