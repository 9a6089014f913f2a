"""Laser model against the UTM-30LX numbers it claims (module docstring of sensors_laser)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from intelligent_lead.errors import TimestampError
from intelligent_lead.messages import Frame
from intelligent_lead.sim.robot import pose_matrix
from intelligent_lead.sim.sensors_laser import LaserConfig, LaserScanner
from intelligent_lead.sim.world import Cylinder, Wall, World


def _ring_world(radius: float) -> World:
    """A 64-gon of walls around the origin (every beam has an echo)."""
    k = np.linspace(0, 2 * np.pi, 65)
    pts = radius * np.stack([np.cos(k), np.sin(k)], axis=1)
    walls = tuple(Wall(*pts[i], *pts[i + 1]) for i in range(64))
    return World(walls=walls)


def test_defaults_are_the_datasheet() -> None:
    cfg = LaserConfig()
    assert cfg.n_beams == 1081
    assert cfg.angles[0] == pytest.approx(math.radians(-135))
    assert cfg.angles[-1] == pytest.approx(math.radians(135))
    assert cfg.rate_hz == 40.0
    scan = LaserScanner(cfg, np.random.default_rng(0)).measure(
        0.0, _ring_world(5.0), pose_matrix(0, 0, 0.3, 0, 0, 0)
    )
    assert scan.ranges.size == 1081
    assert scan.frame is Frame.LASER
    assert scan.scan_time == pytest.approx(0.025)


def test_range_noise_within_chi_square_bounds() -> None:
    cfg = LaserConfig(dropout_probability=0.0)
    world = World(walls=(Wall(4.0, -50.0, 4.0, 50.0),))
    sensor = LaserScanner(cfg, np.random.default_rng(11))
    tf = pose_matrix(0, 0, 0.3, 0, 0, 0)
    truth = sensor.true_ranges(world, tf)
    errs = []
    for k in range(20):
        r = sensor.measure(k * 0.025, world, tf).ranges
        ok = truth <= 10.0  # the near band (beyond 10 m the far sigma applies)
        errs.append(r[ok] - truth[ok])
    e = np.concatenate(errs)
    n = e.size
    s2 = float(np.sum(e**2))
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n)
    assert lo * 0.03**2 < s2 < hi * 0.03**2
    assert abs(float(np.mean(e))) < 4 * 0.03 / math.sqrt(n)


def test_far_noise_uses_the_far_sigma() -> None:
    cfg = LaserConfig(dropout_probability=0.0)
    world = World(walls=(Wall(15.0, -50.0, 15.0, 50.0),))
    sensor = LaserScanner(cfg, np.random.default_rng(2))
    tf = pose_matrix(0, 0, 0.3, 0, 0, 0)
    truth = sensor.true_ranges(world, tf)
    ok = np.isfinite(truth)
    assert np.all(truth[ok] > 10.0)
    e = np.concatenate([sensor.measure(k, world, tf).ranges[ok] - truth[ok] for k in range(20)])
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], e.size)
    assert lo * 0.05**2 < float(np.sum(e**2)) < hi * 0.05**2


def test_max_range_and_empty_space_are_inf() -> None:
    sensor = LaserScanner(LaserConfig(), np.random.default_rng(0))
    far = World(walls=(Wall(40.0, -100.0, 40.0, 100.0),))
    scan = sensor.measure(0.0, far, pose_matrix(0, 0, 0.3, 0, 0, 0))
    assert np.all(np.isinf(scan.ranges))


def test_surface_nearer_than_range_min_is_an_error_reading() -> None:
    # REP 117 / Hokuyo: too near to measure is an error reading below range_min, not "no echo"
    sensor = LaserScanner(LaserConfig(), np.random.default_rng(0))
    world = World(cylinders=(Cylinder(0.35, 0.0, 0.3),))  # surface 0.05 m ahead of the laser
    scan = sensor.measure(0.0, world, pose_matrix(0, 0, 0.3, 0, 0, 0))
    assert scan.ranges[540] == pytest.approx(0.05)
    assert scan.ranges[540] < scan.range_min
    # beams that see nothing within 30 m stay inf (free space), beams that hit stay ≥ range_min
    echoes = scan.ranges[np.isfinite(scan.ranges)]
    assert np.all((echoes < scan.range_min) | (echoes >= scan.range_min))
    assert np.isinf(scan.ranges[0])


def test_dropout_frequency_binomial() -> None:
    p = 0.05
    sensor = LaserScanner(LaserConfig(dropout_probability=p), np.random.default_rng(4))
    world = _ring_world(5.0)
    tf = pose_matrix(0, 0, 0.3, 0, 0, 0)
    n_inf = sum(int(np.sum(np.isinf(sensor.measure(k, world, tf).ranges))) for k in range(10))
    n = 10 * 1081
    lo, hi = stats.binom.ppf([0.0005, 0.9995], n, p)
    assert lo <= n_inf <= hi


def test_pitched_scan_hits_floor_at_h_over_tan() -> None:
    h, pitch = 0.35, math.radians(3.0)
    sensor = LaserScanner(LaserConfig(), np.random.default_rng(0))
    r = sensor.true_ranges(World(), pose_matrix(0, 0, h, 0.0, pitch, 0.0))
    mid = 540  # beam at 0 rad, straight ahead
    assert r[mid] == pytest.approx(h / math.sin(pitch))  # slant range
    assert r[mid] * math.cos(pitch) == pytest.approx(h / math.tan(pitch))  # on the floor
    # Beams at ±90° stay level (pitch is about the laser's y axis): no echo.
    assert math.isinf(r[180])
    assert math.isinf(r[900])


def test_scan_is_in_the_laser_frame() -> None:
    world = World(cylinders=(Cylinder(2.0, 3.0, 0.5),))
    sensor = LaserScanner(LaserConfig(), np.random.default_rng(0))
    # The laser at (2, 0) facing +y sees the cylinder straight ahead at 2.5 m.
    r = sensor.true_ranges(world, pose_matrix(2.0, 0.0, 0.3, 0, 0, math.pi / 2))
    assert r[540] == pytest.approx(2.5)


def test_time_must_not_go_backwards() -> None:
    sensor = LaserScanner(LaserConfig(), np.random.default_rng(0))
    sensor.measure(1.0, World(), pose_matrix(0, 0, 0.3, 0, 0, 0))
    with pytest.raises(TimestampError, match="backwards"):
        sensor.measure(0.5, World(), pose_matrix(0, 0, 0.3, 0, 0, 0))
