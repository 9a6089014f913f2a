"""Safety supervisor: each stop triggered and cleared with its resume delay."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, TimestampError
from intelligent_lead.messages import (
    DriveMode,
    GateReason,
    LaserScan,
    LeadOutput,
    Pose2D,
    Source,
    StopReason,
    UserState,
)
from intelligent_lead.navigation.occupancy import CellState, OccupancyGrid
from intelligent_lead.navigation.safety import (
    SafetyConfig,
    SafetyInputs,
    SafetySupervisor,
    UserPathModel,
)

CFG = SafetyConfig(
    resume_delay=0.5, user_lost_timeout=0.3, user_speed_time_constant=0.0, user_speed_window=0.0
)


def _lead(
    t: float,
    o_d: float = 0.8,
    state: UserState = UserState.TRACKING,
    reason: GateReason = GateReason.OPEN,
) -> LeadOutput:
    return LeadOutput(t, o_d, 0.0, 0.0, reason == GateReason.OPEN, reason, state)


def _fresh(t: float) -> dict[Source, float]:
    return dict.fromkeys(Source, t)


def _scan(t: float, points: list[tuple[float, float]]) -> LaserScan:
    """360° scan with 1° beams, echoes only at the given base-frame points."""
    r = np.full(360, np.inf)
    for x, y in points:
        r[round(math.degrees(math.atan2(y, x))) % 360] = math.hypot(x, y)
    return LaserScan(
        t=t,
        angle_min=0.0,
        angle_increment=math.radians(1.0),
        range_min=0.05,
        range_max=30.0,
        ranges=r,
    )


def _run(sup: SafetySupervisor, t0: float, t1: float, dt: float = 0.05, **kw: object) -> list:
    out = []
    t = t0
    while t <= t1 + 1e-9:
        fields = {
            "t": t,
            "mode": DriveMode.GUIDE_DOG,
            "lead": _lead(t),
            "last_seen": _fresh(t),
            "scan": _scan(t, []),
        }
        fields.update({k: (v(t) if callable(v) else v) for k, v in kw.items()})
        out.append(sup.evaluate(SafetyInputs(**fields)))  # type: ignore[arg-type]
        t += dt
    return out


def _check_cycle(
    sup: SafetySupervisor, reason: StopReason, bad: dict[str, object], good: dict[str, object]
) -> None:
    ok = _run(sup, 0.0, 0.2, **good)
    assert not ok[-1].stop
    stopped = _run(sup, 0.25, 1.0, **bad)
    assert stopped[-1].stop
    assert reason in stopped[-1].reasons
    onset = [e for s in stopped for e in s.events if e.reason == reason]
    assert onset
    assert onset[0].active
    # Clear: still held during the resume delay (0.5 s), released after it.
    cleared = _run(sup, 1.05, 2.0, **good)
    t_release = next(s for s in cleared if reason not in s.reasons)
    ev = [e for s in cleared for e in s.events if e.reason == reason]
    assert len(ev) == 1
    assert not ev[0].active
    assert ev[0].t == pytest.approx(1.05 + 0.5, abs=1e-9)
    assert t_release.speed_limit == math.inf


def test_sensor_stale() -> None:
    def stale(t: float) -> dict[Source, float]:
        seen = _fresh(t)
        seen[Source.LASER] = 0.0
        return seen

    _check_cycle(SafetySupervisor(CFG), StopReason.SENSOR_STALE, {"last_seen": stale}, {})


def test_user_lost() -> None:
    sup = SafetySupervisor(CFG)
    _check_cycle(
        sup, StopReason.USER_LOST, {"lead": lambda t: _lead(t, math.nan, UserState.NO_USER)}, {}
    )


def test_user_lost_waits_for_timeout() -> None:
    sup = SafetySupervisor(CFG)
    out = _run(sup, 0.0, 0.2, lead=None)
    assert StopReason.USER_LOST not in out[-1].reasons  # 0.2 s < 0.3 s
    out = _run(sup, 0.25, 0.4, lead=None)
    assert StopReason.USER_LOST in out[-1].reasons


def test_lead_released() -> None:
    _check_cycle(
        SafetySupervisor(CFG),
        StopReason.LEAD_RELEASED,
        {"lead_attached": False},
        {"lead_attached": True},
    )
    sup = SafetySupervisor(CFG)
    out = _run(
        sup, 0.0, 0.1, lead=lambda t: _lead(t, 0.8, UserState.DEGRADED, GateReason.LEAD_RELEASED)
    )
    assert StopReason.LEAD_RELEASED in out[0].reasons


def test_user_too_fast() -> None:
    # O_D constant while the robot drives at v: the user walks at u = v.
    _check_cycle(
        SafetySupervisor(CFG),
        StopReason.USER_TOO_FAST,
        {"measured_velocity": (1.2, 0.0)},
        {"measured_velocity": (0.5, 0.0)},
    )


def test_user_speed_from_distance_rate() -> None:
    # Robot at 0.5 m/s, O_D shrinking at 0.7 m/s → the user walks at 1.2 m/s.
    sup = SafetySupervisor(CFG)
    out = _run(sup, 0.0, 0.5, measured_velocity=(0.5, 0.0), lead=lambda t: _lead(t, 1.0 - 0.7 * t))
    assert out[-1].user_speed == pytest.approx(1.2)
    assert StopReason.USER_TOO_FAST in out[-1].reasons


def test_a_robot_driving_across_the_users_line_is_not_a_fast_user() -> None:
    # The robot drives at 1.2 m/s across the line to a standing user: O_D barely changes,
    # which with the forward speed standing in reads as a user walking 1.2 m/s; with the
    # lead base's speed along the line (0 here: it moves perpendicular to it) the user
    # stands.
    naive = _run(SafetySupervisor(CFG), 0.0, 0.5, measured_velocity=(1.2, 0.0))
    assert StopReason.USER_TOO_FAST in naive[-1].reasons
    along = _run(SafetySupervisor(CFG), 0.0, 0.5, measured_velocity=(1.2, 0.0), lead_base_speed=0.0)
    assert along[-1].user_speed == pytest.approx(0.0, abs=1e-9)
    assert StopReason.USER_TOO_FAST not in along[-1].reasons


def test_obstacle_in_stop_zone() -> None:
    _check_cycle(
        SafetySupervisor(CFG),
        StopReason.OBSTACLE_IN_STOP_ZONE,
        {"scan": lambda t: _scan(t, [(0.45, 0.0)])},
        {"scan": lambda t: _scan(t, [(3.0, 0.0)])},
    )


def test_stop_zone_grows_with_braking_distance() -> None:
    # 0.8 m ahead: outside the 0.5 m circle; at 1.0 m/s and 1.5 m/s² braking takes
    # 1/(2·1.5) = 0.333 m → the zone reaches 0.833 m.
    sup = SafetySupervisor(CFG)
    slow = _run(sup, 0.0, 0.0, measured_velocity=(0.1, 0.0), scan=lambda t: _scan(t, [(0.8, 0.0)]))
    assert not slow[-1].stop
    fast = _run(
        sup, 0.05, 0.05, measured_velocity=(1.0, 0.0), scan=lambda t: _scan(t, [(0.8, 0.0)])
    )
    assert StopReason.OBSTACLE_IN_STOP_ZONE in fast[-1].reasons


def test_user_path_blocked_behind_robot() -> None:
    # Lead base at −0.45 m; user 0.8 m behind it along the track:
    # the corridor spans x ∈ [−1.45, −0.45].
    cfg = SafetyConfig(resume_delay=0.5, user_speed_time_constant=0.0)
    sup = SafetySupervisor(cfg)
    _run(sup, 0.0, 1.0, measured_velocity=(0.3, 0.0))
    blocked = _run(
        sup, 1.05, 1.05, measured_velocity=(0.3, 0.0), scan=lambda t: _scan(t, [(-1.0, 0.1)])
    )
    assert StopReason.USER_PATH_BLOCKED in blocked[-1].reasons
    sup2 = SafetySupervisor(cfg)
    aside = _run(sup2, 0.0, 0.0, scan=lambda t: _scan(t, [(-1.0, 0.6)]))
    assert StopReason.USER_PATH_BLOCKED not in aside[-1].reasons


def test_user_path_follows_the_track_around_a_turn() -> None:
    # Drive 1 m along +x, then turn on the spot by +90° (left): the track now lies to the left.
    sup = SafetySupervisor(SafetyConfig(user_speed_time_constant=0.0))
    _run(sup, 0.0, 2.0, measured_velocity=(0.5, 0.0))
    _run(sup, 2.05, 3.0, measured_velocity=(0.0, math.pi / 2))
    corridor = sup.user_corridor(0.8)
    np.testing.assert_allclose(corridor[0], [-0.45, 0.0], atol=1e-9)
    # The lead base swung 0.45·π/2 = 0.71 m; the remaining 0.29 m of the 1.0 m corridor runs
    # back along the old track, which ends 0.45 + 0.29 = 0.74 m to the left of the robot.
    # Tolerance: the track is stored every ≥ 0.05 m and the corridor ends at the first stored
    # point past its length, so it may run up to two spacings (0.1 m) long.
    assert corridor[-1, 0] == pytest.approx(0.0, abs=1e-6)
    assert 0.74 - 1e-6 <= corridor[-1, 1] <= 0.84


def _turned_about(model: UserPathModel, **kw: object) -> list:
    """Drive 1 m along +x, then turn on the spot by +180° (left) in 1 s, and stand: the lead
    base (0.45 m behind the centre) swung from world (0.55, 0) through (1, −0.45) to (1.45, 0)."""
    sup = SafetySupervisor(SafetyConfig(user_speed_time_constant=0.0, user_path=model))
    _run(sup, 0.0, 2.0, measured_velocity=(0.5, 0.0))
    _run(sup, 2.05, 3.0, measured_velocity=(0.0, math.pi))
    # then standing, with what the laser sees now
    out = _run(sup, 3.05, 3.1, measured_velocity=(0.0, 0.0), **kw)
    return [sup, *out]


def test_pursuit_corridor_takes_the_chord_not_the_swing_arc() -> None:
    sup = _turned_about(UserPathModel.PURSUIT)[0]
    corridor = sup.user_corridor(0.8)
    base = np.array([-0.45, 0.0])
    np.testing.assert_allclose(corridor[0], base, atol=1e-9)
    # The user stands at the newest track point 0.8 m from the lead base in a straight
    # line: on the swept circle (radius 0.45 about the centre) a chord of 0.8 m spans
    # 2·asin(0.8/0.9) = 125.5° of arc. The track is stored every ≥ 0.05 m and the point
    # is scaled back onto the 0.8 m chord, so it lies up to one spacing inside the circle.
    steps = math.ceil(0.8 / 0.05)
    user = corridor[steps]
    assert np.linalg.norm(user - base) == pytest.approx(0.8, abs=1e-9)
    assert 0.45 - 0.05 <= np.linalg.norm(user) <= 0.45 + 1e-9
    # every point up to there is on the straight chord from the lead base
    chord = corridor[: steps + 1] - base
    unit = (user - base) / 0.8
    np.testing.assert_allclose(chord[:, 0] * unit[1] - chord[:, 1] * unit[0], 0.0, atol=1e-9)
    # then the track on for the 0.2 m margin (ends at the first stored point past it)
    rest = np.linalg.norm(np.diff(corridor[steps:], axis=0), axis=1).sum()
    assert 0.2 - 1e-9 <= rest <= 0.2 + 0.1


def test_obstacle_beside_the_swing_arc_holds_only_the_track_model() -> None:
    # World (1, −0.7), base (0, 0.7) after the half turn: 0.25 m outside the swept arc's
    # middle (within the 0.3 m user radius), 0.42 m from the chord the pursuing user walks
    # (hand-computed: chord from (1.45, 0) to (0.74, −0.37)).
    beside = {"scan": lambda t: _scan(t, [(0.0, 0.7)])}
    track = _turned_about(UserPathModel.TRACK, **beside)
    assert StopReason.USER_PATH_BLOCKED in track[-1].reasons
    pursuit = _turned_about(UserPathModel.PURSUIT, **beside)
    assert StopReason.USER_PATH_BLOCKED not in pursuit[-1].reasons
    # an obstacle on the chord itself (its middle) still stops the robot
    sup = pursuit[0]
    middle = sup.user_corridor(0.8)[8]
    on_chord = _run(
        sup,
        3.15,
        3.2,
        measured_velocity=(0.0, 0.0),
        scan=lambda t: _scan(t, [(float(middle[0]), float(middle[1]))]),
    )
    assert StopReason.USER_PATH_BLOCKED in on_chord[-1].reasons


def test_user_path_against_static_map() -> None:
    data = np.zeros((40, 40), dtype=np.uint8)
    data[20, 5] = CellState.OCCUPIED  # world (0.55, 2.05): 1.0 m behind a robot at (1.55, 2.05)
    grid = OccupancyGrid(data, 0.1)
    sup = SafetySupervisor(SafetyConfig(user_speed_time_constant=0.0), grid=grid)
    out = _run(sup, 0.0, 0.0, pose=Pose2D(0.0, 1.55, 2.05, 0.0))
    assert StopReason.USER_PATH_BLOCKED in out[-1].reasons


def test_operator_and_deceleration_profile() -> None:
    sup = SafetySupervisor(SafetyConfig(deceleration=2.0, resume_delay=0.0, stop_lead_time=0.0))
    out = _run(sup, 0.0, 0.4, dt=0.1, operator_stop=True, measured_velocity=(0.6, 0.0))
    # Onset at v = 0.6 m/s, then −2 m/s² per second: 0.6, 0.4, 0.2, 0, 0.
    assert [s.speed_limit for s in out] == pytest.approx([0.6, 0.4, 0.2, 0.0, 0.0], abs=1e-9)
    assert all(StopReason.OPERATOR in s.reasons for s in out)
    free = _run(sup, 0.5, 0.5)
    assert not free[0].stop
    assert free[0].events[0].reason == StopReason.OPERATOR


def test_stop_profile_brakes_from_the_first_tick_and_leads_the_servo() -> None:
    # Stop decided at t = 0.2 (ticks of 0.1 s) at v0 = 0.6 m/s, a = 2 m/s², lead 0.05 s:
    # the first limit is already one tick plus the lead into the ramp:
    # 0.6 − 2·(0.1 + 0.05) = 0.3, then 0.1, then 0.
    sup = SafetySupervisor(SafetyConfig(deceleration=2.0, stop_lead_time=0.05))
    _run(sup, 0.0, 0.1, dt=0.1, measured_velocity=(0.6, 0.0))
    out = _run(sup, 0.2, 0.4, dt=0.1, operator_stop=True, measured_velocity=(0.6, 0.0))
    assert [s.speed_limit for s in out] == pytest.approx([0.3, 0.1, 0.0], abs=1e-9)
    # a standstill stop brings the yaw-rate bound down as well
    assert all(s.turn_limit == 0.0 for s in out)


def test_autonomous_ignores_user() -> None:
    sup = SafetySupervisor(CFG)
    out = _run(sup, 0.0, 1.0, mode=DriveMode.AUTONOMOUS, lead=None)
    assert not out[-1].stop


def test_time_and_config_errors() -> None:
    sup = SafetySupervisor(CFG)
    _run(sup, 1.0, 1.0)
    with pytest.raises(TimestampError):
        sup.evaluate(SafetyInputs(t=0.5, mode=DriveMode.GUIDE_DOG))
    with pytest.raises(ConfigurationError):
        SafetyConfig(deceleration=0.0)


def test_no_user_state_stops_at_once() -> None:
    sup = SafetySupervisor(CFG)
    out = _run(sup, 0.0, 0.0, lead=lambda t: _lead(t, math.nan, UserState.NO_USER))
    assert StopReason.USER_LOST in out[0].reasons


def _room_scan(t: float, valid: bool, rng: np.random.Generator | None = None) -> LaserScan:
    """360 beams: echoing at 2 m (a room, with 1 cm noise when ``rng``), or error
    readings below range_min (a covered scanner)."""
    noise = rng.normal(0.0, 0.01, 360) if rng is not None else 0.0
    r = np.full(360, 2.0) + noise if valid else np.full(360, 0.01)
    return LaserScan(
        t=t,
        angle_min=0.0,
        angle_increment=math.radians(1.0),
        range_min=0.05,
        range_max=30.0,
        ranges=r,
    )


def _open_scan(t: float) -> LaserScan:
    """No echo on any beam: an open field (free space out to the sensor's range)."""
    return LaserScan(
        t=t,
        angle_min=0.0,
        angle_increment=math.radians(1.0),
        range_min=0.05,
        range_max=30.0,
        ranges=np.full(360, np.inf),
    )


def test_covered_laser_is_stale_within_its_timeout() -> None:
    cfg = SafetyConfig(resume_delay=0.0, laser_blind_timeout=0.05)
    sup = SafetySupervisor(cfg)
    rng = np.random.default_rng(0)
    ok = _run(sup, 0.0, 0.5, dt=0.025, scan=lambda t: _room_scan(t, True, rng))
    assert not ok[-1].stop
    # covered from t = 0.525; the last usable scan at 0.5: stale once 0.05 s have passed
    blind = _run(sup, 0.525, 0.7, dt=0.025, scan=lambda t: _room_scan(t, False))
    flags = [StopReason.SENSOR_STALE in s.reasons for s in blind]
    assert flags[:2] == [False, False]  # 0.525, 0.55: not yet longer than 0.05 s
    assert all(flags[3:])
    events = [e for s in blind for e in s.events if e.reason == StopReason.SENSOR_STALE]
    assert "blind" in events[0].detail
    again = _run(sup, 0.725, 0.8, dt=0.025, scan=lambda t: _room_scan(t, True, rng))
    assert not again[-1].stop


def test_laser_covered_from_the_start_is_stale() -> None:
    sup = SafetySupervisor(SafetyConfig(resume_delay=0.0, laser_blind_timeout=0.05))
    out = _run(sup, 0.0, 0.3, dt=0.025, scan=lambda t: _room_scan(t, False))
    assert StopReason.SENSOR_STALE in out[-1].reasons


def test_no_echo_is_open_space_not_blindness() -> None:
    # a hall, a car park, outdoors: no echoes at all, or a room left behind
    sup = SafetySupervisor(SafetyConfig(resume_delay=0.0))
    rng = np.random.default_rng(1)
    room = _run(sup, 0.0, 0.5, scan=lambda t: _room_scan(t, True, rng))
    hall = _run(sup, 0.55, 3.0, scan=_open_scan)
    assert not any(s.stop for s in room + hall)


def test_frozen_scanner_repeating_a_frame_is_blind() -> None:
    cfg = SafetyConfig(resume_delay=0.0, laser_blind_timeout=0.05, laser_frozen_timeout=0.25)
    sup = SafetySupervisor(cfg)
    rng = np.random.default_rng(2)
    live = _run(sup, 0.0, 0.5, dt=0.025, scan=lambda t: _room_scan(t, True, rng))
    assert not live[-1].stop
    frame = _room_scan(0.0, True, rng).ranges
    stuck = [
        sup.evaluate(
            SafetyInputs(
                t=t,
                mode=DriveMode.GUIDE_DOG,
                lead=_lead(t),
                last_seen=_fresh(t),
                scan=LaserScan(t, 0.0, math.radians(1.0), 0.05, 30.0, frame),
            )
        )
        for t in np.arange(0.525, 1.2, 0.025)
    ]
    flags = [StopReason.SENSOR_STALE in s.reasons for s in stuck]
    # identical from 0.525 (compared with 0.55 on): frozen after 0.25 s, blind 0.05 s later
    first = flags.index(True)
    assert 0.525 + 0.025 * first == pytest.approx(0.85, abs=0.03)
    assert all(flags[first:])


def test_obstacle_stop_allows_turning_other_stops_do_not() -> None:
    cfg = SafetyConfig(resume_delay=0.0, obstacle_turn_rate=0.4)
    sup = SafetySupervisor(cfg)
    out = _run(sup, 0.0, 0.2, measured_velocity=(0.0, 0.3), scan=lambda t: _scan(t, [(0.3, 0.0)]))
    assert out[-1].reasons == frozenset({StopReason.OBSTACLE_IN_STOP_ZONE})
    assert out[-1].speed_limit == 0.0
    assert out[-1].turn_limit == pytest.approx(0.4)
    # add the operator: now the robot must stand still (the yaw-rate bound falls to 0)
    out = _run(
        sup,
        0.25,
        0.6,
        measured_velocity=(0.0, 0.3),
        scan=lambda t: _scan(t, [(0.3, 0.0)]),
        operator_stop=True,
    )
    assert StopReason.OPERATOR in out[-1].reasons
    assert out[-1].turn_limit == 0.0


def test_stale_landmark_slows_before_it_stops() -> None:
    # landmark: slow beyond 0.2 s, stop beyond 1.0 s (guide-dog defaults)
    sup = SafetySupervisor(SafetyConfig(resume_delay=0.0))

    def seen(t: float) -> dict[Source, float]:
        out = _fresh(t)
        out[Source.LANDMARK] = 0.0
        return out

    out = {
        round(s_t, 2): s
        for s_t, s in zip(
            [0.15, 0.4, 1.1],
            [_run(sup, t, t, last_seen=seen)[0] for t in (0.15, 0.4, 1.1)],
            strict=True,
        )
    }
    assert not out[0.15].stop
    assert out[0.15].speed_limit == math.inf
    assert not out[0.4].stop
    assert out[0.4].speed_limit == pytest.approx(0.3)
    assert out[0.4].slowed == frozenset({Source.LANDMARK})
    assert out[1.1].stop
    assert StopReason.SENSOR_STALE in out[1.1].reasons


def test_user_speed_window_closed_form() -> None:
    # Robot at 0.5 m/s, O_D falling at 0.7 m/s from t = 0.5 (a user speeding up to
    # 1.2 m/s at once): with a 0.2 s window and no filter the estimate is the exact
    # secant slope: u(t) = 0.5 + 0.7 · min(t − 0.5, 0.2)/0.2 for t ≥ 0.5.
    cfg = SafetyConfig(user_speed_time_constant=0.0, user_speed_window=0.2)
    sup = SafetySupervisor(cfg)

    def od(t: float) -> float:
        return 0.8 - 0.7 * max(t - 0.5, 0.0)

    out = _run(sup, 0.0, 1.0, measured_velocity=(0.5, 0.0), lead=lambda t: _lead(t, od(t)))
    times = [0.05 * i for i in range(len(out))]
    for t, s in zip(times, out, strict=True):
        if t >= 0.25:
            expected = 0.5 + 0.7 * min(max(t - 0.5, 0.0), 0.2) / 0.2
            assert s.user_speed == pytest.approx(expected, abs=1e-9), t
    assert StopReason.USER_TOO_FAST in out[-1].reasons


@pytest.mark.parametrize(
    ("point", "creeps"),
    [
        ((0.0, 0.45), True),  # beside: driving on moves away from it
        ((-0.3, -0.3), True),  # behind
        ((0.3, 0.0), False),  # ahead
        ((0.2, 0.41), False),  # ahead and within the body's corridor (+ margin)
    ],
)
def test_obstacle_stop_lets_the_robot_creep_away_only_when_nothing_is_ahead(
    point: tuple[float, float], creeps: bool
) -> None:
    cfg = SafetyConfig(resume_delay=0.0, obstacle_creep_speed=0.1)
    sup = SafetySupervisor(cfg)
    out = _run(sup, 0.0, 1.0, measured_velocity=(0.0, 0.0), scan=lambda t: _scan(t, [point]))
    assert out[-1].reasons == frozenset({StopReason.OBSTACLE_IN_STOP_ZONE})
    assert out[-1].speed_limit == (pytest.approx(0.1) if creeps else 0.0)


def test_no_creep_by_default_and_negative_creep_rejected() -> None:
    sup = SafetySupervisor(SafetyConfig(resume_delay=0.0))
    out = _run(sup, 0.0, 1.0, measured_velocity=(0.0, 0.0), scan=lambda t: _scan(t, [(0.0, 0.45)]))
    assert out[-1].speed_limit == 0.0
    with pytest.raises(ConfigurationError, match="obstacle_creep_speed"):
        SafetyConfig(obstacle_creep_speed=-0.1)
