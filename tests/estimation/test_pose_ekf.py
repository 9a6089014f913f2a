"""Pose tracker: odometry integration (closed forms), landmark gating, re-initialisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.estimation.pose_ekf import LocalisationConfig, PoseTracker, _wrap
from intelligent_lead.geometry.rotations import wrap_angle
from intelligent_lead.messages import LandmarkFix, WheelOdometry


def _drive(
    tracker: PoseTracker, left: float, right: float, seconds: float, t0: float = 0.0
) -> float:
    t = t0
    for k in range(round(seconds * 50) + 1):
        t = t0 + k / 50
        tracker.handle_odometry(WheelOdometry(t=t, left=left, right=right))
    return t


def test_straight_line_and_circle_match_closed_forms() -> None:
    tracker = PoseTracker(LocalisationConfig(wheel_base=0.5))
    assert tracker.pose(0.0) is None
    tracker.handle_fix(LandmarkFix(t=0.0, x=1.0, y=2.0, yaw=0.0))
    t = _drive(tracker, 0.4, 0.4, 2.0)
    pose = tracker.pose(t)
    assert pose is not None
    assert (pose.x, pose.y, pose.yaw) == pytest.approx((1.8, 2.0, 0.0), abs=1e-9)
    # Quarter circle: v = 0.3, w = (0.4 - 0.2) / 0.5 = 0.4 rad/s, radius 0.75 m.
    t_start = t
    t = _drive(tracker, 0.2, 0.4, math.pi / 2 / 0.4, t0=t)
    turned = 0.4 * (t - t_start)
    pose = tracker.pose(t)
    assert pose is not None
    # Mid-point integration: chord error v·dt·(ω·dt)²/24 per step ≈ 1.6e-8 m, 196 steps.
    assert pose.x == pytest.approx(1.8 + 0.75 * math.sin(turned), abs=1e-5)
    assert pose.y == pytest.approx(2.0 + 0.75 * (1 - math.cos(turned)), abs=1e-5)
    assert pose.yaw == pytest.approx(turned, abs=1e-9)


def test_wrong_fix_is_gated_and_counted() -> None:
    tracker = PoseTracker()
    tracker.handle_fix(LandmarkFix(t=0.0, x=1.0, y=1.0, yaw=0.1))
    report = tracker.handle_fix(LandmarkFix(t=0.1, x=2.0, y=1.0, yaw=0.1, landmark_id=9))  # "E1"
    assert report is not None
    assert not report.accepted
    assert tracker.stats.fixes_rejected == 1
    pose = tracker.pose(0.1)
    assert pose is not None
    assert pose.x == pytest.approx(1.0)


def test_consistent_disagreeing_fixes_reinitialise() -> None:
    tracker = PoseTracker(LocalisationConfig(reinit_after=5))
    tracker.handle_fix(LandmarkFix(t=0.0, x=1.0, y=1.0, yaw=0.0))
    rng = np.random.default_rng(3)
    for k in range(5):
        tracker.handle_fix(
            LandmarkFix(t=0.1 * (k + 1), x=3.0 + 0.01 * rng.standard_normal(), y=1.0, yaw=0.0)
        )
    assert tracker.stats.reinitialisations == 1
    pose = tracker.pose(0.5)
    assert pose is not None
    assert pose.x == pytest.approx(3.0, abs=0.05)


def test_covariance_grows_with_odometry_and_shrinks_with_fixes() -> None:
    tracker = PoseTracker()
    tracker.handle_fix(LandmarkFix(t=0.0, x=0.0, y=0.0, yaw=0.0))
    p0 = np.trace(tracker.covariance())
    t = _drive(tracker, 0.5, 0.5, 3.0)
    p1 = np.trace(tracker.covariance())
    assert p1 > p0
    tracker.handle_fix(LandmarkFix(t=t, x=1.5, y=0.0, yaw=0.0))
    assert np.trace(tracker.covariance()) < p1


def test_bad_config_is_refused() -> None:
    with pytest.raises(ConfigurationError, match="wheel_base"):
        LocalisationConfig(wheel_base=0.0)


def test_the_trackers_scalar_wrap_is_wrap_angle_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    angles = [*rng.normal(0.0, 10.0, 2000).tolist(), 0.0, -0.0, math.pi, -math.pi, 7 * math.pi]
    for a in angles:
        assert _wrap(a) == float(wrap_angle(a))
        assert math.copysign(1.0, _wrap(a)) == math.copysign(1.0, float(wrap_angle(a)))
    with pytest.raises(InvalidInputError):
        _wrap(math.inf)
