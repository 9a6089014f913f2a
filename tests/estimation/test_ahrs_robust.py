"""Robust AHRS: closed forms, scipy references, disturbances, and real BROAD recordings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter
from scipy.spatial.transform import Rotation

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.estimation.ahrs_robust import (
    RobustAHRS,
    RobustAHRSConfig,
    _butterworth,
    estimate_attitude,
)
from intelligent_lead.messages import Frame

G = 9.80665
FIELD_ENU = np.array([0.0, 20.0, -45.0])  # µT: north and down (dip ≈ 66°)


def _angle_deg(q: np.ndarray, truth: Rotation) -> np.ndarray:
    est = Rotation.from_quat(np.roll(q, -1, axis=-1))  # scipy is scalar last
    return np.degrees((est * truth.inv()).magnitude())


def _static(truth: Rotation, n: int, rate: float = 100.0) -> tuple[np.ndarray, ...]:
    t = np.arange(n) / rate
    acc = np.tile(truth.inv().apply([0.0, 0.0, G]), (n, 1))
    mag = np.tile(truth.inv().apply(FIELD_ENU), (n, 1))
    return t, np.zeros((n, 3)), acc, mag


@pytest.mark.parametrize("tau", [0.5, 3.0])
def test_butterworth_matches_scipy(tau: float) -> None:
    ts = 1.0 / 286.0
    b0, a1, a2 = _butterworth(tau, ts)
    b, a = butter(2, math.sqrt(2.0) / (2.0 * math.pi * tau), fs=1.0 / ts)
    np.testing.assert_allclose([b0, 2 * b0, b0], b, rtol=1e-9)
    np.testing.assert_allclose([1.0, a1, a2], a, rtol=1e-9)


def test_static_attitude_from_gravity_and_field() -> None:
    truth = Rotation.from_euler("ZYX", [40.0, 15.0, -25.0], degrees=True)
    t, gyr, acc, mag = _static(truth, 1500)
    track = estimate_attitude(t, gyr, acc, mag, RobustAHRSConfig(frame=Frame.ENU))
    assert _angle_deg(track.q[-1], truth) < 0.01
    assert track.rest[-1]


def test_ned_output_is_enu_mapped() -> None:
    truth = Rotation.from_euler("ZYX", [40.0, 15.0, -25.0], degrees=True)
    t, gyr, acc, mag = _static(truth, 500)
    enu = estimate_attitude(t, gyr, acc, mag, RobustAHRSConfig(frame=Frame.ENU))
    ned = estimate_attitude(t, gyr, acc, mag, RobustAHRSConfig(frame=Frame.NED))
    enu_to_ned = Rotation.from_matrix([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    assert _angle_deg(ned.q[-1], enu_to_ned * truth) < 0.01
    assert _angle_deg(enu.q[-1], truth) < 0.01


def test_constant_rate_about_gravity_is_exact() -> None:
    """Rotation about the vertical: gravity is fixed in the body, so no correction acts."""
    rate, n, w = 100.0, 1000, math.radians(30.0)
    t = np.arange(n) / rate
    gyr = np.tile([0.0, 0.0, w], (n, 1))
    acc = np.tile([0.0, 0.0, G], (n, 1))
    track = estimate_attitude(t, gyr, acc, None, RobustAHRSConfig(frame=Frame.ENU))
    truth = Rotation.from_rotvec(np.outer(t, [0.0, 0.0, w]))
    assert float(np.max(_angle_deg(track.q, truth))) < 1e-6


def test_bias_at_rest_is_estimated() -> None:
    bias = np.radians([0.3, -0.2, 0.4])
    truth = Rotation.from_euler("ZYX", [10.0, 5.0, 5.0], degrees=True)
    t, gyr, acc, _ = _static(truth, 3000)
    track = estimate_attitude(t, gyr + bias, acc, None, RobustAHRSConfig(frame=Frame.ENU))
    np.testing.assert_allclose(track.gyro_bias[-1], bias, atol=math.radians(0.01))
    est = Rotation.from_quat(np.roll(track.q, -1, axis=-1))
    up_est = est.inv().apply([0.0, 0.0, 1.0])
    up_true = truth.inv().apply([0.0, 0.0, 1.0])
    assert math.degrees(math.acos(min(1.0, float(up_est[-1] @ up_true)))) < 0.1
    # 6-D: the heading (relative to the start) stops drifting once the bias is known
    assert float(_angle_deg(track.q[-1], est[1500])) < 0.05


def test_horizontal_acceleration_does_not_tilt() -> None:
    """±5 m/s² shaking at 1 Hz (a fast translation): the tilt stays within half a degree.

    (The first seconds after the initial averaging hold the low-pass's start-up ringing.)
    """
    rate, n = 100.0, 3000
    t = np.arange(n) / rate
    truth = Rotation.from_euler("ZYX", [0.0, 10.0, 0.0], degrees=True)
    a_world = np.column_stack((5.0 * np.sin(2 * np.pi * t), np.zeros(n), np.zeros(n)))
    acc = truth.inv().apply(a_world + np.array([0.0, 0.0, G]))
    track = estimate_attitude(t, np.zeros((n, 3)), acc, None, RobustAHRSConfig(frame=Frame.ENU))
    assert float(np.max(_angle_deg(track.q[1500:], truth))) < 0.5


def test_magnetic_disturbance_is_rejected_then_recovered() -> None:
    truth = Rotation.from_euler("ZYX", [30.0, 0.0, 0.0], degrees=True)
    n, rate = 6000, 100.0
    t, gyr, acc, mag = _static(truth, n, rate)
    near = (t >= 20.0) & (t < 30.0)
    mag = mag.copy()
    mag[near] += truth.inv().apply([30.0, 0.0, 0.0])  # a magnet beside the sensor
    robust = estimate_attitude(t, gyr, acc, mag, RobustAHRSConfig(frame=Frame.ENU))
    naive = estimate_attitude(
        t, gyr, acc, mag, RobustAHRSConfig(frame=Frame.ENU, mag_rejection=False)
    )
    err_robust = _angle_deg(robust.q, truth)
    err_naive = _angle_deg(naive.q, truth)
    assert robust.mag_disturbed[near].mean() > 0.9
    assert float(np.max(err_robust)) < 0.5
    assert float(np.max(err_naive[near])) > 5.0
    assert not robust.mag_disturbed[-1]


def test_heading_variance_grows_without_magnetometer() -> None:
    rate, n, w = 100.0, 6000, math.radians(30.0)
    t = np.arange(n) / rate
    gyr = np.tile([0.0, 0.0, w], (n, 1))
    acc = np.tile([0.0, 0.0, G], (n, 1))
    cfg = RobustAHRSConfig(frame=Frame.ENU)
    var = estimate_attitude(t, gyr, acc, None, cfg).attitude_variance
    heading = var[:, 2]
    assert np.all(np.diff(heading) >= 0)
    # the bias uncertainty dominates: the heading variance grows about quadratically
    assert heading[-1] / heading[n // 2] > 3.0
    # bias 1-σ over the horizon bounds it from above (Cauchy–Schwarz on the cross term)
    assert heading[-1] <= (cfg.bias_sigma_init * t[-1]) ** 2 + n * (cfg.gyro_noise / rate) ** 2
    # the accelerometer holds the tilt near its floor (raised a little by the bias term)
    assert cfg.tilt_floor**2 <= var[-1, 0] <= (2.0 * cfg.tilt_floor) ** 2


def test_streaming_matches_batch() -> None:
    rng = np.random.default_rng(5)
    n = 400
    t = np.cumsum(np.full(n, 0.01))
    gyr = 0.3 * rng.standard_normal((n, 3))
    acc = np.array([0.0, 0.0, G]) + 0.5 * rng.standard_normal((n, 3))
    mag = FIELD_ENU + rng.standard_normal((n, 3))
    cfg = RobustAHRSConfig(sample_rate=100.0)
    batch = estimate_attitude(t, gyr, acc, mag, cfg)
    f = RobustAHRS(cfg)
    stream = np.array([f.update(t[k], gyr[k], acc[k], mag[k]) for k in range(n)])
    np.testing.assert_allclose(stream, batch.q, atol=1e-12)
    np.testing.assert_allclose(f.gyro_bias, batch.gyro_bias[-1], atol=1e-15)


def test_streaming_rate_from_first_step() -> None:
    truth = Rotation.from_euler("ZYX", [-50.0, 5.0, 20.0], degrees=True)
    t, gyr, acc, mag = _static(truth, 800)
    f = RobustAHRS(RobustAHRSConfig(frame=Frame.ENU))
    for k in range(t.size):
        f.update(t[k], gyr[k], acc[k], mag[k])
    assert _angle_deg(f.q, truth) < 0.05
    with pytest.raises(TimestampError):
        f.update(t[-1], gyr[0], acc[0], mag[0])


def test_bad_input() -> None:
    t, gyr, acc, mag = _static(Rotation.identity(), 10)
    with pytest.raises(TimestampError):
        estimate_attitude(t[::-1].copy(), gyr, acc, mag)
    with pytest.raises(InvalidInputError):
        estimate_attitude(t, gyr[:, :2], acc, mag)
    bad = acc.copy()
    bad[3, 1] = np.nan
    with pytest.raises(InvalidInputError):
        estimate_attitude(t, gyr, bad, mag)
    with pytest.raises(ConfigurationError):
        RobustAHRSConfig(tau_acc=0.0)
    with pytest.raises(ConfigurationError):
        RobustAHRSConfig(frame=Frame.WORLD)


# ---- real recordings (BROAD development trials, ../shared/data/broad-dev) ----

# measured total RMS (deg) with the defaults: 02 1.24, 08 2.64, 15 2.51, 30 1.74; the
# bounds sit a little above (and below the ahrs.Madgwick figures 1.67 / 3.07 / 8.69 / 7.13)
_BROAD_BOUNDS = {
    "02_undisturbed_slow_rotation_B": 1.35,
    "08_undisturbed_fast_rotation_with_breaks_A": 2.90,
    "15_undisturbed_fast_translation_A": 2.75,
    "30_disturbed_stationary_magnet_C": 1.90,
}


@pytest.mark.parametrize("name", sorted(_BROAD_BOUNDS))
def test_broad_trial_error_bound(name: str) -> None:
    broad = pytest.importorskip("benchmarks.broad")
    path = broad.DATA_DIR / f"{name}.mat"
    if not path.is_file():
        pytest.skip(f"BROAD trial not found: {path} (../shared/data absent)")
    trial = broad.load(path)
    track = estimate_attitude(
        trial.t, trial.gyro, trial.accel, trial.mag, RobustAHRSConfig(frame=Frame.ENU)
    )
    assert broad.score(track.q, trial).total <= _BROAD_BOUNDS[name]


def test_magnetometer_latency_is_compensated() -> None:
    """A field sample 10 ms late, at 200 °/s about the vertical: 2° of heading without it."""
    rate, n, w = 1000.0, 5000, math.radians(200.0)
    t = np.arange(n) / rate
    truth = Rotation.from_rotvec(np.outer(t, [0.0, 0.0, w]))
    late = Rotation.from_rotvec(np.outer(t - 0.01, [0.0, 0.0, w]))
    gyr = np.tile([0.0, 0.0, w], (n, 1))
    acc = np.tile([0.0, 0.0, G], (n, 1))
    mag = late.inv().apply(FIELD_ENU)
    cfg = RobustAHRSConfig(frame=Frame.ENU, mag_latency=0.01, estimate_bias=False)
    on = estimate_attitude(t, gyr, acc, mag, cfg)
    off = estimate_attitude(
        t, gyr, acc, mag, RobustAHRSConfig(frame=Frame.ENU, mag_latency=0.0, estimate_bias=False)
    )
    assert float(np.max(_angle_deg(on.q[-1000:], truth[-1000:]))) < 0.05
    assert float(np.min(_angle_deg(off.q[-1000:], truth[-1000:]))) > 1.5
