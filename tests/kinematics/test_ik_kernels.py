"""The compiled position-only IK against a textbook damped-least-squares solve.

The reference is written out here with numpy: ``geometric_jacobian`` for J,
``np.linalg.solve`` for ``(J Jᵀ + λ² I)⁻¹ e`` and the null-space projector formed
explicitly as ``I − Jᵀ (J Jᵀ + 10⁻⁹ I)⁻¹ J``, with the Levenberg–Marquardt accept/reject
of the module docstring. Both implementations of the kernel (numba, when installed, and
the numpy fallback) are checked against it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from intelligent_lead import _jit
from intelligent_lead.kinematics._ik_kernels import dls_position
from intelligent_lead.kinematics.dh import (
    DHChain,
    DHConvention,
    DHLink,
    forward_kinematics,
    geometric_jacobian,
)
from intelligent_lead.kinematics.ik import solve_ik
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD

F = NDArray[np.float64]
PATHS = ("compiled", "numpy")


def _reference(
    chain: DHChain, target: F, q0: F, max_iter: int, tol: float
) -> tuple[F, float, int, bool]:
    """Textbook DLS with λ₀ = 0.01, k = 0.1, a 0.5 rad step limit (solve_ik's defaults)."""
    n = chain.n_joints
    lam, gain, max_step = 1e-2, 0.1, 0.5
    q = q0.copy()
    e = target - forward_kinematics(chain, q)[:3, 3]
    err = float(np.linalg.norm(e))
    iterations = 0
    while err >= tol and iterations < max_iter:
        iterations += 1
        jac = geometric_jacobian(chain, q)[:3]
        jjt = jac @ jac.T
        dq = jac.T @ np.linalg.solve(jjt + lam**2 * np.eye(3), e)
        projector = np.eye(n) - jac.T @ np.linalg.solve(jjt + 1e-9 * np.eye(3), jac)
        dq = dq + projector @ (gain * (q0 - q))
        norm = float(np.linalg.norm(dq))
        if norm > max_step:
            dq *= max_step / norm
        e_new = target - forward_kinematics(chain, q + dq)[:3, 3]
        if float(e_new @ e_new) < float(e @ e):
            q, e = q + dq, e_new
            err = float(np.linalg.norm(e))
            lam = max(lam * 0.5, 1e-6)
        else:
            lam = min(lam * 4.0, 1e3)
            gain *= 0.5
    return q, err, iterations, err < tol


def _call(
    path: str, chain: DHChain, target: F, q0: F, max_iter: int, tol: float
) -> tuple[F, F, float, int, bool]:
    q, T = np.empty(chain.n_joints), np.empty((4, 4))
    axis0 = 0 if chain.convention is DHConvention.STANDARD else 1
    args = (chain._theta, chain._lk0, chain._lkc, chain._lks, chain.base, chain.tool, axis0)
    solve = (target, q0, max_iter, tol, 1e-2, 0.1, 0.5, q, T)
    kernel: _jit.Kernel = dls_position
    out = kernel(*args, *solve) if path == "compiled" else kernel.numpy(*args, *solve)
    err, iterations, ok = out
    return q, T, float(err), int(iterations), bool(ok)


def _random_chain(rng: np.random.Generator, convention: DHConvention) -> DHChain:
    links = tuple(
        DHLink(*rng.uniform(0.05, 0.4, size=2), rng.normal(), theta=float(rng.normal()))
        for _ in range(6)
    )
    return DHChain(links, convention)


@pytest.mark.parametrize("path", PATHS)
def test_thesis_lead_solves_match_the_textbook_steps(path: str) -> None:
    rng = np.random.default_rng(21)
    q_home = np.array([0.0, 0.0, 0.3, 0.6, 0.0, 0.6, 0.0, 0.3])
    for _ in range(40):
        q0 = q_home + 0.2 * rng.normal(size=8)
        target = forward_kinematics(THESIS_LEAD, q0 + 0.1 * rng.normal(size=8))[:3, 3]
        want_q, want_err, want_iter, want_ok = _reference(THESIS_LEAD, target, q0, 30, 1e-7)
        q, T, err, iterations, ok = _call(path, THESIS_LEAD, target, q0, 30, 1e-7)
        assert (iterations, ok) == (want_iter, want_ok)
        np.testing.assert_allclose(q, want_q, rtol=0, atol=1e-9)
        assert math.isclose(err, want_err, rel_tol=1e-6, abs_tol=1e-12)
        np.testing.assert_allclose(T, forward_kinematics(THESIS_LEAD, q), rtol=0, atol=1e-13)


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("convention", list(DHConvention))
def test_random_chains_and_unreachable_targets(path: str, convention: DHConvention) -> None:
    rng = np.random.default_rng(22)
    for _ in range(20):
        chain = _random_chain(rng, convention)
        q0 = rng.normal(size=6)
        # a few iterations toward targets near and far: the rejected steps, the halved
        # pull and the step-length limit are all exercised
        target = forward_kinematics(chain, q0)[:3, 3] + rng.normal(scale=0.5, size=3)
        want_q, want_err, want_iter, want_ok = _reference(chain, target, q0, 8, 1e-9)
        q, _, err, iterations, ok = _call(path, chain, target, q0, 8, 1e-9)
        assert (iterations, ok) == (want_iter, want_ok)
        np.testing.assert_allclose(q, want_q, rtol=0, atol=1e-8)
        assert math.isclose(err, want_err, rel_tol=1e-6, abs_tol=1e-12)


def test_solve_ik_result_is_the_kernels() -> None:
    rng = np.random.default_rng(23)
    q0 = np.array([0.0, 0.0, 0.3, 0.6, 0.0, 0.6, 0.0, 0.3])
    target = forward_kinematics(THESIS_LEAD, q0 + 0.05 * rng.normal(size=8))[:3, 3]
    res = solve_ik(THESIS_LEAD, target, q0, position_only=True, tol=1e-8)
    want_q, _, want_iter, _ = _reference(THESIS_LEAD, target, q0, 100, 1e-8)
    assert res.converged
    assert res.iterations == want_iter
    np.testing.assert_allclose(res.q, want_q, rtol=0, atol=1e-9)
    assert res.tool_pose is not None
    np.testing.assert_allclose(res.tool_pose, forward_kinematics(THESIS_LEAD, res.q), atol=1e-13)
    assert res.orientation_error is None
