"""Tests of the GPS/INS simulator (truth follows the wanted motion; outages honoured)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation.gps_ins import ImuNoise, InsState
from intelligent_lead.geometry.geodesy import normal_gravity
from intelligent_lead.geometry.rotations import euler_to_quat, quat_to_euler
from tests.estimation.ins_sim import GpsErrorModel, VehicleMotion, simulate_ins

LLH0 = np.array([math.radians(37.45), math.radians(126.95), 40.0])


def test_pedestrian_run_follows_the_motion() -> None:
    rng = np.random.default_rng(2)
    truth0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    motion = VehicleMotion(cruise_speed=1.2, acceleration=0.5, static_time=2.0)
    gps = GpsErrorModel(outages=((10.0, 20.0),))
    run = simulate_ins(truth0, motion, 40.0, 10.0, ImuNoise(), gps, rng)
    speeds = np.array([math.hypot(s.velocity[0], s.velocity[1]) for s in run.truth])
    assert speeds[15] == pytest.approx(0.0, abs=1e-9)  # still at t = 1.5 s
    assert speeds[-1] == pytest.approx(1.2, abs=1e-3)
    assert max(abs(s.velocity[2]) for s in run.truth) < 1e-3
    rpy = np.array([quat_to_euler(s.attitude) for s in run.truth])
    assert np.max(np.abs(rpy[:, :2])) < 1e-3  # stays level
    assert np.ptp(rpy[:, 2]) > 0.05  # and weaves
    times = np.array([fx.t for fx in run.fixes])
    assert not np.any((times >= 10.0) & (times < 20.0))
    assert times.size == 40 - 10
    # At rest the accelerometer reads −g (specific force) up to noise and bias.
    g = float(normal_gravity(LLH0[0], LLH0[2]))
    assert np.mean(run.accel[1:15, 2]) == pytest.approx(-g, abs=0.05)


def test_given_biases_are_used() -> None:
    rng = np.random.default_rng(0)
    truth0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    run = simulate_ins(
        truth0,
        VehicleMotion(cruise_speed=0.0),
        5.0,
        10.0,
        ImuNoise(),
        GpsErrorModel(),
        rng,
        accel_bias=np.array([0.1, 0.0, 0.0]),
        gyro_bias=np.zeros(3),
    )
    np.testing.assert_allclose(run.accel_bias[0], [0.1, 0.0, 0.0])


def test_bad_arguments() -> None:
    with pytest.raises(InvalidInputError):
        VehicleMotion(acceleration=0.0)
    truth0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    with pytest.raises(InvalidInputError):
        simulate_ins(
            truth0,
            VehicleMotion(),
            0.0,
            10.0,
            ImuNoise(),
            GpsErrorModel(),
            np.random.default_rng(0),
        )
