"""Gap-aware VFH+: the second look with a smaller safety distance (closed-form gap geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError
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
