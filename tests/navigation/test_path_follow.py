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
    # three points inside a 0.45 m half width close it
    inside = np.array([[1.0, 0.1], [1.2, -0.2], [2.0, 0.0]])
    assert corridor_margin(inside, (0.0, 0.0), (3.0, 0.0), 0.45, 3) == -math.inf
    assert corridor_margin(inside, (0.0, 0.0), (3.0, 0.0), 0.45, 4) < 0
    assert corridor_margin(np.zeros((0, 2)), (0.0, 0.0), (1.0, 0.0), 0.3, 1) == math.inf


def _gap_scan(t: float, gap: float, rng: np.random.Generator, ahead: float) -> LaserScan:
    """Two posts ``ahead`` m ahead, ``gap`` m apart (surface to surface), 2 cm noise."""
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
    ranges = np.where(np.isfinite(ranges), ranges + rng.normal(0, 0.02, ranges.size), np.inf)
    return LaserScan(t, float(angles[0]), math.radians(0.25), 0.1, 30.0, ranges)


def _decide(vfh: VFHPlus, gap: float, ahead: float = 1.0) -> tuple[float | None, float]:
    rng = np.random.default_rng(0)
    pose = Pose2D(0.0, 0.0, 0.0, 0.0)
    result = None
    for k in range(5):
        scan = _gap_scan(0.05 * k, gap, rng, ahead)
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
    # in the gap (posts 0.2 m ahead) VFH+'s enlarged cells cover the way; the corridor
    # is open with a margin of 0.05 m beyond the radius: factor 0.05/0.3, floored at 0.2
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
