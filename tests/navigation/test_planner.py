"""A* planner and waypoint tracker."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import InvalidInputError, NoPathError
from intelligent_lead.messages import Pose2D
from intelligent_lead.navigation._astar_kernel import astar
from intelligent_lead.navigation.maps import dead_end_map, door_map, thesis_room_map
from intelligent_lead.navigation.occupancy import CellState, OccupancyGrid, inflate
from intelligent_lead.navigation.planner import astar_cells, line_of_sight, plan_path
from intelligent_lead.navigation.waypoints import WaypointTracker


def test_astar_octile_length() -> None:
    blocked = np.zeros((10, 10), dtype=bool)
    path = astar_cells(blocked, (0, 0), (3, 7))
    # Octile distance: 3 diagonal + 4 straight moves = 8 cells.
    assert len(path) == 8
    assert path[0] == (0, 0)
    assert path[-1] == (3, 7)


def test_no_corner_cutting() -> None:
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[0, 1] = blocked[1, 0] = True
    with pytest.raises(NoPathError):
        astar_cells(blocked, (0, 0), (2, 2))


def test_open_room_is_one_segment() -> None:
    grid = OccupancyGrid(np.zeros((60, 60), dtype=np.uint8), 0.1)
    assert plan_path(grid, (1.02, 1.03), (4.5, 5.1), 0.3) == [(1.02, 1.03), (4.5, 5.1)]


def test_door_path_goes_through_the_door_and_is_clear() -> None:
    grid = door_map(size=6.0, door_width=1.2, resolution=0.05)
    path = plan_path(grid, (1.5, 1.0), (4.5, 1.0), 0.4)
    assert path[0] == (1.5, 1.0)
    assert path[-1] == (4.5, 1.0)
    blocked = inflate(grid, 0.4).occupied
    cells = [tuple(int(v) for v in grid.world_to_cell(np.array(p))) for p in path]
    for a, b in itertools.pairwise(cells):
        assert line_of_sight(blocked, a, b)
    # The segment crossing the wall (x = 3) crosses it inside the door: |y − 3| < 0.6 m.
    crossings = [
        p[1] + (q[1] - p[1]) * (3.0 - p[0]) / (q[0] - p[0])
        for p, q in itertools.pairwise(path)
        if (p[0] - 3.0) * (q[0] - 3.0) < 0
    ]
    assert len(crossings) == 1
    assert abs(crossings[0] - 3.0) < 0.6


def test_thesis_room_waypoints_are_plannable() -> None:
    grid = thesis_room_map()
    loop = [(1.0, 1.5), (1.0, 4.5), (4.0, 4.5), (4.0, 1.5), (1.0, 1.5)]
    for a, b in itertools.pairwise(loop):
        path = plan_path(grid, a, b, 0.4)
        length = sum(math.dist(p, q) for p, q in itertools.pairwise(path))
        assert length >= math.dist(a, b) - 1e-9


def test_planner_errors() -> None:
    grid = dead_end_map()
    with pytest.raises(InvalidInputError, match="outside"):
        plan_path(grid, (-1.0, 1.0), (1.0, 1.0), 0.3)
    with pytest.raises(NoPathError, match="inside"):
        plan_path(grid, (0.02, 1.0), (1.0, 1.0), 0.3)
    data = np.zeros((20, 20), dtype=np.uint8)
    data[:, 10] = CellState.OCCUPIED
    with pytest.raises(NoPathError, match="no path"):
        plan_path(OccupancyGrid(data, 0.1), (0.3, 1.0), (1.7, 1.0), 0.1)


def test_waypoint_tracker_sequence_and_times() -> None:
    tr = WaypointTracker([(0.0, 0.0), (1.0, 0.0)], reach_radius=0.2, laps=2)
    assert tr.update(Pose2D(1.0, 0.1, 0.0, 0.0)) == (1.0, 0.0)
    assert tr.update(Pose2D(2.0, 0.5, 0.0, 0.0)) == (1.0, 0.0)
    assert tr.update(Pose2D(3.0, 0.9, 0.1, 0.0)) == (0.0, 0.0)
    tr.update(Pose2D(4.0, 0.0, 0.0, 0.0))
    assert tr.update(Pose2D(5.0, 1.0, 0.0, 0.0)) is None
    assert tr.finished
    assert tr.reached == ((0, 1.0), (1, 3.0), (0, 4.0), (1, 5.0))
    tr.reset()
    assert tr.current == (0.0, 0.0)
    assert tr.index == 0
    with pytest.raises(InvalidInputError):
        WaypointTracker([], 0.2)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(2, 40),
    st.integers(2, 40),
    st.floats(0.0, 0.45),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_compiled_search_returns_the_reference_path(
    rows: int, cols: int, density: float, weighted: bool, seed: int
) -> None:
    """The compiled A* and the dictionary-and-tuple reference agree cell for cell (ties
    included: equal costs are common on a grid), and on when there is no path."""
    rng = np.random.default_rng(seed)
    blocked = rng.random((rows, cols)) < density
    free = np.argwhere(~blocked)
    assume(len(free) >= 2)
    (sr, sc), (gr, gc) = free[rng.choice(len(free), 2, replace=False)].tolist()
    extra = rng.choice([0.0, 0.5, 2.0], size=(rows, cols)) if weighted else np.zeros((rows, cols))
    ours = astar(blocked, sr, sc, gr, gc, extra)
    ref = astar.numpy(blocked, sr, sc, gr, gc, extra)
    np.testing.assert_array_equal(ours, ref)
    if ref.shape[0]:
        assert astar_cells(blocked, (sr, sc), (gr, gc), extra if weighted else None) == [
            tuple(c) for c in ref.tolist()
        ]
    else:
        with pytest.raises(NoPathError):
            astar_cells(blocked, (sr, sc), (gr, gc), extra if weighted else None)


def test_path_is_optimal_against_dijkstra() -> None:
    """The weighted path's cost equals scipy's Dijkstra distance on the same 8-connected
    graph (an independent shortest-path solver)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(7)
    rows, cols = 25, 30
    blocked = rng.random((rows, cols)) < 0.25
    extra = rng.choice([0.0, 1.0, 3.0], size=(rows, cols))
    src, dst, w = [], [], []
    for r, c in itertools.product(range(rows), range(cols)):
        if blocked[r, c]:
            continue
        for dr, dc in itertools.product((-1, 0, 1), repeat=2):
            nr, nc = r + dr, c + dc
            if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols) or blocked[nr, nc]:
                continue
            if dr and dc and (blocked[r + dr, c] or blocked[r, c + dc]):
                continue
            src.append(r * cols + c)
            dst.append(nr * cols + nc)
            w.append(math.hypot(dr, dc) * (1.0 + extra[nr, nc]))
    graph = coo_matrix((w, (src, dst)), shape=(rows * cols,) * 2).tocsr()
    free = np.argwhere(~blocked)
    for (sr, sc), (gr, gc) in zip(free[:5].tolist(), free[-5:].tolist(), strict=True):
        best = dijkstra(graph, indices=sr * cols + sc)[gr * cols + gc]
        if not math.isfinite(best):
            with pytest.raises(NoPathError):
                astar_cells(blocked, (sr, sc), (gr, gc), extra)
            continue
        path = astar_cells(blocked, (sr, sc), (gr, gc), extra)
        length = sum(
            math.hypot(b[0] - a[0], b[1] - a[1]) * (1.0 + extra[b])
            for a, b in itertools.pairwise(path)
        )
        assert length == pytest.approx(best, rel=1e-12)


def test_negative_or_nan_cost_is_refused() -> None:
    blocked = np.zeros((4, 4), dtype=bool)
    for bad in (-1.0, math.nan):
        cost = np.zeros((4, 4))
        cost[2, 2] = bad
        with pytest.raises(InvalidInputError, match="cost"):
            astar_cells(blocked, (0, 0), (3, 3), cost)
