"""The link-angle lead estimator (thesis §2.4, (2.16)) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.estimation.link_angle_lead import LinkAngleLead, LinkAngleLeadConfig
from intelligent_lead.geometry.rotations import euler_to_dcm

G = np.array([0.0, 0.0, -9.80665])
DIP = math.radians(50.0)
M = np.array([0.0, math.cos(DIP), -math.sin(DIP)])  # ENU field, north on +y


def _static_lead(rotations: list[np.ndarray], offset: np.ndarray) -> LinkAngleLead:
    lead = LinkAngleLead(LinkAngleLeadConfig(lengths=(0.2, 0.2, 0.2), handle_offset=tuple(offset)))
    gyro = np.zeros((4, 3))
    accel = np.stack([R.T @ -G for R in rotations])
    mag = np.stack([R.T @ M for R in rotations])
    for k in range(30):
        lead.update(0.01 * k, gyro, accel, mag)
    return lead


def test_static_chain_end_is_the_sum_of_link_vectors() -> None:
    """Still links: each AHRS's attitude is exact, so (2.16) gives Σ R_k [d, 0, 0] + R_h b."""
    angles = [(0.1, -0.3, 1.2), (0.0, 0.4, -0.5), (-0.2, 0.1, 2.0), (0.3, 0.2, 0.1)]
    rotations = [euler_to_dcm(*a).T for a in angles]  # body → ENU
    offset = np.array([0.0, 0.01, 0.0])
    lead = _static_lead(rotations, offset)
    origin = np.array([1.0, 2.0, 0.35])
    expected = (
        origin + sum(R @ np.array([0.2, 0.0, 0.0]) for R in rotations[:3]) + rotations[3] @ offset
    )
    np.testing.assert_allclose(lead.wrist(origin), expected, atol=1e-6)


def test_joint_rotations_and_nine_axis_manipulability() -> None:
    """Two links turned 90° apart about z: joint rotation angle π/2; a straight chain has
    a singular 6 × 9 Jacobian (MOM 0), a bent one does not."""
    Rz = euler_to_dcm(0.0, 0.0, -math.pi / 2).T  # body x → world y
    straight = _static_lead([np.eye(3)] * 4, np.zeros(3))
    assert straight.manipulability() == pytest.approx(0.0, abs=1e-9)
    bent = _static_lead([np.eye(3), Rz, np.eye(3), np.eye(3)], np.zeros(3))
    angles = np.linalg.norm(bent.joint_rotations(), axis=1)
    np.testing.assert_allclose(angles, [math.pi / 2, math.pi / 2], atol=1e-6)
    assert bent.manipulability() > 1e-4
