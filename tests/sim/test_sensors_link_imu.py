"""The link-angle lead's simulated AHRS units against closed-form kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.kinematics.dh import forward_kinematics, joint_transforms
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.messages import Frame
from intelligent_lead.sim.sensors_link_imu import LinkImuChain, LinkImuConfig, link_unit_poses

G = 9.80665
Q0 = np.array((0.2, 0.3, 0.3, -0.5, 0.2, 0.6, 0.1, 0.3))
EXACT = LinkImuConfig(gyro_std=0.0, accel_std=0.0, mag_std=0.0, gyro_bias_std=0.0)


def _yaw_pose(psi: float, radius: float) -> np.ndarray:
    """lead_base at ``radius`` from the world z axis, turned by ``psi`` about it."""
    c, s = math.cos(psi), math.sin(psi)
    tf = np.eye(4)
    tf[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    tf[:3, 3] = [radius * c, radius * s, 1.0]
    return tf


def test_unit_poses_follow_the_serial_links_joint_points() -> None:
    poses = link_unit_poses(THESIS_LEAD, Q0)
    frames = joint_transforms(THESIS_LEAD, Q0)
    assert len(poses) == 5
    np.testing.assert_allclose(poses[0], np.eye(4))
    np.testing.assert_allclose(poses[-1], forward_kinematics(THESIS_LEAD, Q0), atol=1e-12)
    for k, (a, b) in enumerate(((2, 3), (3, 5), (5, 7))):
        # the unit sits at the middle of the segment, its x axis along it (0.2 m each)
        pa, pb = frames[a][:3, 3], frames[b][:3, 3]
        np.testing.assert_allclose(poses[k + 1][:3, 3], 0.5 * (pa + pb), atol=1e-12)
        np.testing.assert_allclose(poses[k + 1][:3, 0], (pb - pa) / 0.2, atol=1e-9)
        assert np.linalg.norm(pb - pa) == pytest.approx(0.2, abs=1e-9)


def test_static_units_read_gravity_and_the_field_in_their_body_frame() -> None:
    chain = LinkImuChain(EXACT, THESIS_LEAD, np.random.default_rng(0))
    poses = link_unit_poses(THESIS_LEAD, Q0)
    field = EXACT.field_world
    for i in range(4):
        samples = [chain.measure(k, 0.01 * i, np.eye(4), Q0) for k in range(5)]
    for k, s in enumerate(samples):
        assert s is not None
        assert s.link == k
        assert s.frame is Frame.LEAD_LINK
        rot = poses[k][:3, :3]
        np.testing.assert_allclose(s.specific_force, rot.T @ [0.0, 0.0, G], atol=1e-6)
        np.testing.assert_allclose(s.angular_velocity, 0.0, atol=1e-9)
        np.testing.assert_allclose(s.magnetic_field, rot.T @ field, atol=1e-12)


def test_turning_base_reads_the_rigid_body_rates_at_uneven_state_times() -> None:
    # the physics states of 250 Hz seen at 100 Hz ticks: 8 and 12 ms apart in turn
    omega, radius = 0.6, 0.5
    chain = LinkImuChain(EXACT, THESIS_LEAD, np.random.default_rng(0))
    times = [0.008, 0.02, 0.028, 0.04, 0.048, 0.06]
    out = []
    for t in times:
        out.append(chain.measure(0, t, _yaw_pose(omega * t, radius), Q0))
    for s in out[2:]:
        assert s is not None
        psi = omega * s.t
        rot = _yaw_pose(psi, radius)[:3, :3]
        centripetal = -(omega**2) * radius * np.array([math.cos(psi), math.sin(psi), 0.0])
        expected = rot.T @ (centripetal + np.array([0.0, 0.0, G]))
        np.testing.assert_allclose(s.specific_force, expected, atol=2e-3)
        np.testing.assert_allclose(s.angular_velocity, [0.0, 0.0, omega], atol=1e-9)


def test_bad_units_and_configs_are_refused() -> None:
    chain = LinkImuChain(EXACT, THESIS_LEAD, np.random.default_rng(0))
    with pytest.raises(InvalidInputError):
        chain.measure(5, 0.0, np.eye(4), Q0)
    with pytest.raises(ConfigurationError):
        LinkImuConfig(rate_hz=0.0)
    with pytest.raises(ConfigurationError):
        LinkImuConfig(magnetic_dip=math.pi / 2)
