"""Metrics against hand-made arrays with answers in closed form."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.report.metrics import (
    command_effort,
    gate_check,
    gesture_checks,
    path_metrics,
    resample_by_arc_length,
    route_fraction_covered,
    stop_time_fraction,
    summary_stats,
    time_fraction,
    to_jsonable,
    track_difference,
    waypoint_results,
    waypoint_visits,
)


def test_constant_distance_stats_and_nan_ignored() -> None:
    values = np.full(100, 0.8)
    values[[3, 50]] = np.nan
    s = summary_stats(values)
    assert s.n == 98
    assert s.mean == pytest.approx(0.8, abs=1e-15)
    assert s.max == s.min == 0.8
    assert s.std == pytest.approx(0.0, abs=1e-15)
    assert s.rms == pytest.approx(0.8, abs=1e-15)


def test_stats_of_known_set() -> None:
    # {1, 2, 3, 4}: mean 2.5, population variance 1.25, mean square 7.5
    s = summary_stats([1.0, 2.0, 3.0, 4.0])
    assert (s.mean, s.max, s.min) == (2.5, 4.0, 1.0)
    assert s.std == pytest.approx(math.sqrt(1.25), rel=1e-15)
    assert s.rms == pytest.approx(math.sqrt(7.5), rel=1e-15)


def test_stats_of_nothing_is_nan() -> None:
    s = summary_stats([math.nan, math.inf])
    assert s.n == 0
    assert math.isnan(s.mean)


def test_circle_path_length_and_heading_change() -> None:
    # N chords of a circle of radius r: length N · 2r sin(π/N) exactly (→ 2πr).
    r, n, omega = 1.5, 2000, 0.5
    t = np.linspace(0.0, 2 * math.pi / omega, n + 1)
    x, y = r * np.cos(omega * t), r * np.sin(omega * t)
    m = path_metrics(t, x, y, np.full_like(t, omega))
    assert m.length == pytest.approx(n * 2 * r * math.sin(math.pi / n), rel=1e-12)
    assert m.length == pytest.approx(2 * math.pi * r, rel=1e-5)
    assert m.heading_change == pytest.approx(2 * math.pi, rel=1e-12)  # ω T
    assert m.mean_angular_acceleration == pytest.approx(0.0, abs=1e-12)
    assert m.mean_speed == pytest.approx(r * omega, rel=1e-5)


def test_ramp_yaw_rate_smoothness() -> None:
    # ω = a t → |dω/dt| = a everywhere; ∫|ω| dt over [0, T] = a T² / 2 (trapezoid exact).
    a = 0.3
    t = np.linspace(0.0, 10.0, 201)
    m = path_metrics(t, t, 0 * t, a * t)
    assert m.mean_angular_acceleration == pytest.approx(a, rel=1e-12)
    assert m.heading_change == pytest.approx(a * 100.0 / 2.0, rel=1e-12)
    assert m.length == pytest.approx(10.0, rel=1e-12)


def test_path_metrics_rejects_bad_time() -> None:
    with pytest.raises(InvalidInputError, match="increase"):
        path_metrics([0.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0])


def test_command_effort_of_sine() -> None:
    # ∫_0^{2π} |sin t| dt = 4
    t = np.linspace(0.0, 2 * math.pi, 20001)
    assert command_effort(t, np.sin(t)) == pytest.approx(4.0, rel=1e-7)
    assert command_effort(t, np.full_like(t, np.nan)) == 0.0


def test_time_fraction() -> None:
    t = np.arange(0.0, 10.05, 0.1)
    flags = (t >= 2.0) & (t < 5.0)
    assert time_fraction(t, flags) == pytest.approx(3.0, abs=1e-9)


def test_waypoint_timing_on_a_straight_line() -> None:
    # The robot moves along x at 1 m/s. Waypoint (5, 0.1): within 0.15 m once
    # |x − 5| ≤ √(0.15² − 0.1²) = 0.1118 m → first sample x = 4.89; closest 0.1 m at 5.
    t = np.round(np.arange(0.0, 10.0001, 0.01), 10)
    x, y = t.copy(), np.zeros_like(t)
    res = waypoint_results(t, x, y, [(5.0, 0.1), (8.0, 1.0)], 0.15)
    assert res[0].reached
    assert res[0].time == pytest.approx(4.89, abs=1e-9)
    assert res[0].error == pytest.approx(0.1, abs=1e-12)
    assert res[0].closest_time == pytest.approx(5.0, abs=1e-9)
    assert not res[1].reached
    assert res[1].time is None
    assert res[1].error == pytest.approx(1.0, abs=1e-12)


def test_waypoint_revisited_counts_each_visit() -> None:
    # out along x to 4 and back to 0: the sequence (0,0) → (4,0) → (0,0)
    t = np.linspace(0.0, 8.0, 801)
    x = np.where(t <= 4.0, t, 8.0 - t)
    res = waypoint_results(t, x, np.zeros_like(t), [(0.0, 0.0), (4.0, 0.0), (0.0, 0.0)], 0.15)
    assert [w.reached for w in res] == [True, True, True]
    assert res[0].time == 0.0
    assert res[1].time == pytest.approx(3.85, abs=1e-9)
    assert res[2].time == pytest.approx(7.85, abs=1e-9)


def _square_laps(offsets: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Laps of the unit square (0,0) → (2,0) → (2,2) → (0,2) → (0,0) at 1 m/s, one lap per
    entry of ``offsets``; on each lap the corner (2, 2) is cut by the straight chord that
    passes ``offset`` m from it (a chamfer; 0 drives through the corner)."""
    pts: list[tuple[float, float]] = []
    for off in offsets:
        # a chamfer whose midpoint is `off` from the corner along the diagonal
        c = off * math.sqrt(2.0)  # leg length of the cut-off triangle
        legs = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0 - c), (2.0 - c, 2.0), (0.0, 2.0)]
        pts.extend(legs)
    pts.append((0.0, 0.0))
    xs, ys = [], []
    for (x0, y0), (x1, y1) in itertools.pairwise(pts):
        n = max(2, round(math.hypot(x1 - x0, y1 - y0) / 0.01))
        xs.append(np.linspace(x0, x1, n, endpoint=False))
        ys.append(np.linspace(y0, y1, n, endpoint=False))
    x, y = np.concatenate([*xs, np.array([0.0])]), np.concatenate([*ys, np.array([0.0])])
    return np.arange(x.size) * 0.01, x, y


def test_a_missed_first_lap_is_not_covered_by_the_second() -> None:
    # Lap 1 cuts the corner (2, 2) passing 0.6 m from it, lap 2 drives through it.
    # The closest approach of a chamfer is its midpoint: 0.6 m on lap 1, 0 on lap 2.
    t, x, y = _square_laps([0.6, 0.0])
    square = [(2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)]
    res = waypoint_results(t, x, y, square * 2, 0.5)
    visits = [w.visit_error for w in res]
    np.testing.assert_allclose(visits, [0, 0.6, 0, 0, 0, 0, 0, 0], atol=2e-3)
    assert [w.visit_reached for w in res] == [True, False] + [True] * 6
    # the run-long error of lap 1's corner is the best of both laps, and it counts as
    # reached on lap 2 (what the visits fix)
    assert res[1].error == pytest.approx(0.0, abs=1e-9)
    assert res[1].reached
    assert res[1].time is not None
    assert res[1].time > res[3].visit_end
    # visits tile the run in order
    starts = [w.visit_start for w in res]
    ends = [w.visit_end for w in res]
    assert starts == sorted(starts)
    assert all(e < s2 for e, s2 in zip(ends[:-1], starts[1:], strict=True))
    assert ends[-1] == t[-1]
    # lap 1's corner visit ends before lap 2 begins (lap 1 ends at 2+1.15+... < 8 s)
    assert res[1].visit_end < t[-1] / 2


def test_visits_of_an_out_and_back_route() -> None:
    # out along x to 4 and back to 0 (a U-turn at 4), then a stop 0.3 m short of the
    # third point: visits of 0, 0 and 0.3 m.
    t = np.linspace(0.0, 7.7, 771)
    x = np.where(t <= 4.0, t, 8.0 - t)
    visits = waypoint_visits(t, x, np.zeros_like(t), [(0.0, 0.0), (4.0, 0.0), (0.0, 0.0)], 0.15)
    np.testing.assert_allclose([v.error for v in visits], [0.0, 0.0, 0.3], atol=1e-9)
    assert visits[1].closest_time == pytest.approx(4.0, abs=1e-9)
    # the robot that never reaches the U-turn's point leaves its visit once it is
    # farther than twice its nearest approach plus the radius: 0.3 short of 4 → visit
    # error 0.3, and the point after it still gets its own visit (back through 0 at 7.4 s)
    x2 = np.where(t <= 3.7, t, 7.4 - t)
    short = waypoint_visits(t, x2, np.zeros_like(t), [(4.0, 0.0), (0.0, 0.0)], 0.15)
    assert short[0].error == pytest.approx(0.3, abs=1e-9)
    assert short[1].error == pytest.approx(0.0, abs=1e-9)
    assert short[1].closest_time == pytest.approx(7.4, abs=1e-9)
    assert short[0].end < short[1].start


def test_gate_check_counts() -> None:
    gate = np.array([1, 1, 0, 0, 0, 1])
    speed = np.array([0.1, -0.2, 0.0, 0.0, 0.05, np.nan])
    turn = np.array([0.0, 0.3, 0.0, 0.0, 0.0, np.nan])
    dist = np.array([0.8, 0.8, np.nan, 0.8, 0.8, np.nan])
    g = gate_check(gate, speed, turn, dist)
    assert g.samples == 5
    assert g.gated_samples == 3
    assert g.gated_zero_fraction == pytest.approx(2 / 3)
    assert g.distance_valid_fraction == pytest.approx(4 / 5)


def test_gesture_checks_signs_and_gated() -> None:
    t = np.arange(0.0, 10.0, 0.1)
    speed = np.where(t < 5.0, 0.1, 0.0)
    turn = np.where(t < 5.0, -0.2, 0.0)
    gate = (t < 5.0).astype(int)
    out = gesture_checks(
        t,
        gate,
        speed,
        turn,
        [
            ("up", 1.0, 4.0, "speed+"),
            ("right", 1.0, 4.0, "turn-"),
            ("bend", 6.0, 9.0, "gated"),
            ("left", 1.0, 4.0, "turn+"),
        ],
    )
    assert [c.passed for c in out] == [True, True, True, False]
    with pytest.raises(InvalidInputError, match="unknown expectation"):
        gesture_checks(t, gate, speed, turn, [("x", 1.0, 2.0, "sideways")])


def test_resample_l_shape_equal_spacing() -> None:
    # L of legs 3 and 1: 5 samples at arc length 0, 1, 2, 3, 4
    pts = resample_by_arc_length([0.0, 3.0, 3.0], [0.0, 0.0, 1.0], 5)
    expected = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 1]], dtype=float)
    np.testing.assert_allclose(pts, expected, atol=1e-12)
    with pytest.raises(InvalidInputError):
        resample_by_arc_length([1.0, 1.0], [2.0, 2.0], 5)


def test_track_difference_of_parallel_lines() -> None:
    x = np.linspace(0.0, 4.0, 57)
    d = track_difference((x, np.zeros_like(x)), (np.linspace(0, 4, 13), np.full(13, 0.1)))
    assert d.mean == pytest.approx(0.1, abs=1e-12)
    assert d.max == pytest.approx(0.1, abs=1e-12)
    assert d.length_a == pytest.approx(4.0)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=2, max_size=20),
)
def test_track_difference_with_itself_is_zero(points: list[tuple[float, float]]) -> None:
    xs = np.cumsum([p[0] for p in points]) + np.arange(len(points))  # strictly moving
    ys = np.cumsum([p[1] for p in points])
    d = track_difference((xs, ys), (xs, ys), n=50)
    assert d.max == pytest.approx(0.0, abs=1e-9)


def test_to_jsonable_maps_nan_and_dataclasses() -> None:
    s = summary_stats([math.nan])
    doc = to_jsonable({"a": s, "b": (1, np.float64(2.5)), "c": np.array([math.inf, 1.0])})
    assert doc == {
        "a": {"mean": None, "max": None, "min": None, "std": None, "rms": None, "n": 0},
        "b": [1, 2.5],
        "c": [None, 1.0],
    }


def test_stop_time_fraction_and_route_fraction_covered() -> None:
    t = np.linspace(0.0, 10.0, 101)
    stopped = t >= 7.5 - 1e-9
    assert stop_time_fraction(t, stopped) == pytest.approx(0.25)
    # an L-shaped route of 4 m; the track drives the first leg and half of the second
    route = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]
    x = np.concatenate([np.linspace(0.0, 2.0, 50), np.full(25, 2.0)])
    y = np.concatenate([np.zeros(50), np.linspace(0.0, 1.0, 25)])
    frac = route_fraction_covered(x, y, route, corridor=0.1, spacing=0.01)
    assert frac == pytest.approx((2.0 + 1.1) / 4.0, abs=0.01)  # + the corridor's reach
    # going near the route's end out of order does not count
    jump_x = np.concatenate([[2.0], x[:10]])
    jump_y = np.concatenate([[2.0], y[:10]])
    assert route_fraction_covered(jump_x, jump_y, route, corridor=0.1) < 0.25


def test_a_detour_round_an_obstacle_on_the_line_still_covers_the_route() -> None:
    # a 6 m straight route; the track swings 1 m to the side for 1.2 m of it (an obstacle
    # on the line) and comes back: covered, unless the gap allowed is shorter than that
    route = [(0.0, 0.0), (6.0, 0.0)]
    x = np.linspace(0.0, 6.0, 601)
    y = np.where((x > 2.4) & (x < 3.6), 1.0, 0.0)
    assert route_fraction_covered(x, y, route, corridor=0.3, spacing=0.01) == pytest.approx(1.0)
    short = route_fraction_covered(x, y, route, corridor=0.3, spacing=0.01, max_gap=0.5)
    assert short == pytest.approx((2.4 + 0.3) / 6.0, abs=0.01)
    # a robot that stops before the end covers no more than it drove
    stop = x <= 4.0
    got = route_fraction_covered(x[stop], y[stop], route, corridor=0.3, spacing=0.01)
    assert got == pytest.approx((4.0 + 0.3) / 6.0, abs=0.01)
