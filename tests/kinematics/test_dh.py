"""D-H forward kinematics, Jacobian and manipulability (thesis (2.7)–(2.9), (3.46)).

Reference values of the thesis lead (Table 2.4) from Robotics Toolbox for Python 1.5.0
(``DHRobot`` of ``RevoluteDH``/``RevoluteMDH`` links, lengths in mm, the S row as a
fixed tool), as quoted with the task; the Jacobian against central finite differences of
the forward kinematics; the link matrices against products of elementary transforms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.geometry.rotations import euler_to_dcm, rot_x, rot_z, skew
from intelligent_lead.geometry.transforms import make_transform
from intelligent_lead.kinematics.dh import (
    DHChain,
    DHConvention,
    DHLink,
    JointType,
    chain_reach,
    forward_kinematics,
    geometric_jacobian,
    joint_transforms,
    link_transform,
    manipulability,
    manipulability_batch,
    pose_to_position_euler,
)
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD, THESIS_LEAD_MODIFIED
from tests.strategies import joint_vectors

Q = np.arange(1, 9) * 0.1

# Robotics Toolbox for Python 1.5.0, standard DH, mm (quoted with the task).
RTB_ROTATION = np.array(
    [
        [-0.810315083, -0.315473948, -0.493827556],
        [0.534961265, -0.054286572, -0.843130721],
        [0.239177572, -0.947380154, 0.212755570],
    ]
)
RTB_POSITION_MM = np.array([347.994580103, -413.708034428, 180.184123600])
RTB_MANIPULABILITY = 3.494376704e-03
RTB_MODIFIED_POSITION_MM = np.array([-290.433943642, -159.978361960, 496.382705372])
RTB_MODIFIED_MANIPULABILITY = 6.280191160e-03

# 9 decimals printed: rotation to 1e-8, positions to 1e-6 mm, manipulability rel 1e-8.


def test_thesis_lead_at_zero() -> None:
    t = forward_kinematics(THESIS_LEAD, np.zeros(8))
    np.testing.assert_allclose(t[:3, :3], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(t[:3, 3] * 1000.0, [0.0, -610.0, 50.0], atol=1e-9)
    assert manipulability(geometric_jacobian(THESIS_LEAD, np.zeros(8))) == pytest.approx(
        0.0, abs=1e-9
    )


def test_thesis_lead_matches_robotics_toolbox() -> None:
    t = forward_kinematics(THESIS_LEAD, Q)
    np.testing.assert_allclose(t[:3, :3], RTB_ROTATION, atol=1e-8)
    np.testing.assert_allclose(t[:3, 3] * 1000.0, RTB_POSITION_MM, atol=1e-6)
    m = manipulability(geometric_jacobian(THESIS_LEAD, Q))
    assert m == pytest.approx(RTB_MANIPULABILITY, rel=1e-8)


def test_modified_reading_matches_robotics_toolbox() -> None:
    t0 = forward_kinematics(THESIS_LEAD_MODIFIED, np.zeros(8))
    np.testing.assert_allclose(t0[:3, 3] * 1000.0, [0.0, 0.0, 660.0], atol=1e-9)
    t = forward_kinematics(THESIS_LEAD_MODIFIED, Q)
    np.testing.assert_allclose(t[:3, 3] * 1000.0, RTB_MODIFIED_POSITION_MM, atol=1e-6)
    m = manipulability(geometric_jacobian(THESIS_LEAD_MODIFIED, Q))
    assert m == pytest.approx(RTB_MODIFIED_MANIPULABILITY, rel=1e-8)


def _tz(d: float) -> np.ndarray:
    return make_transform(np.eye(3), [0.0, 0.0, d])


def _tx(a: float) -> np.ndarray:
    return make_transform(np.eye(3), [a, 0.0, 0.0])


def _rz(t: float) -> np.ndarray:
    return make_transform(rot_z(t), np.zeros(3))


def _rx(t: float) -> np.ndarray:
    return make_transform(rot_x(t), np.zeros(3))


@pytest.mark.parametrize("convention", list(DHConvention))
def test_link_matrix_is_product_of_elementary_transforms(convention: DHConvention) -> None:
    links = (
        DHLink(a=0.3, alpha=0.7, d=0.1, theta=0.2, offset=0.05),
        DHLink(a=-0.2, alpha=-1.1, d=0.4, theta=0.3, joint_type=JointType.PRISMATIC, offset=0.1),
    )
    chain = DHChain(links, convention)
    q = np.array([0.9, 0.25])
    got = link_transform(chain, q)
    theta = [0.2 + 0.05 + 0.9, 0.3]
    d = [0.1, 0.4 + 0.1 + 0.25]
    for i, k in enumerate(links):
        if convention is DHConvention.STANDARD:
            expected = _rz(theta[i]) @ _tz(d[i]) @ _tx(k.a) @ _rx(k.alpha)
        else:
            expected = _rx(k.alpha) @ _tx(k.a) @ _rz(theta[i]) @ _tz(d[i])
        np.testing.assert_allclose(got[i], expected, atol=1e-14)


@pytest.mark.parametrize("chain", [THESIS_LEAD, THESIS_LEAD_MODIFIED])
@settings(deadline=None, max_examples=40)
@given(q=joint_vectors(8))
def test_fk_composition_and_rigidity(chain: DHChain, q: np.ndarray) -> None:
    frames = joint_transforms(chain, q)
    assert frames.shape == (9, 4, 4)
    np.testing.assert_allclose(frames[-1] @ chain.tool, forward_kinematics(chain, q), atol=1e-14)
    r = forward_kinematics(chain, q)[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-13)
    assert np.linalg.norm(forward_kinematics(chain, q)[:3, 3]) <= chain_reach(chain) + 1e-12


def _fd_jacobian(chain: DHChain, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(q.size):
        e = np.zeros(q.size)
        e[i] = h
        tp, tm = forward_kinematics(chain, q + e), forward_kinematics(chain, q - e)
        v = (tp[:3, 3] - tm[:3, 3]) / (2 * h)
        dr = (tp[:3, :3] - tm[:3, :3]) / (2 * h)
        w_skew = dr @ forward_kinematics(chain, q)[:3, :3].T  # Ṙ Rᵀ = S(ω)
        cols.append(np.concatenate([v, [w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]]]))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("chain", [THESIS_LEAD, THESIS_LEAD_MODIFIED])
@settings(deadline=None, max_examples=25)
@given(q=joint_vectors(8))
def test_jacobian_matches_finite_differences(chain: DHChain, q: np.ndarray) -> None:
    # central differences: error O(h²) ≈ 1e-12 plus rounding ≈ 1e-10
    np.testing.assert_allclose(geometric_jacobian(chain, q), _fd_jacobian(chain, q), atol=1e-8)


def test_jacobian_with_prismatic_joint_base_and_tool() -> None:
    base = make_transform(rot_z(0.4) @ rot_x(0.2), [0.1, -0.2, 0.3])
    tool = make_transform(rot_x(-0.3), [0.05, 0.0, 0.02])
    for convention in DHConvention:
        chain = DHChain(
            (
                DHLink(a=0.2, alpha=0.5, d=0.1),
                DHLink(a=0.1, alpha=-0.7, d=0.0, joint_type=JointType.PRISMATIC),
                DHLink(a=0.3, alpha=1.2, d=-0.1, offset=0.3),
            ),
            convention,
            tool=tool,
            base=base,
        )
        q = np.array([0.3, 0.15, -0.8])
        np.testing.assert_allclose(geometric_jacobian(chain, q), _fd_jacobian(chain, q), atol=1e-8)
        assert chain_reach(chain) == math.inf


def test_batched_fk_and_jacobian_match_single() -> None:
    rng = np.random.default_rng(11)
    qs = rng.uniform(-math.pi, math.pi, size=(3, 4, 8))
    t = forward_kinematics(THESIS_LEAD, qs)
    j = geometric_jacobian(THESIS_LEAD, qs)
    assert t.shape == (3, 4, 4, 4)
    assert j.shape == (3, 4, 6, 8)
    np.testing.assert_allclose(t[1, 2], forward_kinematics(THESIS_LEAD, qs[1, 2]), atol=1e-15)
    np.testing.assert_allclose(j[2, 3], geometric_jacobian(THESIS_LEAD, qs[2, 3]), atol=1e-15)
    m = manipulability_batch(j)
    assert m.shape == (3, 4)
    assert m[0, 1] == pytest.approx(manipulability(j[0, 1]), rel=1e-12)


def test_manipulability_is_sqrt_det() -> None:
    j = geometric_jacobian(THESIS_LEAD, Q)
    assert manipulability(j) == pytest.approx(math.sqrt(np.linalg.det(j @ j.T)), rel=1e-9)
    assert manipulability(np.ones((4, 2))) == 0.0  # more rows than columns: rank < m
    with pytest.raises(InvalidInputError):
        manipulability(np.ones((2, 2, 2)))


def test_pose_to_position_euler_2_9() -> None:
    r = euler_to_dcm(0.3, -0.4, 2.0).T  # C_b^n: tool axes in the base frame
    t = make_transform(r, [0.1, 0.2, 0.3])
    pos, rpy = pose_to_position_euler(t)
    np.testing.assert_allclose(pos, [0.1, 0.2, 0.3])
    # (2.9) with 1-based entries
    expected = [
        math.atan2(t[2, 1], t[2, 2]),
        math.atan2(-t[2, 0], math.hypot(t[2, 1], t[2, 2])),
        math.atan2(t[1, 0], t[0, 0]),
    ]
    np.testing.assert_allclose(rpy, expected, atol=1e-14)
    np.testing.assert_allclose(rpy, [0.3, -0.4, 2.0], atol=1e-14)


def test_angular_jacobian_column_is_axis() -> None:
    # For a revolute joint the angular column equals its axis; spot-check the skew identity.
    j = geometric_jacobian(THESIS_LEAD, Q)
    frames = joint_transforms(THESIS_LEAD, Q)
    p = forward_kinematics(THESIS_LEAD, Q)[:3, 3]
    for i in range(8):
        z, o = frames[i, :3, 2], frames[i, :3, 3]
        np.testing.assert_allclose(j[3:, i], z, atol=1e-15)
        np.testing.assert_allclose(j[:3, i], skew(z) @ (p - o), atol=1e-15)


def test_bad_inputs() -> None:
    with pytest.raises(InvalidInputError, match="8 joint values"):
        forward_kinematics(THESIS_LEAD, np.zeros(7))
    with pytest.raises(InvalidInputError):
        forward_kinematics(THESIS_LEAD, np.full(8, np.nan))
    with pytest.raises(ConfigurationError):
        DHLink(a=float("nan"), alpha=0.0, d=0.0)
    with pytest.raises(ConfigurationError):
        DHChain(())
    with pytest.raises(ConfigurationError):
        DHChain((DHLink(0.1, 0.0, 0.0),), tool=np.eye(4) * 2.0)
