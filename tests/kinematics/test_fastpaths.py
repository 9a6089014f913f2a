"""The single-configuration fast paths of dh and ik agree with the general (batched) paths."""

from __future__ import annotations

import numpy as np
import pytest

from intelligent_lead.kinematics._fk_kernels import revolute_jacobian
from intelligent_lead.kinematics.dh import (
    DHChain,
    DHConvention,
    DHLink,
    forward_kinematics,
    geometric_jacobian,
    joint_transforms,
)
from intelligent_lead.kinematics.ik import _solve_spd3, solve_ik
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD


def _random_chain(rng: np.random.Generator, convention: DHConvention) -> DHChain:
    links = tuple(
        DHLink(*rng.normal(size=3), theta=float(rng.normal()), offset=float(rng.normal()))
        for _ in range(5)
    )
    return DHChain(links, convention)


@pytest.mark.parametrize("convention", list(DHConvention))
def test_one_configuration_equals_the_batched_path(convention: DHConvention) -> None:
    rng = np.random.default_rng(11)
    for _ in range(100):
        chain = _random_chain(rng, convention)
        q = 3.0 * rng.normal(size=5)
        # a (1, n) batch takes the general code; the one-configuration path may be the
        # compiled kernel, whose sums run in another order: equal to rounding (a few ulp)
        for fn in (joint_transforms, forward_kinematics, geometric_jacobian):
            np.testing.assert_allclose(fn(chain, q), fn(chain, q[None])[0], rtol=0, atol=1e-13)


def test_solve_spd3_matches_lapack() -> None:
    rng = np.random.default_rng(12)
    for _ in range(200):
        j = rng.normal(size=(3, 8))
        a = j @ j.T
        b = rng.normal(size=3)
        for shift in (1e-9, 1e-4, 1.0):
            np.testing.assert_allclose(
                _solve_spd3(a, shift, b), np.linalg.solve(a + shift * np.eye(3), b), rtol=1e-9
            )


def test_position_ik_still_reaches_targets() -> None:
    rng = np.random.default_rng(13)
    q0 = np.array([0.0, 0.0, 0.3, 0.6, 0.0, 0.6, 0.0, 0.3])
    for _ in range(50):
        q = q0 + 0.3 * rng.normal(size=8)
        target = forward_kinematics(THESIS_LEAD, q)[:3, 3]
        res = solve_ik(THESIS_LEAD, target, q + 0.05 * rng.normal(size=8), position_only=True)
        assert res.converged
        p = forward_kinematics(THESIS_LEAD, res.q)[:3, 3]
        assert np.linalg.norm(p - target) < 1e-6


@pytest.mark.parametrize("convention", list(DHConvention))
def test_compiled_jacobian_equals_its_numpy_twin_bit_for_bit(convention: DHConvention) -> None:
    # element-wise arithmetic only: numba and numpy round every operation alike
    rng = np.random.default_rng(14)
    axis0 = 0 if convention is DHConvention.STANDARD else 1
    for _ in range(100):
        chain = _random_chain(rng, convention)
        q = 3.0 * rng.normal(size=5)
        frames = joint_transforms(chain, q)
        tool = frames[-1] @ chain.tool
        a, b = np.empty((6, 5)), np.empty((6, 5))
        revolute_jacobian(frames, tool, axis0, a)
        revolute_jacobian.numpy(frames, tool, axis0, b)
        np.testing.assert_array_equal(a, b)
        # the general (batched) code's Jacobian: columns z × (p − o); z
        np.testing.assert_allclose(a, geometric_jacobian(chain, q[None])[0], rtol=0, atol=1e-13)
