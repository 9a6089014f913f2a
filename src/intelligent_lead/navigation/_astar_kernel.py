"""Compiled A* search of :func:`~intelligent_lead.navigation.planner.astar_cells`.

A guide-dog route plans fifteen legs on a 140 × 120 grid before the robot moves, and a
navigating robot re-plans on every blocked path; in Python dictionaries, sets and tuples
a leg costs tens of milliseconds. The loops here run the same search on arrays: the same
open list ordered by ``(f, g, row, col)`` (the tuple order of the Python version, whose
nodes are ``(row, col)`` tuples), the same closed-set and "strictly cheaper" rules and the
same floating-point operations, so both return the same path cell for cell
(:func:`_astar_py` is the fallback and the reference). Compiled with numba on first use
(see :mod:`intelligent_lead._jit`).
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._jit import Kernel

__all__ = ["astar"]

_SQRT2 = math.sqrt(2.0)

Cells = NDArray[np.int64]


def _astar(
    blocked: NDArray[np.bool_],
    sr: int,
    sc: int,
    gr: int,
    gc: int,
    extra: NDArray[np.float64],
) -> Cells:
    rows, cols = blocked.shape
    g = np.full((rows, cols), np.inf)
    parent = np.full((rows, cols), -1, dtype=np.int64)  # row * cols + col of the parent
    closed = np.zeros((rows, cols), dtype=np.bool_)
    dr0, dc0 = abs(sr - gr), abs(sc - gc)
    h0 = (dr0 + dc0) + (_SQRT2 - 2.0) * min(dr0, dc0)
    g[sr, sc] = 0.0
    heap = [(h0, 0.0, sr, sc)]
    while len(heap) > 0:
        _, g_cost, r, c = heapq.heappop(heap)
        if closed[r, c]:
            continue
        if r == gr and c == gc:
            n = 1
            k = parent[r, c]
            while k >= 0:
                n += 1
                k = parent[k // cols, k % cols]
            path = np.empty((n, 2), dtype=np.int64)
            i = n - 1
            k = r * cols + c
            while k >= 0:
                path[i, 0] = k // cols
                path[i, 1] = k % cols
                i -= 1
                k = parent[k // cols, k % cols]
            return path
        closed[r, c] = True
        for m in range(8):
            # _MOVES's order: the four neighbours, then the diagonals
            if m < 4:
                dr = 1 if m == 0 else (-1 if m == 1 else 0)
                dc = 1 if m == 2 else (-1 if m == 3 else 0)
                step = 1.0
            else:
                dr = 1 if m < 6 else -1
                dc = 1 if m % 2 == 0 else -1
                step = _SQRT2
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or blocked[nr, nc]:
                continue
            if dr != 0 and dc != 0 and (blocked[r + dr, c] or blocked[r, c + dc]):
                continue  # no corner cutting
            new = g_cost + step * (1.0 + extra[nr, nc])
            if new < g[nr, nc]:
                g[nr, nc] = new
                parent[nr, nc] = r * cols + c
                ddr, ddc = abs(nr - gr), abs(nc - gc)
                hn = (ddr + ddc) + (_SQRT2 - 2.0) * min(ddr, ddc)
                heapq.heappush(heap, (new + hn, new, nr, nc))
    return np.empty((0, 2), dtype=np.int64)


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


def _astar_py(
    blocked: NDArray[np.bool_],
    sr: int,
    sc: int,
    gr: int,
    gc: int,
    extra: NDArray[np.float64],
) -> Cells:
    """The search in Python dictionaries and tuples (the fallback and the reference)."""
    rows, cols = blocked.shape
    occupied = blocked.tolist()
    cost = extra.tolist()
    start, goal = (sr, sc), (gr, gc)

    def h(r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        return (dr + dc) + (_SQRT2 - 2.0) * min(dr, dc)

    g = {start: 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    heap = [(h(sr, sc), 0.0, start)]
    closed: set[tuple[int, int]] = set()
    while heap:
        _, g_cost, node = heapq.heappop(heap)
        if node in closed:
            continue
        if node == goal:
            path = [node]
            while path[-1] in parent:
                path.append(parent[path[-1]])
            return np.array(path[::-1], dtype=np.int64)
        closed.add(node)
        r, c = node
        for dr, dc, step in _MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or occupied[nr][nc]:
                continue
            if dr and dc and (occupied[r + dr][c] or occupied[r][c + dc]):
                continue  # no corner cutting
            new = g_cost + step * (1.0 + cost[nr][nc])
            if new < g.get((nr, nc), math.inf):
                g[(nr, nc)] = new
                parent[(nr, nc)] = node
                heapq.heappush(heap, (new + h(nr, nc), new, (nr, nc)))
    return np.empty((0, 2), dtype=np.int64)


def _example() -> list[tuple[object, ...]]:
    """The argument types :func:`astar_cells` passes (its own C-ordered copies)."""
    return [(np.zeros((2, 2), dtype=np.bool_), 0, 0, 1, 1, np.zeros((2, 2)))]


astar = Kernel(_astar, _astar_py, examples=_example)
"""``astar(blocked, sr, sc, gr, gc, extra)``: the cheapest 8-connected path from cell
``(sr, sc)`` to ``(gr, gc)`` as (k, 2) rows and columns, start first; (0, 2) when there is
none. A step into cell n costs its length times ``1 + extra[n]``; the caller checks the
cells and the costs."""
