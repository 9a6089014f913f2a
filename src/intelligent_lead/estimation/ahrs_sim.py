"""Simulated IMU data with a known attitude, for the AHRS tests, demo and benchmark.

The truth is a slow rotation about all axes given by its Euler angles (bounded roll and
pitch, yaw turning); the body rates come from the Euler rates by the inverse of (2.2),
evaluated at the middle of each sample interval (second-order consistent with a
zero-order-hold integrator). Sensors: ``f^b = C_n^b g_up`` at rest (2.12), normalised field
``h^b = C_n^b h^n`` (2.14) with a dip angle, white noise and a constant gyro bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation import _quat
from intelligent_lead.messages import Frame

__all__ = ["CSV_COLUMNS", "ImuSimConfig", "ImuSimulation", "simulate_imu", "simulate_imu_csv"]

FloatArray = NDArray[np.float64]

CSV_COLUMNS = ("t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z")
"""Columns :func:`simulate_imu_csv` writes (the input format of ``ilead ahrs``)."""


@dataclass(frozen=True, slots=True)
class ImuSimConfig:
    """Sensor and motion parameters (defaults: the synthetic set of ``benchmarks/bench_ahrs.py``).

    Attributes:
        rate: sample rate, Hz.
        gyro_noise: gyro white noise per sample, rad/s.
        accel_noise: accelerometer white noise per sample, m/s².
        mag_noise: noise of the normalised magnetic field per sample.
        gyro_bias: constant gyro bias (3,), rad/s.
        dip: magnetic dip (inclination), rad, positive down.
        frame: navigation frame, NED or ENU.
        gravity: m/s².
        roll_amplitude, pitch_amplitude: rad; yaw_rate: mean yaw rate, rad/s.
    """

    rate: float = 100.0
    gyro_noise: float = 0.01
    accel_noise: float = 0.05
    mag_noise: float = 0.01
    gyro_bias: tuple[float, float, float] = (0.01, -0.01, 0.01)
    dip: float = math.radians(60.0)
    frame: Frame = Frame.NED
    gravity: float = 9.80665
    roll_amplitude: float = 0.6
    pitch_amplitude: float = 0.4
    yaw_rate: float = 0.05


@dataclass(frozen=True, slots=True, eq=False)
class ImuSimulation:
    """Simulated samples and the true attitude (body in ``frame``).

    Attributes:
        t: (N,) s; gyro (N, 3) rad/s; accel (N, 3) m/s²; mag (N, 3) normalised;
        q_true (N, 4) attitude quaternions (C_n^b of (2.17)); euler_true (N, 3) rad.
    """

    t: FloatArray
    gyro: FloatArray
    accel: FloatArray
    mag: FloatArray
    q_true: FloatArray
    euler_true: FloatArray
    frame: Frame


def _euler(cfg: ImuSimConfig, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    w1, w2, w3 = 2 * math.pi * 0.011, 2 * math.pi * 0.017, 2 * math.pi * 0.007
    a, b = cfg.roll_amplitude, cfg.pitch_amplitude
    ang = np.stack(
        [a * np.sin(w1 * t), b * np.sin(w2 * t + 1.0), cfg.yaw_rate * t + 0.8 * np.sin(w3 * t)],
        axis=1,
    )
    rate = np.stack(
        [
            a * w1 * np.cos(w1 * t),
            b * w2 * np.cos(w2 * t + 1.0),
            cfg.yaw_rate + 0.8 * w3 * np.cos(w3 * t),
        ],
        axis=1,
    )
    return ang, rate


def simulate_imu(
    seconds: float, rng: np.random.Generator, config: ImuSimConfig | None = None
) -> ImuSimulation:
    """Simulate ``seconds`` of IMU data (see the module docstring).

    Args:
        seconds: duration, s.
        rng: random generator for the noise.
        config: motion and sensor parameters.
    """
    cfg = config if config is not None else ImuSimConfig()
    if not (math.isfinite(seconds) and seconds > 0):
        raise InvalidInputError(f"seconds must be positive, got {seconds}")
    dt = 1.0 / cfg.rate
    t = np.arange(round(seconds * cfg.rate), dtype=np.float64) * dt
    ang, _ = _euler(cfg, t)
    mid, rate = _euler(cfg, t - 0.5 * dt)
    phi, theta = mid[:, 0], mid[:, 1]
    # Body rates from Euler rates, the inverse of (2.2).
    p = rate[:, 0] - np.sin(theta) * rate[:, 2]
    q = np.cos(phi) * rate[:, 1] + np.sin(phi) * np.cos(theta) * rate[:, 2]
    r = -np.sin(phi) * rate[:, 1] + np.cos(phi) * np.cos(theta) * rate[:, 2]
    omega = np.stack([p, q, r], axis=1)
    quats = np.array([_quat.euler_to_quat(*e) for e in ang])
    up_g = (
        np.array([0.0, 0.0, -cfg.gravity])
        if cfg.frame is Frame.NED
        else np.array([0, 0, cfg.gravity])
    )
    cd, sd = math.cos(cfg.dip), math.sin(cfg.dip)
    h_n = np.array([cd, 0.0, sd]) if cfg.frame is Frame.NED else np.array([0.0, cd, -sd])
    C = np.array([_quat.dcm_nb(qq) for qq in quats])
    acc = C @ up_g + rng.normal(0.0, cfg.accel_noise, (t.size, 3))  # (2.12)
    mag = C @ h_n + rng.normal(0.0, cfg.mag_noise, (t.size, 3))  # (2.14)
    gyro = omega + np.asarray(cfg.gyro_bias) + rng.normal(0.0, cfg.gyro_noise, (t.size, 3))
    return ImuSimulation(t, gyro, acc, mag, quats, ang, cfg.frame)


def simulate_imu_csv(
    path: str | Path, seconds: float, rng: np.random.Generator, config: ImuSimConfig | None = None
) -> ImuSimulation:
    """Write :func:`simulate_imu` data as CSV (columns :data:`CSV_COLUMNS`) and return it.

    The file is written atomically (``ilead ahrs --demo`` names it), its missing parent
    folders created.
    """
    from intelligent_lead.atomic import atomic_write

    sim = simulate_imu(seconds, rng, config)
    data = np.column_stack([sim.t, sim.gyro, sim.accel, sim.mag])
    with atomic_write(Path(path), "w") as fh:
        np.savetxt(fh, data, delimiter=",", header=",".join(CSV_COLUMNS), comments="", fmt="%.10g")
    return sim
