"""Trajectory, IMU and GPS simulator for the GPS/INS filter's tests and benchmarks.

A level ground vehicle (or, with a low speed, a pedestrian) accelerates to a cruise speed
and weaves with a sinusoidal yaw rate. At each step the error-free IMU output that
produces the wanted motion is computed from the true state by inverting (3.26) and the
attitude kinematics (``f^b = C_n^b (a^n − g^n + (2ω_ie + ω_en) × v)``,
``ω_ib^b = ω_nb^b + C_n^b ω_in^n``), and the truth is integrated with the filter's own
:func:`~intelligent_lead.estimation.gps_ins.mechanise`: the truth is exactly what an
error-free IMU gives, so the filter's only errors are the simulated sensor errors.
Sensor errors: constant-plus-random-walk biases and white noise (:class:`ImuNoise`),
GPS white noise, and outages (no fixes inside given intervals).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation.gps_ins import (
    ImuNoise,
    InsState,
    earth_rate_ned,
    mechanise,
    transport_rate_ned,
)
from intelligent_lead.geometry.geodesy import (
    WGS84,
    Ellipsoid,
    GravityModel,
    meridian_radius,
    normal_gravity,
    transverse_radius,
)
from intelligent_lead.geometry.rotations import quat_to_dcm
from intelligent_lead.messages import GpsFix

__all__ = ["GpsErrorModel", "InsRun", "VehicleMotion", "simulate_ins"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class VehicleMotion:
    """Wanted motion of a level vehicle.

    Attributes:
        cruise_speed: m/s (≈ 1.2 for a pedestrian, 10–20 for a car; 0 for a static IMU).
        acceleration: forward acceleration until the cruise speed, m/s².
        turn_rate_amplitude: amplitude of the sinusoidal yaw rate, rad/s.
        turn_period: period of the yaw-rate sinusoid, s.
        static_time: time standing still before moving off (for static alignment), s.
    """

    cruise_speed: float = 10.0
    acceleration: float = 1.0
    turn_rate_amplitude: float = 0.05
    turn_period: float = 60.0
    static_time: float = 0.0

    def __post_init__(self) -> None:
        if not (
            self.cruise_speed >= 0
            and self.acceleration > 0
            and self.turn_period > 0
            and self.static_time >= 0
        ):
            raise InvalidInputError(f"invalid vehicle motion {self}")


@dataclass(frozen=True, slots=True)
class GpsErrorModel:
    """GPS receiver model.

    Attributes:
        rate_hz: fix rate, Hz.
        position_std: white noise [north, east, up], m.
        velocity_std: white noise per NED axis, m/s.
        dop: DOP reported with every fix.
        outages: ``(start, end)`` intervals (s) without fixes.
    """

    rate_hz: float = 1.0
    position_std: tuple[float, float, float] = (1.5, 1.5, 3.0)
    velocity_std: float = 0.1
    dop: float = 1.5
    outages: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True, slots=True, eq=False)
class InsRun:
    """A simulated run.

    Attributes:
        t: IMU sample times (N,), s; sample k covers ``(t[k-1], t[k]]``.
        truth: true states at ``t`` (N,) (``truth[0]`` at ``t[0]`` is the start).
        gyro: measured rates (N, 3), rad/s (row 0 unused).
        accel: measured specific forces (N, 3), m/s² (row 0 unused).
        fixes: GPS fixes, each at one of the times ``t``.
        accel_bias: true accelerometer bias (N, 3); gyro_bias likewise.
    """

    t: FloatArray
    truth: tuple[InsState, ...]
    gyro: FloatArray
    accel: FloatArray
    fixes: tuple[GpsFix, ...]
    accel_bias: FloatArray
    gyro_bias: FloatArray


def _ideal_imu(
    state: InsState, t: float, motion: VehicleMotion, ellipsoid: Ellipsoid, model: GravityModel
) -> tuple[FloatArray, FloatArray]:
    lat, _, h = state.llh
    v = state.velocity
    speed = math.hypot(v[0], v[1])
    cnb = quat_to_dcm(state.attitude)
    forward = cnb[0]  # body x in NED
    a_fwd = motion.acceleration if speed < motion.cruise_speed - 1e-9 else 0.0
    a_fwd = min(a_fwd, (motion.cruise_speed - speed) / 0.1) if motion.cruise_speed > 0 else 0.0
    if t < motion.static_time:
        a_fwd = 0.0
    yaw_rate = motion.turn_rate_amplitude * math.sin(2 * math.pi * t / motion.turn_period)
    if speed < 0.5:
        yaw_rate = 0.0
    right = np.array([-forward[1], forward[0], 0.0])
    a_n = a_fwd * forward + yaw_rate * speed * right
    w_ie = earth_rate_ned(lat, ellipsoid)
    w_en = transport_rate_ned(state.llh, v, ellipsoid)
    g_n = np.array([0.0, 0.0, float(normal_gravity(lat, h, ellipsoid, model))])
    f_n = a_n - g_n + np.cross(2.0 * w_ie + w_en, v)
    w_nb = np.array([0.0, 0.0, yaw_rate])
    return cnb @ (w_ie + w_en) + w_nb, cnb @ f_n


def simulate_ins(
    initial: InsState,
    motion: VehicleMotion,
    duration: float,
    imu_rate_hz: float,
    imu_noise: ImuNoise,
    gps: GpsErrorModel,
    rng: np.random.Generator,
    *,
    ellipsoid: Ellipsoid = WGS84,
    gravity_model: GravityModel = GravityModel.SOMIGLIANA,
    accel_bias: FloatArray | None = None,
    gyro_bias: FloatArray | None = None,
) -> InsRun:
    """Simulate truth, IMU and GPS from ``initial`` for ``duration`` seconds.

    Args:
        initial: true start state (its biases are ignored).
        motion: wanted vehicle motion.
        duration: s.
        imu_rate_hz: IMU rate, Hz.
        imu_noise: IMU error model; the initial biases are drawn from its ``*_bias_std``
            unless given.
        gps: GPS model.
        rng: random generator.
        ellipsoid: reference ellipsoid.
        gravity_model: gravity of the truth (and of the filter under test).
        accel_bias: fixed initial accelerometer bias (3,), m/s² (else drawn).
        gyro_bias: fixed initial gyro bias (3,), rad/s (else drawn).
    """
    if not (duration > 0 and imu_rate_hz > 0 and gps.rate_hz > 0):
        raise InvalidInputError("duration and rates must be positive")
    n = round(duration * imu_rate_hz) + 1
    dt = 1.0 / imu_rate_hz
    t = np.arange(n, dtype=np.float64) * dt
    ba = (
        rng.normal(0.0, imu_noise.accel_bias_std, 3)
        if accel_bias is None
        else np.asarray(accel_bias, dtype=np.float64)
    )
    bg = (
        rng.normal(0.0, imu_noise.gyro_bias_std, 3)
        if gyro_bias is None
        else np.asarray(gyro_bias, dtype=np.float64)
    )
    truth = [InsState(initial.llh, initial.velocity, initial.attitude)]
    gyro = np.zeros((n, 3))
    accel = np.zeros((n, 3))
    bas = np.zeros((n, 3))
    bgs = np.zeros((n, 3))
    bas[0], bgs[0] = ba, bg
    sq = math.sqrt(imu_rate_hz)
    every = max(1, round(imu_rate_hz / gps.rate_hz))
    fixes: list[GpsFix] = []
    pos_std = np.asarray(gps.position_std)
    for k in range(1, n):
        prev = truth[-1]
        w_true, f_true = _ideal_imu(prev, t[k - 1], motion, ellipsoid, gravity_model)
        ba = ba + rng.normal(0.0, imu_noise.accel_bias_walk * math.sqrt(dt), 3)
        bg = bg + rng.normal(0.0, imu_noise.gyro_bias_walk * math.sqrt(dt), 3)
        bas[k], bgs[k] = ba, bg
        gyro[k] = w_true + bg + rng.normal(0.0, imu_noise.gyro_noise_density * sq, 3)
        accel[k] = f_true + ba + rng.normal(0.0, imu_noise.accel_noise_density * sq, 3)
        cur = mechanise(prev, w_true, f_true, dt, ellipsoid, gravity_model)
        truth.append(cur)
        in_outage = any(a <= t[k] < b for a, b in gps.outages)
        if k % every == 0 and not in_outage:
            lat, lon, h = cur.llh
            e = rng.normal(0.0, 1.0, 3) * pos_std
            rn = float(meridian_radius(lat, ellipsoid)) + h
            re = (float(transverse_radius(lat, ellipsoid)) + h) * math.cos(lat)
            vel = cur.velocity + rng.normal(0.0, gps.velocity_std, 3)
            fixes.append(
                GpsFix(
                    t=float(t[k]),
                    latitude=lat + e[0] / rn,
                    longitude=lon + e[1] / re,
                    height=h + e[2],
                    velocity_ned=vel,
                    dop=gps.dop,
                )
            )
    return InsRun(t, tuple(truth), gyro, accel, tuple(fixes), bas, bgs)
