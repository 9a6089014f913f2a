"""Stalls and the BARN score, against hand-computed series."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.report.progress import barn_score, route_remaining, stalls


def test_steady_driving_is_no_stall() -> None:
    t = np.arange(0.0, 20.0, 0.05)
    s = stalls(t.tolist(), (10.0 - 0.5 * t).tolist())  # 0.5 m/s toward the goal
    assert s.total == 0.0
    assert s.longest == 0.0
    assert s.count == 0


def test_a_pause_and_a_tail_are_stalls() -> None:
    t = [0.0, 1.0, 2.0, 3.0, 9.0, 10.0, 11.0, 20.0]
    d = [5.0, 4.0, 3.0, 3.0, 2.0, 1.0, 1.0, 1.0]
    s = stalls(t, d)
    # 2 → 9 (7 s, progress at 9) and 10 → 20 (10 s, to the end)
    assert s.longest == pytest.approx(10.0)
    assert s.total == pytest.approx(17.0)
    assert s.count == 2


def test_dithering_back_and_forth_is_a_stall() -> None:
    t = np.arange(0.0, 10.0, 0.1)
    d = 3.0 + 0.3 * np.sin(2 * np.pi * t / 2.0)  # ±0.3 m, no net progress after the first dip
    s = stalls(t.tolist(), d.tolist())
    assert s.longest > 8.0


@given(st.lists(st.floats(0.0, 100.0), min_size=1, max_size=50))
def test_stalls_never_exceed_the_duration(remaining: list[float]) -> None:
    t = [0.5 * k for k in range(len(remaining))]
    s = stalls(t, remaining)
    assert 0.0 <= s.longest <= s.total <= t[-1] + 1e-9


def test_barn_score_closed_form() -> None:
    # T_opt = 10 s: clip(T, 20, 80)
    assert barn_score(True, 5.0, 10.0) == pytest.approx(0.5)
    assert barn_score(True, 40.0, 10.0) == pytest.approx(0.25)
    assert barn_score(True, 200.0, 10.0) == pytest.approx(0.125)
    assert barn_score(False, 15.0, 10.0) == 0.0
    with pytest.raises(InvalidInputError):
        barn_score(True, 1.0, math.nan)


def test_route_remaining_follows_the_reached_waypoints() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.array([0.0, 1.0, 2.0, 2.0])
    y = np.array([0.0, 0.0, 0.0, 1.0])
    wps = [(2.0, 0.0), (2.0, 2.0)]
    r = route_remaining(t, x, y, wps, [2.0, None])
    np.testing.assert_allclose(r, [2.0 + 2.0, 1.0 + 2.0, 2.0, 1.0])
    done = route_remaining(t, x, y, wps, [1.0, 2.5])
    assert math.isnan(done[3])
