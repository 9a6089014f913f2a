"""Gap-aware VFH+: the second look with a smaller safety distance (closed-form gap geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import LaserScan, Pose2D
from intelligent_lead.navigation.vfh import VFHConfig, VFHPlus
from intelligent_lead.navigation.vfh_gap import GapAwareVFH, make_vfh

W = 33
C = W // 2


def _corridor(half_width_cells: int) -> np.ndarray:
    """Two walls of full-certainty cells east of the robot, ``half_width_cells`` cells to
    either side of its row: a straight run east passes each cell centre at exactly
    ``half_width_cells × 0.1`` m (the closed-form clearance of the ray)."""
    grid = np.zeros((W, W))
    grid[C + half_width_cells, C + 1 :] = 15.0
    grid[C - half_width_cells, C + 1 :] = 15.0
    return grid


# r_{r+s} = 0.55 m (plain) against 0.40 m (gap look); the walls' centres lie 0.5 m from the
# straight run east: closed by the plain enlargement, open to the gap look.
CONFIG = VFHConfig(robot_radius=0.4, safety_distance=0.15, gap_safety_distance=0.0)


def test_plain_vfh_rejects_the_gap_the_gap_look_takes() -> None:
    plain = VFHPlus(CONFIG)
    plain.set_certainty(_corridor(5), (C, C))
    full = plain.evaluate(0.0, 0.0, 0.0, 0.0)
    assert full.masked[0]  # 0.5 m < 0.55 m: the straight run is closed
    vfh = GapAwareVFH(CONFIG)
    vfh.set_certainty(_corridor(5), (C, C))
    result = vfh.evaluate(0.0, 0.0, 0.0, 0.0)
    assert vfh.in_gap
    assert not result.masked[0]  # 0.5 m > 0.40 m: open
    assert result.chosen == pytest.approx(0.0, abs=1e-9)


def test_too_narrow_for_the_robot_body_stays_closed() -> None:
    vfh = GapAwareVFH(CONFIG)
    vfh.set_certainty(_corridor(3), (C, C))  # 0.3 m < the 0.4 m robot radius
    result = vfh.evaluate(0.0, 0.0, 0.0, 0.0)
    assert result.masked[0]
    assert result.chosen is None or abs(result.chosen) > math.radians(30)


def test_free_run_keeps_the_thesis_decision_and_leaves_gap_mode() -> None:
    vfh = GapAwareVFH(CONFIG)
    vfh.set_certainty(_corridor(5), (C, C))
    vfh.evaluate(0.0, 0.0, 0.0, 0.0)
    assert vfh.in_gap
    plain = VFHPlus(CONFIG)
    open_grid = _corridor(8)  # 0.8 m: free for both enlargements
    vfh.set_certainty(open_grid, (C, C))
    plain.set_certainty(open_grid, (C, C))
    a = vfh.evaluate(0.1, 0.0, 0.0, 0.0)
    b = plain.evaluate(0.1, 0.0, 0.0, 0.0)
    assert not vfh.in_gap
    assert a.chosen == b.chosen
    np.testing.assert_array_equal(a.masked, b.masked)


def test_gap_decision_is_held_while_the_plain_one_stays_closed() -> None:
    vfh = GapAwareVFH(CONFIG)
    vfh.set_certainty(_corridor(5), (C, C))
    first = vfh.evaluate(0.0, 0.0, 0.0, 0.0)
    # the target moves 40° off the corridor: the plain view now offers a cheaper-looking
    # wide valley, but the robot keeps the gap decision instead of flipping
    second = vfh.evaluate(0.1, 0.0, math.radians(40.0), 0.0)
    assert vfh.in_gap
    assert first.chosen is not None
    assert second.chosen is not None


def test_factory_and_validation() -> None:
    assert type(make_vfh(VFHConfig())) is VFHPlus
    assert isinstance(make_vfh(CONFIG), GapAwareVFH)
    with pytest.raises(ConfigurationError):
        VFHConfig(safety_distance=0.1, gap_safety_distance=0.1)
    with pytest.raises(ConfigurationError):
        GapAwareVFH(VFHConfig())


# ---------------------------------------------------------------- no reversal in a gap
def _pocket() -> np.ndarray:
    """Full-certainty walls 0.7 m north, south and east of the robot: open to the west only."""
    grid = np.zeros((W, W))
    grid[C + 7, :] = grid[C - 7, :] = 15.0
    grid[C - 7 : C + 8, C + 7] = 15.0
    return grid


def _scan(walls_y: float, across_x: float | None) -> LaserScan:
    """A 270° scan from the window's centre facing east: walls at y = ±walls_y (and one
    across at x = across_x), exact ranges."""
    angles = np.radians(np.arange(-135.0, 135.01, 0.25))
    s = np.abs(np.sin(angles))
    ranges = np.where(s > 1e-9, walls_y / np.maximum(s, 1e-12), np.inf)
    if across_x is not None:
        c = np.cos(angles)
        ranges = np.minimum(ranges, np.where(c > 1e-9, across_x / np.maximum(c, 1e-12), np.inf))
    ranges = np.where(ranges < 30.0, ranges, np.inf)
    return LaserScan(0.0, float(angles[0]), math.radians(0.25), 0.02, 30.0, ranges)


_POSE = Pose2D(0.0, (C + 0.5) * 0.1, (C + 0.5) * 0.1, 0.0)  # the centre of cell (C, C)


def _reversed_decision(scan: LaserScan | None) -> tuple[GapAwareVFH, float | None, float]:
    vfh = GapAwareVFH(CONFIG)
    vfh.set_certainty(_corridor(5), (C, C))
    first = vfh.evaluate(0.0, 0.0, 0.0, 0.0)
    assert first.chosen == pytest.approx(0.0, abs=1e-9)  # east, through the gap
    if scan is not None:
        vfh.update_grid(scan, _POSE, (0.0, 0.0, 0.0))
    vfh.set_certainty(_pocket(), (C, C))  # the grid now closes the way east
    second = vfh.evaluate(0.1, 0.0, 0.0, 0.0)
    return vfh, second.chosen, second.speed_factor


def test_a_reversal_goes_ahead_without_scan_points() -> None:
    _, chosen, _ = _reversed_decision(None)
    assert chosen is not None
    assert abs(chosen) > math.pi / 2


def test_no_reversal_while_the_scan_keeps_the_way_on_open() -> None:
    # walls 0.8 m to either side: the disc of r_{r+s} = 0.55 m travels 0.5 m east with a
    # margin of 0.25 m; VFH's distance factor on 0.25 + d_s = 0.40 m beyond the radius
    vfh, chosen, factor = _reversed_decision(_scan(0.8, None))
    assert vfh.holds == 1
    assert chosen == pytest.approx(0.0, abs=1e-12)
    cfg = CONFIG
    expected = (0.25 + cfg.safety_distance - cfg.stop_clearance) / (
        cfg.slow_clearance - cfg.stop_clearance
    )
    assert factor == pytest.approx(expected)


@pytest.mark.parametrize(("walls_y", "across_x"), [(0.8, 0.9), (0.54, None)])
def test_the_reversal_goes_ahead_once_the_scan_closes_the_way(
    walls_y: float, across_x: float | None
) -> None:
    # a wall across 0.9 m ahead (the disc touches it after 0.35 m < 0.5 m), or side walls
    # nearer than r_{r+s}: the previous direction is not kept
    vfh, chosen, _ = _reversed_decision(_scan(walls_y, across_x))
    assert vfh.holds == 0
    assert chosen is not None
    assert abs(chosen) > math.pi / 2


def test_a_free_run_to_a_new_target_is_not_held_back() -> None:
    """At a waypoint the route may turn by more than ``reversal``: with a straight run to
    the new target free (an empty grid) the turn toward it is taken, though the scan keeps
    the old direction open too (walls 1.5 m to either side)."""
    vfh = GapAwareVFH(CONFIG)
    vfh.update_grid(_scan(1.5, None), _POSE, (0.0, 0.0, 0.0))
    vfh.set_certainty(np.zeros((W, W)), (C, C))
    old_leg = math.radians(120.0)
    first = vfh.evaluate(0.0, 0.0, old_leg, 0.0)
    assert first.chosen is not None
    assert abs(math.remainder(first.chosen - old_leg, 2.0 * math.pi)) < math.radians(5.0)
    second = vfh.evaluate(0.1, 0.0, 0.0, 0.0)  # the next point lies east
    assert vfh.holds == 0
    assert second.chosen is not None
    assert abs(second.chosen) < math.radians(5.0)
