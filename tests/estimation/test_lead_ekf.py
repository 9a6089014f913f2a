"""The lead's EKF: Jacobian vs finite differences, FK and range updates, gating, gaps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import FrameError, InvalidInputError
from intelligent_lead.estimation import _quat
from intelligent_lead.estimation.ekf import UpdateReason
from intelligent_lead.estimation.lead_ekf import (
    LeadEKF,
    LeadEKFConfig,
    lead_dynamics,
    lead_jacobian,
    wrist_kinematics,
)
from intelligent_lead.estimation.lead_sim import NOMINAL_POSE, simulate_lead_demo
from intelligent_lead.estimation.quality import QualityIndex, QualityPolicy, Sense
from intelligent_lead.kinematics.dh import (
    DHChain,
    DHConvention,
    DHLink,
    JointType,
    forward_kinematics,
    geometric_jacobian,
    manipulability,
)
from intelligent_lead.kinematics.encoder import handle_position_covariance, quantisation_std
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.messages import Frame, ImuSample, Source

G_N = np.array([0.0, 0.0, -9.80665])


def _rest_sample(t: float, q: np.ndarray) -> ImuSample:
    # At rest the accelerometer reads −C_n^b g_n (specific force, z up).
    return ImuSample(t=t, angular_velocity=np.zeros(3), specific_force=-_quat.dcm_nb(q) @ G_N)


def test_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = np.concatenate(
            [rng.normal(size=3), rng.normal(size=3), _quat.normalize(rng.normal(size=4))]
        )
        w, f = rng.normal(size=3), rng.normal(size=3)
        A = lead_jacobian(x, w, G_N)
        eps = 1e-6
        fd = np.column_stack(
            [
                (lead_dynamics(x + eps * e, w, f, G_N) - lead_dynamics(x - eps * e, w, f, G_N))
                / (2 * eps)
                for e in np.eye(10)
            ]
        )
        # The rotation matrix (3.45) assumes |q| = 1, so only the tangent of the unit
        # sphere is defined: compare along directions orthogonal to q.
        T = np.eye(10)
        q = x[6:]
        T[6:, 6:] -= np.outer(q, q)
        np.testing.assert_allclose(A @ T, fd @ T, atol=1e-7)


def test_wrist_kinematics_matches_helper_a() -> None:
    th = NOMINAL_POSE
    kin = wrist_kinematics(THESIS_LEAD, th)
    np.testing.assert_allclose(kin.transform, forward_kinematics(THESIS_LEAD, th), atol=1e-14)
    J = geometric_jacobian(THESIS_LEAD, th)
    np.testing.assert_allclose(kin.jacobian, J, atol=1e-14)
    assert kin.manipulability == pytest.approx(manipulability(J[:3]), rel=1e-9)
    s = quantisation_std()
    np.testing.assert_allclose(
        s * s * kin.jacobian[:3] @ kin.jacobian[:3].T,
        handle_position_covariance(THESIS_LEAD, th, np.full(8, s)),
        atol=1e-15,
    )


def test_initialises_on_first_fk_and_reports_fk_pose() -> None:
    ekf = LeadEKF()
    assert not ekf.initialized
    rep = ekf.update_shoulder_range(0.0, [0.0, -0.9, 0.4], 1e-4 * np.eye(3), 0.5, 0.02)
    assert rep.reason is UpdateReason.NOT_INITIALIZED
    rep = ekf.update_joint_angles(0.0, NOMINAL_POSE)
    assert rep.accepted
    assert ekf.initialized
    assert ekf.t == 0.0
    T = forward_kinematics(THESIS_LEAD, NOMINAL_POSE)
    np.testing.assert_allclose(ekf.wrist_position, T[:3, 3])
    # The state's attitude is the handle's: C_b^n(q) = T's rotation (lead_sensor → lead_base).
    np.testing.assert_allclose(_quat.dcm_nb(ekf.attitude).T, T[:3, :3], atol=1e-12)
    assert ekf.last_update_time[Source.ENCODERS] == 0.0


def test_static_handle_stays_put_with_imu_at_rest() -> None:
    ekf = LeadEKF()
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    q = ekf.attitude
    p0 = ekf.wrist_position
    for k in range(1, 101):
        ekf.predict_imu(_rest_sample(0.01 * k, q))
        if k % 4 == 0:
            ekf.update_joint_angles(0.01 * k, NOMINAL_POSE)
    np.testing.assert_allclose(ekf.wrist_position, p0, atol=1e-5)
    assert np.all(np.abs(ekf.velocity) < 1e-3)
    assert ekf.stats.predictions >= 100


def test_fused_wrist_beats_forward_kinematics_on_a_shaking_base() -> None:
    res = simulate_lead_demo(6.0, np.random.default_rng(4))
    assert res.fused.shape == res.truth.shape == res.fk.shape
    # The base vibration (4 mm heave, 0.5° tilt at 8 Hz) is all FK error; the IMU sees it.
    assert res.rms_error("fused") < 0.7 * res.rms_error("fk")


def test_manipulability_gate_drops_stretched_pose() -> None:
    ekf = LeadEKF()
    rep = ekf.update_joint_angles(0.0, np.zeros(8))  # stretched: MOM = 0
    assert rep.reason is UpdateReason.QUALITY
    assert not ekf.initialized
    assert ekf.stats.rejected == {("encoders", UpdateReason.QUALITY): 1}


def test_shoulder_range_update_closed_form_and_gate() -> None:
    cfg = LeadEKFConfig(use_fk_orientation=False)
    ekf = LeadEKF(cfg)
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    p = ekf.wrist_position
    shoulder = p + np.array([0.0, -0.5, 0.0])
    P_pp = ekf.wrist_covariance
    u = (p - shoulder) / 0.5
    sd = 0.003
    rep = ekf.update_shoulder_range(0.0, shoulder, np.zeros((3, 3)), 0.502, sd)
    assert rep.accepted
    # Scalar closed form: Δp = P u (d − r) / (uᵀ P u + σ²).
    s = float(u @ P_pp @ u) + sd * sd
    np.testing.assert_allclose(ekf.wrist_position - p, P_pp @ u * 0.002 / s, atol=1e-12)
    # An outlier (30 cm off) is gated and counted; the state does not move.
    before = ekf.wrist_position
    rep = ekf.update_shoulder_range(0.0, shoulder, 1e-6 * np.eye(3), 0.8, sd)
    assert rep.reason is UpdateReason.GATED
    np.testing.assert_array_equal(ekf.wrist_position, before)
    assert ekf.stats.rejected[("shoulder_range", UpdateReason.GATED)] == 1


def test_bad_input_never_touches_state() -> None:
    ekf = LeadEKF()
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    s0 = ekf.state
    with pytest.raises(InvalidInputError):
        ekf.update_joint_angles(0.01, np.full(8, math.nan))
    with pytest.raises(InvalidInputError):
        ekf.update_joint_angles(0.01, np.zeros(7))
    with pytest.raises(InvalidInputError):
        ekf.update_shoulder_range(0.01, [0, 0, math.inf], np.eye(3), 0.5, 0.01)
    with pytest.raises(InvalidInputError):
        ekf.update_shoulder_range(0.01, [0, 0, 0], -np.eye(3), 0.5, 0.01)
    with pytest.raises(FrameError):
        ekf.predict_imu(
            ImuSample(
                t=0.02, angular_velocity=np.zeros(3), specific_force=np.zeros(3), frame=Frame.NED
            )
        )
    np.testing.assert_array_equal(ekf.state.x, s0.x)
    np.testing.assert_array_equal(ekf.state.P, s0.P)
    assert ekf.t == 0.0


def test_out_of_order_is_counted() -> None:
    ekf = LeadEKF()
    ekf.update_joint_angles(1.0, NOMINAL_POSE)
    q = ekf.attitude
    ekf.predict_imu(_rest_sample(1.01, q))
    ekf.predict_imu(_rest_sample(1.005, q))
    rep = ekf.update_joint_angles(0.5, NOMINAL_POSE)
    stats = ekf.stats
    assert rep.reason is UpdateReason.OUT_OF_ORDER
    assert stats.rejected[("imu", UpdateReason.OUT_OF_ORDER)] == 1
    assert stats.rejected[("encoders", UpdateReason.OUT_OF_ORDER)] == 1


def test_missing_imu_predicts_and_recovers() -> None:
    ekf = LeadEKF()
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    # Encoders only for 0.5 s: the filter predicts without IMU and follows the FK.
    for k in range(1, 126):
        ekf.update_joint_angles(0.004 * k, NOMINAL_POSE)
    fk = forward_kinematics(THESIS_LEAD, NOMINAL_POSE)[:3, 3]
    np.testing.assert_allclose(ekf.wrist_position, fk, atol=1e-3)
    assert Source.IMU not in ekf.last_update_time
    assert ekf.age(Source.IMU, 0.5) == math.inf
    # The IMU comes back: it is used again and its age resets.
    q = ekf.attitude
    for k in range(1, 11):
        ekf.predict_imu(_rest_sample(0.5 + 0.01 * k, q))
    assert ekf.age(Source.IMU, 0.6) == pytest.approx(0.0)
    np.testing.assert_allclose(ekf.wrist_position, fk, atol=2e-3)
    # Covariance stays symmetric positive definite throughout.
    np.linalg.cholesky(ekf.state.P)


def test_external_wrist_position_update() -> None:
    ekf = LeadEKF(LeadEKFConfig(use_fk_orientation=False))
    rep = ekf.update_wrist_position(0.0, [0.2, -0.5, 0.05], 1e-6 * np.eye(3))
    assert rep.reason is UpdateReason.NOT_INITIALIZED
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    p = ekf.wrist_position
    P_pp = ekf.wrist_covariance
    z = p + np.array([0.001, 0.0, 0.0])
    R = 4e-6 * np.eye(3)
    rep = ekf.update_wrist_position(0.0, z, R)
    assert rep.accepted
    # Linear closed form for H = [I 0 0]: Δp = P (P + R)⁻¹ (z − p).
    np.testing.assert_allclose(
        ekf.wrist_position - p, P_pp @ np.linalg.solve(P_pp + R, z - p), atol=1e-12
    )
    with pytest.raises(InvalidInputError):
        ekf.update_wrist_position(0.0, z, np.array([[1.0, 2.0, 0], [0, 1.0, 0], [0, 0, 1.0]]))


@pytest.mark.parametrize("convention", list(DHConvention))
def test_wrist_kinematics_prismatic_and_modified(convention: DHConvention) -> None:
    links = (
        DHLink(a=0.1, alpha=0.5, d=0.05),
        DHLink(a=0.0, alpha=-0.7, d=0.2, joint_type=JointType.PRISMATIC),
        DHLink(a=0.2, alpha=0.3, d=0.0),
    )
    chain = DHChain(links=links, convention=convention)
    q = np.array([0.3, 0.1, -0.4])
    kin = wrist_kinematics(chain, q)
    np.testing.assert_allclose(kin.jacobian, geometric_jacobian(chain, q), atol=1e-14)
    np.testing.assert_allclose(kin.transform, forward_kinematics(chain, q), atol=1e-14)


def test_manipulability_weight_inflates_r() -> None:
    # MOM of the nominal pose ≈ 0.0096 m³ (helper A's manipulability); between 1e-3 and 0.1
    # the policy inflates R by (0.1 / MOM)².
    policy = QualityPolicy(QualityIndex.MANIPULABILITY, Sense.HIGHER_IS_BETTER, 1e-3, 0.1)
    ekf = LeadEKF(LeadEKFConfig(manipulability_policy=policy, fk_gate=None))
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    rep = ekf.update_joint_angles(0.0, NOMINAL_POSE)
    mom = manipulability(geometric_jacobian(THESIS_LEAD, NOMINAL_POSE)[:3])
    assert rep.accepted
    assert rep.r_scale == pytest.approx((0.1 / mom) ** 2, rel=1e-9)


@pytest.mark.parametrize(
    "cov",
    [
        np.diag([1e-4, 0.0, 2e-4]),  # diagonal, singular
        np.array([[2e-4, 1e-4, 0.0], [1e-4, 2e-4, 0.0], [0.0, 0.0, 1e-4]]),
        np.array([[1e-4, 2e-4, 0.0], [2e-4, 1e-4, 0.0], [0.0, 0.0, 1e-4]]),  # indefinite
        np.array([[1e-4, 1e-5, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]]),  # not symmetric
        np.diag([1e-4, -1e-9, 1e-4]),
        np.zeros((3, 3)),
    ],
)
def test_shoulder_covariance_is_taken_exactly_when_symmetric_and_semi_definite(
    cov: np.ndarray,
) -> None:
    psd = bool(np.allclose(cov, cov.T)) and float(np.linalg.eigvalsh(cov).min()) >= 0.0
    ekf = LeadEKF()
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    shoulder = ekf.wrist_position + np.array([0.0, -0.5, 0.0])
    if psd:
        ekf.update_shoulder_range(0.0, shoulder, cov, 0.5, 0.01)
    else:
        with pytest.raises(InvalidInputError, match="semi-definite"):
            ekf.update_shoulder_range(0.0, shoulder, cov, 0.5, 0.01)
