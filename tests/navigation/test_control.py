"""Motion controller: (4.10)/(4.11) wiring per mode, PD step responses, limits."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from intelligent_lead.errors import ConfigurationError, TimestampError
from intelligent_lead.messages import DriveMode, GateReason, LeadOutput, Pose2D, UserState
from intelligent_lead.navigation.control import (
    ControlInputs,
    ControllerConfig,
    DiffDriveKinematics,
    MotionController,
    ObstacleSlowing,
    PDGains,
    target_direction,
)
from intelligent_lead.navigation.user_speed import lead_base_speed_from_user
from intelligent_lead.navigation.vfh import VFHPlus

FAST = DiffDriveKinematics(wheel_base=0.5, max_wheel_speed=100.0, max_wheel_accel=1e6)


def _lead(
    t: float, o_d: float, o_s: float = 0.0, o_t: float = 0.0, gate: bool = True
) -> LeadOutput:
    return LeadOutput(
        t=t,
        user_distance=o_d,
        speed_command=o_s,
        turn_command=o_t,
        gate_open=gate,
        reason=GateReason.OPEN if gate else GateReason.BENT_OVER,
        state=UserState.TRACKING,
    )


def _free_config(**over: object) -> ControllerConfig:
    base: dict[str, object] = {
        "max_linear": 50.0,
        "max_angular": 50.0,
        "max_linear_accel": 1e6,
        "max_angular_accel": 1e6,
        "derivative_time_constant": 0.0,
        "turn_slowdown": False,
        "kinematics": FAST,
    }
    base.update(over)
    return ControllerConfig(**base)  # type: ignore[arg-type]


@given(st.floats(-2, 2), st.floats(-3, 3))
def test_kinematics_round_trip(v: float, w: float) -> None:
    kin = DiffDriveKinematics()
    back = kin.to_body(*kin.to_wheels(v, w))
    assert back == pytest.approx((v, w), abs=1e-12)


def test_kinematics_limits_keep_curvature_and_direction() -> None:
    kin = DiffDriveKinematics(wheel_base=0.5, max_wheel_speed=1.0, max_wheel_accel=2.0)
    left, right = kin.limit(1.0, 2.0, (1.0, 2.0), 1.0)  # speed limit only
    assert (left, right) == pytest.approx((0.5, 1.0))
    left, right = kin.limit(1.0, 0.0, (0.0, 0.0), 0.1)  # change 1.0 allowed 0.2
    assert (left, right) == pytest.approx((0.2, 0.0))


def test_mode_wiring() -> None:
    # O_S = 0.1, O_T = 0.2, O_D = 1.0, heading 0.3, waypoint at bearing 0.5 rad.
    pose = Pose2D(0.0, 0.0, 0.0, 0.3)
    target = (10 * math.cos(0.5), 10 * math.sin(0.5))
    lead = _lead(0.0, 1.0, 0.1, 0.2)
    expected = {
        DriveMode.AUTONOMOUS: (0.5 - 0.3, math.nan),  # (4.10), no lead
        DriveMode.MOBILE_JOYSTICK: (0.2, 0.8 + 0.1 - 1.0),  # h_e = O_T
        DriveMode.COLLABORATION: (0.5 + 0.2 - 0.3, 0.8 + 0.1 - 1.0),
        DriveMode.GUIDE_DOG: (0.5 - 0.3, 0.8 - 1.0),  # O_S, O_T ignored
    }
    for mode, (h_e, p_e) in expected.items():
        ctl = MotionController(ControllerConfig(), mode)
        out = ctl.step(ControlInputs(t=0.0, pose=pose, lead=lead, target=target))
        assert out.heading_error == pytest.approx(h_e), mode
        if math.isnan(p_e):
            assert math.isnan(out.distance_error)
        else:
            assert out.distance_error == pytest.approx(p_e), mode
        assert not out.idle


def test_vfh_direction_is_h_vfh() -> None:
    vfh = VFHPlus()
    res = vfh.evaluate(0.0, 0.3, 1.1, 0.0)  # empty window: chosen = target 1.1 rad
    ctl = MotionController(ControllerConfig(), DriveMode.COLLABORATION)
    out = ctl.step(
        ControlInputs(
            t=0.0, pose=Pose2D(0.0, 0.0, 0.0, 0.3), lead=_lead(0.0, 0.8, 0.0, 0.1), vfh=res
        )
    )
    assert out.heading_reference == pytest.approx(1.1)
    assert out.heading_error == pytest.approx(1.1 + 0.1 - 0.3)


@pytest.mark.parametrize(
    ("slowing", "o_d", "expected"),
    [
        # request K_p · p_e = 1.2 · (0.8 − O_D); VFH+ factor 0.2; cruise 0.5 m/s
        (ObstacleSlowing.SCALE, 0.5, 1.2 * 0.3 * 0.2),
        (ObstacleSlowing.LIMIT, 0.5, 0.2 * 0.5),  # capped at factor · cruise
        (ObstacleSlowing.SCALE, 0.75, 1.2 * 0.05 * 0.2),
        (ObstacleSlowing.LIMIT, 0.75, 1.2 * 0.05),  # under the cap: as asked
    ],
)
def test_collaboration_obstacle_slowing_scales_or_bounds_the_speed(
    slowing: ObstacleSlowing, o_d: float, expected: float
) -> None:
    import dataclasses

    res = dataclasses.replace(VFHPlus().evaluate(0.0, 0.0, 0.0, 0.0), speed_factor=0.2)
    cfg = _free_config(distance_gains=PDGains(1.2, 0.0), cruise_speed=0.5, obstacle_slowing=slowing)
    ctl = MotionController(cfg, DriveMode.COLLABORATION)
    for t in (0.0, 0.01):  # the first tick has no time to ramp in
        out = ctl.step(
            ControlInputs(t=t, pose=Pose2D(t, 0.0, 0.0, 0.0), lead=_lead(t, o_d), vfh=res)
        )
    assert out.heading_error == pytest.approx(0.0)
    assert out.velocity.linear == pytest.approx(expected, rel=1e-9)


def test_gate_closed_zeroes_user_commands() -> None:
    ctl = MotionController(ControllerConfig(), DriveMode.MOBILE_JOYSTICK)
    out = ctl.step(ControlInputs(t=0.0, lead=_lead(0.0, 0.8, 0.3, 0.4, gate=False)))
    assert out.heading_error == 0.0
    assert out.distance_error == pytest.approx(0.0)


def test_missing_inputs_idle() -> None:
    for mode in DriveMode:
        ctl = MotionController(ControllerConfig(), mode)
        out = ctl.step(ControlInputs(t=0.0, measured_velocity=(0.0, 0.0)))
        assert out.idle
        assert out.velocity.linear == 0.0
        assert out.velocity.angular == 0.0


def _heading_run(kp: float, kd: float, t_end: float, dt: float = 1e-3) -> float:
    """AUTONOMOUS at zero cruise speed: ḣ = ω on a pure integrator, target 1 rad away."""
    cfg = _free_config(heading_gains=PDGains(kp, kd), cruise_speed=0.0)
    ctl = MotionController(cfg, DriveMode.AUTONOMOUS)
    yaw, w, t = 0.0, 0.0, 0.0
    target = (1000 * math.cos(1.0), 1000 * math.sin(1.0))
    while t < t_end - 1e-12:
        out = ctl.step(
            ControlInputs(
                t=t, pose=Pose2D(t, 0.0, 0.0, yaw), target=target, measured_velocity=(0.0, w)
            )
        )
        w = out.velocity.angular
        yaw += w * dt
        t += dt
    return 1.0 - yaw


def test_heading_p_step_response_closed_form() -> None:
    # ḣ = K_p (r − h) → e(t) = e0 exp(−K_p t); forward Euler at dt = 1 ms:
    # relative error ≈ K_p² dt t / 2 = 2e-3.
    assert _heading_run(2.0, 0.0, 1.0) == pytest.approx(math.exp(-2.0), rel=5e-3)


def test_heading_pd_step_response_closed_form() -> None:
    # ḣ = K_p e + K_d ė with ė = −ḣ → ḣ = K_p/(1 + K_d) e → e(t) = e0 exp(−K_p t/(1 + K_d)).
    assert _heading_run(2.0, 0.5, 1.0) == pytest.approx(math.exp(-2.0 / 1.5), rel=1e-2)


def _distance_run(
    feedforward: bool, user_speed: float, kp: float, t_end: float, d0: float, dt: float = 1e-3
) -> float:
    """MOBILE_JOYSTICK: O_D' = v − u (the user walks behind at u)."""
    cfg = _free_config(
        distance_gains=PDGains(kp, 0.0), feedforward=feedforward, user_speed_time_constant=0.0
    )
    ctl = MotionController(cfg, DriveMode.MOBILE_JOYSTICK)
    o_d, v, t = d0, 0.0, 0.0
    while t < t_end - 1e-12:
        out = ctl.step(ControlInputs(t=t, lead=_lead(t, o_d), measured_velocity=(v, 0.0)))
        v = out.velocity.linear
        o_d += (v - user_speed) * dt
        t += dt
    return o_d


def test_distance_p_step_response_closed_form() -> None:
    # User standing: O_D' = K_p (p_d − O_D) → O_D = 0.8 − 0.3 exp(−K_p t) from O_D(0) = 0.5.
    got = _distance_run(False, 0.0, 1.5, 1.0, 0.5)
    assert got == pytest.approx(0.8 - 0.3 * math.exp(-1.5), rel=2e-3)


def test_pd_alone_leaves_steady_state_error_feedforward_removes_it() -> None:
    # Walking at u = 0.5 m/s: PD alone settles where K_p p_e = u → O_D = p_d − u/K_p.
    pd = _distance_run(False, 0.5, 2.0, 8.0, 0.5)
    assert pd == pytest.approx(0.8 - 0.5 / 2.0, abs=2e-3)
    ff = _distance_run(True, 0.5, 2.0, 8.0, 0.5)
    assert ff == pytest.approx(0.8, abs=5e-3)


@given(
    st.floats(-3.0, 3.0),
    st.floats(0.3, 2.0),
    st.floats(-1.0, 1.0),
    st.floats(-1.5, 1.5),
    st.floats(-0.6, 0.1),
    st.floats(-0.2, 0.2),
)
def test_lead_base_speed_is_the_rate_of_the_distance_to_a_standing_user(
    bearing: float, reach: float, v: float, w: float, ox: float, oy: float
) -> None:
    # Planar geometry, no formula shared with the function: the robot at the origin facing
    # +x, its lead base at (ox, oy), a standing user at ``reach`` from the base in direction
    # ``bearing`` (base_link). After dt of (v, ω) the base has moved; the distance's rate is
    # the base's speed away from the user.
    user = (ox + reach * math.cos(bearing), oy + reach * math.sin(bearing))
    seen = (-(user[1] - oy), user[0] - ox)  # lead_base: x right, y forward

    def base_after(dt: float) -> tuple[float, float]:
        yaw = w * dt
        x = v * dt if abs(w) < 1e-12 else v / w * math.sin(yaw)
        y = 0.0 if abs(w) < 1e-12 else v / w * (1.0 - math.cos(yaw))
        return (
            x + ox * math.cos(yaw) - oy * math.sin(yaw),
            y + ox * math.sin(yaw) + oy * math.cos(yaw),
        )

    h = 1e-6
    rate = (math.dist(base_after(h), user) - math.dist(base_after(-h), user)) / (2 * h)
    assert lead_base_speed_from_user(seen, (ox, oy), v, w) == pytest.approx(rate, abs=1e-5)


def _crossing_run(geometry: bool, t_end: float = 20.0, dt: float = 0.01) -> tuple[float, float]:
    """MOBILE_JOYSTICK with the feed-forward, the robot facing +x across the line to a user
    80° off its tail (lead base on the axle); the user walks straight at the base to stay
    0.75 m from it. The fastest the robot and the user went, m/s."""
    cfg = _free_config(
        distance_gains=PDGains(1.0, 0.0), feedforward=True, user_speed_time_constant=0.0
    )
    ctl = MotionController(cfg, DriveMode.MOBILE_JOYSTICK)
    beta = math.radians(80.0)
    x, v, t = 0.0, 0.0, 0.0
    ux, uy = -0.8 * math.cos(beta), -0.8 * math.sin(beta)
    fastest_robot = fastest_user = 0.0
    while t < t_end - 1e-12:
        o_d = math.hypot(x - ux, uy)
        seen = (-uy, ux - x)  # lead_base: x right, y forward
        along = lead_base_speed_from_user(seen, (0.0, 0.0), v, 0.0) if geometry else math.nan
        inputs = ControlInputs(
            t=t, lead=_lead(t, o_d), measured_velocity=(v, 0.0), lead_base_speed=along
        )
        v = ctl.step(inputs).velocity.linear
        u = max(0.0, 1.5 * (o_d - 0.75))
        ux += u * (x - ux) / o_d * dt
        uy += u * -uy / o_d * dt
        x += v * dt
        t += dt
        fastest_robot, fastest_user = max(fastest_robot, v), max(fastest_user, u)
    return fastest_robot, fastest_user


def test_a_robot_across_the_users_line_does_not_credit_its_speed_to_the_user() -> None:
    # Read as the user's own (u = v − dO_D/dt with dO_D/dt ≈ v cos 80° − u), the robot's
    # speed feeds forward into itself and the robot surges to several times the user's
    # pace; seen along the line it keeps to the user's.
    robot, user = _crossing_run(geometry=True)
    assert robot <= 1.1 * user
    robot_naive, user_naive = _crossing_run(geometry=False)
    assert robot_naive > 3.0 * user_naive


def test_user_lagging_slows_robot() -> None:
    cfg = ControllerConfig()
    ctl = MotionController(cfg, DriveMode.GUIDE_DOG)
    pose = Pose2D(0.0, 0.0, 0.0, 0.0)
    near = ctl.step(
        ControlInputs(
            t=0.0, pose=pose, lead=_lead(0.0, 0.8), target=(5.0, 0.0), measured_velocity=(0.5, 0.0)
        )
    )
    ctl2 = MotionController(cfg, DriveMode.GUIDE_DOG)
    far = ctl2.step(
        ControlInputs(
            t=0.0, pose=pose, lead=_lead(0.0, 1.1), target=(5.0, 0.0), measured_velocity=(0.5, 0.0)
        )
    )
    assert far.distance_error < 0
    # The first step keeps the measured speed (ramp); a step later the lagging case is slower.
    a = ctl.step(
        ControlInputs(
            t=0.1, pose=pose, lead=_lead(0.1, 0.8), target=(5.0, 0.0), measured_velocity=(0.5, 0.0)
        )
    )
    b = ctl2.step(
        ControlInputs(
            t=0.1, pose=pose, lead=_lead(0.1, 1.1), target=(5.0, 0.0), measured_velocity=(0.5, 0.0)
        )
    )
    assert near.velocity.linear == pytest.approx(0.5)
    assert b.velocity.linear < a.velocity.linear


def test_set_mode_ramps_from_measured_velocity() -> None:
    cfg = ControllerConfig(max_linear_accel=1.0)
    ctl = MotionController(cfg, DriveMode.AUTONOMOUS)
    pose = Pose2D(0.0, 0.0, 0.0, 0.0)
    ctl.step(ControlInputs(t=0.0, pose=pose, target=(5.0, 0.0)))
    ctl.set_mode(DriveMode.MOBILE_JOYSTICK, 0.1)
    out = ctl.step(ControlInputs(t=0.1, lead=_lead(0.1, 0.3), measured_velocity=(0.4, 0.0)))
    # Starts from the measured 0.4 m/s (not the old command), moves at most a·dt = 0.1 m/s.
    assert 0.3 - 1e-9 <= out.velocity.linear <= 0.5 + 1e-9
    assert ctl.mode == DriveMode.MOBILE_JOYSTICK
    with pytest.raises(TimestampError):
        ctl.set_mode(DriveMode.AUTONOMOUS, 0.0)


def test_speed_limit_stops_turning_too() -> None:
    ctl = MotionController(_free_config(), DriveMode.AUTONOMOUS)
    out = ctl.step(
        ControlInputs(t=0.0, pose=Pose2D(0.0, 0.0, 0.0, 0.0), target=(0.0, 5.0), speed_limit=0.0)
    )
    assert out.velocity.linear == 0.0
    assert out.velocity.angular == 0.0
    assert out.wheels.left == 0.0
    assert out.wheels.right == 0.0


def test_turn_limit_allows_turning_in_place_while_linear_speed_is_held() -> None:
    # An obstacle stop: v held at 0, the yaw rate bounded by the supervisor's 0.5 rad/s.
    # Target straight left of the robot: h_e = π/2, P gain 1.5 → ω_ref = 2.36, bounded.
    ctl = MotionController(_free_config(), DriveMode.AUTONOMOUS)
    for t in (0.0, 0.05):  # the first tick starts the ramps from rest (dt = 0)
        out = ctl.step(
            ControlInputs(
                t=t,
                pose=Pose2D(t, 0.0, 0.0, 0.0),
                target=(0.0, 5.0),
                speed_limit=0.0,
                turn_limit=0.5,
            )
        )
    assert out.velocity.linear == pytest.approx(0.0, abs=1e-12)
    assert out.velocity.angular == pytest.approx(0.5)
    # wheels counter-rotating at ±b/2·ω (turning on the spot)
    assert out.wheels.left == pytest.approx(-out.wheels.right)
    # a standstill stop (turn_limit 0) holds the yaw rate at 0
    ctl = MotionController(_free_config(), DriveMode.AUTONOMOUS)
    for t in (0.0, 0.05):
        out = ctl.step(
            ControlInputs(
                t=t,
                pose=Pose2D(t, 0.0, 0.0, 0.0),
                target=(0.0, 5.0),
                speed_limit=0.0,
                turn_limit=0.0,
            )
        )
    assert out.velocity.angular == 0.0


def test_emergency_stop_is_not_slowed_by_the_ramps() -> None:
    # Driving at 0.5 m/s with 1 m/s² command ramps and 1.5 m/s² wheel limits: a safety
    # limit of 0.2 m/s applies at once (the wheel servos, not the controller, limit the
    # braking), where the ramps alone would allow 0.5 − 1.5·0.05 = 0.425 m/s.
    kin = DiffDriveKinematics(max_wheel_speed=1.5, max_wheel_accel=1.5)
    cfg = ControllerConfig(kinematics=kin, turn_slowdown=False, max_linear_accel=1.0)
    ctl = MotionController(cfg, DriveMode.AUTONOMOUS)
    pose = Pose2D(0.0, 0.0, 0.0, 0.0)
    ctl.step(ControlInputs(t=0.0, pose=pose, target=(5.0, 0.0), measured_velocity=(0.5, 0.0)))
    out = ctl.step(
        ControlInputs(
            t=0.05, pose=pose, target=(5.0, 0.0), measured_velocity=(0.5, 0.0), speed_limit=0.2
        )
    )
    assert out.velocity.linear == pytest.approx(0.2)


def test_blocked_vfh_stops_forward_motion() -> None:
    import numpy as np

    vfh = VFHPlus()
    w = vfh.config.window_cells
    grid = np.zeros((w, w))
    c = w // 2
    for k in range(0, 360, 10):
        a = math.radians(k)
        grid[c + round(3 * math.sin(a)), c + round(3 * math.cos(a))] = 15.0
    vfh.set_certainty(grid, (0, 0))
    res = vfh.evaluate(0.0, 0.0, 0.0, 0.0)
    ctl = MotionController(_free_config(), DriveMode.AUTONOMOUS)
    out = ctl.step(
        ControlInputs(t=0.0, pose=Pose2D(0.0, 0.0, 0.0, 0.0), target=(5.0, 0.0), vfh=res)
    )
    assert out.blocked
    assert out.velocity.linear == 0.0


def test_config_validation() -> None:
    with pytest.raises(ConfigurationError):
        ControllerConfig(cruise_speed=2.0, max_linear=1.0)
    with pytest.raises(ConfigurationError):
        PDGains(-1.0)
    with pytest.raises(ConfigurationError):
        DiffDriveKinematics(wheel_base=0.0)


def test_target_direction() -> None:
    pose = Pose2D(0.0, 1.0, 1.0, 0.7)
    assert target_direction(pose, (1.0, 3.0)) == pytest.approx(math.pi / 2)
    assert target_direction(pose, None) == 0.7
