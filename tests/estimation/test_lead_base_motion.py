"""The lead EKF on a moving base: rotating-frame model, its Jacobian, and the filter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation import _quat
from intelligent_lead.estimation.base_motion import BaseMotionConfig, BaseMotionEstimator
from intelligent_lead.estimation.lead_ekf import LeadEKF
from intelligent_lead.estimation.lead_model import (
    BaseMotion,
    base_motion_jacobian,
    compensate,
    compensate_imu,
    lead_dynamics,
    lead_jacobian,
)
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.messages import ImuSample

G_N = np.array([0.0, 0.0, -9.80665])
Q0 = np.array([0.0, 0.2, 0.6, 0.3, 0.1, 0.5, 0.2, 0.4])


def _state(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return np.concatenate([rng.normal(0, 0.5, 3), rng.normal(0, 0.3, 3), q / np.linalg.norm(q)])


def _motion(rng: np.random.Generator) -> BaseMotion:
    return BaseMotion(rng.normal(0, 0.7, 3), rng.normal(0, 0.5, 3), rng.normal(0, 1.0, 3))


def _relative_dynamics(x: np.ndarray, w: np.ndarray, f: np.ndarray, m: BaseMotion) -> np.ndarray:
    wc, fc = compensate_imu(x, w, f, m)
    return lead_dynamics(x, wc, fc, G_N)


def test_compensated_model_is_the_rotating_frame_law() -> None:
    """ṙ, r̈ of the compensated model equal the rotating-frame kinematics in closed form.

    Reference: r̈ = C_b^n f + g − a₀ − Ω̇ × r − Ω × (Ω × r) − 2 Ω × ṙ (e.g. Goldstein §4.10),
    with ṙ = C_b^n v_b and v̇_b = C_n^b r̈ − (ω − C_n^b Ω) × v_b.
    """
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, m = _state(rng), _motion(rng)
        w, f = rng.normal(0, 1, 3), rng.normal(0, 5, 3)
        C = _quat.dcm_nb(x[6:])
        r, v_b = x[:3], x[3:6]
        r_dot = C.T @ v_b
        W = m.angular_velocity
        r_ddot = (
            C.T @ f
            + G_N
            - m.linear_acceleration
            - np.cross(m.angular_acceleration, r)
            - np.cross(W, np.cross(W, r))
            - 2 * np.cross(W, r_dot)
        )
        v_dot = C @ r_ddot - np.cross(w - C @ W, v_b)
        out = _relative_dynamics(x, w, f, m)
        np.testing.assert_allclose(out[:3], r_dot, atol=1e-12)
        np.testing.assert_allclose(out[3:6], v_dot, atol=1e-11)


def test_base_motion_jacobian_matches_finite_differences() -> None:
    """∂v'/∂[p, v] = lead_jacobian(ω_c) + base_motion_jacobian, by central differences."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        x, m = _state(rng), _motion(rng)
        w, f = rng.normal(0, 1, 3), rng.normal(0, 5, 3)
        wc, _ = compensate_imu(x, w, f, m)
        A = lead_jacobian(x, wc, G_N)[3:6, :6] + base_motion_jacobian(x, m)
        h = 1e-6
        fd = np.empty((3, 6))
        for k in range(6):
            dx = np.zeros(10)
            dx[k] = h
            fd[:, k] = (
                _relative_dynamics(x + dx, w, f, m)[3:6] - _relative_dynamics(x - dx, w, f, m)[3:6]
            ) / (2 * h)
        np.testing.assert_allclose(A, fd, atol=1e-7)


def _fixed_handle_imu(t: float, T: np.ndarray, m: BaseMotion) -> ImuSample:
    """IMU of a handle fixed in a frame turning at constant Ω with origin acceleration a₀.

    Closed form (no relative motion): ω_b = C_n^b Ω, f_b = C_n^b (a₀ + Ω × (Ω × r) − g).
    """
    C = T[:3, :3].T
    W, r = m.angular_velocity, T[:3, 3]
    f = C @ (m.linear_acceleration + np.cross(W, np.cross(W, r)) - G_N)
    return ImuSample(t=t, angular_velocity=C @ W, specific_force=f)


@pytest.mark.parametrize("known", [True, False])
def test_handle_fixed_in_a_turning_base_stays_put_only_with_the_base_motion(known: bool) -> None:
    """Coasting 1 s on the IMU alone: with the base motion the handle stays where FK put it;
    with the thesis's inertial model the robot's turn and acceleration drag it away."""
    T = forward_kinematics(THESIS_LEAD, Q0)
    m = BaseMotion(np.array([0.0, 0.0, 0.6]), np.zeros(3), np.array([-0.3, 0.2, 0.0]))
    ekf = LeadEKF()
    ekf.set_base_motion(m if known else BaseMotion.still())
    ekf.update_joint_angles(0.0, Q0)
    ekf.predict_imu(_fixed_handle_imu(0.0, T, m))
    for k in range(1, 101):
        ekf.predict_imu(_fixed_handle_imu(0.01 * k, T, m))
    drift = float(np.linalg.norm(ekf.wrist_position - T[:3, 3]))
    if known:
        assert drift < 1e-3  # Euler integration error of a 10 ms step only
    else:
        assert drift > 0.05  # ½ a t² with a ≈ 0.4 m/s² plus the turn, far above 1 mm


def test_base_motion_estimator_closed_form() -> None:
    """Odometry v = 0.8 + 0.5 t, yaw rate 0.4 rad/s: a₀ from the rigid-body formula."""
    r = (0.1, -0.35, 0.3)
    est = BaseMotionEstimator(BaseMotionConfig(lead_base_offset=r, window=0.2))
    for k in range(20):
        t = 0.02 * k
        est.add_odometry(t, 0.8 + 0.5 * t, 0.4)
    t = 0.38
    m = est.motion(t)
    v, w = 0.8 + 0.5 * t, 0.4
    a_axle = np.array([-w * v, 0.5, 0.0])
    W = np.array([0.0, 0.0, w])
    expected = a_axle + np.cross(W, np.cross(W, np.asarray(r)))
    np.testing.assert_allclose(m.angular_velocity, W)
    np.testing.assert_allclose(m.angular_acceleration, 0.0, atol=1e-9)
    np.testing.assert_allclose(m.linear_acceleration, expected, atol=1e-9)


def test_base_motion_estimator_copy_is_independent() -> None:
    """A deep copy continues from the same readings, and the two then evolve apart."""
    import copy

    est = BaseMotionEstimator()
    for k in range(8):
        est.add_odometry(0.02 * k, 0.5 + 0.3 * k * 0.02, 0.2)
        est.add_gyro(0.02 * k, 0.21)
    twin = copy.deepcopy(est)
    for a, b in zip(
        (est.motion(0.15).linear_acceleration, est.motion(0.15).angular_velocity),
        (twin.motion(0.15).linear_acceleration, twin.motion(0.15).angular_velocity),
        strict=True,
    ):
        np.testing.assert_array_equal(a, b)
    twin.add_odometry(0.16, 2.0, -1.0)  # a jump in speed and rate, in the copy only
    twin.add_gyro(0.16, -1.0)
    assert est.motion(0.16).angular_velocity[2] == 0.21
    assert twin.motion(0.16).angular_velocity[2] == -1.0
    assert twin.motion(0.16).linear_acceleration[1] > est.motion(0.16).linear_acceleration[1]


def test_base_motion_between_readings_and_after_the_gyro_times_out() -> None:
    """Between readings the motion holds; once the gyro's rate is older than its timeout the
    odometry's rate takes over, and a new reading changes the value."""
    est = BaseMotionEstimator(BaseMotionConfig(gyro_timeout=0.1))
    for k in range(5):
        est.add_odometry(0.02 * k, 0.5, 0.3)
    est.add_gyro(0.08, 0.25)
    assert est.motion(0.09).angular_velocity[2] == 0.25
    assert est.motion(0.17).angular_velocity[2] == 0.25  # 0.09 s old: still the gyro
    assert est.motion(0.19).angular_velocity[2] == 0.3  # 0.11 s old: the odometry's
    est.add_odometry(0.2, 0.5, 0.35)
    assert est.motion(0.2).angular_velocity[2] == 0.35


def test_default_filter_does_not_diverge_when_the_base_motion_is_unknown() -> None:
    """The library default (motion unknown) on the turning base: FK keeps it within mm."""
    T = forward_kinematics(THESIS_LEAD, Q0)
    m = BaseMotion(np.array([0.0, 0.0, 0.8]), np.zeros(3), np.array([-0.5, 0.3, 0.0]))
    ekf = LeadEKF()
    for k in range(0, 500):
        t = 0.004 * k
        if k % 2 == 0:
            ekf.predict_imu(_fixed_handle_imu(t, T, m))
        ekf.update_joint_angles(t, Q0)
    assert float(np.linalg.norm(ekf.wrist_position - T[:3, 3])) < 2e-3
    assert ekf.resets == 0
    assert math.isfinite(float(ekf.wrist_covariance.sum()))


@pytest.mark.parametrize("path", ["compiled", "loops", "numpy"])
def test_compensate_kernel_is_the_compensation_and_the_jacobian(path: str) -> None:
    """The one-call kernel against :func:`compensate_imu` and :func:`base_motion_jacobian`
    (each checked above against a closed form and finite differences)."""
    rng = np.random.default_rng(11)
    call = {"compiled": compensate, "loops": compensate.loops, "numpy": compensate.numpy}[path]
    for _ in range(20):
        x, m = _state(rng), _motion(rng)
        w, f, dt = rng.normal(0, 1.0, 3), rng.normal(0, 5.0, 3), float(rng.uniform(0.001, 0.02))
        w_c, f_c, B = np.empty(3), np.empty(3), np.empty((3, 6))
        call(x, w, f, m.angular_velocity, m.angular_acceleration, m.linear_acceleration,
             dt, w_c, f_c, B)  # fmt: skip
        ref_w, ref_f = compensate_imu(x, w, f, m)
        np.testing.assert_allclose(w_c, ref_w, rtol=0, atol=1e-13)
        np.testing.assert_allclose(f_c, ref_f, rtol=0, atol=1e-12)
        np.testing.assert_allclose(B, dt * base_motion_jacobian(x, m), rtol=0, atol=1e-14)


def test_base_motion_estimator_motion_is_the_checked_constructors() -> None:
    """The motion's arrays are the ndarray formula's, bit for bit, and pass the checks."""
    r = np.array([0.1, -0.35, 0.3])
    est = BaseMotionEstimator(BaseMotionConfig(lead_base_offset=(0.1, -0.35, 0.3)))
    for k in range(6):
        est.add_wheels(0.02 * k, 0.3 + 0.01 * k * k, 0.5 - 0.02 * k, 0.56)
        got = est.motion(0.02 * k + 0.015)
        w = float(got.angular_velocity[2])
        wdot = float(got.angular_acceleration[2])
        v, vdot = 0.5 * (0.3 + 0.01 * k * k + 0.5 - 0.02 * k), est._speed.slope()
        a_axle = np.array([-w * v, vdot, 0.0])
        a0 = a_axle + np.array((-wdot * r[1] - w * w * r[0], wdot * r[0] - w * w * r[1], 0.0))
        assert got.linear_acceleration.tobytes() == a0.tobytes()
        checked = BaseMotion(
            got.angular_velocity, got.angular_acceleration, got.linear_acceleration
        )
        for name in ("angular_velocity", "angular_acceleration", "linear_acceleration"):
            assert getattr(got, name).tobytes() == getattr(checked, name).tobytes()
            assert getattr(got, name).dtype == np.float64
        assert got.is_still is checked.is_still is False


def test_base_motion_that_overflows_is_refused_as_before() -> None:
    est = BaseMotionEstimator(BaseMotionConfig())
    est.add_odometry(0.0, 1e300, 1e300)  # ω v overflows
    with pytest.raises(InvalidInputError):
        est.motion(0.0)


@pytest.mark.parametrize(
    ("values", "still"),
    [((0.0, -0.0, 0.0), True), ((0.0, 1e-300, 0.0), False), ((math.nan, 0.0, 0.0), False)],
)
def test_is_still_is_ndarray_any_of_each_term(values: tuple[float, ...], still: bool) -> None:
    zero = np.zeros(3)
    motion = BaseMotion._of_finite(zero, zero, np.array(values))
    assert motion.is_still is still
    assert motion.is_still is not bool(np.array(values).any() or zero.any())
