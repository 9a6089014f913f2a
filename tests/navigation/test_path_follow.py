"""The VFH+ path fallback: lookahead point, corridor margin, and when it overrides VFH+."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.messages import LaserScan, Pose2D
from intelligent_lead.navigation.path_follow import (
    PathFallbackVFH,
    PathFollowConfig,
    corridor_margin,
    lookahead_point,
    sweep_distance,
)
from intelligent_lead.navigation.vfh import VFHConfig, VFHPlus


def test_lookahead_point_walks_along_the_polyline() -> None:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    p, k = lookahead_point(path, (0.2, 0.1), 1.0)
    assert k == 0
    assert p == pytest.approx((1.0, 0.0))
    p, k = lookahead_point(path, (0.9, 0.0), 0.5)
    assert k == 1
    assert p == pytest.approx((1.0, 0.5))
    p, _ = lookahead_point(path, (1.0, 0.9), 5.0)
    assert p == pytest.approx((1.0, 1.0))  # the end when the path ends sooner


def test_lookahead_search_window_does_not_shortcut_a_loop() -> None:
    # a U: the far leg passes 0.2 m from the robot, the window keeps the near vertex
    path = np.array(
        [[x, 0.0] for x in np.arange(0, 2.01, 0.1)]
        + [[2.0, 0.2]]
        + [[x, 0.2] for x in np.arange(1.9, -0.01, -0.1)]
    )
    _, k = lookahead_point(path, (0.5, 0.12), 0.3, start_index=4, window=5)
    assert k == 5
    _, k_all = lookahead_point(path, (0.5, 0.12), 0.3, start_index=0, window=0)
    assert k_all > 20  # without the window the far leg (nearer) would win


def test_corridor_margin_closed_form() -> None:
    pts = np.array([[1.0, 0.5], [2.0, -0.4], [-1.0, 0.0]])
    # distances to the segment (0,0)–(3,0): 0.5, 0.4, 1.0 (behind the start)
    assert corridor_margin(pts, (0.0, 0.0), (3.0, 0.0), 0.3, 1) == pytest.approx(0.1)
    # the nearest point is taken for noise with min_points 2: the second one counts
    assert corridor_margin(pts, (0.0, 0.0), (3.0, 0.0), 0.3, 2) == pytest.approx(0.2)
    # three points inside a 0.45 m half width close it
    inside = np.array([[1.0, 0.1], [1.2, -0.2], [2.0, 0.0]])
    assert corridor_margin(inside, (0.0, 0.0), (3.0, 0.0), 0.45, 3) == -math.inf
    assert corridor_margin(inside, (0.0, 0.0), (3.0, 0.0), 0.45, 4) == math.inf
    assert corridor_margin(np.zeros((0, 2)), (0.0, 0.0), (1.0, 0.0), 0.3, 1) == math.inf


def _walls(width: float) -> np.ndarray:
    """Dense points of two walls along x ∈ [0, 2] m at y = ±width/2."""
    x = np.linspace(0.0, 2.0, 401)
    left = np.column_stack([x, np.full_like(x, width / 2)])
    return np.concatenate([left, left * (1.0, -1.0)])


@pytest.mark.parametrize("radius", [0.2, 0.3])
def test_corridor_refuses_a_passage_narrower_than_the_footprint(radius: float) -> None:
    # a passage exactly the footprint's width passes with zero margin; 2 mm narrower is
    # refused whatever min_points (the walls are hit by hundreds of points)
    exact = corridor_margin(_walls(2 * radius), (0.0, 0.0), (1.0, 0.0), radius, 3)
    assert exact == pytest.approx(0.0, abs=1e-12)
    wider = corridor_margin(_walls(2 * radius + 0.1), (0.0, 0.0), (1.0, 0.0), radius, 3)
    assert wider == pytest.approx(0.05)
    narrow = _walls(2 * radius - 0.002)
    for k in (1, 3, 10):
        assert corridor_margin(narrow, (0.0, 0.0), (1.0, 0.0), radius, k) == -math.inf


def test_sweep_distance_closed_form() -> None:
    r = 0.2
    # ahead 1 m, 0.1 m to the side: touched after 1 − √(r² − 0.1²)
    one = np.array([[1.0, 0.1]])
    assert sweep_distance(one, (0.0, 0.0), 0.0, r, 1) == pytest.approx(1.0 - math.sqrt(0.03))
    # the same along a rotated direction from another origin
    c, s = math.cos(2.0), math.sin(2.0)
    moved = np.array([[0.5 + c * 1.0 - s * 0.1, -1.0 + s * 1.0 + c * 0.1]])
    got = sweep_distance(moved, (0.5, -1.0), 2.0, r, 1)
    assert got == pytest.approx(1.0 - math.sqrt(0.03))
    # passed by (side ≥ r), wholly behind, or already overlapped (0)
    assert sweep_distance(np.array([[1.0, 0.25]]), (0.0, 0.0), 0.0, r, 1) == math.inf
    assert sweep_distance(np.array([[-0.3, 0.0]]), (0.0, 0.0), 0.0, r, 1) == math.inf
    assert sweep_distance(np.array([[-0.1, 0.0]]), (0.0, 0.0), 0.0, r, 1) == 0.0
    # min_points: the k-th touch distance
    three = np.array([[0.5, 0.0], [0.8, 0.0], [1.2, 0.0]])
    assert sweep_distance(three, (0.0, 0.0), 0.0, r, 2) == pytest.approx(0.6)
    assert sweep_distance(three, (0.0, 0.0), 0.0, r, 4) == math.inf


def test_admissible_factor_closed_form() -> None:
    f = PathFollowConfig(cruise_speed=1.0, deceleration=0.8, stop_buffer=0.03, reaction_time=0.1)
    # d = 0.5 − 0.03 − 0.6·0.1 = 0.41: v = √(2·0.8·0.41)
    assert f.admissible_factor(0.5, 0.6) == pytest.approx(math.sqrt(2 * 0.8 * 0.41))
    assert f.admissible_factor(0.05, 0.3) == 0.0
    assert f.admissible_factor(math.inf, 1.0) == 1.0
    assert f.admissible_factor(10.0, 0.0) == 1.0


def _gap_scan(
    t: float, gap: float, rng: np.random.Generator, ahead: float, noise: float = 0.02
) -> LaserScan:
    """Two posts ``ahead`` m ahead, ``gap`` m apart (surface to surface), ``noise`` m σ."""
    angles = np.radians(np.arange(-90.0, 90.01, 0.25))
    ranges = np.full(angles.size, np.inf)
    for cy in (gap / 2 + 0.075, -(gap / 2 + 0.075)):
        # a post of radius 0.075 m at (1, cy): ray–circle intersection
        b = np.cos(angles) * ahead + np.sin(angles) * cy
        c = ahead * ahead + cy * cy - 0.075**2
        disc = b * b - c
        hit = disc >= 0
        r = np.where(hit, b - np.sqrt(np.where(hit, disc, 0.0)), np.inf)
        ranges = np.minimum(ranges, r)
    ranges = np.where(np.isfinite(ranges), ranges + rng.normal(0, noise, ranges.size), np.inf)
    return LaserScan(t, float(angles[0]), math.radians(0.25), 0.1, 30.0, ranges)


def _decide(
    vfh: VFHPlus, gap: float, ahead: float = 1.0, noise: float = 0.02
) -> tuple[float | None, float]:
    rng = np.random.default_rng(0)
    pose = Pose2D(0.0, 0.0, 0.0, 0.0)
    result = None
    for k in range(5):
        scan = _gap_scan(0.05 * k, gap, rng, ahead, noise)
        vfh.update_grid(scan, pose, (0.0, 0.0, 0.0))
        result = vfh.evaluate(scan.t, 0.0, 0.0, 0.0, 3.0)
    assert result is not None
    return result.chosen, result.speed_factor


def test_fallback_passes_a_gap_plain_vfh_rejects() -> None:
    # a 0.5 m gap for a 0.2 m robot: VFH+ (r + d_s = 0.3 m, 0.1 m cells) sees it closed
    cfg = VFHConfig(robot_radius=0.2)
    chosen, _ = _decide(VFHPlus(cfg), 0.5)
    assert chosen is None or abs(chosen) > math.radians(10)
    follower = PathFallbackVFH(cfg)
    follower.set_path([(0.0, 0.0), (3.0, 0.0)])
    chosen, _ = _decide(follower, 0.5)
    assert chosen == pytest.approx(0.0, abs=math.radians(10))
    # in the gap (posts 0.2 m ahead) VFH+'s enlarged cells cover the way; the footprint's
    # corridor is open with a margin of about 0.05 m (less the noise of its third-nearest
    # point): factor margin/0.3, floored at 0.2; nothing lies in the footprint's way ahead
    follower = PathFallbackVFH(cfg)
    follower.set_path([(0.0, 0.0), (3.0, 0.0)])
    chosen, factor = _decide(follower, 0.5, ahead=0.2)
    assert follower.fallback_ticks > 0
    assert chosen == pytest.approx(0.0, abs=1e-9)
    assert factor == pytest.approx(0.2)


def test_fallback_refuses_a_gap_narrower_than_the_robot() -> None:
    follower = PathFallbackVFH(VFHConfig(robot_radius=0.2), PathFollowConfig())
    follower.set_path([(0.0, 0.0), (3.0, 0.0)])
    chosen, _ = _decide(follower, 0.25, ahead=0.2)  # 0.25 m < 0.4 m diameter
    assert chosen is None or abs(chosen) > math.radians(10)
    assert follower.fallback_ticks == 0


def test_without_a_path_it_is_plain_vfh() -> None:
    cfg = VFHConfig(robot_radius=0.2)
    a, fa = _decide(VFHPlus(cfg), 1.5)
    b, fb = _decide(PathFallbackVFH(cfg), 1.5)
    assert a == b
    assert fa == fb


def _wall_ahead_scan(distance: float) -> LaserScan:
    """A straight wall ``distance`` m ahead of the scanner, across its whole view."""
    angles = np.radians(np.arange(-135.0, 135.01, 0.25))
    ranges = np.where(np.abs(angles) < math.radians(80), distance / np.cos(angles), np.inf)
    return LaserScan(0.0, float(angles[0]), math.radians(0.25), 0.02, 30.0, ranges)


def test_fallback_turns_on_the_spot_when_the_heading_points_into_an_obstacle() -> None:
    # robot facing +y, a wall 0.22 m ahead (0.02 m beyond its 0.2 m radius); the path runs
    # along +x, where the footprint's corridor is open: the fallback steers along the
    # path but the footprint's travel along the heading (0.02 m, less the 0.03 m stop
    # buffer) admits no forward speed: it turns on the spot
    cfg = VFHConfig(robot_radius=0.2)
    follower = PathFallbackVFH(cfg, PathFollowConfig(cruise_speed=1.0))
    follower.set_path([(0.0, 0.0), (3.0, 0.0)])
    pose = Pose2D(0.0, 0.0, 0.0, math.pi / 2)
    follower.update_grid(_wall_ahead_scan(0.22), pose, (0.0, 0.0, 0.0))
    result = follower.evaluate(0.0, math.pi / 2, 0.0, 0.0, 3.0)
    assert result.chosen is not None
    assert abs(result.chosen) < math.radians(10)
    assert result.speed_factor == 0.0
    # 0.5 m ahead: the admissible speed √(2·1·(0.3 − 0.03)) caps nothing below 1
    far = PathFallbackVFH(cfg, PathFollowConfig(cruise_speed=1.0))
    far.set_path([(0.0, 0.0), (3.0, 0.0)])
    far.update_grid(_wall_ahead_scan(0.5), pose, (0.0, 0.0, 0.0))
    assert far.evaluate(0.0, math.pi / 2, 0.0, 0.0, 3.0).speed_factor > 0.0


@pytest.mark.parametrize(("gap", "passes"), [(0.4, True), (0.41, True), (0.39, False)])
def test_fallback_gap_exactly_the_footprint_passes(gap: float, passes: bool) -> None:
    # noise-free posts 0.2 m ahead, surface to surface ``gap`` m apart, robot 0.4 m wide
    follower = PathFallbackVFH(VFHConfig(robot_radius=0.2))
    follower.set_path([(0.0, 0.0), (3.0, 0.0)])
    chosen, factor = _decide(follower, gap, ahead=0.2, noise=0.0)
    if passes:
        assert follower.fallback_ticks > 0
        assert chosen == pytest.approx(0.0, abs=1e-9)
        assert factor > 0.0
    else:
        assert follower.fallback_ticks == 0


def _empty_scan() -> LaserScan:
    angles = np.radians(np.arange(-135.0, 135.01, 0.25))
    return LaserScan(
        0.0, float(angles[0]), math.radians(0.25), 0.02, 30.0, np.full(angles.size, np.inf)
    )


def test_known_obstacles_are_tested_without_ignoring_a_point() -> None:
    # the laser sees nothing; one known outline point 0.15 m ahead, 0.195 m to the side
    # (5 mm inside the 0.2 m footprint's band): the footprint touches it after
    # 0.15 − √(0.2² − 0.195²); the admissible speed is √(2·1·(that − 0.03)) of 1 m/s.
    # A single laser point there would be taken for noise (min_points 3).
    cfg = VFHConfig(robot_radius=0.2)
    follow = PathFollowConfig(cruise_speed=1.0, deceleration=1.0, reaction_time=0.0)
    pose = Pose2D(0.0, 0.0, 0.0, 0.0)
    plain = PathFallbackVFH(cfg, follow)
    plain.set_path([(0.0, 0.0), (3.0, 0.0)])
    plain.update_grid(_empty_scan(), pose, (0.0, 0.0, 0.0))
    assert plain.evaluate(0.0, 0.0, 0.0, 0.0, 3.0).speed_factor == pytest.approx(1.0)
    known = PathFallbackVFH(cfg, follow)
    known.set_path([(0.0, 0.0), (3.0, 0.0)])
    known.set_known_obstacles(np.array([[0.15, 0.195]]))
    known.update_grid(_empty_scan(), pose, (0.0, 0.0, 0.0))
    touch = 0.15 - math.sqrt(0.2**2 - 0.195**2)
    expected = math.sqrt(2.0 * (touch - 0.03))
    assert known.evaluate(0.0, 0.0, 0.0, 0.0, 3.0).speed_factor == pytest.approx(expected)
