"""LeadPipeline: ordering, freshness, dropouts, release, trims, late drops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, TimestampError
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.encoder import angles_to_counts
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.lead.pipeline import LeadPipeline, LeadPipelineConfig
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    Frame,
    GateReason,
    ImuSample,
    Joint,
    LaserScan,
    SkeletonFrame,
    Source,
    TrimPressed,
    UserState,
)

G = 9.80665
Q_POSE = np.array([0.2, -0.6, 0.1, 0.9, 0.2, 0.4, 0.0, 0.0])
T_POSE = forward_kinematics(THESIS_LEAD, Q_POSE)
WRIST = T_POSE[:3, 3]
TRIM_SPEED = math.hypot(0.30, 0.27)
# body built around the FK wrist: right arm straight forward at D_SH = TRIM_SPEED
RIGHT = WRIST - np.array([0.0, TRIM_SPEED, 0.0])
LEFT = RIGHT - np.array([0.4, 0.0, 0.0])
TORSO = (LEFT + RIGHT) / 2 - np.array([0.0, 0.0, 0.3])
BODY = {Joint.LEFT_SHOULDER: LEFT, Joint.RIGHT_SHOULDER: RIGHT, Joint.TORSO: TORSO}


def _stream(t_end, *, skeleton_gap=None, body=None, enc_until=math.inf):
    """Static user and lead: encoders 250 Hz, IMU 100 Hz (at rest), skeleton 30 Hz."""
    body = body if body is not None else BODY
    counts = angles_to_counts(Q_POSE)
    f_b = T_POSE[:3, :3].T @ np.array([0.0, 0.0, G])  # at rest: f = −g, in the sensor frame
    msgs = []
    for k in range(int(t_end * 250) + 1):
        if k / 250 <= enc_until:
            msgs.append(EncoderReading(k / 250, counts))
    msgs += [ImuSample(k / 100, np.zeros(3), f_b) for k in range(int(t_end * 100) + 1)]
    for k in range(int(t_end * 30) + 1):
        t = k / 30
        if skeleton_gap is not None and skeleton_gap[0] <= t < skeleton_gap[1]:
            continue
        msgs.append(SkeletonFrame(t, dict(body)))
    return sorted(msgs, key=lambda m: m.t)


def test_static_user_is_tracked_with_open_gate():
    pipe = LeadPipeline()
    for m in _stream(1.0):
        pipe.handle(m)
    out = pipe.output(1.0)
    assert out.state is UserState.TRACKING
    assert out.reason is GateReason.OPEN
    assert out.gate_open
    # wrist ≈ FK: encoder quantisation (0.088°) over 0.6 m ≈ 1 mm, so |O_S| ≲ 3 mm
    assert abs(out.speed_command) < 3e-3
    assert abs(out.turn_command) < 0.02
    expected = np.linalg.norm(LEFT + RIGHT + TORSO) / 3  # (4.9) by hand
    assert out.user_distance == pytest.approx(expected, abs=1e-12)
    assert out.fresh == {Source.ENCODERS, Source.IMU, Source.SKELETON}
    assert 0 <= out.latency < 0.01
    assert math.isfinite(out.speed_command_std)
    assert out.speed_command_std > 0
    stats = pipe.stats
    assert stats.outputs == 1
    assert stats.total_late_dropped == 0
    assert stats.range_accepted + stats.range_rejected > 0


def test_shuffled_within_window_gives_same_outputs_as_sorted():
    msgs = _stream(1.5)
    rng = np.random.default_rng(3)
    window = 0.05
    arrival = np.array([m.t for m in msgs]) + rng.uniform(0, 0.9 * window, len(msgs))
    shuffled = [msgs[k] for k in np.argsort(arrival, kind="stable")]
    arrival_sorted = np.sort(arrival)
    out_times = np.arange(0.1, 1.4, 1 / 30)

    def run(seq, arrivals):
        pipe = LeadPipeline(LeadPipelineConfig(reorder_window=window))
        outs, j = [], 0
        for msg, a in zip(seq, arrivals, strict=True):
            # an output at t_k is asked for once the clock passed t_k + window
            while j < len(out_times) and a > out_times[j] + window:
                outs.append(pipe.output(out_times[j]))
                j += 1
            pipe.handle(msg)
        return outs, pipe.stats

    ref_arrivals = np.array([m.t for m in msgs])
    ref, _ref_stats = run(msgs, ref_arrivals)
    got, got_stats = run(shuffled, arrival_sorted)
    assert len(ref) == len(got) > 30
    assert got_stats.total_late_dropped == 0
    for a, b in zip(ref, got, strict=True):
        assert (a.user_distance, a.speed_command, a.turn_command) == (
            b.user_distance,
            b.speed_command,
            b.turn_command,
        )
        assert a.state is b.state
        assert a.reason is b.reason


def test_skeleton_dropout_degraded_then_no_user():
    cfg = LeadPipelineConfig(skeleton_stale=0.2, skeleton_lost=1.0)
    pipe = LeadPipeline(cfg)
    for m in _stream(3.0, skeleton_gap=(1.0, 10.0)):
        pipe.handle(m)
        if m.t == 0.9:
            tracked = pipe.output(0.9)
        if m.t == 1.5:
            degraded = pipe.output(1.5)
    assert tracked.state is UserState.TRACKING
    assert degraded.state is UserState.DEGRADED
    assert degraded.reason is GateReason.NO_SKELETON
    assert degraded.speed_command == 0.0
    assert degraded.turn_command == 0.0
    # body model = last body translated with the (static) wrist: O_D unchanged
    assert degraded.user_distance == pytest.approx(tracked.user_distance, abs=2e-3)
    assert Source.SKELETON not in degraded.fresh
    lost = pipe.output(3.0)
    assert lost.state is UserState.NO_USER
    assert lost.reason is GateReason.NO_USER
    assert math.isnan(lost.user_distance)
    assert lost.speed_command == 0.0


def test_empty_skeleton_frames_are_not_fresh():
    # The user out of view: frames keep arriving at 30 Hz, with no joints, from t = 1.0.
    cfg = LeadPipelineConfig(skeleton_stale=0.2, skeleton_lost=1.0)
    pipe = LeadPipeline(cfg)
    msgs = [
        SkeletonFrame(m.t, {}) if isinstance(m, SkeletonFrame) and m.t >= 1.0 else m
        for m in _stream(2.5)
    ]
    for m in msgs:
        pipe.handle(m)
    assert Source.SKELETON in pipe.output(0.95).fresh
    late = pipe.output(1.5)
    assert Source.SKELETON not in late.fresh
    assert late.state is UserState.DEGRADED
    assert pipe.output(2.5).state is UserState.NO_USER


def test_encoder_stall_is_flagged_and_wrist_lost_after_coast():
    pipe = LeadPipeline(LeadPipelineConfig(wrist_coast=0.5))
    for m in _stream(2.0, enc_until=1.0):
        pipe.handle(m)
        if m.t == 1.2:
            coasting = pipe.output(1.2)
    assert Source.ENCODERS not in coasting.fresh
    assert Source.IMU in coasting.fresh
    assert coasting.state is UserState.TRACKING  # IMU coasting within wrist_coast
    out = pipe.output(2.0)
    assert out.state is UserState.DEGRADED
    assert out.reason is GateReason.NO_WRIST
    assert math.isfinite(out.user_distance)
    assert out.turn_command == 0.0


def test_release_gives_no_user_and_reattach_recovers():
    pipe = LeadPipeline()
    for m in _stream(1.0):
        pipe.handle(m)
    pipe.handle(ForceReading(1.0, 0.5, attached=False))
    out = pipe.output(1.0)
    assert out.state is UserState.NO_USER
    assert out.reason is GateReason.LEAD_RELEASED
    assert math.isnan(out.user_distance)
    assert out.speed_command == 0.0
    pipe.handle(ForceReading(1.01, 5.0, attached=True))
    assert pipe.output(1.01).state is UserState.TRACKING


def test_trim_press_captures_current_pose():
    # wrist pushed 5 cm forward and 3 cm left of the neutral pose: non-zero commands
    shifted = {j: p + np.array([0.03, -0.05, 0.0]) for j, p in BODY.items()}
    pipe = LeadPipeline()
    for m in _stream(1.0, body=shifted):
        pipe.handle(m)
    before = pipe.output(1.0)
    assert before.speed_command > 0.04
    assert before.turn_command > 0.05
    pipe.handle(TrimPressed(1.0))
    after = pipe.output(1.0)
    assert abs(after.speed_command) < 1e-9
    assert abs(after.turn_command) < 1e-9
    assert pipe.stats.trims_applied == 1


def test_trim_without_user_is_rejected():
    pipe = LeadPipeline()
    pipe.handle(TrimPressed(0.0))
    pipe.output(0.1)
    pipe.handle(TrimPressed(0.2))
    assert pipe.stats.trims_rejected >= 1
    assert pipe.stats.trims_applied == 0


def test_late_and_backwards_messages_are_counted_not_raised():
    pipe = LeadPipeline(LeadPipelineConfig(reorder_window=0.05))
    for m in _stream(1.0):
        pipe.handle(m)
    pipe.handle(EncoderReading(0.5, angles_to_counts(Q_POSE)))  # 0.5 s back: beyond window
    pipe.handle(SkeletonFrame(0.97, dict(BODY)))  # within the window: fine
    stats = pipe.stats
    assert stats.late_dropped == {Source.ENCODERS: 1}
    pipe.handle(LaserScan(1.0, 0.0, 0.1, 0.1, 30.0, np.ones(4)))
    assert pipe.stats.ignored == 1
    pipe.output(1.0)
    with pytest.raises(TimestampError):
        pipe.output(0.5)


def test_wrong_frame_and_wrong_size_are_rejected_and_counted():
    pipe = LeadPipeline(LeadPipelineConfig(reorder_window=0.0))
    pipe.handle(SkeletonFrame(0.0, dict(BODY), frame=Frame.SKELETON_CAMERA))
    pipe.handle(EncoderReading(0.01, np.array([1, 2, 3])))
    out = pipe.output(0.02)  # applies both
    assert pipe.stats.rejected == {Source.SKELETON: 1, Source.ENCODERS: 1}
    assert out.state is UserState.NO_USER


def test_config_validation():
    with pytest.raises(ConfigurationError):
        LeadPipelineConfig(skeleton_lost=0.1, skeleton_stale=0.2)
    with pytest.raises(ConfigurationError):
        LeadPipelineConfig(reorder_window=-1.0)


def test_left_handed_pipeline_uses_the_left_shoulder():
    from intelligent_lead.lead.outputs import Handedness, OutputConfig

    # mirror the roles: the FK wrist is now in front of the *left* shoulder
    left = WRIST - np.array([0.0, TRIM_SPEED, 0.0])
    right = left + np.array([0.4, 0.0, 0.0])
    torso = (left + right) / 2 - np.array([0.0, 0.0, 0.3])
    body = {Joint.LEFT_SHOULDER: left, Joint.RIGHT_SHOULDER: right, Joint.TORSO: torso}
    cfg = LeadPipelineConfig(output=OutputConfig(handedness=Handedness.LEFT))
    pipe = LeadPipeline(cfg)
    for m in _stream(1.0, body=body):
        pipe.handle(m)
    out = pipe.output(1.0)
    assert out.gate_open
    assert out.shoulder_wrist == pytest.approx(TRIM_SPEED, abs=3e-3)
    assert pipe.stats.range_accepted > 0


def test_messages_reject_nan_and_wrong_shapes_at_construction():
    from intelligent_lead.errors import InvalidInputError

    with pytest.raises(InvalidInputError):
        ImuSample(0.0, np.array([np.nan, 0, 0]), np.zeros(3))
    with pytest.raises(InvalidInputError):
        EncoderReading(0.0, np.array([0.5, 1.0]))
    with pytest.raises(InvalidInputError):
        SkeletonFrame(0.0, {Joint.TORSO: np.zeros(2)})


class _FakeWrist:
    """A wrist estimator that reports the FK position of the last angles (Protocol fake)."""

    def __init__(self) -> None:
        self.initialized = False
        self.wrist_position = np.zeros(3)
        self.wrist_covariance = np.eye(3) * 1e-6
        self.ranges = 0

    def predict_imu(self, sample):
        return None

    def update_joint_angles(self, t, joint_angles):
        from intelligent_lead.estimation.ekf import UpdateReason, UpdateReport

        self.initialized = True
        self.wrist_position = forward_kinematics(THESIS_LEAD, np.asarray(joint_angles))[:3, 3]
        return UpdateReport(True, np.zeros(3), np.eye(3), 0.0, UpdateReason.ACCEPTED)

    def update_shoulder_range(self, t, shoulder, shoulder_cov, distance, distance_std):
        from intelligent_lead.estimation.ekf import UpdateReason, UpdateReport

        self.ranges += 1
        return UpdateReport(True, np.zeros(1), np.eye(1), 0.0, UpdateReason.ACCEPTED)


def test_pipeline_accepts_any_wrist_estimator():
    fake = _FakeWrist()
    pipe = LeadPipeline(estimator=fake)
    for m in _stream(0.5):
        pipe.handle(m)
    out = pipe.output(0.5)
    # the fake's wrist is FK of the quantised angles: within a count (0.088°) × 0.6 m
    assert out.shoulder_wrist == pytest.approx(TRIM_SPEED, abs=2e-3)
    assert out.state is UserState.TRACKING
    assert pipe.estimator.ranges > 0


def test_public_surface():
    import intelligent_lead.lead as lead

    assert sorted(lead.__all__) == sorted(n for n in lead.__all__ if hasattr(lead, n))
    assert {"LeadPipeline", "compute_outputs", "ArmLengths"} <= set(lead.__all__)


def test_an_imu_delivered_a_tick_late_re_applies_only_the_span_it_is_late_by(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Each tick's IMU sample stamped at or just before the tick arrives after its output
    (as the simulator's IMU does). The checkpoint each output then keeps before that span
    changes no output, and a rollback re-applies a few messages, not 50 ms of them."""
    msgs = _stream(1.5)
    ticks = np.arange(1, 30) * 0.05

    def run() -> tuple[list[tuple[float, float, float, UserState]], int, int]:
        pipe = LeadPipeline()
        outs, held, j = [], [], 0
        for t in ticks:
            batch = [m for m in msgs[j:] if m.t <= t + 1e-12]
            j += len(batch)
            late = [m for m in batch if isinstance(m, ImuSample) and t - m.t < 0.0025]
            for m in held + [m for m in batch if all(m is not h for h in late)]:
                pipe.handle(m)
            held = late
            out = pipe.output(float(t))
            outs.append((out.user_distance, out.speed_command, out.turn_command, out.state))
        return outs, pipe.stats.rollbacks, pipe.stats.reapplied

    got, rollbacks, reapplied = run()
    monkeypatch.setattr(LeadPipeline, "_checkpoint_before_late", lambda self, limit: None)
    ref, ref_rollbacks, ref_reapplied = run()
    assert got == ref
    assert rollbacks == ref_rollbacks > 10
    assert reapplied < ref_reapplied / 2
