"""Compiled small-matrix kernels against independent references and their numpy twins.

References: the textbook formulas written out with numpy/scipy in the test (``Φ P Φᵀ +
G Q Gᵀ dt``, ``scipy.linalg.cho_factor``/``cho_solve`` for ``S⁻¹ e``, the Joseph form
with an explicit block-diagonal ``M``), never the kernels' own output. Every kernel is
checked on its compiled path (numba, when installed) and on its numpy fallback.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.linalg import block_diag, cho_factor, cho_solve

from intelligent_lead import _jit
from intelligent_lead.estimation._lead_kernels import (
    ACCEPTED,
    DEFERRED,
    INFLATED,
    NOT_POSITIVE_DEFINITE,
    REJECTED,
    fk_innovation,
    propagate,
    track_still,
    update,
)
from intelligent_lead.estimation.ekf_kernels import (
    innovation,
    joseph_covariance,
    predict_covariance,
)
from intelligent_lead.kinematics._fk_kernels import revolute_frames, revolute_wrist
from intelligent_lead.kinematics.dh import (
    _cumulative,
    _link_matrices,
    forward_kinematics,
    geometric_jacobian,
)
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD

F = NDArray[np.float64]
PATHS = ("compiled", "numpy")


def _call(kernel: _jit.Kernel, path: str, *args: object) -> object:
    return kernel(*args) if path == "compiled" else kernel.numpy(*args)


def _spd(rng: np.random.Generator, n: int) -> F:
    a = rng.normal(size=(n, n))
    return a @ a.T + 0.1 * np.eye(n)


@pytest.mark.parametrize("path", PATHS)
def test_predict_covariance(path: str) -> None:
    rng = np.random.default_rng(1)
    for n, k in ((10, 6), (4, 2), (1, 1)):
        P, Phi = _spd(rng, n), np.eye(n) + 0.1 * rng.normal(size=(n, n))
        G, qc, dt = rng.normal(size=(n, k)), rng.uniform(0.1, 2.0, k), 0.004
        want = Phi @ P @ Phi.T + G @ np.diag(qc) @ G.T * dt
        got = np.asarray(_call(predict_covariance, path, Phi, P, G, qc, dt))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(got, got.T)


@pytest.mark.parametrize("path", PATHS)
def test_innovation(path: str) -> None:
    rng = np.random.default_rng(2)
    for n, m in ((10, 3), (10, 7), (5, 1)):
        P, R = _spd(rng, n), _spd(rng, m)
        H, e = rng.normal(size=(m, n)), rng.normal(size=m)
        PHt, S, Si, d2 = _call(innovation, path, P, H, R, e)  # type: ignore[misc]
        S_ref = H @ P @ H.T + R
        np.testing.assert_allclose(PHt, P @ H.T, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(Si @ S_ref, np.eye(m), atol=1e-9)
        assert d2 == pytest.approx(float(e @ cho_solve(cho_factor(S_ref), e)), rel=1e-9)


@pytest.mark.parametrize("path", PATHS)
def test_innovation_flags_a_covariance_that_is_not_positive_definite(path: str) -> None:
    P = np.eye(3)
    H = np.eye(3)
    R = -2.0 * np.eye(3)  # S = −I
    _, _, Si, d2 = _call(innovation, path, P, H, R, np.ones(3))  # type: ignore[misc]
    assert np.isnan(d2)
    assert np.all(np.isnan(Si))


@pytest.mark.parametrize("path", PATHS)
def test_joseph_covariance(path: str) -> None:
    rng = np.random.default_rng(3)
    n, m = 10, 3
    P, R = _spd(rng, n), _spd(rng, m)
    H = rng.normal(size=(m, n))
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    J = np.eye(4) - np.outer(q, q)
    for block, j0 in ((J, 6), (np.zeros((0, 0)), 0)):
        M = block_diag(np.eye(j0), block) if block.size else np.eye(n)
        L = M @ (np.eye(n) - K @ H)
        want = L @ P @ L.T + (M @ K) @ R @ (M @ K).T
        got = np.asarray(_call(joseph_covariance, path, P, K, H, R, block, j0))
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12)
        np.testing.assert_array_equal(got, got.T)


@pytest.mark.parametrize("path", PATHS)
def test_revolute_frames_match_the_link_product(path: str) -> None:
    rng = np.random.default_rng(4)
    chain = THESIS_LEAD
    for _ in range(20):
        q = rng.uniform(-3.0, 3.0, chain.n_joints)
        want = _cumulative(chain, _link_matrices(chain, q[None]))[0]
        got = _call(
            revolute_frames, path, chain._theta, q, chain._lk0, chain._lkc, chain._lks, chain.base
        )
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


def test_jit_off_keeps_the_numpy_version(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(_jit.JIT_ENV, "0")
    calls: list[str] = []

    def loops(x: float) -> float:
        calls.append("loops")
        return x + 1.0

    def fallback(x: float) -> float:
        calls.append("numpy")
        return x + 1.0

    k = _jit.Kernel(loops, fallback)
    assert k.implementation == "not used yet"
    assert k(1.0) == 2.0
    assert k(2.0) == 3.0
    assert calls == ["numpy", "numpy"]
    assert k.implementation.startswith("numpy")
    assert _jit.status()[k.name].startswith("numpy")


def test_compiled_when_numba_is_there() -> None:
    pytest.importorskip("numba", reason="numba is not installed")
    if not _jit.jit_enabled():
        pytest.skip("ILEAD_JIT=0 in the environment")
    P = np.eye(2)
    predict_covariance(P, P, np.eye(2), np.ones(2), 1.0)
    assert _jit.status()["predict_covariance"] == "numba"


@pytest.mark.parametrize("path", PATHS)
def test_revolute_wrist_against_dh_jacobian(path: str) -> None:
    """Tool pose, geometric Jacobian and det(J_v J_vᵀ) against the general D-H routines."""
    rng = np.random.default_rng(7)
    c = THESIS_LEAD
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, c.n_joints)
        T, J = np.full((4, 4), np.nan), np.full((6, c.n_joints), np.nan)
        det = _call(
            revolute_wrist, path, c._theta, q, c._lk0, c._lkc, c._lks, c.base, c.tool, 0, T, J
        )
        np.testing.assert_allclose(T, forward_kinematics(c, q), rtol=1e-12, atol=1e-14)
        J_ref = geometric_jacobian(c, q)
        np.testing.assert_allclose(J, J_ref, rtol=1e-12, atol=1e-14)
        Jv = J_ref[:3]
        assert det == pytest.approx(float(np.linalg.det(Jv @ Jv.T)), rel=1e-9, abs=1e-18)


def _state(rng: np.random.Generator) -> tuple[F, F]:
    x = np.concatenate((rng.normal(size=3), rng.normal(size=3), rng.normal(size=4)))
    x[6:] /= np.linalg.norm(x[6:])
    return x, _spd(rng, 10) * 1e-3


@pytest.mark.parametrize("path", PATHS)
def test_propagate_against_the_written_out_step(path: str) -> None:
    """Φ = I + A dt with the exact R(δq) block plus the base term B; Q_d = G Q_c Gᵀ dt."""
    from intelligent_lead.estimation import _quat
    from intelligent_lead.estimation.lead_model import lead_dynamics, lead_jacobian

    rng = np.random.default_rng(8)
    for _ in range(10):
        x, P = _state(rng)
        w, f = rng.normal(size=3), rng.normal(size=3) + np.array([0.0, 0.0, 9.8])
        g, dt = np.array([0.0, 0.0, -9.81]), 0.004
        B = 0.01 * rng.normal(size=(3, 6))
        var_v, var_g = 2e-3, 3e-5
        x1, P1 = np.full(10, np.nan), np.full((10, 10), np.nan)
        ok = _call(propagate, path, x, P, w, f, g, dt, var_v, var_g, B, x1, P1)
        assert ok is True or ok == 1
        phi = np.eye(10) + lead_jacobian(x, w, g) * dt
        phi[6:, 6:] = _quat.right_matrix(_quat.delta_quat(w, dt))
        phi[3:6, :6] += B
        G = np.vstack([_quat.skew(x[3:6]), 0.5 * _quat.xi(x[6:])])
        Q = np.zeros((10, 10))
        Q[3:, 3:] = var_g * dt * (G @ G.T)
        Q[3:6, 3:6] += var_v * dt * np.eye(3)
        np.testing.assert_allclose(P1, phi @ P @ phi.T + Q, rtol=1e-11, atol=1e-15)
        np.testing.assert_array_equal(P1, P1.T)
        x_ref = x + lead_dynamics(x, w, f, g) * dt
        np.testing.assert_allclose(x1[:6], x_ref[:6], rtol=1e-12, atol=1e-14)
        q_ref = _quat.right_matrix(_quat.delta_quat(w, dt)) @ x[6:]
        q_ref *= np.sign(q_ref[0]) / np.linalg.norm(q_ref)  # the scalar part kept ≥ 0
        np.testing.assert_allclose(x1[6:], q_ref, atol=1e-15)


@pytest.mark.parametrize("path", PATHS)
def test_update_against_the_textbook_kalman_step(path: str) -> None:
    """K = P Hᵀ S⁻¹, x + K e renormalised, Joseph form with the renormalisation's Jacobian."""
    rng = np.random.default_rng(9)
    H = np.eye(10)[[0, 1, 2, 6, 7, 8, 9]]
    for _ in range(10):
        x, P = _state(rng)
        R, e = _spd(rng, 7) * 1e-4, 0.01 * rng.normal(size=7)
        x1, P1, S = np.full(10, np.nan), np.full((10, 10), np.nan), np.full((7, 7), np.nan)
        d2, scale, status = _call(  # type: ignore[misc]
            update, path, x, P, H, R, e, np.inf, False, False, x1, P1, S
        )
        S_ref = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S_ref)
        x_ref = x + K @ e
        x_ref[6:] /= np.linalg.norm(x_ref[6:])
        q = x_ref[6:]
        M = block_diag(np.eye(6), np.eye(4) - np.outer(q, q))
        L = M @ (np.eye(10) - K @ H)
        P_ref = L @ P @ L.T + (M @ K) @ R @ (M @ K).T
        P_ref[6:, 6:] += 1e-12 * np.outer(q, q)
        assert status == ACCEPTED
        assert scale == 1.0
        assert d2 == pytest.approx(float(e @ cho_solve(cho_factor(S_ref), e)), rel=1e-10)
        np.testing.assert_allclose(S, S_ref, rtol=1e-12)
        np.testing.assert_allclose(x1, x_ref, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(P1, P_ref, rtol=1e-9, atol=1e-16)
        np.testing.assert_array_equal(P1, P1.T)
        # a gate below d² rejects (outputs untouched), defers, or inflates S to meet it
        x2, P2, S2 = np.full(10, np.nan), np.full((10, 10), np.nan), np.empty((7, 7))
        for reject, defer, want in ((True, False, REJECTED), (True, True, DEFERRED),
                                    (False, True, DEFERRED)):  # fmt: skip
            *_, st = _call(update, path, x, P, H, R, e, 0.5 * d2, reject, defer, x2, P2, S2)  # type: ignore[misc]
            assert st == want
            assert np.isnan(x2).all()
            assert np.isnan(P2).all()
        _, scale2, st2 = _call(update, path, x, P, H, R, e, 0.5 * d2, False, False, x2, P2, S2)  # type: ignore[misc]
        assert st2 == INFLATED
        assert scale2 == pytest.approx(2.0)
        np.testing.assert_allclose(S2, 2.0 * S_ref, rtol=1e-12)
        # the inflated update is the textbook step with R + (κ − 1) S
        K2 = P @ H.T @ np.linalg.inv(2.0 * S_ref)
        x_ref2 = x + K2 @ e
        x_ref2[6:] /= np.linalg.norm(x_ref2[6:])
        np.testing.assert_allclose(x2, x_ref2, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("path", PATHS)
def test_update_flags_an_innovation_covariance_that_is_not_positive_definite(path: str) -> None:
    x, P = _state(np.random.default_rng(10))
    H = np.eye(10)[:3]
    outs = (np.full(10, np.nan), np.full((10, 10), np.nan), np.empty((3, 3)))
    d2, _, st = _call(  # type: ignore[misc]
        update, path, x, P, H, -10.0 * np.eye(3), np.ones(3), np.inf, False, True, *outs
    )
    assert st == NOT_POSITIVE_DEFINITE
    assert np.isnan(d2)
    assert np.isnan(outs[0]).all()


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("m", [3, 7])
def test_fk_innovation_against_the_written_out_measurement(path: str, m: int) -> None:
    """Position: p_FK − p, σ² J_v J_vᵀ + floor² I; attitude: the tangent part of q_FK − q
    (q_FK on q's hemisphere) and ½Ξ C (σ² J_ω J_ωᵀ + floor² I) Cᵀ ½Ξᵀ + 10⁻¹⁰ q qᵀ."""
    from intelligent_lead.estimation import _quat

    rng = np.random.default_rng(11)
    c = THESIS_LEAD
    for k in range(10):
        q = rng.uniform(-1.5, 1.5, c.n_joints)
        T, J = forward_kinematics(c, q), geometric_jacobian(c, q)
        x, _ = _state(rng)
        if k % 2:  # the FK attitude on the far hemisphere of the state's
            x[6:] = -_quat.dcm_to_quat(T[:3, :3].T) + 0.01 * rng.normal(size=4)
            x[6:] /= np.linalg.norm(x[6:])
        var, fp, fq = 3e-6, 1e-6, 4e-6
        e, R = np.full(m, np.nan), np.full((m, m), np.nan)
        _call(fk_innovation, path, T, J, x, var, fp, fq, e, R)
        np.testing.assert_allclose(e[:3], T[:3, 3] - x[:3], rtol=1e-13, atol=1e-15)
        R_p = var * J[:3] @ J[:3].T + fp * np.eye(3)
        np.testing.assert_allclose(R[:3, :3], R_p, rtol=1e-12, atol=1e-18)
        if m == 3:
            continue
        qs = x[6:]
        q_fk = _quat.dcm_to_quat(T[:3, :3].T)
        q_fk = q_fk if q_fk @ qs >= 0 else -q_fk
        dq = q_fk - qs
        np.testing.assert_allclose(e[3:], dq - (qs @ dq) * qs, rtol=1e-12, atol=1e-15)
        G = 0.5 * _quat.xi(qs) @ _quat.dcm_nb(qs)
        S_w = var * J[3:] @ J[3:].T + fq * np.eye(3)
        np.testing.assert_allclose(
            R[3:, 3:], G @ S_w @ G.T + 1e-10 * np.outer(qs, qs), rtol=1e-11, atol=1e-20
        )
        np.testing.assert_array_equal(R[:3, 3:], 0.0)
        np.testing.assert_array_equal(R[3:, :3], 0.0)


@pytest.mark.parametrize("path", PATHS)
def test_track_still_resets_the_joints_that_moved(path: str) -> None:
    last = np.array([0.1, 0.2, 0.3, 0.4])
    theta = last + np.array([0.0, 1e-3, 0.0, 1e-13])  # joint 3 within 10⁻¹²: not a move
    since = np.array([0.5, 0.5, 1.0, 0.2])
    turned = np.ones(4)
    evidence = np.ones((2, 4))
    n = _call(track_still, path, theta, last, since, turned, evidence, 1.0)
    np.testing.assert_array_equal(since, [0.5, 1.0, 1.0, 0.2])
    np.testing.assert_array_equal(turned, [1.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(evidence, [[1.0, 0.0, 1.0, 1.0]] * 2)
    assert n == 2  # joints 0 and 3; joint 2's clock started at t itself


def test_warm_up_covers_what_the_lead_ekf_calls() -> None:
    """After warm_up, a lead EKF cycle (base motion unknown and known) compiles nothing new:
    the examples have the array layouts and read-only flags the package passes."""
    pytest.importorskip("numba", reason="numba is not installed")
    if not _jit.jit_enabled():
        pytest.skip("ILEAD_JIT=0 in the environment")
    from intelligent_lead.estimation.lead_ekf import BaseMotion, LeadEKF
    from intelligent_lead.messages import Frame, ImuSample

    _jit.warm_up()
    kernels = [k for k in _jit._KERNELS if k._examples is not None]
    # none fell back to numpy (a helper numba cannot compile would do that silently)
    assert {k.name: k.implementation for k in kernels} == {k.name: "numba" for k in kernels}
    before = {k.name: len(k._fn.signatures) for k in kernels}  # type: ignore[union-attr]
    q0 = np.array([0.0, 0.2, 0.6, 0.3, 0.1, 0.5, 0.2, 0.4])
    for base in (None, BaseMotion(np.array([0.0, 0.0, 0.3]), np.zeros(3), np.zeros(3))):
        ekf = LeadEKF()
        ekf.set_base_motion(base)
        ekf.update_joint_angles(0.0, q0)
        imu = ImuSample(
            t=0.004,
            angular_velocity=np.array([0.1, 0.0, 0.2]),
            specific_force=np.array([0.0, 0.1, 9.8]),
            frame=Frame.LEAD_SENSOR,
        )
        ekf.predict_imu(imu)
        ekf.update_joint_angles(0.008, q0 + 0.01)
        ekf.update_wrist_position(0.009, ekf.wrist_position, 1e-6 * np.eye(3))
    after = {k.name: len(k._fn.signatures) for k in kernels}  # type: ignore[union-attr]
    assert after == before
