"""Exact clearance of one point in a grid world (what the collision checks score)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.navigation.occupancy import OccupancyGrid
from intelligent_lead.sim.world import Box, World


def _brute(grid: OccupancyGrid, x: float, y: float) -> float:
    """Distance from (x, y) to the nearest occupied cell's square, by brute force."""
    res = grid.resolution
    c = grid.cell_to_world(np.argwhere(grid.occupied).astype(np.float64))
    qx = np.maximum(np.abs(c[:, 0] - x) - res / 2, 0.0)
    qy = np.maximum(np.abs(c[:, 1] - y) - res / 2, 0.0)
    return float(np.hypot(qx, qy).min())


def test_clearance_at_is_exact_near_grid_obstacles() -> None:
    rng = np.random.default_rng(3)
    occ = rng.random((60, 80)) < 0.04
    grid = OccupancyGrid(occ, 0.05)
    world = World.from_occupancy(grid)
    pts = rng.uniform((0.0, 0.0), (4.0, 3.0), size=(400, 2))
    checked = 0
    for x, y in pts:
        exact = _brute(grid, x, y)
        got = world.clearance_at(float(x), float(y))
        if grid.is_occupied(np.array([[x, y]]))[0] or exact > 0.5:
            continue
        assert got == pytest.approx(exact, abs=1e-12)
        checked += 1
    assert checked > 200


def test_a_disc_beside_a_cell_corner_is_scored_by_its_own_position() -> None:
    # one occupied cell [0, 0.05]²; a point at (0.24, 0.14) lies √(0.19² + 0.09²) = 0.210 m
    # from it: a 0.2 m disc there clears it, though its cell's centre scores 0.199 m
    occ = np.zeros((20, 20), dtype=bool)
    occ[0, 0] = True
    grid = OccupancyGrid(occ, 0.05)
    world = World.from_occupancy(grid)
    x, y = 0.05 + 0.19, 0.05 + 0.09
    expected = math.hypot(0.19, 0.09)
    assert world.clearance_at(x, y) == pytest.approx(expected)
    # the cell lookup scores the cell centre (0.225, 0.125): 0.2236 − 0.025
    lookup = float(world.clearance(np.array([[x, y]]))[0])
    assert lookup == pytest.approx(math.hypot(4, 2) * 0.05 - 0.025)


def test_clearance_at_takes_the_nearer_of_grid_and_shapes() -> None:
    occ = np.zeros((20, 20), dtype=bool)
    occ[0, 0] = True
    grid = OccupancyGrid(occ, 0.05)
    box = Box(0.5, 0.5, 0.1, 0.1, 0.0, 1.0)
    world = World(grid=grid, boxes=(box,))
    assert world.clearance_at(0.5, 0.3) == pytest.approx(0.15)
    assert world.clearance_at(0.1, 0.05) == pytest.approx(0.05)
