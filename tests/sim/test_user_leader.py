"""The LEADER steers the robot it walks behind: it judges the robot, not itself.

References: the sign conventions of thesis Fig. 4.1 (wrist left = turn left, forward =
faster), the route geometry (closed-form bearings and distances) and the configuration's
stated delay and limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.sim.user import LeaderConfig, LeaderRoute, LeaderSteering, UserConfig
from intelligent_lead.sim.world import Cylinder, Wall, World

DT = 0.02
QUIET = UserConfig(leader=LeaderConfig(noise=0.0))
PROPORTIONAL = UserConfig(leader=LeaderConfig(noise=0.0, push_integral_time=math.inf))
"""The push without its learned part (the tests of the proportional law)."""


def _anchor(x: float, y: float, heading: float) -> np.ndarray:
    """The lead's anchor of a robot centred at (x, y) facing ``heading`` (mounted at the
    default ``anchor_in_robot``: forward, left of the centre)."""
    fwd, left = QUIET.leader.anchor_in_robot
    f = np.array([math.cos(heading), math.sin(heading), 0.0])
    lft = np.array([-math.sin(heading), math.cos(heading), 0.0])
    return np.concatenate([np.array([x, y, 1.0]) + fwd * f + left * lft, f])


def _steer(
    leader: LeaderSteering,
    robot: tuple[float, float, float],
    seconds: float,
    world: World | None = None,
    t0: float = 0.0,
) -> np.ndarray:
    """Show the leader a robot standing at ``robot`` for ``seconds``; the last gesture."""
    gesture = np.zeros(3)
    clearance = None if world is None else world.clearance
    for k in range(round(seconds / DT)):
        t = t0 + k * DT
        leader.observe(t, _anchor(*robot))
        gesture = leader.gesture(t, clearance)
    return gesture


def _leader(
    points: tuple[tuple[float, float], ...],
    laps: tuple[float, ...] = (60.0,),
    config: UserConfig = QUIET,
) -> LeaderSteering:
    return LeaderSteering(LeaderRoute(points, laps), config, np.random.default_rng(0))


def test_it_steers_the_robot_by_the_robot_s_heading_not_its_own() -> None:
    # the robot faces +y; the next point is straight ahead of the robot: no turn, a push
    leader = _leader(((1.0, 4.0),))
    g = _steer(leader, (1.0, 1.0, math.pi / 2), 1.0)
    assert abs(g[1]) < 1e-9
    assert g[0] > 0.0


def test_wrist_left_turns_a_robot_left_and_right_turns_it_right() -> None:
    left = _steer(_leader(((0.0, 3.0),)), (1.0, 1.0, 0.0), 1.0)
    right = _steer(_leader(((0.0, -1.0),)), (1.0, 1.0, 0.0), 1.0)
    assert left[1] > 0.0
    assert right[1] < 0.0
    limit = QUIET.gesture_limit
    assert abs(left[1]) <= limit + 1e-12
    assert abs(right[1]) <= limit + 1e-12


def test_the_answer_comes_after_the_reaction_delay() -> None:
    leader = _leader(((1.0, 4.0),))
    delay = QUIET.leader.reaction_delay
    # a robot facing away from the point (east) for the first 2 s, then facing it (north)
    for k in range(round(2.0 / DT)):
        leader.observe(k * DT, _anchor(1.0, 1.0, 0.0))
        leader.gesture(k * DT, None)
    t = 2.0
    leader.observe(t, _anchor(1.0, 1.0, math.pi / 2))
    before = leader.gesture(t + delay - 2 * DT, None)
    leader.observe(t + delay + DT, _anchor(1.0, 1.0, math.pi / 2))
    after = leader.gesture(t + delay + DT, None)
    assert before[1] > 0.0  # still sees the robot facing east: turn left toward north
    assert abs(after[1]) < 1e-9


def test_a_point_counts_as_passed_when_the_robot_not_the_user_is_there() -> None:
    leader = _leader(((1.0, 4.0), (4.0, 4.0)))
    _steer(leader, (1.0, 1.0, math.pi / 2), 1.0)
    assert leader.waypoint_index == 0
    _steer(leader, (1.0, 3.9, math.pi / 2), 1.0, t0=1.0)
    assert leader.waypoint_index == 1


def test_laps_are_counted_and_the_leader_stops_the_robot_at_the_end() -> None:
    leader = _leader(((1.0, 2.0), (1.0, 1.0)), laps=(30.0,))
    _steer(leader, (1.0, 2.0, math.pi / 2), 1.0)
    g = _steer(leader, (1.0, 1.0, -math.pi / 2), 1.0, t0=1.0)
    assert leader.done
    assert leader.laps_completed == 1
    assert g[0] <= 0.0  # pulls back
    assert g[1] == 0.0  # no turn


def test_pace_follows_the_lap_time() -> None:
    # same place, same heading: a shorter lap time asks for more speed (a bigger push)
    slow = _steer(_leader(((1.0, 9.0),), laps=(120.0,)), (1.0, 1.0, math.pi / 2), 1.0)
    fast = _steer(_leader(((1.0, 9.0),), laps=(20.0,)), (1.0, 1.0, math.pi / 2), 1.0)
    assert fast[0] > slow[0] > 0.0


def test_it_steers_the_robot_around_a_cylinder_on_its_route() -> None:
    world = World(walls=(), cylinders=(Cylinder(1.0, 2.0, 0.25),))
    open_floor = _steer(_leader(((1.0, 5.0),)), (1.0, 1.0, math.pi / 2), 3.0)
    around = _steer(_leader(((1.0, 5.0),)), (1.0, 1.0, math.pi / 2), 3.0, world)
    assert abs(open_floor[1]) < 1e-9
    assert abs(around[1]) > 0.01  # turns away from the straight line through the cylinder


def test_a_stopped_robot_is_steered_out_with_a_turn_and_a_creep() -> None:
    leader = _leader(((3.0, 1.0),))
    cfg = QUIET.leader
    # the robot faces north, the point is east; it does not move for longer than stall_time
    g = _steer(leader, (1.0, 1.0, math.pi / 2), cfg.stall_time + 1.0)
    assert leader.recovering
    assert g[0] == pytest.approx(cfg.recovery_push)
    assert g[1] == pytest.approx(-QUIET.gesture_limit)  # full turn right, toward the point


def test_tremor_is_seeded_and_bounded_in_spread() -> None:
    noisy = UserConfig(leader=LeaderConfig(noise=0.004))
    runs = []
    for _ in range(2):
        leader = LeaderSteering(
            LeaderRoute(((1.0, 4.0),), (60.0,)), noisy, np.random.default_rng(3)
        )
        runs.append([leader.gesture(k * DT, None)[1] for k in range(2000)])
    assert runs[0] == runs[1]
    assert 0.002 < float(np.std(runs[0])) < 0.006


def test_config_rejects_non_positive_values() -> None:
    with pytest.raises(ConfigurationError, match="lookahead"):
        LeaderConfig(lookahead=0.0)
    with pytest.raises(ConfigurationError, match="noise"):
        LeaderConfig(noise=-1.0)


def test_a_point_the_robot_went_past_is_not_driven_back_to() -> None:
    # the robot cut the corner: 0.6 m from the point, but past it along the first leg
    leader = _leader(((1.0, 4.0), (4.0, 4.0)))
    _steer(leader, (1.0, 1.0, math.pi / 2), 1.0)
    g = _steer(leader, (1.5, 4.3, 0.0), 1.0, t0=1.0)
    assert leader.waypoint_index == 1
    assert abs(g[1]) < 0.05  # facing the next point: no turn back toward the missed one


def test_the_aim_rounds_a_corner_at_most_corner_cut_past_it() -> None:
    # 0.5 m before a left corner (route east then north), facing it: the aim is 0.3 m up
    # the next leg, at (4.0, 1.3), not the full lookahead past the corner
    corner = _leader(((4.0, 1.0), (4.0, 4.0)))
    g = _steer(corner, (3.5, 1.0, 0.0), 0.5)
    expected = QUIET.turn_gesture_gain * math.atan2(0.3, 0.5)
    assert g[1] == pytest.approx(min(expected, QUIET.gesture_limit), rel=1e-6)
    # without corner cutting the aim is the point itself: straight ahead, no turn
    no_cut = LeaderSteering(
        LeaderRoute(((4.0, 1.0), (4.0, 4.0)), (60.0,)),
        UserConfig(leader=LeaderConfig(noise=0.0, corner_cut=0.0)),
        np.random.default_rng(0),
    )
    assert abs(_steer(no_cut, (3.5, 1.0, 0.0), 0.5)[1]) < 1e-9


def test_a_point_the_robot_came_near_and_leaves_counts_as_passed() -> None:
    # the robot turns away 0.3 m short of the point (within the 0.5 m reach radius)
    leader = _leader(((1.0, 4.0), (4.0, 4.0)))
    _steer(leader, (1.0, 1.0, math.pi / 2), 1.0)
    _steer(leader, (1.0, 3.7, math.pi / 2), 1.0, t0=1.0)
    assert leader.waypoint_index == 0
    _steer(leader, (1.5, 3.6, 0.0), 1.0, t0=2.0)
    assert leader.waypoint_index == 1


def test_the_detour_starts_before_the_obstacle_reaches_the_aim_point() -> None:
    # a cylinder on the route 2.2 m ahead: beyond the aim point (0.9 m ahead) but within
    # the lane the leader judges (aim + detour_horizon); without the horizon it is unseen
    world = World(walls=(), cylinders=(Cylinder(1.0, 3.2, 0.25),))
    short = UserConfig(leader=LeaderConfig(noise=0.0, detour_horizon=0.0))
    near_only = LeaderSteering(LeaderRoute(((1.0, 6.0),), (60.0,)), short, np.random.default_rng(0))
    assert abs(_steer(near_only, (1.0, 1.0, math.pi / 2), 3.0, world)[1]) < 1e-9
    ahead = _steer(_leader(((1.0, 6.0),)), (1.0, 1.0, math.pi / 2), 3.0, world)
    assert abs(ahead[1]) > 0.01


def test_the_detour_keeps_the_robot_s_body_clear_of_the_obstacle() -> None:
    # cylinder surface 0.15 m left of the route (x = 1): the least sideways shift whose
    # lane keeps robot_clearance is to the right, x ≥ 0.6 + 0.25 + 0.62 = 1.47 m, i.e.
    # the first 0.05 m step past it, -0.50 m (left would need -1.27 m > max_detour)
    world = World(walls=(), cylinders=(Cylinder(0.6, 3.0, 0.25),))
    leader = _leader(((1.0, 6.0),))
    shift = leader._detour_for(
        np.array([1.0, 1.5]), np.array([1.0, 1.0]), np.array([0.0, 1.0]), world.clearance
    )
    assert shift == pytest.approx(-0.50)
    lane_x = 1.0 - shift * 1.0  # normal of +y is -x
    assert lane_x - 0.6 - 0.25 >= QUIET.leader.robot_clearance


def _drive(
    leader: LeaderSteering,
    speed: float,
    seconds: float,
    accel: float = 0.0,
    start: tuple[float, float] = (1.0, 1.0),
) -> tuple[np.ndarray, float]:
    """Show the leader a robot driving north from ``start`` at ``speed + accel·t``; the
    last gesture and its time."""
    gesture = np.zeros(3)
    t = 0.0
    for k in range(round(seconds / DT) + 1):
        t = k * DT
        y = start[1] + speed * t + 0.5 * accel * t * t
        leader.observe(t, _anchor(start[0], y, math.pi / 2))
        gesture = leader.gesture(t, None)
    return gesture, t


def test_the_push_is_proportional_to_the_speed_error_at_a_steady_speed() -> None:
    # 100 m north in 1000 s: planned pace 0.1 m/s. A robot seen at a steady 0.05 m/s
    # (no acceleration): forward = speed_gesture_gain · (pace − 0.05), with the pace the
    # remaining path from the delayed view over the time left to the lap's deadline.
    leader = _leader(((1.0, 101.0),), laps=(1000.0,), config=PROPORTIONAL)
    g, t = _drive(leader, 0.05, 10.0)
    seen_y = 1.0 + 0.05 * (t - QUIET.leader.reaction_delay)
    pace = (101.0 - seen_y) / (1000.0 - t)
    assert g[0] == pytest.approx(QUIET.speed_gesture_gain * (pace - 0.05), rel=1e-3)


def test_the_leader_holds_back_a_robot_ahead_of_the_pace_more_firmly() -> None:
    # the same robot seen at 0.2 m/s, twice the pace: the pull uses brake_gesture_gain
    leader = _leader(((1.0, 101.0),), laps=(1000.0,), config=PROPORTIONAL)
    g, t = _drive(leader, 0.2, 10.0)
    seen_y = 1.0 + 0.2 * (t - QUIET.leader.reaction_delay)
    pace = (101.0 - seen_y) / (1000.0 - t)
    pull = QUIET.leader.brake_gesture_gain * (pace - 0.2)
    assert pull < 0.0
    assert QUIET.leader.brake_gesture_gain > QUIET.speed_gesture_gain
    assert g[0] == pytest.approx(pull, rel=1e-3)


def test_the_push_eases_off_as_the_robot_accelerates() -> None:
    # a robot accelerating at a: a first-order speed filter (time constant τ) lags a ramp
    # by a·τ and its derivative tends to a, so the expected speed v_seen − a·τ +
    # anticipation·a is below the true seen speed by a·(τ − anticipation); the push is
    # smaller than it would be for a robot cruising at the same seen speed.
    a = 0.01
    cfg = QUIET.leader
    tau = 0.5  # the judged speed's smoothing (user_leader._SPEED_TIME)
    leader = _leader(((1.0, 101.0),), laps=(1000.0,), config=PROPORTIONAL)
    g, t = _drive(leader, 0.0, 8.0, accel=a)
    t_seen = t - cfg.reaction_delay
    seen_y = 1.0 + 0.5 * a * t_seen**2
    pace = (101.0 - seen_y) / (1000.0 - t)
    expected = a * t_seen - a * tau + cfg.speed_anticipation * a
    assert g[0] == pytest.approx(QUIET.speed_gesture_gain * (pace - expected), abs=2e-4)
    cruising = QUIET.speed_gesture_gain * (pace - a * t_seen)
    assert g[0] < cruising + QUIET.speed_gesture_gain * a * (tau - cfg.speed_anticipation) + 2e-4


def test_the_leader_learns_to_push_harder_for_a_robot_that_stays_below_the_pace() -> None:
    # The robot keeps a steady 0.05 m/s under a 0.1 m/s pace: on top of the proportional
    # push the leader adds speed_gesture_gain · ∫ error dt / push_integral_time. Once its
    # judged speed has settled (after a few seconds) the push grows at that rate: compare
    # the gestures after 5 s and after 10 s of the same drive.
    cfg = QUIET.leader
    gain = QUIET.speed_gesture_gain

    def pace(t: float) -> float:
        return (101.0 - (1.0 + 0.05 * (t - cfg.reaction_delay))) / (1000.0 - t)

    g5, t5 = _drive(_leader(((1.0, 101.0),), laps=(1000.0,)), 0.05, 5.0)
    g10, t10 = _drive(_leader(((1.0, 101.0),), laps=(1000.0,)), 0.05, 10.0)
    error = 0.5 * (pace(t5) + pace(t10)) - 0.05
    grown = gain * (pace(t10) - pace(t5)) + gain * error * (t10 - t5) / cfg.push_integral_time
    assert g10[0] - g5[0] == pytest.approx(grown, rel=1e-2)
    # a robot that never speeds up: the push stops growing at the gesture limit
    g, _ = _drive(_leader(((1.0, 101.0),), laps=(1000.0,)), 0.05, 120.0)
    assert g[0] == pytest.approx(QUIET.gesture_limit, abs=1e-9)


def test_config_rejects_a_non_positive_push_integral_time() -> None:
    with pytest.raises(ConfigurationError, match="push_integral_time"):
        LeaderConfig(push_integral_time=0.0)


def test_the_pace_follows_the_absolute_lap_schedule_and_is_capped() -> None:
    # laps of 40 s and 20 s round a 4 m out-and-back route (lap path 4 m from the start)
    route = ((1.0, 3.0), (1.0, 1.0))
    leader = _leader(route, laps=(40.0, 20.0))
    _steer(leader, (1.0, 1.0, math.pi / 2), 0.5)
    cfg = QUIET.leader
    centre = np.array([1.0, 2.0])
    # lap 1, 10 s in, 3 m to go (1 m to the top, 2 m back): 3 m over 30 s; cap 1.5 × 0.1
    assert leader.pace(10.0, centre) == pytest.approx(3.0 / 30.0)
    # 35 s in: 3 m over 5 s = 0.6 m/s is capped at pace_margin × 4 m / 40 s
    assert leader.pace(35.0, centre) == pytest.approx(cfg.pace_margin * 4.0 / 40.0)
    # lap 2 begins late, at 50 s: its deadline stays 40 + 20 = 60 s from the start
    _steer(leader, (1.0, 3.0, math.pi / 2), 1.0, t0=1.0)
    _steer(leader, (1.0, 1.0, -math.pi / 2), 1.0, t0=50.0)
    assert leader.laps_completed == 1
    # 2.2 m to go (0.2 m to the top, 2 m back) over 60 − 52 = 8 s: 0.275 m/s, under the
    # cap of 1.5 × 4 m / 20 s = 0.3 m/s (a lap clock restarted at 50 s would ask 2.2 / 18)
    assert leader.pace(52.0, np.array([1.0, 2.8])) == pytest.approx(2.2 / 8.0)
    # 3.5 m to go over 8 s would be 0.44 m/s: capped
    assert leader.pace(52.0, np.array([1.0, 1.5])) == pytest.approx(cfg.pace_margin * 4.0 / 20.0)


def test_the_escape_heading_is_the_nearest_that_gets_no_nearer_the_obstacle() -> None:
    # a wall 0.55 m east of the robot, the aim straight into it (east). Along heading θ
    # the clearance is 0.55 − s·cos θ; keeping ≥ 0.55 − 0.02 out to 0.8 m needs
    # cos θ ≤ 0.025, i.e. θ ≥ 88.6°: on the 10° grid, ±90°, left tried first.
    world = World(walls=(Wall(0.55, -5.0, 0.55, 5.0),))
    leader = _leader(((3.0, 0.0),))
    heading = leader.escape_heading(np.array([0.0, 0.0]), 0.0, world.clearance)
    assert heading == pytest.approx(math.pi / 2)
    # with the aim 30° off the wall's normal the nearest clear heading is still 90° away
    # from the normal, 60° from the aim, on the aim's side
    assert leader.escape_heading(
        np.array([0.0, 0.0]), math.radians(-30.0), world.clearance
    ) == pytest.approx(-math.pi / 2)
    # open floor: the aim itself
    open_floor = World(walls=(Wall(5.0, -5.0, 5.0, 5.0),))
    assert leader.escape_heading(np.array([0.0, 0.0]), 0.3, open_floor.clearance) == pytest.approx(
        0.3
    )


def test_a_stalled_robot_facing_a_wall_is_turned_along_it_and_crept_out() -> None:
    # the robot stands 0.55 m from a wall, facing it, with the route beyond the wall's
    # end: once stalled the leader turns it toward the escape heading (north, +90°) in
    # proportion to the heading error, pushing only recovery_push, and keeps doing so
    # after the robot starts moving until it is robot_clearance clear
    world = World(walls=(Wall(0.55, -5.0, 0.55, 5.0),))
    leader = _leader(((3.0, 0.0),))
    cfg = QUIET.leader
    g = _steer(leader, (0.0, 0.0, 0.0), cfg.stall_time + 1.0, world)
    assert leader.recovering
    assert leader.escaping
    assert g[0] == pytest.approx(cfg.recovery_push)
    assert g[1] == pytest.approx(min(QUIET.turn_gesture_gain * math.pi / 2, QUIET.gesture_limit))
    # now facing north and moving along the wall (no longer stalled): still escaping,
    # no turn back into the wall
    t0 = cfg.stall_time + 1.0
    for k in range(round(1.0 / DT)):
        t = t0 + k * DT
        leader.observe(t, _anchor(0.0, 0.1 * k * DT, math.pi / 2))
        g = leader.gesture(t, world.clearance)
    assert not leader.recovering
    assert leader.escaping
    assert g[0] == pytest.approx(cfg.recovery_push)
    assert abs(g[1]) < 1e-9
    # far enough along (escape_length from where it stalled): steered normally again
    for k in range(round(8.0 / DT)):
        t = t0 + 1.0 + k * DT
        leader.observe(t, _anchor(0.0, 0.1 + 0.1 * k * DT, math.pi / 2))
        g = leader.gesture(t, world.clearance)
    assert not leader.escaping


def test_a_stalled_robot_facing_the_way_out_is_pushed_for_the_pace() -> None:
    # The robot stands on open floor facing its point 30 m east (lap 60 s) for longer
    # than stall_time: it is "stalled", but it already faces the way out (the escape
    # heading is the aim itself), so the leader pushes for the pace, not the recovery
    # push: pace = 30 m / (60 − t) s (under the caps 1.5 × 30/60 and cruise_limit),
    # push = speed_gesture_gain · pace (the robot is seen standing), clipped.
    open_floor = World(walls=(Wall(40.0, -5.0, 40.0, 5.0),))
    leader = _leader(((31.0, 1.0),))
    cfg = QUIET.leader
    seconds = cfg.stall_time + 1.0
    g = _steer(leader, (1.0, 1.0, 0.0), seconds, open_floor)
    assert leader.recovering
    t = round(seconds / DT - 1) * DT
    pace = min(30.0 / (60.0 - t), cfg.pace_margin * 30.0 / 60.0, cfg.cruise_limit)
    push = min(QUIET.speed_gesture_gain * pace, QUIET.gesture_limit)
    assert push > cfg.recovery_push
    assert g[0] == pytest.approx(push, rel=1e-9)
    assert abs(g[1]) < 1e-9
    # facing 30° away from it (more than recovery_aligned): turned first, recovery push
    turned = _leader(((31.0, 1.0),))
    g = _steer(turned, (1.0, 1.0, math.radians(30.0)), seconds, open_floor)
    assert turned.recovering
    assert g[0] == pytest.approx(cfg.recovery_push)
    assert g[1] < 0.0
