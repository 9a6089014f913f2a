"""BARN-like worlds: BARN's cellular automaton, the passage, the layout of the real maps."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.navigation import barn_worlds as bw
from intelligent_lead.navigation.occupancy import inflate, load_map_server
from intelligent_lead.navigation.planner import astar_cells

DEV = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "barn-dev"


def _barn_smooth_reference(field: np.ndarray) -> np.ndarray:
    """BARN's ObstacleMap._smooth written out cell by cell (the benchmark's loops)."""
    rows, cols = field.shape
    new = field.copy()
    for r in range(rows):
        for c in range(cols):
            count = 0
            for i in range(r - 1, r + 2):
                for j in range(c - 1, c + 2):
                    if 0 <= i < rows and 0 <= j < cols:
                        if i != r or j != c:
                            count += int(field[i, j])
                    elif i < 0 or i >= rows:
                        count += 1  # beyond the walls counts as filled
            if count > 4:
                new[r, c] = True
            elif count < 2:
                new[r, c] = False
    return new


@pytest.mark.parametrize("smooth_iter", [0, 1, 3])
def test_cellular_field_matches_barn_rule(smooth_iter: int) -> None:
    field = bw.cellular_field(np.random.default_rng(5), 0.3, smooth_iter)
    rng = np.random.default_rng(5)
    ref = rng.random((30, 30)) < 0.3
    ref[0, :] = ref[-1, :] = True
    for _ in range(smooth_iter):
        ref = _barn_smooth_reference(ref)
    np.testing.assert_array_equal(field, ref)


def test_clear_passage_leaves_a_kernel_wide_way_through() -> None:
    field = np.zeros((30, 30), dtype=bool)
    field[0, :] = field[-1, :] = True
    field[:, 15] = True  # a solid wall across the way
    out = bw.clear_passage(field, 4)
    # exactly one 4-cell window of the wall (one column) was cleared, nothing else
    assert int((field & ~out).sum()) == 4
    assert not np.any(out & ~field)
    # the kernel fits: 4×4 free windows join column 0 to the last column
    windows = np.array(
        [[not out[r : r + 4, c : c + 4].any() for c in range(27)] for r in range(1, 26)]
    )
    cells = astar_cells(~windows, (int(np.argmax(windows[:, 0])), 0), (0, 26))
    assert cells[-1][1] == 26
    assert bw.clear_passage(out, 4) is not out  # already open: unchanged copy
    np.testing.assert_array_equal(bw.clear_passage(out, 4), out)


@pytest.mark.skipif(not DEV.is_dir(), reason="shared BARN development worlds not present")
@pytest.mark.parametrize("world", [3, 151, 297])
def test_rasterised_field_equals_the_real_barn_map(world: int) -> None:
    data = json.loads((DEV / f"world_{world}.json").read_text())
    field = np.zeros((30, 30), dtype=bool)
    field[0, :] = field[-1, :] = True
    for x, y, _ in data["cylinders_xyr"]:
        row, col = round((-0.075 - x) / 0.15), round((y - 5.175) / 0.15)
        if 0 < row < 29 and 0 <= col < 30:
            field[row, col] = True
    grid, cylinders = bw._rasterise(field)
    real = load_map_server(DEV / f"world_{world}.yaml")
    assert grid.shape == real.shape
    assert grid.origin == real.origin
    np.testing.assert_array_equal(grid.occupied, real.occupied)
    assert len(cylinders) == len(data["cylinders_xyr"])
    start = bw.barn_world(bw.BarnWorldSpec(0, 0.2, 2)).start
    assert start[:2] == pytest.approx(tuple(data["start_pose"][:2]))
    assert start[2] == pytest.approx(data["start_pose"][2], abs=1e-3)
    assert bw.barn_world(bw.BarnWorldSpec(0, 0.2, 2)).goal == pytest.approx(tuple(data["goal"]))


def test_family_spans_the_bands_and_every_world_is_passable() -> None:
    family = bw.world_family(120)
    assert len(family) == 120
    worlds = [bw.barn_world(s) for s in family[::4]]
    bands = Counter(w.band for w in worlds)
    assert set(bands) == set(bw.DifficultyBand)
    for w in worlds:
        blocked = inflate(w.grid, 0.2).occupied
        s = tuple(int(v) for v in w.grid.world_to_cell(np.array(w.start[:2])))
        g = tuple(int(v) for v in w.grid.world_to_cell(np.array(w.goal)))
        assert astar_cells(blocked, (s[0], s[1]), (g[0], g[1]))
        assert abs(w.goal[1] - w.start[1]) == pytest.approx(10.0)


def test_same_spec_same_world() -> None:
    spec = bw.BarnWorldSpec(seed=42, fill=0.25, smooth_iter=3)
    np.testing.assert_array_equal(bw.barn_world(spec).field, bw.barn_world(spec).field)
