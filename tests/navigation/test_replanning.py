"""Planning fallbacks: margin ladder, clearance cost, endpoint substitution, progress watch."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import ndimage

from intelligent_lead.errors import ConfigurationError, NoPathError
from intelligent_lead.navigation import maps
from intelligent_lead.navigation.occupancy import OccupancyGrid, obstacle_outline
from intelligent_lead.navigation.planner import astar_cells
from intelligent_lead.navigation.replanning import (
    ProgressWatch,
    clearance_cost,
    geodesic_distance,
    plan_with_fallbacks,
    remaining_distance,
)


def _two_gaps() -> OccupancyGrid:
    """6 m × 4 m room; a 1 m thick wall (x 2.5–3.5 m) with a 0.6 m channel (y 0.7–1.3 m)
    and a 1.4 m channel (y 1.9–3.3 m)."""
    occ = np.zeros((80, 120), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 50:70] = True
    occ[14:26, 50:70] = False
    occ[38:66, 50:70] = False
    return OccupancyGrid(occ, 0.05)


def test_margin_ladder_takes_the_widest_margin_that_has_a_path() -> None:
    # 1.0 m door: the inflation (radius + margin) must stay below the half width, 0.5 m
    grid = maps.door_map(size=6.0, door_width=1.0)
    plan = plan_with_fallbacks(
        grid, (1.5, 1.5), (4.5, 4.5), 0.2, (0.5, 0.25, 0.1), start_within=0.3, goal_within=1.0
    )
    assert plan.margin == pytest.approx(0.25)
    assert plan.dense[0] == (1.5, 1.5)
    assert plan.waypoints[-1] == pytest.approx((4.5, 4.5))
    with pytest.raises(NoPathError):
        plan_with_fallbacks(
            grid, (1.5, 1.5), (4.5, 4.5), 0.2, (0.6, 0.5), start_within=0.3, goal_within=1.0
        )


def test_clearance_cost_moves_the_path_to_the_wide_gap() -> None:
    grid = _two_gaps()
    start, goal = (1.0, 1.2), (5.0, 1.2)
    short = plan_with_fallbacks(
        grid, start, goal, 0.2, (0.0,), start_within=0.3, goal_within=1.0, clearance_weight=0.0
    )
    safe = plan_with_fallbacks(grid, start, goal, 0.2, (0.0,), start_within=0.3, goal_within=1.0)
    # the shortest path takes the 0.6 m channel (straight line), the costed one the wide one
    assert max(y for _, y in short.dense) < 1.5
    assert max(y for _, y in safe.dense) > 1.9
    # its smallest clearance on the bare map is larger
    d = ndimage.distance_transform_edt(~grid.occupied) * grid.resolution

    def min_clear(path: tuple[tuple[float, float], ...]) -> float:
        cells = grid.world_to_cell(np.asarray(path))
        return float(d[cells[:, 0], cells[:, 1]].min())

    assert min_clear(safe.dense) > min_clear(short.dense) + 0.2


def test_clearance_cost_closed_form() -> None:
    occ = np.zeros((1, 21), dtype=bool)
    occ[0, 0] = True
    cost = clearance_cost(OccupancyGrid(occ, 0.1), 0.2, 0.5, 3.0)
    # d = 0.1 k: cost = 3 · clip(1 − (d − 0.2)/0.5, 0, 1)
    for k in (1, 2, 4, 7, 10):
        expected = 3.0 * min(1.0, max(0.0, 1.0 - (0.1 * k - 0.2) / 0.5))
        assert cost[0, k] == pytest.approx(expected)
    with pytest.raises(ConfigurationError):
        clearance_cost(OccupancyGrid(occ, 0.1), 0.2, 0.0, 1.0)


def test_astar_cost_zero_is_the_shortest_path() -> None:
    blocked = np.zeros((20, 20), dtype=bool)
    blocked[5:15, 10] = True
    plain = astar_cells(blocked, (10, 2), (10, 18))
    zero = astar_cells(blocked, (10, 2), (10, 18), cost=np.zeros((20, 20)))

    def length(p: list[tuple[int, int]]) -> float:
        return sum(math.dist(a, b) for a, b in itertools.pairwise(p))

    assert length(zero) == pytest.approx(length(plain))


def test_geodesic_distance_goes_around_a_wall() -> None:
    blocked = np.zeros((11, 11), dtype=bool)
    blocked[0:10, 5] = True  # a wall with a gap at the last row
    d = geodesic_distance(blocked, (0, 0), 0.1)
    assert d[0, 4] == pytest.approx(0.4)
    # from (0, 6) around the wall's end (row 10) to (0, 0), octile steps by hand:
    # (0,6)→(10,5): 9 + √2; (10,5)→(9,4): √2; (9,4)→(0,0): 5 + 4√2 (cells of 0.1 m)
    r2 = math.sqrt(2.0)
    assert d[0, 6] == pytest.approx(0.1 * ((9 + r2) + r2 + (5 + 4 * r2)))
    assert math.isinf(d[5, 5])


def test_remaining_distance() -> None:
    assert remaining_distance((0.0, 0.0), [(3.0, 4.0), (3.0, 0.0)]) == pytest.approx(9.0)
    assert remaining_distance((1.0, 1.0), []) == 0.0


def test_progress_watch_reports_a_stall_after_its_time() -> None:
    watch = ProgressWatch(stall_time=2.0, progress=0.1)
    assert not watch.update(0.0, 5.0)
    assert not watch.update(1.0, 4.5)  # progress
    assert not watch.update(2.9, 4.45)  # less than 0.1 m: no progress, 1.9 s
    assert watch.update(3.0, 4.45)
    watch.reset(3.0)
    assert not watch.update(4.0, 4.45)


def _channel(cells: int, res: float = 0.05) -> OccupancyGrid:
    """A 3 m × 2 m room split at x = 1.5 m by a wall with a channel ``cells`` cells wide."""
    rows, cols = round(2.0 / res), round(3.0 / res)
    occ = np.zeros((rows, cols), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    mid = cols // 2
    occ[:, mid - 2 : mid + 2] = True
    lo = rows // 2 - cells // 2
    occ[lo : lo + cells, mid - 2 : mid + 2] = False
    return OccupancyGrid(occ, res)


@pytest.mark.parametrize("cells", [8, 9, 12])
def test_margin_zero_refuses_a_channel_narrower_than_the_footprint(cells: int) -> None:
    # a channel of n cells (n·res wide) is crossed by cell centres; the best one sits
    # (⌈n/2⌉ − ½)·res from either wall: a disc of that radius fits exactly (touching is
    # no collision), one 1 mm wider does not
    res = 0.05
    grid = _channel(cells, res)
    fits = (math.ceil(cells / 2) - 0.5) * res
    start, goal = (0.5, 1.0), (2.5, 1.0)
    plan = plan_with_fallbacks(
        grid, start, goal, fits, (0.0,), start_within=0.3, goal_within=1.0, clearance_weight=0.0
    )
    # every cell of the path clears every wall square by the radius (brute force)
    occ_rc = np.argwhere(grid.occupied)
    centres = grid.cell_to_world(occ_rc.astype(np.float64))
    for x, y in plan.dense[1:-1]:
        qx = np.maximum(np.abs(centres[:, 0] - x) - res / 2, 0.0)
        qy = np.maximum(np.abs(centres[:, 1] - y) - res / 2, 0.0)
        assert float(np.hypot(qx, qy).min()) >= fits - 1e-9
    with pytest.raises(NoPathError):
        plan_with_fallbacks(
            grid, start, goal, fits + 0.001, (0.0,), start_within=0.3, goal_within=1.0
        )


def test_obstacle_outline_is_the_exposed_cell_edges() -> None:
    occ = np.zeros((20, 20), dtype=bool)
    occ[10, 10] = occ[10, 11] = True  # two cells side by side: [0.5, 0.6] × [0.5, 0.55]
    grid = OccupancyGrid(occ, 0.05)
    pts = obstacle_outline(grid, spacing=0.01)
    # every point lies on the union's boundary, none on the shared inner edge x = 0.55
    on_x = np.isclose(pts[:, 0], 0.5) | np.isclose(pts[:, 0], 0.6)
    on_y = np.isclose(pts[:, 1], 0.5) | np.isclose(pts[:, 1], 0.55)
    inside_x = (pts[:, 0] > 0.5 - 1e-9) & (pts[:, 0] < 0.6 + 1e-9)
    inside_y = (pts[:, 1] > 0.5 - 1e-9) & (pts[:, 1] < 0.55 + 1e-9)
    assert np.all((on_x & inside_y) | (on_y & inside_x))
    assert not np.any(np.isclose(pts[:, 0], 0.55) & (pts[:, 1] > 0.501) & (pts[:, 1] < 0.549))
    # the nearest outline point is the exact distance to the rectangle (closed form),
    # to the sampling's sagitta
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(0.0, 1.0, size=(50, 2)):
        exact = math.hypot(max(0.5 - x, 0.0, x - 0.6), max(0.5 - y, 0.0, y - 0.55))
        if exact < 0.1:
            continue
        got = float(np.hypot(pts[:, 0] - x, pts[:, 1] - y).min())
        assert got == pytest.approx(exact, abs=2e-4)
