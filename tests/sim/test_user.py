"""The walking user: arm geometry, obstacles, following, reaction delay, gestures, events.

Reference values are closed forms (law of cosines, the thesis's θ_V (4.3) with the
corrected normal (4.5) computed here independently, delay arithmetic) or the
configuration's own stated limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import Joint, Pose2D
from intelligent_lead.sim.user import (
    DelayLine,
    Gesture,
    GestureSegment,
    Handedness,
    LeaderRoute,
    ScheduledEvent,
    UserBehaviour,
    UserConfig,
    UserEvent,
    WalkingUser,
    experiment_5_1_script,
    solve_elbow,
)
from intelligent_lead.sim.world import Wall, World

DT = 0.01


def _user(
    behaviour: UserBehaviour = UserBehaviour.FOLLOWER,
    config: UserConfig | None = None,
    *,
    seed: int = 0,
    x: float = 1.0,
    y: float = 1.0,
    yaw: float = 0.0,
    **kwargs: object,
) -> WalkingUser:
    return WalkingUser(
        config or UserConfig(),
        behaviour,
        Pose2D(0.0, x, y, yaw),
        np.random.default_rng(seed),
        **kwargs,  # type: ignore[arg-type]
    )


def _drag(user: WalkingUser, speed: float, duration: float, world: object = None) -> list[float]:
    """Pull the handle along +x at ``speed`` from the user's neutral grip; return speeds."""
    handle = user.wrist_world
    speeds = []
    t = user.t
    for _ in range(round(duration / DT)):
        t += DT
        handle = handle + np.array([speed * DT, 0.0, 0.0])
        user.step(t, DT, handle, world)  # type: ignore[arg-type]
        user.grasp(handle, world)  # type: ignore[arg-type]
        speeds.append(user.speed)
    return speeds


def _arm_lengths(user: WalkingUser) -> list[float]:
    j = user.skeleton_world()
    return [
        float(np.linalg.norm(j[Joint.RIGHT_SHOULDER] - j[Joint.RIGHT_ELBOW])),
        float(np.linalg.norm(j[Joint.RIGHT_ELBOW] - j[Joint.RIGHT_WRIST])),
        float(np.linalg.norm(j[Joint.LEFT_SHOULDER] - j[Joint.LEFT_ELBOW])),
        float(np.linalg.norm(j[Joint.LEFT_ELBOW] - j[Joint.LEFT_WRIST])),
    ]


def _theta_v(joints: dict[Joint, np.ndarray], wrist: np.ndarray) -> float:
    """θ_V of thesis (4.3) with the corrected normal (4.5) n = (SL − T) × (SR − T)."""
    sl, sr, torso = joints[Joint.LEFT_SHOULDER], joints[Joint.RIGHT_SHOULDER], joints[Joint.TORSO]
    n = np.cross(sl - torso, sr - torso)
    arm = wrist - sr
    return math.acos(float(n @ arm) / float(np.linalg.norm(n) * np.linalg.norm(arm)))


def _body_offset(user: WalkingUser) -> np.ndarray:
    """Wrist minus right shoulder in the body frame (x forward, y left, z up)."""
    j = user.skeleton_world()
    d = j[Joint.RIGHT_WRIST] - j[Joint.RIGHT_SHOULDER]
    c, s = math.cos(user.pose.yaw), math.sin(user.pose.yaw)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


# ---------------------------------------------------------------- geometry
@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(0.08, 0.99),
)
def test_solve_elbow_has_exact_segment_lengths(
    shoulder: list[float], direction: list[float], fraction: float
) -> None:
    l_ua, l_la = 0.30, 0.27
    d = np.asarray(direction)
    if np.linalg.norm(d) < 1e-3:
        d = np.array([1.0, 0.0, 0.0])
    s = np.asarray(shoulder)
    reach = abs(l_ua - l_la) + fraction * (l_ua + l_la - abs(l_ua - l_la))
    w = s + reach * d / np.linalg.norm(d)
    e = solve_elbow(s, w, l_ua, l_la, np.array([0.0, 0.0, -1.0]))
    assert np.linalg.norm(e - s) == pytest.approx(l_ua, abs=1e-9)
    assert np.linalg.norm(e - w) == pytest.approx(l_la, abs=1e-9)


def test_solve_elbow_points_toward_preference_and_refuses_out_of_range() -> None:
    s, w = np.zeros(3), np.array([0.4, 0.0, 0.0])
    e = solve_elbow(s, w, 0.3, 0.27, np.array([0.0, 0.0, -1.0]))
    assert e[2] < 0.0
    with pytest.raises(InvalidInputError, match="outside the arm's range"):
        solve_elbow(s, np.array([0.6, 0.0, 0.0]), 0.3, 0.27, np.array([0.0, 0.0, -1.0]))


def test_neutral_grip_matches_trim_speed_and_opens_gate() -> None:
    user = _user()
    j = user.skeleton_world()
    d_sh = float(np.linalg.norm(user.wrist_world - j[Joint.RIGHT_SHOULDER]))
    # TRIM_SPEED = √(L_UA² + L_LA²) (4.6) = 0.4036 m; the neutral grip is 0.397 m
    assert d_sh == pytest.approx(math.hypot(0.30, 0.27), abs=0.01)
    assert math.degrees(_theta_v(j, user.wrist_world)) < 45.0
    assert user.wrist_world[2] > j[Joint.TORSO][2]


def test_anthropometry_heights() -> None:
    cfg = UserConfig(height=1.80)
    user = _user(config=cfg)
    j = user.skeleton_world()
    # Drillis & Contini ratios (Winter, Fig. 4.1): shoulder 0.818 H
    assert j[Joint.RIGHT_SHOULDER][2] == pytest.approx(0.818 * 1.80)
    assert j[Joint.HEAD][2] > j[Joint.RIGHT_SHOULDER][2] > j[Joint.TORSO][2]
    width = np.linalg.norm(j[Joint.LEFT_SHOULDER] - j[Joint.RIGHT_SHOULDER])
    assert width == pytest.approx(cfg.shoulder_width)


def test_arm_lengths_constant_through_walk_gestures_and_events() -> None:
    script = experiment_5_1_script(start=0.5, hold=1.0)
    events = (
        ScheduledEvent(2.0, 0.5, UserEvent.STUMBLE),
        ScheduledEvent(4.0, 1.0, UserEvent.LET_GO),
    )
    for behaviour in (UserBehaviour.FOLLOWER, UserBehaviour.GESTURES):
        user = _user(behaviour, script=script, events=events)
        handle = user.wrist_world
        t = 0.0
        for k in range(1300):
            t += DT
            handle = handle + np.array([0.004 * math.cos(0.01 * k), 0.002, 0.0])
            user.step(t, DT, handle)
            if user.holding:
                user.grasp(user.desired_wrist_world if k % 2 else handle)  # type: ignore[arg-type]
            lengths = _arm_lengths(user)
            np.testing.assert_allclose(lengths, [0.30, 0.27, 0.30, 0.27], atol=1e-9)


def test_left_handed_user_holds_with_the_left_wrist() -> None:
    user = _user(config=UserConfig(handedness=Handedness.LEFT))
    j = user.skeleton_world()
    np.testing.assert_allclose(j[Joint.LEFT_WRIST], user.wrist_world)
    assert np.linalg.norm(j[Joint.LEFT_WRIST] - j[Joint.LEFT_SHOULDER]) < 0.45


# ---------------------------------------------------------------- obstacles
def test_wall_clips_the_body_and_counts_collisions() -> None:
    user = _user(x=1.0)
    # wall along x = 2.0 (a callable clearance: distance to the plane x = 2)
    speeds = _drag(user, 0.5, 6.0, world=lambda p: 2.0 - p[:, 0])
    assert user.pose.x <= 2.0 - user.config.body_radius + 1e-12
    assert user.stats.collisions > 0
    assert user.stats.collision_episodes >= 1
    assert speeds[-1] == pytest.approx(0.0, abs=1e-9)


def test_world_wall_blocks_and_the_lead_is_let_go() -> None:
    world = World(walls=(Wall(2.0, -5.0, 2.0, 5.0),))
    user = _user(x=1.0)
    _drag(user, 0.5, 6.0, world=world)
    assert float(world.clearance(np.array([[user.pose.x, user.pose.y]]))[0]) >= 0.25 - 1e-9
    assert user.stats.collisions > 0
    # the handle went on through the wall; the arm could not follow it
    assert user.stats.forced_releases >= 1


def test_slides_along_a_wall_it_meets_at_an_angle() -> None:
    user = _user(x=1.2, y=1.0, yaw=math.pi / 2)  # walking along +y, wall on the right
    handle = user.wrist_world
    t = 0.0
    for _ in range(300):
        t += DT
        handle = handle + np.array([0.1 * DT, 0.4 * DT, 0.0])
        user.step(t, DT, handle, lambda p: 1.6 - p[:, 0])
        user.grasp(handle, lambda p: 1.6 - p[:, 0])
    assert user.pose.x <= 1.35 + 1e-12
    assert user.stats.collisions > 0
    assert user.pose.y > 1.6  # kept going along the wall
    assert user.holding


def test_the_body_keeps_out_of_what_body_world_adds_only() -> None:
    # A disc of radius 0.4 m (the robot) centred at x = 2.3 stands in the walk along +x;
    # only ``body_world`` holds it. The body (radius 0.25 m) stops at x ≤ 2.3 − 0.65.
    y0 = _user(x=1.0).pose.y

    def disc(p: np.ndarray) -> np.ndarray:
        return np.asarray(np.hypot(p[:, 0] - 2.3, p[:, 1] - y0) - 0.4)

    user = _user(x=1.0)
    handle = user.wrist_world
    t = user.t
    for _ in range(round(6.0 / DT)):
        t += DT
        handle = handle + np.array([0.5 * DT, 0.0, 0.0])
        user.step(t, DT, handle, None, body_world=disc)
        user.grasp(handle, disc)
    assert user.pose.x <= 2.3 - 0.65 + 1e-12
    assert user.stats.collisions > 0
    # without it the same pull walks on through x = 2.3
    free = _user(x=1.0)
    _drag(free, 0.5, 6.0)
    assert free.pose.x > 2.3


# ---------------------------------------------------------------- following
def test_follower_keeps_pace_with_a_steady_pull() -> None:
    user = _user()
    speeds = _drag(user, 0.5, 12.0)
    assert np.mean(speeds[-300:]) == pytest.approx(0.5, abs=0.01)
    # steady stretch of the pull = speed / gain
    assert user.stats.max_speed_reached <= user.config.comfortable_speed + 1e-9


def test_follower_stays_below_its_comfortable_pace_when_pulled_too_fast() -> None:
    user = _user()
    _drag(user, 1.5, 4.0)
    assert user.stats.max_speed_reached <= user.config.comfortable_speed + 1e-9
    assert user.config.comfortable_speed <= user.config.max_speed
    assert user.stats.pulled_steps > 0 or user.stats.forced_releases > 0


def test_reaction_delay() -> None:
    cfg = UserConfig(reaction_delay=0.3)
    user = _user(config=cfg)
    handle = user.wrist_world
    t, first_move = 0.0, None
    for _ in range(100):
        t = round(t + DT, 10)
        pulled = handle + np.array([0.1, 0.0, 0.0]) if t >= 0.2 else handle
        user.step(t, DT, pulled)
        if first_move is None and user.speed > 0:
            first_move = t
    assert first_move is not None
    # the pull appears at 0.2 s and is acted on one delay later
    assert first_move == pytest.approx(0.5, abs=DT + 1e-9)


def test_follower_is_deterministic_for_a_seed() -> None:
    events = (ScheduledEvent(1.0, 0.4, UserEvent.STUMBLE),)
    a = _user(seed=7, events=events)
    b = _user(seed=7, events=events)
    _drag(a, 0.5, 2.0)
    _drag(b, 0.5, 2.0)
    ja, jb = a.skeleton_world(), b.skeleton_world()
    for joint in Joint:
        np.testing.assert_array_equal(ja[joint], jb[joint])


def test_gait_bobs_only_while_walking() -> None:
    user = _user()
    heights = []
    for _ in range(100):
        user.step(user.t + DT, DT, user.wrist_world)
        heights.append(user.skeleton_world()[Joint.HEAD][2])
    assert np.ptp(heights) == pytest.approx(0.0, abs=1e-12)
    handle = user.wrist_world
    t = user.t
    heights = []
    for _ in range(800):
        t += DT
        handle = handle + np.array([0.8 * DT, 0.0, 0.0])
        user.step(t, DT, handle)
        user.grasp(handle)
        heights.append(user.skeleton_world()[Joint.HEAD][2])
    bob = user.config.bob_amplitude
    assert 1.5 * bob < np.ptp(heights[-300:]) <= 2.0 * bob + 1e-9


# ---------------------------------------------------------------- leader
def test_leader_needs_a_route() -> None:
    with pytest.raises(ConfigurationError, match="route"):
        _user(UserBehaviour.LEADER)


# ---------------------------------------------------------------- scripted gestures
def test_experiment_5_1_script_signs_and_gate_crossings() -> None:
    script = experiment_5_1_script(start=1.0, hold=2.0)
    user = _user(UserBehaviour.GESTURES, script=script)
    neutral = _body_offset(user)
    start = user.pose
    mid = {seg.gesture: seg.start + 0.5 * seg.duration for seg in script}
    # the bend takes bend_angle / bend_rate to develop: sample it at the segment's end
    bend_end = next(s for s in script if s.gesture is Gesture.BEND)
    seen: dict[Gesture, tuple[np.ndarray, float, float, float]] = {}
    t = 0.0
    for _ in range(round(25.0 / DT)):
        t = round(t + DT, 10)
        user.step(t, DT, user.wrist_world)
        j = user.skeleton_world()
        sample = (
            _body_offset(user) - neutral,
            _theta_v(j, user.wrist_world),
            float(user.wrist_world[2]),
            float(j[Joint.TORSO][2]),
        )
        for g, tm in mid.items():
            if g is not Gesture.BEND and abs(t - tm) < DT / 2:
                seen[g] = sample
        if abs(t - (bend_end.start + bend_end.duration - 0.35)) < DT / 2:
            seen[Gesture.BEND] = sample
    amp = user.config.gesture_amplitude
    assert seen[Gesture.SPEED_UP][0][0] == pytest.approx(amp, abs=1e-9)
    assert seen[Gesture.SLOW_DOWN][0][0] == pytest.approx(-amp, abs=1e-9)
    assert seen[Gesture.LEFT][0][1] == pytest.approx(amp, abs=1e-9)
    assert seen[Gesture.RIGHT][0][1] == pytest.approx(-amp, abs=1e-9)
    assert math.degrees(seen[Gesture.BEND][1]) > 45.0
    lowered = seen[Gesture.LOWER_WRIST]
    assert lowered[2] < lowered[3]  # wrist below the torso joint
    # back to neutral at the end, and the robot-still experiment never walks
    assert math.degrees(_theta_v(user.skeleton_world(), user.wrist_world)) < 45.0
    assert user.bend == pytest.approx(0.0)
    assert (user.pose.x, user.pose.y) == (start.x, start.y)


# ---------------------------------------------------------------- events
def test_let_go_and_grasp_again() -> None:
    events = (ScheduledEvent(0.5, 0.5, UserEvent.LET_GO),)
    user = _user(events=events)
    states = []
    t = 0.0
    for _ in range(150):
        t = round(t + DT, 10)
        user.step(t, DT, user.wrist_world)
        states.append((t, user.holding, user.desired_wrist_world is None))
    assert all(h for tm, h, _ in states if tm < 0.5)
    assert all(not h and none for tm, h, none in states if 0.5 <= tm < 1.0)
    assert all(h for tm, h, _ in states if tm >= 1.0)


def test_stumble_dips_speed_and_jerks_the_wrist() -> None:
    events = (ScheduledEvent(10.0, 0.4, UserEvent.STUMBLE),)
    user = _user(events=events)
    before = _drag(user, 0.5, 10.0)
    during = _drag(user, 0.5, 0.4)
    assert min(during) < 0.5 * np.mean(before[-100:])
    assert np.linalg.norm(user.gesture_offset) > 0.5 * user.config.stumble_jerk


def test_over_speed_exceeds_the_limit() -> None:
    events = (ScheduledEvent(0.0, 3.0, UserEvent.OVER_SPEED),)
    user = _user(events=events)
    _drag(user, 1.3, 3.0)
    assert user.stats.max_speed_reached > user.config.max_speed
    assert user.stats.max_speed_reached <= user.config.over_speed + 1e-9


def test_bend_forward_event_tilts_the_torso() -> None:
    events = (ScheduledEvent(0.0, 2.0, UserEvent.BEND_FORWARD),)
    user = _user(events=events)
    for _ in range(100):
        user.step(user.t + DT, DT, user.wrist_world)
    assert user.bend == pytest.approx(user.config.bend_angle)
    j = user.skeleton_world()
    assert j[Joint.HEAD][0] > user.pose.x + 0.3  # head ahead of the feet


# ---------------------------------------------------------------- input checking
def test_bad_inputs() -> None:
    user = _user()
    with pytest.raises(InvalidInputError, match="dt"):
        user.step(1.0, 0.0, None)
    with pytest.raises(InvalidInputError, match="handle_world"):
        user.step(1.0, DT, np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ConfigurationError, match="reach"):
        UserConfig(neutral_wrist_forward=0.7)
    with pytest.raises(ConfigurationError, match="height"):
        UserConfig(height=-1.0)
    with pytest.raises(ConfigurationError):
        GestureSegment(0.0, 0.0, Gesture.LEFT)
    with pytest.raises(ConfigurationError):
        LeaderRoute(waypoints=(), lap_times=(1.0,))


def test_delay_line() -> None:
    line = DelayLine(0.2)
    assert line.read(0.0) is None
    for k in range(10):
        line.push(0.1 * k, np.array([float(k)]))
    # at t = 0.9 the newest value at or before 0.7 s is the one pushed at 0.7
    assert line.read(0.9)[0] == pytest.approx(7.0)  # type: ignore[index]
    with pytest.raises(TimestampError):
        line.push(0.5, np.array([0.0]))


def test_a_standing_leader_turns_to_face_the_anchor_a_follower_keeps_its_heading() -> None:
    # the anchor stands 0.8 m to the user's left (north of a user facing east): a LEADER
    # turns its body toward the robot it steers (the handle in front of the chest), a
    # FOLLOWER standing still keeps its heading (both stand: no pull, anchor still)
    route = LeaderRoute(((5.0, 5.0),), (60.0,))
    anchor = np.array([1.0, 1.8, 1.0])
    forward = np.array([0.0, 1.0, 0.0])
    leader = _user(UserBehaviour.LEADER, route=route)
    follower = _user(UserBehaviour.FOLLOWER)
    for k in range(1, 151):
        t = k * 0.02
        leader.step(t, 0.02, None, None, anchor, forward)
        follower.step(t, 0.02, None, None, anchor, forward)
    assert leader.pose.yaw == pytest.approx(math.pi / 2, abs=math.radians(1.0))
    assert follower.pose.yaw == pytest.approx(0.0, abs=1e-12)
