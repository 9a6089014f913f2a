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
from intelligent_lead.estimation.ekf_kernels import (
    innovation,
    joseph_covariance,
    predict_covariance,
)
from intelligent_lead.kinematics._fk_kernels import revolute_frames
from intelligent_lead.kinematics.dh import _cumulative, _link_matrices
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
