"""VFH+ stages against hand-computed small cases (Ulrich & Borenstein 1998)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import ConfigurationError, FrameError
from intelligent_lead.messages import Frame, LaserScan, Pose2D
from intelligent_lead.navigation.vfh import (
    CandidateKind,
    Valley,
    VFHConfig,
    VFHPlus,
    binary_histogram,
    candidate_sectors,
    find_valleys,
    masked_histogram,
    primary_histogram,
    sector_distance,
    select_candidate,
    turning_limits,
    window_geometry,
)

CFG = VFHConfig()
GEO = window_geometry(CFG)
W = CFG.window_cells
C = W // 2
# d_max = √2 · 16 · 0.1 m, so d_max² = 5.12 m² and b = (a − 1)/d_max² = 1/5.12 = 0.1953125.
B = 0.1953125


def _one_cell(row: int, col: int, certainty: float = 10.0) -> np.ndarray:
    g = np.zeros((W, W))
    g[row, col] = certainty
    return g


def test_one_cell_ahead_sector_magnitude_enlargement() -> None:
    # 1.2 m along +x: β = 0, γ = asin(0.5/1.2) = 24.62° → sectors −4..4 (±20°), not ±25°.
    h = primary_histogram(_one_cell(C, C + 12), GEO, 72)
    m = 10.0**2 * (2.0 - B * 1.2**2)  # c² (a − b d²) = 100 · 1.71875
    assert m == pytest.approx(171.875)
    expected = np.zeros(72)
    expected[[68, 69, 70, 71, 0, 1, 2, 3, 4]] = m
    np.testing.assert_allclose(h, expected, rtol=1e-12)


def test_one_cell_diagonal_includes_exact_borders() -> None:
    # (+0.5, +0.5) m: d = 0.7071 m, β = 45°, γ = asin(0.5/0.7071) = 45° → sectors 0..18 inclusive.
    h = primary_histogram(_one_cell(C + 5, C + 5, 3.0), GEO, 72)
    m = 9.0 * (2.0 - B * 0.5)
    assert set(np.flatnonzero(h)) == set(range(19))
    np.testing.assert_allclose(h[:19], m)


def test_cell_inside_enlargement_blocks_half_plane() -> None:
    # 0.3 m to the left (+y) < r_{r+s} = 0.5 m: γ = 90°, so sectors 0..36 (0°..180°).
    h = primary_histogram(_one_cell(C + 3, C), GEO, 72)
    assert set(np.flatnonzero(h)) == set(range(37))


def test_robot_cell_is_ignored() -> None:
    assert not primary_histogram(_one_cell(C, C), GEO, 72).any()


def _naive_primary(grid: np.ndarray, cfg: VFHConfig) -> np.ndarray:
    """VFH+ eq. 1–5 written cell by cell, sector by sector."""
    n = cfg.sectors
    alpha = 2 * math.pi / n
    d_max = math.sqrt(2) * (cfg.window_cells // 2) * cfg.resolution
    b = (cfg.magnitude_a - 1) / d_max**2
    h = np.zeros(n)
    c0 = cfg.window_cells // 2
    for i in range(cfg.window_cells):
        for j in range(cfg.window_cells):
            if grid[i, j] == 0 or (i == c0 and j == c0):
                continue
            dx, dy = (j - c0) * cfg.resolution, (i - c0) * cfg.resolution
            d = math.hypot(dx, dy)
            beta = math.atan2(dy, dx)
            r = cfg.enlargement_radius
            gamma = math.pi / 2 if d <= r else math.asin(r / d)
            m = grid[i, j] ** 2 * (cfg.magnitude_a - b * d * d)
            for k in range(n):
                diff = abs((k * alpha - beta + math.pi) % (2 * math.pi) - math.pi)
                if diff <= gamma + 1e-7:
                    h[k] += m
    return h


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31))
def test_primary_matches_cell_by_cell_definition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random((W, W)) < 0.03, rng.integers(1, 16, (W, W)), 0).astype(float)
    np.testing.assert_allclose(
        primary_histogram(grid, GEO, 72), _naive_primary(grid, CFG), rtol=1e-9
    )


def test_binary_hysteresis() -> None:
    primary = np.array([50.0, 150.0, 150.0, 300.0, 300.0, 50.0])
    previous = np.array([True, True, False, False, True, False])
    out = binary_histogram(primary, previous, 100.0, 250.0)
    np.testing.assert_array_equal(out, [False, True, False, True, True, False])


def test_turning_circle_masks_right_side() -> None:
    # Heading 0, r = v/ω_max = 1 m. Right centre (0, −1), left centre (0, +1), reach 1 + 0.5.
    # Cell at (0.5, −1.0): 0.5 m from the right centre (blocks), 2.06 m from the left (not).
    grid = _one_cell(C - 10, C + 5, 10.0)
    phi_r, phi_l = turning_limits(grid, GEO, 0.0, 1.0, 0.5, 5.0)
    assert phi_r == pytest.approx(math.atan2(-1.0, 0.5))  # −63.43°
    assert phi_l == pytest.approx(math.pi)
    masked = masked_histogram(np.zeros(72, dtype=bool), 0.0, phi_r, phi_l)
    assert not masked[60]  # −60° still reachable
    assert masked[59]
    assert masked[40]
    assert not masked[:37].any()  # the whole left side is open
    # At rest the circles shrink to the robot: 1.118 m > r_{r+s}, nothing is masked.
    assert turning_limits(grid, GEO, 0.0, 0.0, 0.5, 5.0) == (-math.pi, math.pi)
    # Below the certainty threshold the cell does not mask.
    assert turning_limits(grid, GEO, 0.0, 1.0, 0.5, 10.0) == (-math.pi, math.pi)


def test_turning_circle_left_with_rotated_heading() -> None:
    # Heading 90°: left centre at (−1, 0); a cell at (−1.0, 0.5) is 0.5 m from it.
    grid = _one_cell(C + 5, C - 10, 10.0)
    phi_r, phi_l = turning_limits(grid, GEO, math.pi / 2, 1.0, 0.5, 5.0)
    assert phi_r == pytest.approx(-math.pi)
    assert phi_l == pytest.approx(math.atan2(0.5, -1.0) - math.pi / 2)


def test_find_valleys_with_wrap() -> None:
    masked = np.ones(12, dtype=bool)
    masked[[10, 11, 0, 1]] = False
    masked[[5, 6]] = False
    assert set(find_valleys(masked)) == {Valley(10, 1, 4), Valley(5, 6, 2)}
    assert find_valleys(np.ones(12, dtype=bool)) == ()
    assert find_valleys(np.zeros(12, dtype=bool)) == (Valley(0, 11, 12),)


def test_candidates_wide_narrow_target() -> None:
    wide = Valley(10, 40, 31)  # border difference 30 > S_max = 16
    c = candidate_sectors((wide,), 25.0, 16, 72)
    assert c == [
        (18.0, CandidateKind.WIDE_RIGHT),
        (32.0, CandidateKind.WIDE_LEFT),
        (25.0, CandidateKind.TARGET),
    ]
    assert len(candidate_sectors((wide,), 15.0, 16, 72)) == 2  # target outside [18, 32]
    narrow = Valley(10, 20, 11)
    assert candidate_sectors((narrow,), 0.0, 16, 72) == [(15.0, CandidateKind.NARROW)]
    wrapped = Valley(65, 12, 20)  # 65..71, 0..12: difference 19
    got = candidate_sectors((wrapped,), 0.0, 16, 72)
    assert got[:2] == [(1.0, CandidateKind.WIDE_RIGHT), (4.0, CandidateKind.WIDE_LEFT)]
    assert (0.0, CandidateKind.TARGET) not in got  # 0 lies before c_r = 1
    assert candidate_sectors((Valley(0, 71, 72),), 7.5, 16, 72) == [(7.5, CandidateKind.TARGET)]


def test_cost_weights() -> None:
    assert sector_distance(70.0, 2.0, 72) == 4.0
    assert sector_distance(2.0, 70.0, 72) == 4.0
    cands = [(2.0, CandidateKind.NARROW), (8.0, CandidateKind.NARROW)]
    out = select_candidate(cands, 0.0, 10.0, 10.0, CFG)
    # g = 5Δt + 1Δh + 0.5Δp: 5·2 + 8 + 4 = 22 and 5·8 + 2 + 1 = 43.
    assert [c.cost for c in out] == [22.0, 43.0]
    assert out[0].direction == pytest.approx(2 * 5 * math.pi / 180)


def test_weights_must_be_goal_oriented() -> None:
    with pytest.raises(ConfigurationError, match="μ1 > μ2 \\+ μ3"):
        VFHConfig(mu_target=1.5, mu_heading=1.0, mu_previous=0.5)
    with pytest.raises(ConfigurationError, match="odd"):
        VFHConfig(window_cells=32)
    with pytest.raises(ConfigurationError, match="scan_fov"):
        VFHConfig(scan_fov=(1.0, -1.0))


def _scan(ranges: np.ndarray, angle_min: float, inc: float, t: float = 0.0) -> LaserScan:
    return LaserScan(
        t=t, angle_min=angle_min, angle_increment=inc, range_min=0.1, range_max=30.0, ranges=ranges
    )


def test_grid_update_hits_and_clearing() -> None:
    vfh = VFHPlus()
    pose = Pose2D(0.0, 0.05, 0.05, 0.0)  # centre of global cell (0, 0)
    grid = np.zeros((W, W))
    grid[C, C + 5] = 10.0  # 0.5 m ahead: will be seen as free
    vfh.set_certainty(grid, (0, 0))
    scan = _scan(np.array([1.0]), 0.0, 0.01)  # one beam straight ahead, echo at 1.0 m
    vfh.update_grid(scan, pose, (0.0, 0.0, 0.0))
    g = vfh.certainty
    assert g[C, C + 10] == CFG.certainty_increment  # end point at x = 1.05 → cell +10
    assert g[C, C + 5] == 10.0 - CFG.certainty_decrement
    for _ in range(10):
        vfh.update_grid(scan, pose, (0.0, 0.0, 0.0))
    assert vfh.certainty[C, C + 10] == CFG.certainty_max


def test_fov_limits_used_beams() -> None:
    vfh = VFHPlus()
    pose = Pose2D(0.0, 0.05, 0.05, 0.0)
    # A beam at −100° (outside −90…+90°) and one at +100° are ignored.
    scan = _scan(np.array([1.0, 1.0]), -100 * math.pi / 180, 200 * math.pi / 180)
    vfh.update_grid(scan, pose, (0.0, 0.0, 0.0))
    assert not vfh.certainty.any()


def test_window_follows_robot_by_whole_cells() -> None:
    vfh = VFHPlus()
    grid = np.zeros((W, W))
    grid[C, C - 5] = 7.0  # 0.5 m behind the robot (outside the laser's field of view)
    vfh.set_certainty(grid, (0, 0))
    empty = _scan(np.full(181, np.inf), -math.pi / 2, math.pi / 180)
    vfh.update_grid(empty, Pose2D(0.0, 0.25, 0.05, 0.0), (0.0, 0.0, 0.0))  # moved 2 cells +x
    g = vfh.certainty
    assert g[C, C - 7] == 7.0
    assert g.sum() == 7.0


def test_decide_picks_the_gap_and_reports_stages() -> None:
    vfh = VFHPlus()
    n = 1081
    a0, inc = -3 * math.pi / 4, 1.5 * math.pi / (n - 1)
    ang = a0 + inc * np.arange(n)
    with np.errstate(divide="ignore"):
        r = np.where(np.cos(ang) > 0.05, 1.2 / np.cos(ang), np.inf)
    y = r * np.sin(ang)
    r = np.where((y > 0.4) & (y < 2.0), np.inf, r)  # an opening to the left
    r = np.where(r > 25, np.inf, r)
    scan = _scan(r, a0, inc)
    pose = Pose2D(0.0, 0.05, 0.05, 0.0)
    for _ in range(4):
        res = vfh.decide(scan, pose, (0.0, 0.0, 0.0), 0.0, 0.3)
    assert res.chosen is not None
    assert 0.3 < res.chosen < math.pi / 2  # to the left, into the opening
    assert res.primary[0] > CFG.threshold_high
    assert res.binary[0]
    assert res.masked[0]
    assert res.grid.shape == (W, W)
    assert not res.grid.flags.writeable
    assert min(res.candidates, key=lambda c: c.cost).direction == res.chosen
    assert 0.0 <= res.speed_factor <= 1.0


def test_decide_free_space_goes_to_target() -> None:
    vfh = VFHPlus()
    scan = _scan(np.full(181, np.inf), -math.pi / 2, math.pi / 180)
    res = vfh.decide(scan, Pose2D(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, 0.5)
    assert res.chosen == pytest.approx(1.0)
    assert res.speed_factor == 1.0
    assert res.nearest_obstacle == math.inf


def test_decide_blocked_everywhere() -> None:
    vfh = VFHPlus()
    grid = np.zeros((W, W))
    for k in range(0, 360, 10):
        a = math.radians(k)
        grid[C + round(3 * math.sin(a)), C + round(3 * math.cos(a))] = 15.0
    vfh.set_certainty(grid, (0, 0))
    res = vfh.evaluate(0.0, 0.0, 0.0, 0.0)
    assert res.blocked
    assert res.chosen is None
    assert res.speed_factor == 0.0


def test_pose_must_be_world() -> None:
    vfh = VFHPlus()
    scan = _scan(np.full(3, np.inf), 0.0, 0.1)
    with pytest.raises(FrameError):
        vfh.decide(scan, Pose2D(0.0, 0.0, 0.0, 0.0, Frame.BASE), (0.0, 0.0, 0.0), 0.0, 0.0)


def test_target_in_front_of_a_wall_is_a_candidate() -> None:
    # A wall 1.3 m to the left (+y) blocks the target sector (90°) in the full histogram, but
    # the target is only 0.5 m away: nearer than the wall minus r_{r+s}, so it is reachable.
    vfh = VFHPlus()
    grid = np.zeros((W, W))
    grid[C + 13, :] = 15.0
    vfh.set_certainty(grid, (0, 0))
    far = vfh.evaluate(0.0, 0.0, math.pi / 2, 0.0)
    assert far.masked[18]
    assert CandidateKind.TARGET not in {c.kind for c in far.candidates}
    vfh.reset()
    vfh.set_certainty(grid, (0, 0))
    near = vfh.evaluate(0.0, 0.0, math.pi / 2, 0.0, target_distance=0.5)
    assert near.chosen == pytest.approx(math.pi / 2)
    assert near.speed_factor > 0.0


def test_clearing_works_across_a_wide_scan() -> None:
    # A 270° scan starting at −135°: a beam at +120° (beyond 180° from the first beam)
    # still clears the cells it passes through when the field of view allows it.
    vfh = VFHPlus(VFHConfig(scan_fov=(-math.pi, math.pi)))
    grid = np.zeros((W, W))
    a = math.radians(120.0)
    row, col = C + round(0.8 * math.sin(a) / 0.1), C + round(0.8 * math.cos(a) / 0.1)
    grid[row, col] = 10.0
    vfh.set_certainty(grid, (0, 0))
    n = 1081
    scan = _scan(np.full(n, np.inf), -3 * math.pi / 4, 1.5 * math.pi / (n - 1))
    vfh.update_grid(scan, Pose2D(0.0, 0.05, 0.05, 0.0), (0.0, 0.0, 0.0))
    assert vfh.certainty[row, col] == 10.0 - CFG.certainty_decrement


def _beside_a_post() -> np.ndarray:
    # a 0.3 m post 0.6–0.8 m north of the robot (cells of x ∈ ±0.1 m, y ∈ 0.6..0.8 m)
    g = np.zeros((W, W))
    g[C + 6 : C + 9, C - 1 : C + 2] = 15.0
    return g


@pytest.mark.parametrize(
    ("spot", "speed", "turns_to_target"),
    [(None, 0.16, False), (0.2, 0.16, True), (0.2, 0.3, False)],
)
def test_a_slow_robot_turns_on_the_spot_toward_a_target_beside_a_post(
    spot: float | None, speed: float, turns_to_target: bool
) -> None:
    # Heading 128° with the target at 10° (a right turn of 118°). The post is at 90°,
    # 0.6 m away: its cells (±0.1 m wide) enlarged by r_{r+s} = 0.5 m block
    # 80.5° − asin(0.5/0.608) = 25° up to 155°, so the target's sector is free in the
    # binary histogram. At 0.16 m/s the right
    # turning circle (radius 0.16/0.8 = 0.2 m, centre 0.2 (sin θ, −cos θ) = (0.158, 0.123))
    # passes 0.50 m < 0.2 + 0.5 m from the post's nearest cell (0, 0.6): VFH+ eq. 7–9 mask
    # the whole right side beyond −38°, and plain VFH+ picks a valley on the far side.
    # A turn on the spot (radius 0) keeps clear of a post 0.6 m away, so with
    # spot_turn_speed ≥ the speed the target is the choice.
    cfg = VFHConfig(max_yaw_rate=0.8, spot_turn_speed=spot)
    vfh = VFHPlus(cfg)
    vfh.set_certainty(_beside_a_post(), (25, 10))
    heading, target = math.radians(128.0), math.radians(10.0)
    res = vfh.evaluate(0.0, heading, target, speed)
    assert res.chosen is not None
    turn = math.remainder(res.chosen - heading, 2 * math.pi)
    if turns_to_target:
        # the valley 155°..25° is wide: VFH+'s candidate keeps S_max/2 = 40° from its
        # border at 25°, i.e. −15°, turning right toward the target
        assert res.turning_radius == 0.0
        assert turn < 0
        assert math.degrees(res.chosen) == pytest.approx(-15.0)
    else:
        assert res.turning_radius == pytest.approx(speed / 0.8)
        assert turn > math.radians(90.0)  # left, the long way round
    with pytest.raises(ConfigurationError, match="spot_turn_speed"):
        VFHConfig(spot_turn_speed=-0.1)
