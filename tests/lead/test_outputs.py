"""Output algorithm (thesis (4.1)–(4.9)): gestures, gate, trims, handedness, references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.lead.outputs import (
    ArmLengths,
    BodyCovariances,
    Handedness,
    NormalOrientation,
    OutputConfig,
    Trims,
    capture_trims,
    compute_outputs,
    output_jacobian,
    shoulder_wrist_from_elbow,
)
from intelligent_lead.messages import GateReason
from tests.strategies import wrist_offsets

# A hand-built upright user 0.8 m behind the lead base, facing +y (lead_base: x right).
TORSO = np.array([0.0, -0.8, 1.1])
LEFT = np.array([-0.2, -0.8, 1.4])
RIGHT = np.array([0.2, -0.8, 1.4])
ARMS = ArmLengths(0.30, 0.27)
TRIM_SPEED = math.hypot(0.30, 0.27)  # (4.6), by hand
NEUTRAL = RIGHT + np.array([0.0, TRIM_SPEED, 0.0])  # arm straight forward at D_SH = trim


def _out(wrist, left=LEFT, right=RIGHT, torso=TORSO, **kw):
    return compute_outputs(wrist, left, right, torso, ARMS, None, OutputConfig(**kw))


def test_neutral_pose_gives_zero_commands_and_centroid_distance():
    o = _out(NEUTRAL)
    assert o.valid
    assert o.gate_open
    assert o.reason is GateReason.OPEN
    assert o.speed_command == pytest.approx(0.0, abs=1e-12)
    assert o.turn_command == pytest.approx(0.0, abs=1e-12)
    # (4.9) by hand: centroid (0, -0.8, 1.3); its norm / 1 (sum / 3 then norm).
    assert o.user_distance == pytest.approx(math.hypot(0.8, 1.3), abs=1e-12)
    assert o.theta_v == pytest.approx(0.0, abs=1e-12)
    assert o.theta_h == pytest.approx(math.pi / 2, abs=1e-12)


@pytest.mark.parametrize(
    ("delta", "speed_sign", "turn_sign"),
    [
        ((0.0, 0.08, 0.0), 1, 0),  # push forward = faster
        ((0.0, -0.08, 0.0), -1, 0),  # pull back = slower
        ((-0.08, 0.0, 0.0), 1, 1),  # wrist left (−x) = turn left (positive)
        ((0.08, 0.0, 0.0), 1, -1),  # wrist right = turn right
    ],
)
@pytest.mark.parametrize("hand", list(Handedness))
def test_four_gestures_of_fig_4_1(delta, speed_sign, turn_sign, hand):
    if hand is Handedness.RIGHT:
        wrist, left, right = NEUTRAL + np.array(delta), LEFT, RIGHT
    else:
        # The same gesture by a left-handed user holding with the left hand.
        wrist = LEFT + np.array([0.0, TRIM_SPEED, 0.0]) + np.array(delta)
        left, right = LEFT, RIGHT
    o = _out(wrist, left, right, handedness=hand)
    assert o.gate_open
    if turn_sign == 0:
        assert o.turn_command == pytest.approx(0.0, abs=1e-12)
        assert np.sign(o.speed_command) == speed_sign
    else:
        assert np.sign(o.turn_command) == turn_sign
        # sideways motion lengthens D_SH: speed goes up a little, by Pythagoras
        assert o.shoulder_wrist == pytest.approx(math.hypot(TRIM_SPEED, 0.08), abs=1e-12)


def test_right_triangle_reference_values():
    # Arms 0.3 / 0.4 and wrist at SR + (−0.3, 0.4, 0): D_SH = 0.5 (3-4-5 triangle), the
    # elbow is a right angle, θ_H = acos(0.3/0.5), θ_V = acos(0.4/0.5).
    arms = ArmLengths(0.3, 0.4)
    wrist = RIGHT + np.array([-0.3, 0.4, 0.0])
    o = compute_outputs(wrist, LEFT, RIGHT, TORSO, arms)
    assert o.shoulder_wrist == pytest.approx(0.5, abs=1e-12)
    assert o.theta_e == pytest.approx(math.pi / 2, abs=1e-12)
    assert o.theta_h == pytest.approx(math.acos(0.6), abs=1e-12)
    assert o.theta_v == pytest.approx(math.acos(0.8), abs=1e-12)
    assert o.speed_command == pytest.approx(0.0, abs=1e-12)  # default trim = 0.5
    assert o.turn_command == pytest.approx(math.asin(0.6), abs=1e-12)  # left, positive
    assert not o.elbow_clipped


def test_elbow_straight_and_inverse():
    o = _out(RIGHT + np.array([0.0, 0.57, 0.0]))
    assert o.theta_e == pytest.approx(0.0, abs=1e-7)
    for theta in (0.0, 0.4, 1.2, math.pi / 2, 2.5):
        d = shoulder_wrist_from_elbow(theta, ARMS)
        o = _out(RIGHT + np.array([0.0, d, 0.0]))
        assert o.theta_e == pytest.approx(theta, abs=1e-7)


def test_arm_too_long_is_clipped_not_nan():
    o = _out(RIGHT + np.array([0.0, 0.9, 0.0]))
    assert o.elbow_clipped
    assert o.theta_e == 0.0
    assert o.gate_open


def test_normal_points_toward_the_robot():
    # Raising the wrist 45° above the forward direction sits exactly at the threshold:
    # θ_V is measured from +y (the chest normal) — the gate closes at ≥ 45°.
    o = _out(RIGHT + np.array([0.0, 0.3, 0.3]))
    assert o.theta_v == pytest.approx(math.pi / 4, abs=1e-12)
    o2 = _out(RIGHT + np.array([0.0, 0.3, 0.29]))
    assert o2.gate_open


def test_bending_over_closes_the_gate():
    # Upper body pitched 50° forward about the hip: shoulders move forward and down;
    # the chest normal tilts toward the floor; the hand stays on the handle above torso.
    pitch = math.radians(50)
    hip = np.array([0.0, -0.8, 0.9])
    rot = np.array(
        [[1, 0, 0], [0, math.cos(pitch), math.sin(pitch)], [0, -math.sin(pitch), math.cos(pitch)]]
    )
    torso, left, right = (hip + rot @ (p - hip) for p in (TORSO, LEFT, RIGHT))
    wrist = right + np.array([0.0, 0.4, 0.0])
    assert wrist[2] > torso[2]
    o = _out(wrist, left, right, torso)
    assert o.theta_v == pytest.approx(pitch, abs=1e-12)
    assert not o.gate_open
    assert o.reason is GateReason.BENT_OVER
    assert o.speed_command == 0.0
    assert o.turn_command == 0.0
    assert o.user_distance > 0
    # a configurable threshold opens it again
    assert _out(wrist, left, right, torso, bend_threshold=math.radians(60)).gate_open


def test_hanging_arm_closes_the_gate():
    wrist = RIGHT + np.array([0.0, 0.1, -0.55])
    o = _out(wrist)
    assert o.reason is GateReason.ARM_LOW
    assert not o.gate_open
    assert o.speed_command == 0.0
    assert o.turn_command == 0.0
    assert math.isfinite(o.user_distance)


def test_trims_capture_current_values():
    wrist = NEUTRAL + np.array([-0.05, 0.06, 0.02])
    o = _out(wrist)
    trims = capture_trims(o)
    assert trims.speed == o.shoulder_wrist
    assert trims.turn == o.theta_h
    o2 = compute_outputs(wrist, LEFT, RIGHT, TORSO, ARMS, trims)
    assert o2.speed_command == pytest.approx(0.0, abs=1e-12)
    assert o2.turn_command == pytest.approx(0.0, abs=1e-12)
    assert Trims.default(ArmLengths(0.3, 0.4)) == Trims(0.5, math.pi / 2)
    with pytest.raises(InvalidInputError, match="invalid pose"):
        capture_trims(_out(RIGHT))


def _mirror(p):
    return np.array([-p[0], p[1], p[2]])


@settings(max_examples=60, deadline=None)
@given(offset=wrist_offsets)
def test_handedness_mirror_symmetry(offset):
    wrist = RIGHT + np.array(offset)
    right_handed = _out(wrist)
    assume(abs(right_handed.theta_v - math.pi / 4) > 1e-9)  # on the gate: rounding decides
    # Mirror x: the user's left becomes right; labels swap with the mirror.
    lefty = compute_outputs(
        _mirror(wrist),
        _mirror(RIGHT),
        _mirror(LEFT),
        _mirror(TORSO),
        ARMS,
        None,
        OutputConfig(handedness=Handedness.LEFT),
    )
    assert lefty.reason is right_handed.reason
    assert lefty.speed_command == pytest.approx(right_handed.speed_command, abs=1e-12)
    # a mirror reverses left and right: the same gesture mirrored turns the other way
    assert lefty.turn_command == pytest.approx(-right_handed.turn_command, abs=1e-12)
    assert lefty.theta_v == pytest.approx(right_handed.theta_v, abs=1e-12)
    assert lefty.user_distance == pytest.approx(right_handed.user_distance, abs=1e-12)


@pytest.mark.parametrize(
    ("wrist", "left", "right", "torso"),
    [
        (NEUTRAL, RIGHT, RIGHT, TORSO),  # coincident shoulders
        (NEUTRAL, LEFT, RIGHT, (LEFT + RIGHT) / 2),  # torso on the shoulder line
        (NEUTRAL, LEFT, RIGHT, RIGHT),  # torso at a shoulder
        (RIGHT, LEFT, RIGHT, TORSO),  # wrist at the shoulder
    ],
)
def test_degenerate_geometry_is_invalid_not_nan(wrist, left, right, torso):
    o = _out(wrist, left, right, torso)
    assert not o.valid
    assert o.reason is GateReason.INVALID_GEOMETRY
    assert o.speed_command == 0.0
    assert o.turn_command == 0.0
    assert math.isfinite(o.user_distance)


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, 0], [0, 0, math.inf]])
def test_bad_input_raises(bad):
    with pytest.raises(InvalidInputError):
        _out(np.array(bad, dtype=float))


def test_bad_configuration_raises():
    with pytest.raises(ConfigurationError):
        ArmLengths(0.0, 0.3)
    with pytest.raises(ConfigurationError):
        OutputConfig(bend_threshold=0.0)


def test_mislabelled_shoulders_close_the_gate_with_chest_normal():
    swapped = _out(NEUTRAL, RIGHT, LEFT)  # tracker swapped the labels
    assert not swapped.gate_open
    assert swapped.reason is GateReason.BENT_OVER
    toward = _out(NEUTRAL, RIGHT, LEFT, normal_orientation=NormalOrientation.TOWARD_LEAD_BASE)
    # n flipped forward again: θ_V is the angle from +y to the (swapped) shoulder–wrist line
    assert toward.theta_v == pytest.approx(math.atan2(0.4, TRIM_SPEED), abs=1e-12)


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@settings(max_examples=80, deadline=None)
@given(
    yaw=st.floats(-math.pi, math.pi),
    shift=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-1, 1)),
    offset=wrist_offsets,
)
def test_rigid_motion_invariance(yaw, shift, offset):
    wrist = RIGHT + np.array(offset)
    ref = _out(wrist)
    assume(abs(ref.theta_v - math.pi / 4) > 1e-9)  # exactly on the gate: rounding decides
    rot, t = _rot_z(yaw), np.array(shift)
    moved = _out(*(rot @ p + t for p in (wrist, LEFT, RIGHT, TORSO)))
    for name in ("speed_command", "turn_command", "theta_v", "theta_h", "theta_e"):
        assert getattr(moved, name) == pytest.approx(getattr(ref, name), abs=1e-9)
    assert moved.reason is ref.reason
    # O_D is the distance to the lead base origin: invariant under rotation about z only
    rotated = _out(*(rot @ p for p in (wrist, LEFT, RIGHT, TORSO)))
    assert rotated.user_distance == pytest.approx(ref.user_distance, abs=1e-12)


@pytest.mark.parametrize("hand", list(Handedness))
def test_jacobian_matches_finite_differences(hand):
    rng = np.random.default_rng(5)
    cfg = OutputConfig(handedness=hand)
    pts = [NEUTRAL + rng.normal(0, 0.05, 3), LEFT, RIGHT, TORSO]
    if hand is Handedness.LEFT:
        pts[0] = LEFT + np.array([0.02, 0.35, 0.05])
    x0 = np.concatenate(pts)
    trims = Trims.default(ARMS)

    def f(x):
        o = compute_outputs(x[0:3], x[3:6], x[6:9], x[9:12], ARMS, trims, cfg)
        return np.array([o.user_distance, o.speed_raw, o.turn_raw])

    h = 1e-6
    num = np.column_stack([(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(12)])
    ana = output_jacobian(*pts, config=cfg)
    # central differences: truncation O(h²·f''') ≈ 1e-12, rounding ≈ 1e-16/h = 1e-10
    np.testing.assert_allclose(ana, num, atol=1e-8)


def test_std_propagation_matches_monte_carlo():
    rng = np.random.default_rng(11)
    cov = BodyCovariances.isotropic(0.005, 0.01)
    o = compute_outputs(NEUTRAL, LEFT, RIGHT, TORSO, ARMS, None, None, cov)
    n = 20000
    noise = rng.normal(0, 1, (n, 12)) * np.repeat([0.005, 0.01, 0.01, 0.01], 3)
    samples = np.array(
        [
            [
                (
                    r := compute_outputs(
                        NEUTRAL + d[0:3], LEFT + d[3:6], RIGHT + d[6:9], TORSO + d[9:12], ARMS
                    )
                ).user_distance,
                r.speed_raw,
                r.turn_raw,
            ]
            for d in noise[:2000]
        ]
    )
    emp = samples.std(axis=0)
    # 2,000 samples: the std of a sample std is σ/√(2n) ≈ 1.6 %; allow 8 % for that and
    # the second-order terms of these small (≤ 3 %) relative perturbations.
    np.testing.assert_allclose(
        emp, [o.user_distance_std, o.speed_raw_std, o.turn_raw_std], rtol=0.08
    )
    assert o.speed_command_std == o.speed_raw_std
    gated = compute_outputs(
        RIGHT + np.array([0, 0.1, -0.5]), LEFT, RIGHT, TORSO, ARMS, None, None, cov
    )
    assert gated.speed_command_std == 0.0
    assert math.isfinite(gated.user_distance_std)


def test_body_covariances_with_a_checked_body_are_the_constructors() -> None:
    body_cov = np.eye(3) * 0.03**2
    body = BodyCovariances(body_cov, body_cov, body_cov, body_cov)
    wrist = np.array([[2e-4, 1e-5, 0.0], [1e-5, 3e-4, 2e-6], [0.0, 2e-6, 1e-4]])
    fast = BodyCovariances._with_body(wrist, body)
    full = BodyCovariances(wrist, body_cov, body_cov, body_cov)
    np.testing.assert_array_equal(fast.stacked(), full.stacked())
    assert fast.wrist is not wrist  # a copy, as the constructor's
    for bad in (np.full((3, 3), np.nan), -np.eye(3), np.eye(2)):
        with pytest.raises(InvalidInputError):
            BodyCovariances._with_body(bad, body)
