"""The lead EKF's handle-gyro bias, learnt from the FK's attitude corrections.

The truth is closed-form: joint angles as smooth functions of time, the handle's pose by
forward kinematics (2.7), the IMU's rate and specific force by central differences of
that pose, and a constant gyro bias added to the rate. The encoders are quantised as the
MAE2-A2 reads them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.estimation import _quat
from intelligent_lead.estimation.lead_ekf import BaseMotion, LeadEKF, LeadEKFConfig
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.encoder import MAE2_A2
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.messages import ImuSample

Q0 = np.array([0.0, 0.2, 0.6, 0.3, 0.1, 0.5, 0.2, 0.4])
G_N = np.array([0.0, 0.0, -9.80665])
BIAS = math.radians(0.2) * np.array([1.0, -1.0, 0.5])  # an MTi's turn-on bias, 1σ order
PHASES = np.linspace(0.0, 2.0, 8)


@dataclass(frozen=True)
class Outcome:
    bias: np.ndarray
    flagged: int  # FK updates after which a joint was flagged
    updates: int
    attitude_rms: float  # rad, over the second half, against the true attitude


def _q(t: float, still: int | None) -> np.ndarray:
    q = Q0 + 0.3 * np.sin(0.7 * t + PHASES)
    if still is not None:
        q[still] = Q0[still]  # the other joints carry the motion
    return q


def _ride(tau: float, still: int | None = None, duration: float = 20.0) -> Outcome:
    """IMU at 100 Hz, FK every 40 ms (the robot's pipeline), the base still and known."""
    ekf = LeadEKF(replace(LeadEKFConfig(), gyro_bias_time=tau))
    ekf.set_base_motion(BaseMotion.still())
    h = 1e-4
    flagged = updates = 0
    errors: list[float] = []
    for k in range(round(duration / 0.01)):
        t = 0.01 * k
        T0 = forward_kinematics(THESIS_LEAD, _q(t, still))
        Tp = forward_kinematics(THESIS_LEAD, _q(t + h, still))
        Tm = forward_kinematics(THESIS_LEAD, _q(t - h, still))
        Om = T0[:3, :3].T @ (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
        w = 0.5 * np.array([Om[2, 1] - Om[1, 2], Om[0, 2] - Om[2, 0], Om[1, 0] - Om[0, 1]])
        acc = (Tp[:3, 3] - 2 * T0[:3, 3] + Tm[:3, 3]) / (h * h)
        f = T0[:3, :3].T @ (acc - G_N)
        ekf.predict_imu(ImuSample(t=t, angular_velocity=w + BIAS, specific_force=f))
        if k % 4:
            continue
        counts = np.rint(_q(t, still) / MAE2_A2.step)
        ekf.update_joint_angles(t, counts * MAE2_A2.step)
        updates += 1
        flagged += ekf.faulty_joint is not None
        if t > duration / 2:
            E = _quat.dcm_nb(ekf.attitude) @ T0[:3, :3]  # C_n^b (estimate) · C_b^n (truth)
            errors.append(math.acos(min(1.0, max(-1.0, (float(np.trace(E)) - 1.0) / 2.0))))
    return Outcome(ekf.gyro_bias, flagged, updates, math.sqrt(float(np.mean(np.square(errors)))))


def test_the_bias_is_learnt_and_the_attitude_follows_the_fk() -> None:
    """The estimate comes within 25 % of the true bias, and the attitude error drops by more
    than half against the thesis's 10-state model, which has no bias state."""
    thesis, learnt = _ride(0.0), _ride(5.0)
    assert np.all(thesis.bias == 0.0)
    assert np.linalg.norm(learnt.bias - BIAS) < 0.25 * np.linalg.norm(BIAS)
    assert learnt.attitude_rms < 0.5 * thesis.attitude_rms
    assert thesis.flagged == learnt.flagged == 0


def test_a_still_wrist_joint_is_not_flagged_as_stuck_under_a_gyro_bias() -> None:
    """Joint 7 still while the others move: the bias's lasting attitude offset lies along its
    mostly rotational column, so without a bias estimate it scores like a stuck encoder."""
    thesis, learnt = _ride(0.0, still=6), _ride(5.0, still=6)
    assert thesis.flagged > 0.1 * thesis.updates
    assert learnt.flagged == 0


def test_a_stuck_encoder_is_still_flagged_with_the_bias_learnt() -> None:
    """Joint 4's reading freezes while the joint turns on at 0.2 rad/s: the bias estimate
    (at most gyro_bias_limit) cannot take that motion, and the detector flags the joint."""
    ekf = LeadEKF(replace(LeadEKFConfig(), gyro_bias_time=5.0))
    ekf.set_base_motion(BaseMotion.still())
    h = 1e-4

    def q_at(t: float) -> np.ndarray:
        q = Q0 + 0.1 * np.sin(2.0 * t + PHASES)
        q[3] += 0.2 * max(t - 4.0, 0.0)
        return q

    flagged: set[int] = set()
    for k in range(600):  # 6 s: the bias settles for 4 s, then joint 4 is stuck for 2 s
        t = 0.01 * k
        T0 = forward_kinematics(THESIS_LEAD, q_at(t))
        Tp = forward_kinematics(THESIS_LEAD, q_at(t + h))
        Tm = forward_kinematics(THESIS_LEAD, q_at(t - h))
        Om = T0[:3, :3].T @ (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
        w = 0.5 * np.array([Om[2, 1] - Om[1, 2], Om[0, 2] - Om[2, 0], Om[1, 0] - Om[0, 1]])
        f = T0[:3, :3].T @ ((Tp[:3, 3] - 2 * T0[:3, 3] + Tm[:3, 3]) / (h * h) - G_N)
        ekf.predict_imu(ImuSample(t=t, angular_velocity=w + BIAS, specific_force=f))
        if k % 4 == 0:
            q_read = q_at(t)
            q_read[3] = q_at(min(t, 4.0))[3]  # frozen from 4 s on
            ekf.update_joint_angles(t, q_read)
            if ekf.faulty_joint is not None:
                flagged.add(ekf.faulty_joint)
    assert flagged == {3}
    assert np.all(np.abs(ekf.gyro_bias) <= LeadEKFConfig().gyro_bias_limit)


@pytest.mark.parametrize(
    ("field", "value"),
    [("gyro_bias_time", -1.0), ("gyro_bias_time", math.nan), ("gyro_bias_limit", 0.0)],
)
def test_bad_bias_parameters_are_refused(field: str, value: float) -> None:
    with pytest.raises(ConfigurationError, match=field):
        replace(LeadEKFConfig(), **{field: value})
