"""Named faults: each fault's effect on the message stream, determinism, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    ImuSample,
    InputMessage,
    Joint,
    LandmarkFix,
    LaserScan,
    SkeletonFrame,
    Source,
    WheelCommand,
    WheelOdometry,
)
from intelligent_lead.sim.faults import (
    SLOWING_FAULTS,
    STOPPING_FAULTS,
    FaultInjector,
    FaultKind,
    FaultResponse,
    FaultSpec,
    FaultyPlant,
    expected_response,
    fault_defaults,
    message_source,
)
from intelligent_lead.sim.user import UserEvent

START, DURATION = 1.0, 0.5


def _times(rate: float, until: float = 2.0) -> np.ndarray:
    return np.arange(1, int(until * rate) + 1) / rate


def _skeleton(t: float) -> SkeletonFrame:
    return SkeletonFrame(t=t, joints={Joint.TORSO: [0.0, -0.8, 1.1]})


def _encoders(t: float, base: int = 1000) -> EncoderReading:
    return EncoderReading(t=t, counts=np.arange(8, dtype=np.int64) + base + int(t * 250))


def _imu(t: float, rng: np.random.Generator) -> ImuSample:
    return ImuSample(
        t=t,
        angular_velocity=0.01 * rng.standard_normal(3),
        specific_force=np.array([0.0, 0.0, 9.80665]) + 0.01 * rng.standard_normal(3),
    )


def _scan(t: float) -> LaserScan:
    return LaserScan(
        t=t,
        angle_min=-math.pi / 2,
        angle_increment=math.pi / 180,
        range_min=0.1,
        range_max=30.0,
        ranges=np.full(181, 3.0),
    )


def _inside(t: float) -> bool:
    return START <= t < START + DURATION


def _run(
    inj: FaultInjector, msgs: list[InputMessage]
) -> list[tuple[InputMessage, InputMessage | None]]:
    return [(m, inj.filter(m)) for m in msgs]


def test_every_kind_has_defaults_and_builds() -> None:
    for kind in FaultKind:
        spec = FaultSpec(kind, START, DURATION)
        assert dict(spec.params) == dict(fault_defaults(kind))
        assert FaultSpec.from_dict(spec.to_dict()) == spec


def test_stopping_faults_and_intended_responses() -> None:
    assert {
        FaultKind.LEAD_RELEASED,
        FaultKind.STREAM_STALL,
        FaultKind.USER_OVER_SPEED,
        FaultKind.LASER_MISSING,
    } == STOPPING_FAULTS
    assert {FaultKind.USER_OUT_OF_VIEW} == SLOWING_FAULTS

    def response(kind: FaultKind, **params: float | str) -> FaultResponse:
        return expected_response(FaultSpec(kind, START, DURATION, params))

    assert response(FaultKind.LEAD_RELEASED) is FaultResponse.STOP
    assert response(FaultKind.USER_OVER_SPEED) is FaultResponse.STOP
    assert response(FaultKind.LASER_MISSING) is FaultResponse.STOP
    assert response(FaultKind.LASER_MISSING, fraction=0.5) is FaultResponse.NONE
    assert response(FaultKind.USER_OUT_OF_VIEW) is FaultResponse.SLOW
    assert response(FaultKind.SKELETON_DROPOUT) is FaultResponse.SLOW
    assert response(FaultKind.SKELETON_DROPOUT, probability=0.5) is FaultResponse.NONE
    assert response(FaultKind.LANDMARK_DROPOUT) is FaultResponse.SLOW
    assert response(FaultKind.LANDMARK_DROPOUT, probability=0.5) is FaultResponse.NONE
    for source in ("encoders", "imu", "laser", "odometry"):
        assert response(FaultKind.STREAM_STALL, source=source) is FaultResponse.STOP
    for source in ("skeleton", "landmark"):
        assert response(FaultKind.STREAM_STALL, source=source) is FaultResponse.SLOW
    for source in ("force", "trim", "gps"):
        assert response(FaultKind.STREAM_STALL, source=source) is FaultResponse.NONE
    assert response(FaultKind.WHEEL_SLIP) is FaultResponse.NONE


@pytest.mark.parametrize(
    ("kind", "params", "match"),
    [
        (FaultKind.SKELETON_DROPOUT, {"nope": 1.0}, "no parameters"),
        (FaultKind.SKELETON_DROPOUT, {"probability": 1.5}, r"\[0, 1\]"),
        (FaultKind.STREAM_STALL, {"source": "sonar"}, "source must be"),
        (FaultKind.WHEEL_SLIP, {"wheel": "middle"}, "left"),
        (FaultKind.WHEEL_SLIP, {"factor": 0.0}, "factor"),
        (FaultKind.ENCODER_GLITCH, {"joint": 1.5}, "integer"),
        (FaultKind.IMU_SATURATION, {"gyro_range": -1.0}, "positive"),
    ],
)
def test_bad_parameters_are_refused(kind: FaultKind, params: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        FaultSpec(kind, START, DURATION, params)  # type: ignore[arg-type]


def test_bad_window_is_refused() -> None:
    with pytest.raises(ConfigurationError):
        FaultSpec(FaultKind.LASER_MISSING, START, 0.0)
    with pytest.raises(ConfigurationError):
        FaultSpec(FaultKind.LASER_MISSING, math.nan, 1.0)


def test_skeleton_dropout_drops_frames_only_in_the_window() -> None:
    inj = FaultInjector([FaultSpec(FaultKind.SKELETON_DROPOUT, START, DURATION)])
    for msg, out in _run(inj, [_skeleton(t) for t in _times(30.0)]):
        assert (out is None) == _inside(msg.t)
    act = inj.activity()[0]
    assert act.affected == 15  # 30 Hz × 0.5 s
    assert act.first_effect is not None
    assert START <= act.first_effect < START + 1 / 30


def test_partial_skeleton_dropout_rate() -> None:
    inj = FaultInjector(
        [FaultSpec(FaultKind.SKELETON_DROPOUT, 0.0, 1000.0, {"probability": 0.3})], seed=4
    )
    out = [inj.filter(_skeleton(t)) for t in _times(30.0, 100.0)]
    dropped = sum(o is None for o in out) / len(out)
    # binomial n = 3000, p = 0.3: σ = 0.0084; 4σ bound
    assert abs(dropped - 0.3) < 0.034


def test_user_out_of_view_empties_frames() -> None:
    inj = FaultInjector([FaultSpec(FaultKind.USER_OUT_OF_VIEW, START, DURATION)])
    for msg, out in _run(inj, [_skeleton(t) for t in _times(30.0)]):
        assert isinstance(out, SkeletonFrame)
        assert out.t == msg.t
        assert (len(out.joints) == 0) == _inside(msg.t)


def test_stalled_stream_sends_nothing_in_the_window_and_leaves_others() -> None:
    inj = FaultInjector(
        [FaultSpec(FaultKind.STREAM_STALL, START, DURATION, {"source": "encoders"})]
    )
    for t in _times(250.0):
        assert (inj.filter(_encoders(t)) is None) == _inside(t)
        assert inj.filter(_skeleton(t)) is not None


def test_stuck_joint_holds_its_onset_count() -> None:
    inj = FaultInjector([FaultSpec(FaultKind.ENCODER_STUCK, START, DURATION, {"joint": 3})])
    held = []
    for t in _times(250.0):
        msg = _encoders(t)
        out = inj.filter(msg)
        assert isinstance(out, EncoderReading)
        others = np.delete(np.arange(8), 3)
        np.testing.assert_array_equal(out.counts[others], msg.counts[others])
        if _inside(t):
            held.append(int(out.counts[3]))
        else:
            assert out.counts[3] == msg.counts[3]
    assert len(set(held)) == 1
    assert len(held) == 125


def test_encoder_glitch_jumps_one_joint_by_n_counts_modulo_a_turn() -> None:
    inj = FaultInjector(
        [FaultSpec(FaultKind.ENCODER_GLITCH, START, DURATION, {"joint": 0, "counts": 4000})]
    )
    for t in _times(250.0):
        msg = _encoders(t)
        out = inj.filter(msg)
        assert isinstance(out, EncoderReading)
        expected = (msg.counts[0] + 4000) % 4096 if _inside(t) else msg.counts[0]
        assert out.counts[0] == expected
        np.testing.assert_array_equal(out.counts[1:], msg.counts[1:])


def test_imu_bias_step_shifts_the_mean() -> None:
    rng = np.random.default_rng(1)
    bias = {
        "gyro_x": 0.1,
        "gyro_y": 0.0,
        "gyro_z": -0.05,
        "accel_x": 0.0,
        "accel_y": 0.4,
        "accel_z": 0.0,
    }
    inj = FaultInjector([FaultSpec(FaultKind.IMU_BIAS_STEP, START, DURATION, bias)])
    diffs_in, diffs_out = [], []
    for t in _times(100.0):
        msg = _imu(t, rng)
        out = inj.filter(msg)
        assert isinstance(out, ImuSample)
        d = np.concatenate(
            [out.angular_velocity - msg.angular_velocity, out.specific_force - msg.specific_force]
        )
        (diffs_in if _inside(t) else diffs_out).append(d)
    np.testing.assert_allclose(np.mean(diffs_in, axis=0), [0.1, 0, -0.05, 0, 0.4, 0], atol=1e-12)
    np.testing.assert_array_equal(np.array(diffs_out), 0.0)


def test_imu_saturation_clips_to_the_range() -> None:
    rng = np.random.default_rng(2)
    inj = FaultInjector(
        [
            FaultSpec(
                FaultKind.IMU_SATURATION, START, DURATION, {"gyro_range": 0.005, "accel_range": 5.0}
            )
        ]
    )
    for t in _times(100.0):
        msg = _imu(t, rng)
        out = inj.filter(msg)
        assert isinstance(out, ImuSample)
        if _inside(t):
            assert np.all(np.abs(out.angular_velocity) <= 0.005)
            assert out.specific_force[2] == 5.0  # gravity's 9.8 m/s² clipped
        else:
            np.testing.assert_array_equal(out.specific_force, msg.specific_force)


def test_laser_missing_reports_error_readings_like_a_covered_scanner() -> None:
    # a covered scanner reports error codes (ranges below range_min), never "no echo"
    inj = FaultInjector([FaultSpec(FaultKind.LASER_MISSING, START, DURATION)])
    for t in _times(40.0):
        out = inj.filter(_scan(t))
        assert isinstance(out, LaserScan)
        assert not np.any(np.isinf(out.ranges))
        assert np.all(out.ranges < out.range_min) == _inside(t)
        if not _inside(t):
            assert np.all(out.ranges == 3.0)


def test_laser_spurious_returns_short_echoes() -> None:
    params = {"fraction": 0.2, "min_range": 0.2, "max_range": 0.6}
    inj = FaultInjector([FaultSpec(FaultKind.LASER_SPURIOUS, START, DURATION, params)], seed=3)
    fractions = []
    for t in _times(40.0):
        out = inj.filter(_scan(t))
        assert isinstance(out, LaserScan)
        short = out.ranges < 3.0
        if _inside(t):
            assert np.all((out.ranges[short] >= 0.2 - 1e-6) & (out.ranges[short] <= 0.6 + 1e-6))
            fractions.append(short.mean())
        else:
            assert not short.any()
    # 20 scans × 181 beams, p = 0.2: σ of the mean fraction = 0.0066; 4σ
    assert abs(np.mean(fractions) - 0.2) < 0.027


def test_landmark_jump_is_a_constant_offset_of_the_magnitude() -> None:
    inj = FaultInjector(
        [FaultSpec(FaultKind.LANDMARK_JUMP, START, DURATION, {"magnitude": 0.7})], seed=5
    )
    offsets = []
    for t in _times(10.0):
        msg = LandmarkFix(t=t, x=2.0, y=3.0, yaw=0.1)
        out = inj.filter(msg)
        assert isinstance(out, LandmarkFix)
        if _inside(t):
            offsets.append((out.x - msg.x, out.y - msg.y))
        else:
            assert (out.x, out.y) == (msg.x, msg.y)
    assert len(set(offsets)) == 1
    assert math.hypot(*offsets[0]) == pytest.approx(0.7)


def test_landmark_dropout() -> None:
    inj = FaultInjector([FaultSpec(FaultKind.LANDMARK_DROPOUT, START, DURATION)])
    for t in _times(10.0):
        assert (inj.filter(LandmarkFix(t=t, x=1.0, y=1.0, yaw=0.0)) is None) == _inside(t)


@pytest.mark.parametrize(
    ("kind", "event"),
    [
        (FaultKind.LEAD_RELEASED, UserEvent.LET_GO),
        (FaultKind.USER_STUMBLE, UserEvent.STUMBLE),
        (FaultKind.USER_OVER_SPEED, UserEvent.OVER_SPEED),
    ],
)
def test_user_faults_become_scheduled_events(kind: FaultKind, event: UserEvent) -> None:
    inj = FaultInjector([FaultSpec(kind, START, DURATION)])
    (ev,) = inj.events()
    assert (ev.start, ev.duration, ev.event) == (START, DURATION, event)
    # messages pass untouched
    msg = ForceReading(t=START + 0.1, force=5.0, attached=True)
    assert inj.filter(msg) is msg


class _FakePlant:
    def __init__(self) -> None:
        self.commands: list[WheelCommand] = []
        self.t = 0.0

    def advance(self, until: float) -> list[InputMessage]:
        self.t = until
        return [
            WheelOdometry(
                t=until,
                left=self.commands[-1].left if self.commands else 0.0,
                right=self.commands[-1].right if self.commands else 0.0,
            )
        ]

    def apply(self, command: WheelCommand) -> None:
        self.commands.append(command)


def test_wheel_slip_moves_the_ground_less_while_odometry_reports_the_rim() -> None:
    inj = FaultInjector([FaultSpec(FaultKind.WHEEL_SLIP, START, DURATION, {"factor": 0.25})])
    fake = _FakePlant()
    plant = FaultyPlant(fake, inj)
    for t in _times(20.0):
        for msg in plant.advance(t):
            out = inj.filter(msg)
            assert isinstance(out, WheelOdometry)
            if _inside(t) and _inside(t - 0.05):
                # the plant's wheel turned at 0.25 × the command; odometry says 0.5
                assert out.left == pytest.approx(0.5)
                assert out.right == pytest.approx(0.5)
        plant.apply(WheelCommand(t=t, left=0.5, right=0.5))
        cmd = fake.commands[-1]
        assert cmd.left == (0.125 if _inside(t) else 0.5)
        assert cmd.right == 0.5


def test_composed_faults_apply_in_order_and_record_activity() -> None:
    faults = [
        FaultSpec(FaultKind.ENCODER_GLITCH, START, DURATION, {"joint": 2, "counts": 10}),
        FaultSpec(FaultKind.STREAM_STALL, START + 0.25, DURATION, {"source": "encoders"}),
    ]
    inj = FaultInjector(faults)
    outs = [(t, inj.filter(_encoders(t))) for t in _times(250.0)]
    glitch, stall = inj.activity()
    assert glitch.affected == 125  # the glitch saw every reading of its window
    assert stall.first_effect == pytest.approx(START + 0.25, abs=1 / 250)
    assert sum(o is None for _, o in outs) == 125


def test_same_seed_same_faults() -> None:
    spec = [FaultSpec(FaultKind.LASER_SPURIOUS, 0.0, 10.0, {"fraction": 0.3})]
    a = [FaultInjector(spec, seed=9).filter(_scan(t)) for t in (0.1,)]
    b = [FaultInjector(spec, seed=9).filter(_scan(t)) for t in (0.1,)]
    c = [FaultInjector(spec, seed=10).filter(_scan(t)) for t in (0.1,)]
    assert isinstance(a[0], LaserScan)
    assert isinstance(b[0], LaserScan)
    assert isinstance(c[0], LaserScan)
    np.testing.assert_array_equal(a[0].ranges, b[0].ranges)
    assert not np.array_equal(a[0].ranges, c[0].ranges)


def test_message_source_names_every_stream() -> None:
    assert message_source(_scan(0.1)) is Source.LASER
    assert message_source(_skeleton(0.1)) is Source.SKELETON
    assert message_source(_encoders(0.1)) is Source.ENCODERS


def test_specs_hash_and_pickle() -> None:
    import pickle

    spec = FaultSpec(FaultKind.WHEEL_SLIP, 1.0, 2.0, {"factor": 0.3})
    assert pickle.loads(pickle.dumps(spec)) == spec
    assert len({spec, FaultSpec(FaultKind.WHEEL_SLIP, 1.0, 2.0, {"factor": 0.3})}) == 1
