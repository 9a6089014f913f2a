"""The estimation package's fast paths agree with their reference implementations."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from intelligent_lead.errors import NotPositiveDefiniteError
from intelligent_lead.estimation import _quat, ekf
from intelligent_lead.estimation.lead_ekf import BaseMotion, LeadEKF, lead_dynamics, lead_jacobian
from intelligent_lead.estimation.lead_model import half_xi_dcm as _half_xi_dcm
from intelligent_lead.geometry.rotations import dcm_to_quat, quat_to_dcm
from intelligent_lead.messages import Frame, ImuSample


@pytest.mark.parametrize("probability", sorted(ekf._CHI2_TABLE))
@pytest.mark.parametrize("dof", range(1, 8))
def test_chi2_table_matches_scipy(probability: float, dof: int) -> None:
    ekf.chi2_threshold.cache_clear()
    assert ekf.chi2_threshold(probability, dof) == pytest.approx(
        float(chi2.ppf(probability, dof)), rel=1e-13
    )


def test_chi2_outside_table_uses_scipy() -> None:
    assert ekf.chi2_threshold(0.95, 2) == pytest.approx(5.991464547107979, rel=1e-12)
    assert ekf.chi2_threshold(0.999, 9) == pytest.approx(float(chi2.ppf(0.999, 9)), rel=1e-13)


def _imu(t: float, w: tuple[float, float, float], f: tuple[float, float, float]) -> ImuSample:
    return ImuSample(
        t=t, angular_velocity=np.array(w), specific_force=np.array(f), frame=Frame.LEAD_SENSOR
    )


def test_propagate_matches_lead_jacobian_and_dynamics() -> None:
    """One IMU step equals Φ = I + A dt (q block R(δq)), Q_d = G Q_c Gᵀ dt, Euler f(x)."""
    ekf = LeadEKF()
    ekf.set_base_motion(BaseMotion.still())  # the thesis's inertial lead base
    q0 = np.array([0.0, 0.2, 0.6, 0.3, 0.1, 0.5, 0.2, 0.4])
    ekf.update_joint_angles(0.0, q0)
    ekf.predict_imu(_imu(0.0, (0.3, -0.2, 0.5), (0.1, 0.2, 9.7)))
    ekf.update_joint_angles(0.004, q0 + 0.001)  # gives the state a velocity
    x, P = ekf._x.copy(), ekf._P.copy()
    w, f, dt = np.array([0.4, -0.3, 0.7]), np.array([0.2, -0.1, 9.9]), 0.006
    ekf.predict_imu(_imu(0.01, tuple(w), tuple(f)))
    g_n = np.array([0.0, 0.0, -ekf.config.gravity])
    phi = np.eye(10) + lead_jacobian(x, w, g_n) * dt
    phi[6:, 6:] = _quat.right_matrix(_quat.delta_quat(w, dt))
    G = np.vstack([_quat.skew(x[3:6]), 0.5 * _quat.xi(x[6:])])
    Q = np.zeros((10, 10))
    Q[3:, 3:] = ekf._var_gyro * dt * (G @ G.T)
    Q[3:6, 3:6] += ekf._var_acc * dt * np.eye(3)
    P_ref = phi @ P @ phi.T + Q
    np.testing.assert_allclose(ekf._P, 0.5 * (P_ref + P_ref.T), rtol=1e-12, atol=1e-18)
    x_ref = x + lead_dynamics(x, w, f, g_n) * dt
    np.testing.assert_allclose(ekf._x[:6], x_ref[:6], rtol=1e-12, atol=1e-15)
    q_ref = _quat.right_matrix(_quat.delta_quat(w, dt)) @ x[6:]
    np.testing.assert_allclose(ekf._x[6:], q_ref / np.linalg.norm(q_ref), atol=1e-15)


def test_deepcopy_is_independent() -> None:
    a = LeadEKF()
    q0 = np.array([0.0, 0.2, 0.6, 0.3, 0.1, 0.5, 0.2, 0.4])
    a.update_joint_angles(0.0, q0)
    a.predict_imu(_imu(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 9.8)))
    b = copy.deepcopy(a)
    b.predict_imu(_imu(0.01, (0.1, 0.0, 0.0), (0.0, 0.0, 9.8)))
    b.update_joint_angles(0.012, q0 + 0.01)
    assert a.t == 0.0
    assert b.t == pytest.approx(0.012)
    assert a.stats.predictions == 0
    assert b.stats.predictions > 0
    assert a.stats.total_accepted == 1
    assert b.stats.total_accepted == 2
    c = copy.deepcopy(a)
    for f in (a, c):
        f.predict_imu(_imu(0.01, (0.1, 0.0, 0.0), (0.0, 0.0, 9.8)))
        f.update_joint_angles(0.012, q0 + 0.01)
    np.testing.assert_array_equal(a._x, c._x)
    np.testing.assert_array_equal(a._P, c._P)


def test_fast_dcm_to_quat_is_the_geometry_function() -> None:
    rng = np.random.default_rng(5)
    qs = rng.normal(size=(300, 4))
    qs[:20, 1:] = 0.0
    qs[20:40, :2] = 0.0
    for q in qs:
        c = quat_to_dcm(q)
        ref = dcm_to_quat(c[None])[0]  # the batched (general) path
        np.testing.assert_array_equal(_quat.dcm_to_quat(c), ref)
        np.testing.assert_array_equal(dcm_to_quat(c), ref)


def test_half_xi_dcm() -> None:
    rng = np.random.default_rng(6)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        np.testing.assert_allclose(_half_xi_dcm(q), 0.5 * _quat.xi(q) @ _quat.dcm_nb(q), atol=1e-15)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(-3.0, 3.0), min_size=9, max_size=9),
    st.floats(-2.0, 2.0),
    st.floats(-12.0, 12.0),
)
def test_check_covariance_3x3_decides_as_lapack(
    entries: list[float], shift: float, log_scale: float
) -> None:
    """The 3 × 3 scalar path accepts exactly the matrices LAPACK's Cholesky factors, and
    returns numpy's symmetrisation bit for bit (cases within 1e-9 of singular skipped)."""
    A = np.reshape(entries, (3, 3))
    P = (A @ A.T + shift * np.eye(3)) * 10.0**log_scale
    eig = np.linalg.eigvalsh(P)
    assume(abs(eig.min()) > 1e-9 * max(abs(eig).max(), 1e-300))
    try:
        np.linalg.cholesky(P)
        lapack_ok = True
    except np.linalg.LinAlgError:
        lapack_ok = False
    if lapack_ok:
        out = ekf.check_covariance("P", P)
        assert out.dtype == np.float64
        np.testing.assert_array_equal(out, 0.5 * (P + P.T))
    else:
        with pytest.raises(NotPositiveDefiniteError, match="not positive definite"):
            ekf.check_covariance("P", P)


def test_check_covariance_3x3_symmetry_and_integers() -> None:
    with pytest.raises(NotPositiveDefiniteError, match="not symmetric"):
        ekf.check_covariance("P", np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    # a rounding-level asymmetry is accepted and averaged away
    P = np.diag([2.0, 3.0, 4.0])
    P[0, 1], P[1, 0] = 0.1, 0.1 * (1.0 + 1e-12)
    out = ekf.check_covariance("P", P)
    assert out[0, 1] == out[1, 0]
    np.testing.assert_array_equal(ekf.check_covariance("P", np.eye(3, dtype=np.int64)), np.eye(3))
    assert ekf.check_covariance("P", np.eye(3, dtype=np.int64)).dtype == np.float64
