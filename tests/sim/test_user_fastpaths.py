"""The user's per-step float geometry against the same formulas written with numpy arrays.

References: ``Rz(yaw) · local + position`` with :func:`planar_rotation` and ``@``; the arm
clip ``s + r/|r| · clip(|r|)`` with ``np.linalg.norm``; the move's four candidates
(full, x slide, y slide, stay) all asked of the clearance at once, as a reference for the
move that asks for the slides only when the full move is blocked.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.messages import Pose2D
from intelligent_lead.sim.user import UserBehaviour, UserConfig, WalkingUser
from intelligent_lead.sim.user_body import planar_rotation

F = NDArray[np.float64]


def _user(seed: int = 0) -> WalkingUser:
    rng = np.random.default_rng(seed)
    return WalkingUser(
        UserConfig(),
        UserBehaviour.FOLLOWER,
        Pose2D(0.0, float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)), float(rng.normal())),
        rng,
    )


def _scramble(user: WalkingUser, rng: np.random.Generator) -> None:
    """Put the user in a random walking state (heading, bend, gait phase, velocity)."""
    user._set_yaw(float(rng.uniform(-math.pi, math.pi)))
    user._bend = float(rng.uniform(0.0, 0.5))
    user._phase = float(rng.uniform(0.0, 2.0 * math.pi))
    user._velocity = rng.normal(scale=0.6, size=2)
    user._speed = float(np.linalg.norm(user._velocity))
    user._position = rng.uniform(-3, 3, size=2)
    user._update_gait()


def _body_point_ref(user: WalkingUser, forward: float, left: float, height: float, gait: bool) -> F:
    cfg = user.config
    scale = min(float(np.linalg.norm(user.velocity)) / cfg.comfortable_speed, 1.0)
    phase = user._phase
    bob = cfg.bob_amplitude * scale * math.sin(2.0 * phase) if gait else 0.0
    sway = cfg.sway_amplitude * scale * math.sin(phase) if gait else 0.0
    up = height - cfg.hip_height
    cb, sb = math.cos(user.bend), math.sin(user.bend)
    local = np.array(
        [forward * cb + up * sb, left + sway, cfg.hip_height + bob + up * cb - forward * sb]
    )
    out: F = planar_rotation(user.pose.yaw) @ local
    out[:2] += user._position
    return out


def test_upper_body_points_match_the_rotation_formula() -> None:
    rng = np.random.default_rng(51)
    user = _user()
    for _ in range(300):
        _scramble(user, rng)
        f, lt, h = rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0.8, 1.7)
        for gait in (True, False):
            got = user._upper_body_point(f, lt, h, gait)
            np.testing.assert_allclose(got, _body_point_ref(user, f, lt, h, gait), atol=1e-15)


def test_the_grip_matches_the_clipped_arm_formula() -> None:
    rng = np.random.default_rng(52)
    user = _user()
    cfg = user.config
    lo, hi = cfg.arm_reach
    margin = cfg.bob_amplitude + cfg.sway_amplitude
    for _ in range(300):
        _scramble(user, rng)
        offset = rng.normal(scale=0.3, size=3)  # some beyond the arm's reach, clipped
        side = -1.0 if cfg.handedness.value == "right" else 1.0
        shoulder = _body_point_ref(
            user, 0.0, side * 0.5 * cfg.shoulder_width, cfg.shoulder_height, False
        )
        local = np.array([cfg.neutral_wrist_forward, 0.0, -cfg.neutral_wrist_drop]) + offset
        r = planar_rotation(user.pose.yaw) @ local
        d = float(np.linalg.norm(r))
        want = shoulder + r / d * min(max(d, lo + margin), hi - margin)
        np.testing.assert_allclose(user._wrist_from_offset(offset), want, atol=1e-15)


def test_speed_and_gait_follow_the_walk() -> None:
    user = _user(3)
    handle = user.wrist_world
    t = 0.0
    for _ in range(200):
        t += 0.004
        handle = handle + np.array([0.0016, 0.0004, 0.0])
        user.step(t, 0.004, handle)
        user.grasp(handle)
        assert math.isclose(user.speed, float(np.linalg.norm(user.velocity)), rel_tol=1e-15)
        cfg = user.config
        scale = min(user.speed / cfg.comfortable_speed, 1.0)
        bob, sway = user._gait_offsets()
        assert bob == cfg.bob_amplitude * scale * math.sin(2.0 * user._phase)
        assert sway == cfg.sway_amplitude * scale * math.sin(user._phase)
    assert user.speed > 0.1


def test_a_move_equals_the_four_candidate_rule() -> None:
    rng = np.random.default_rng(53)

    def clearance(points: F) -> F:  # the corner of two walls, x = 1 and y = 1
        out: F = np.minimum(1.0 - points[:, 0], 1.0 - points[:, 1])
        return out

    for _ in range(500):
        user = _user()
        user._position = rng.uniform(0.4, 0.8, size=2)
        move = rng.normal(scale=0.05, size=2)
        start = user._position.copy()
        # the reference: every candidate asked at once, the first free slide taken
        candidates = np.array([move, [move[0], 0.0], [0.0, move[1]], [0.0, 0.0]])
        free = clearance(start + candidates) >= user.config.body_radius
        want = move if free[0] else next((candidates[i] for i in (1, 2) if free[i]), np.zeros(2))
        got = user._move(move, clearance)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(user._position, start + want)
        assert user.stats.collisions == (0 if free[0] else 1)
