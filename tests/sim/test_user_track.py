"""Walking in the robot's track: a LEADER keeps its distance from a robot that stops or turns.

References: plane geometry (the distance to the anchor, the direction away from it, the
point straight behind the robot).
"""

from __future__ import annotations

import math

import numpy as np

from intelligent_lead.sim.user_track import TrackFollower

DISTANCE = 0.73
GAIN = 1.0


def _drive_north(follower: TrackFollower, to_y: float) -> float:
    """Feed a robot's anchor moving north along x = 0 from y = 0 to ``to_y``; the last t."""
    t = 0.0
    for y in np.arange(0.0, to_y + 1e-9, 0.01):
        t += 0.1
        follower.velocity(t, np.array([0.0, y, 1.0, 0.0, 1.0, 0.0]), np.array([0.0, y - 0.73]))
    return t


def test_a_leader_steps_back_when_the_anchor_comes_closer_than_its_distance() -> None:
    follower = TrackFollower(DISTANCE, GAIN, breadcrumbs=True)
    t = _drive_north(follower, 2.0)
    # the robot stands; its anchor has swung toward the user, 0.45 m from them (a robot
    # turning on the spot); the user must move away from it, not along the old track
    anchor = np.array([0.3, 1.6, 1.0, 1.0, 0.0, 0.0])
    user = np.array([0.0, 1.27])
    v = follower.velocity(t + 0.1, anchor, user)
    v = follower.velocity(t + 0.2, anchor, user)  # anchor still: no feed-forward left
    away = (user - anchor[:2]) / np.linalg.norm(user - anchor[:2])
    gap = float(np.linalg.norm(user - anchor[:2]))
    assert gap < DISTANCE
    assert float(np.dot(v, away)) > 0.0  # away from the anchor
    assert float(np.dot(v, np.array([-1.0, 0.0]))) > 0.0  # and toward behind the robot


def test_a_leader_walks_round_behind_a_robot_that_turns_on_the_spot() -> None:
    """The robot, facing north, turns on the spot to face east (its anchor 0.45 m behind
    its centre swings from south to west of it); the user, walking as the track says,
    ends up ``DISTANCE`` straight behind the anchor, not beside the robot, and keeps clear
    of the anchor on the way."""
    follower = TrackFollower(DISTANCE, GAIN, breadcrumbs=True)
    t = _drive_north(follower, 2.0)
    centre = np.array([0.0, 2.45])
    user = np.array([0.0, 2.0 - DISTANCE])
    dt = 0.02
    closest = np.inf
    for k in range(1, 2001):  # 40 s: the quarter turn in 6 s, then standing
        t += dt
        heading = math.pi / 2 - min(k * dt / 6.0, 1.0) * math.pi / 2
        forward = np.array([math.cos(heading), math.sin(heading)])
        anchor = centre - 0.45 * forward
        felt = np.array([anchor[0], anchor[1], 1.0, forward[0], forward[1], 0.0])
        user = user + dt * follower.velocity(t, felt, user)
        closest = min(closest, float(np.linalg.norm(user - anchor)))
    behind = np.array([-0.45 - DISTANCE, 2.45])
    np.testing.assert_allclose(user, behind, atol=0.02)
    assert closest > 0.5


def test_a_leader_far_enough_away_still_walks_in_the_track() -> None:
    follower = TrackFollower(DISTANCE, GAIN, breadcrumbs=True)
    t = _drive_north(follower, 2.0)
    anchor = np.array([0.0, 2.0, 1.0, 0.0, 1.0, 0.0])
    user = np.array([0.2, 1.0])  # 1.02 m away, off the track by 0.2 m
    follower.velocity(t + 0.1, anchor, user)
    v = follower.velocity(t + 0.2, anchor, user)
    # toward the crumb 0.73 m behind the anchor on its own path: (0, 1.27)
    np.testing.assert_allclose(v, GAIN * (np.array([0.0, 2.0 - DISTANCE]) - user), atol=0.02)
