"""The link-angle lead in the lead pipeline: (2.16) against the serial link's FK, routing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.estimation.base_motion import BaseMotionConfig
from intelligent_lead.geometry.rotations import euler_to_dcm
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.lead.link_angle_wrist import LinkAngleWrist, link_angle_config_for
from intelligent_lead.lead.pipeline import LeadPipeline, LeadPipelineConfig
from intelligent_lead.messages import (
    Frame,
    ImuSample,
    LeadKind,
    LinkImuSample,
    Source,
    WheelOdometry,
)
from intelligent_lead.sim.sensors_link_imu import LinkImuChain, LinkImuConfig

EXACT = LinkImuConfig(gyro_std=0.0, accel_std=0.0, mag_std=0.0, gyro_bias_std=0.0)


def _static_samples(q: np.ndarray, base_world: np.ndarray, n: int) -> list[LinkImuSample]:
    chain = LinkImuChain(EXACT, THESIS_LEAD, np.random.default_rng(1))
    out = []
    for i in range(n):
        for k in range(chain.n_units):
            s = chain.measure(k, 0.01 * i, base_world, q)
            if s is not None:
                out.append(s)
    return out


def test_geometry_is_the_thesis_links() -> None:
    cfg, origin = link_angle_config_for(THESIS_LEAD)
    assert cfg.lengths == pytest.approx((0.2, 0.2, 0.2))  # Table 2.4: three 0.2 m segments
    assert len(origin) == 3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_static_hand_is_the_serial_links_forward_kinematics(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.8, 0.8, THESIS_LEAD.n_joints)
    base = np.eye(4)
    # a tilted, turned robot: the hand stays in lead_base
    base[:3, :3] = euler_to_dcm(0.05, -0.04, rng.uniform(-math.pi, math.pi))
    base[:3, 3] = [2.0, 1.0, 1.0]
    est = LinkAngleWrist()
    assert not est.initialized
    assert np.all(np.isnan(est.wrist_position))
    for s in _static_samples(q, base, 30):
        est.update_link_imu(s)
    assert est.initialized
    truth = forward_kinematics(THESIS_LEAD, q)[:3, 3]  # the independent serial-link FK
    np.testing.assert_allclose(est.wrist_position, truth, atol=2e-3)
    assert est.manipulability > 0.0


def test_pipeline_runs_the_link_angle_lead_from_link_samples() -> None:
    q = np.array((0.2, 0.3, 0.3, -0.5, 0.2, 0.6, 0.1, 0.3))
    pipe = LeadPipeline(LeadPipelineConfig(kind=LeadKind.LINK_ANGLE, reorder_window=0.0))
    assert isinstance(pipe.estimator, LinkAngleWrist)
    for s in _static_samples(q, np.eye(4), 30):
        pipe.handle(s)
    out = pipe.output(0.3)
    assert Source.LINK_IMU in out.fresh
    assert pipe.stats.processed[Source.LINK_IMU] == 5 * 28
    truth = forward_kinematics(THESIS_LEAD, q)[:3, 3]
    np.testing.assert_allclose(pipe.estimator.wrist_position, truth, atol=2e-3)


def test_link_samples_to_the_serial_lead_are_rejected_not_raised() -> None:
    pipe = LeadPipeline(LeadPipelineConfig(reorder_window=0.0))
    pipe.handle(LinkImuSample(0.01, 1, np.zeros(3), np.array([0, 0, 9.8]), np.ones(3)))
    pipe.output(0.02)
    assert pipe.stats.rejected[Source.LINK_IMU] == 1


def test_link_sample_validation() -> None:
    from intelligent_lead.errors import InvalidInputError

    with pytest.raises(InvalidInputError):
        LinkImuSample(0.0, -1, np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidInputError):
        LinkImuSample(0.0, 0, np.zeros(3), np.full(3, np.nan), np.zeros(3))


def test_odometry_gives_the_lead_ekf_the_rigid_body_base_motion() -> None:
    v, w, track = 0.8, 0.5, 0.56
    r = (0.15, -0.40, 1.0)
    cfg = LeadPipelineConfig(
        base_motion=BaseMotionConfig(lead_base_offset=r), wheel_base=track, reorder_window=0.0
    )
    pipe = LeadPipeline(cfg)
    left, right = v - w * track / 2, v + w * track / 2
    for i in range(20):
        t = 0.02 * i
        pipe.handle(WheelOdometry(t, left, right))
        pipe.handle(ImuSample(t + 0.01, np.zeros(3), np.array([0.0, 0.0, 9.8])))
    pipe.output(0.4)
    motion = pipe.estimator.base_motion  # type: ignore[attr-defined]
    assert motion is not None
    np.testing.assert_allclose(motion.angular_velocity, [0.0, 0.0, w], atol=1e-9)
    np.testing.assert_allclose(motion.angular_acceleration, 0.0, atol=1e-9)
    # steady turn: a₀ = Ω × v_axle + Ω × (Ω × r), in lead_base axes (x right, y forward)
    expected = np.array([-w * v, 0.0, 0.0]) + np.array([-(w**2) * r[0], -(w**2) * r[1], 0.0])
    np.testing.assert_allclose(motion.linear_acceleration, expected, atol=1e-9)


def test_without_a_base_motion_config_odometry_is_ignored() -> None:
    pipe = LeadPipeline(LeadPipelineConfig(reorder_window=0.0))
    pipe.handle(WheelOdometry(0.0, 0.5, 0.5))
    pipe.handle(ImuSample(0.01, np.zeros(3), np.array([0.0, 0.0, 9.8]), frame=Frame.LEAD_SENSOR))
    pipe.output(0.02)
    assert pipe.stats.ignored == 1
    assert not pipe.estimator.base_motion_known  # type: ignore[attr-defined]
