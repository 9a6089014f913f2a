"""Quality indices wired into the lead EKF (§3.4): attachment, MOM, faulty encoders."""

from __future__ import annotations

import numpy as np
import pytest

from intelligent_lead.estimation.ekf import UpdateReason
from intelligent_lead.estimation.lead_ekf import BaseMotion, LeadEKF
from intelligent_lead.estimation.quality import QualityIndex, QualityPolicy, Sense
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.messages import ImuSample

Q0 = np.array([0.0, 0.2, 0.6, 0.3, 0.1, 0.5, 0.2, 0.4])
G_N = np.array([0.0, 0.0, -9.80665])


def _imu(t: float, T: np.ndarray, w_base: np.ndarray | None = None) -> ImuSample:
    C = T[:3, :3].T
    w = np.zeros(3) if w_base is None else C @ w_base
    return ImuSample(t=t, angular_velocity=w, specific_force=C @ -G_N)


def test_attachment_index_drops_fk_while_the_base_is_detached() -> None:
    """Force below the ATTACHMENT threshold: FK updates dropped (QUALITY); above: used."""
    ekf = LeadEKF()
    ekf.update_joint_angles(0.0, Q0)
    assert ekf.update_attachment(0.01, 0.1) is False  # 0.1 N < 0.5 N
    moved = Q0 + 0.05
    report = ekf.update_joint_angles(0.02, moved)
    assert not report.accepted
    assert report.reason is UpdateReason.QUALITY
    T0 = forward_kinematics(THESIS_LEAD, Q0)
    np.testing.assert_allclose(ekf.wrist_position, T0[:3, 3], atol=1e-9)
    assert ekf.update_attachment(0.03, 5.0) is True
    assert ekf.update_joint_angles(0.04, moved).accepted
    assert not np.allclose(ekf.wrist_position, T0[:3, 3], atol=1e-4)


def test_attachment_threshold_is_the_policy() -> None:
    """Changing the index's threshold changes which forces detach the base."""
    from dataclasses import replace

    from intelligent_lead.estimation.lead_ekf import LeadEKFConfig

    strict = QualityPolicy(QualityIndex.ATTACHMENT, Sense.HIGHER_IS_BETTER, 10.0, 10.0)
    ekf = LeadEKF(replace(LeadEKFConfig(), attachment_policy=strict))
    assert ekf.update_attachment(0.0, 5.0) is False
    assert LeadEKF().update_attachment(0.0, 5.0) is True


def test_manipulability_policy_drops_a_stretched_lead() -> None:
    """A straight lead has MOM ≈ 0 (3.46): with the default policy its FK is dropped."""
    ekf = LeadEKF()
    ekf.update_joint_angles(0.0, Q0)
    report = ekf.update_joint_angles(0.004, np.zeros(8))  # every joint 0: stretched chain
    assert report.reason is UpdateReason.QUALITY


def _run_stuck(known: bool) -> tuple[float, float, int | None]:
    """Joint 3 moves at 0.2 rad/s while its encoder is stuck; the IMU sees the true motion.

    Returns (fused error, FK error, flagged joint) after 1.5 s. The base is still, so the
    handle IMU's rate and specific force are the closed forms of the true pose.
    """
    ekf = LeadEKF()
    if known:
        ekf.set_base_motion(BaseMotion.still())
    h = 1e-4
    phases = np.linspace(0.0, 2.0, 8)

    def q_at(t: float) -> np.ndarray:
        q = Q0 + 0.1 * np.sin(2.0 * t + phases)  # every joint keeps moving
        q[3] += 0.2 * t
        return q

    fused_err = fk_err = 0.0
    for k in range(376):
        t = 0.004 * k
        q_true = q_at(t)
        if k % 2 == 0:
            T0 = forward_kinematics(THESIS_LEAD, q_true)
            Tp, Tm = (
                forward_kinematics(THESIS_LEAD, q_at(t + h)),
                forward_kinematics(THESIS_LEAD, q_at(t - h)),
            )
            Om = T0[:3, :3].T @ (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
            w = 0.5 * np.array([Om[2, 1] - Om[1, 2], Om[0, 2] - Om[2, 0], Om[1, 0] - Om[0, 1]])
            acc = (Tp[:3, 3] - 2 * T0[:3, 3] + Tm[:3, 3]) / (h * h)
            f = T0[:3, :3].T @ (acc - G_N)
            ekf.predict_imu(ImuSample(t=t, angular_velocity=w, specific_force=f))
        q_read = q_true.copy()
        if t >= 0.5:
            q_read[3] = q_at(0.5)[3]  # stuck from 0.5 s on
        ekf.update_joint_angles(t, q_read)
        truth = forward_kinematics(THESIS_LEAD, q_true)[:3, 3]
        fused_err = float(np.linalg.norm(ekf.wrist_position - truth))
        fk_err = float(np.linalg.norm(forward_kinematics(THESIS_LEAD, q_read)[:3, 3] - truth))
    return fused_err, fk_err, ekf.faulty_joint


def test_stuck_encoder_is_flagged_and_bridged_with_the_imu() -> None:
    """After 1 s stuck (0.2 rad of travel) FK is centimetres off; the fused wrist is not."""
    fused, fk, flagged = _run_stuck(known=True)
    assert flagged == 3
    assert fk > 0.01  # 0.2 rad of joint travel at the handle's lever
    # the error made before detection (0.5 s × 0.2 rad/s) stays; after it the IMU holds
    assert fused < 0.5 * fk


def test_stuck_encoder_only_flagged_when_the_base_motion_is_unknown() -> None:
    """Without a base-motion model the IMU cannot carry the joint: flagged, FK kept."""
    fused, fk, flagged = _run_stuck(known=False)
    assert flagged == 3
    assert abs(fused - fk) < 0.5 * fk


def _stuck_joints_by_arrays(
    ekf: LeadEKF, t: float, e: np.ndarray, R: np.ndarray, cols: object, J: np.ndarray
) -> tuple[list[int], np.ndarray]:
    """The stuck-joint score as whole-array expressions (the reference the filter's
    per-joint loop must equal bit for bit); returns the flags and the new evidence."""
    cfg = ekf.config
    evidence = ekf._evidence.copy()
    still = ekf._still_since < t
    frozen = ((t - ekf._still_since) >= cfg.stuck_after) & (ekf._turned >= cfg.stuck_rotation)
    acc = still & ~ekf._marginalised
    if acc.any():
        U = ekf._joint_columns(J, e.size)[:, acc]
        SiU = np.linalg.solve(ekf._P[cols][:, cols] + R, U)  # type: ignore[index]
        evidence[0, acc] += e @ SiU
        evidence[1, acc] += np.einsum("ij,ij->j", U, SiU)
    a, b = evidence
    with np.errstate(invalid="ignore"):
        frozen &= np.abs(a) >= cfg.stuck_evidence * np.sqrt(b)
    return [int(j) for j in np.flatnonzero(frozen)], evidence


@pytest.mark.parametrize("m", [3, 7])
def test_the_stuck_joint_score_is_the_array_formula(m: int) -> None:
    from intelligent_lead.estimation._lead_encoders import _COLS_P, _COLS_PQ

    rng = np.random.default_rng(m)
    ekf = LeadEKF()
    ekf.update_joint_angles(0.0, np.full(8, 0.3))
    ekf.set_base_motion(BaseMotion.still())
    n = 8
    cols = _COLS_PQ if m == 7 else _COLS_P
    for trial in range(40):
        ekf._n_still = 1
        ekf._still_since = rng.uniform(0.0, 2.0, n)
        ekf._turned = rng.uniform(0.0, 1.0, n)
        ekf._marginalised = rng.random(n) < 0.2
        ekf._evidence = np.vstack((rng.normal(0, 5, n), rng.uniform(0, 4, n)))
        if trial % 5 == 0:
            ekf._evidence[1, 2] = -1e-12  # rounding below zero: never flagged
        e, R = rng.normal(0, 0.01, m), np.eye(m) * 1e-4
        J = rng.normal(size=(6, n))
        expected, evidence = _stuck_joints_by_arrays(ekf, 1.5, e, R, cols, J)
        assert ekf._stuck_joints(1.5, e, R, cols, J) == expected
        assert ekf._evidence.tobytes() == evidence.tobytes()
