"""Simulated handle IMU with real-world effects, and the robust AHRS on its output."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.estimation.ahrs_robust import RobustAHRSConfig, estimate_attitude
from intelligent_lead.messages import Frame
from intelligent_lead.sim.sensors_imu import ImuConfig, ImuModel

FIELD = (0.0, 20.0, -45.0)  # world taken as ENU (x east, y north, z up), µT


def _pose(t: float) -> np.ndarray:
    rot = Rotation.from_euler(
        "ZYX", [0.8 * math.sin(0.2 * t), 0.3 * math.sin(0.31 * t), 0.2 * math.sin(0.43 * t)]
    )
    tf = np.eye(4)
    tf[:3, :3] = rot.as_matrix()
    tf[:3, 3] = [0.3 * math.sin(math.pi * t), 0.2 * math.sin(0.7 * math.pi * t), 0.0]
    return tf


def _record(cfg: ImuConfig, seconds: float) -> tuple[np.ndarray, ...]:
    imu = ImuModel(cfg, np.random.default_rng(7))
    t_out, gyr, acc, mag, truth = [], [], [], [], []
    for k in range(int(seconds * cfg.rate_hz) + 2):
        t = k / cfg.rate_hz
        sample = imu.measure_pose(t, _pose(t))
        if sample is None:
            continue
        assert sample.magnetic_field is not None
        t_out.append(sample.t)
        gyr.append(sample.angular_velocity)
        acc.append(sample.specific_force)
        mag.append(sample.magnetic_field)
        truth.append(_pose(sample.t)[:3, :3])
    return tuple(np.array(x) for x in (t_out, gyr, acc, mag, truth))


def _effects() -> ImuConfig:
    return ImuConfig(
        magnetic_field_world=FIELD,
        magnetometer_noise_std=0.3,
        gyro_bias_std=math.radians(0.5),
        vibration_frequency_hz=23.0,
        vibration_accel_amplitude=1.0,
        vibration_gyro_amplitude=math.radians(2.0),
        magnetic_disturbance_world=(20.0, 0.0, -20.0),
        magnetic_disturbance_period=40.0,
        magnetic_disturbance_duration=8.0,
    )


def test_effects_appear_in_the_samples() -> None:
    t, _, acc, mag, _ = _record(_effects(), 50.0)
    norm = np.linalg.norm(mag, axis=1)
    near = (t % 40.0) >= 32.0
    assert abs(norm[~near].mean() - math.hypot(20.0, 45.0)) < 0.5
    assert norm[near].mean() > norm[~near].mean() + 5.0
    spectrum = np.abs(np.fft.rfft(acc[:, 0] - acc[:, 0].mean()))
    freqs = np.fft.rfftfreq(acc.shape[0], 1.0 / 100.0)
    assert (
        abs(freqs[np.argmax(spectrum[freqs > 5.0]) + np.count_nonzero(freqs <= 5.0)] - 23.0) < 0.2
    )


def test_robust_ahrs_holds_under_bias_vibration_and_motor_field() -> None:
    t, gyr, acc, mag, truth = _record(_effects(), 120.0)
    track = estimate_attitude(t, gyr, acc, mag, RobustAHRSConfig(frame=Frame.ENU))
    est = Rotation.from_quat(np.roll(track.q, -1, axis=1))
    err = np.degrees((est * Rotation.from_matrix(truth).inv()).magnitude())
    assert track.mag_disturbed[(t % 40.0) > 33.0].mean() > 0.8
    assert float(np.sqrt(np.mean(err[1000:] ** 2))) < 2.0


def test_bad_disturbance_schedule() -> None:
    with pytest.raises(ConfigurationError):
        ImuConfig(magnetic_disturbance_period=5.0, magnetic_disturbance_duration=6.0)
