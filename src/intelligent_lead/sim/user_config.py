"""What the simulated user is and does, as values: behaviours, gestures, events, routes,
anthropometry and counters (thesis §4.1, chapter 5).

The walking model itself is :class:`intelligent_lead.sim.user.WalkingUser`; the LEADER's
steering is :mod:`intelligent_lead.sim.user_leader`, walking in the robot's track
:mod:`intelligent_lead.sim.user_track`. Everything here is a frozen value or an Enum.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.lead.outputs import DEFAULT_FOREARM, DEFAULT_UPPER_ARM
from intelligent_lead.messages import Handedness

__all__ = [
    "ClearanceFn",
    "Gesture",
    "GestureSegment",
    "Handedness",
    "LeaderConfig",
    "LeaderRoute",
    "ScheduledEvent",
    "SupportsClearance",
    "UserBehaviour",
    "UserConfig",
    "UserEvent",
    "UserStats",
]

FloatArray = NDArray[np.float64]
ClearanceFn = Callable[[FloatArray], FloatArray]
"""Distance (m) from each point of an (N, 2) world array to the nearest obstacle surface."""


class SupportsClearance(Protocol):
    """Anything with a vectorised ``clearance`` (``sim.world.World`` is one)."""

    def clearance(self, points: FloatArray) -> FloatArray:
        """Distance (m, negative inside) from each (N, 2) world point to an obstacle."""
        ...


class UserBehaviour(Enum):
    """What the user does with the lead."""

    FOLLOWER = "follower"
    """Guide dog (thesis §5.5): walks where the lead pulls, keeping a comfortable arm."""
    LEADER = "leader"
    """Joystick / collaboration (§5.3–5.4): own route, steers with Fig. 4.1 gestures."""
    GESTURES = "gestures"
    """Experiment 5.1: stands still and plays a scripted gesture sequence."""


class Gesture(Enum):
    """Scripted hand/body gestures of experiment 5.1 (thesis Fig. 4.1, §5.1)."""

    SPEED_UP = "speed_up"
    """Push the wrist forward (O_S > 0)."""
    SLOW_DOWN = "slow_down"
    """Pull the wrist back (O_S < 0)."""
    LEFT = "left"
    """Move the wrist to the user's left (O_T > 0)."""
    RIGHT = "right"
    """Move the wrist to the user's right (O_T < 0)."""
    BEND = "bend"
    """Bend the torso forward past the gate's 45° (θ_V ≥ 45°)."""
    LOWER_WRIST = "lower_wrist"
    """Let the arm hang: wrist below the torso joint."""


class UserEvent(Enum):
    """Disturbances that can be scheduled on any behaviour."""

    BEND_FORWARD = "bend_forward"
    LET_GO = "let_go"
    """Release the handle for the event's duration, then grasp it again."""
    STUMBLE = "stumble"
    """Brief speed dip and a wrist jerk."""
    OVER_SPEED = "over_speed"
    """Walk forward at ``UserConfig.over_speed``, above the guide-mode limit."""


@dataclass(frozen=True, slots=True)
class GestureSegment:
    """One gesture held from ``start`` for ``duration`` seconds (ramps in and out)."""

    start: float
    duration: float
    gesture: Gesture

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start) and math.isfinite(self.duration) and self.duration > 0):
            raise ConfigurationError(f"gesture segment needs finite start, duration > 0: {self}")


@dataclass(frozen=True, slots=True)
class ScheduledEvent:
    """An event active on ``[start, start + duration)``, s."""

    start: float
    duration: float
    event: UserEvent

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start) and math.isfinite(self.duration) and self.duration > 0):
            raise ConfigurationError(f"event needs finite start, duration > 0: {self}")

    def active(self, t: float) -> bool:
        """True while the event is in force at time ``t``."""
        return self.start <= t < self.start + self.duration


@dataclass(frozen=True, slots=True)
class LeaderRoute:
    """The LEADER's own route: waypoints (world, m) walked in order, once per lap.

    Attributes:
        waypoints: (x, y) points of one lap, world frame, m.
        lap_times: time allowed for each lap, s (thesis §5.3: 120 s then 80 s).
        reach_radius: a waypoint counts as reached within this distance, m.
    """

    waypoints: tuple[tuple[float, float], ...]
    lap_times: tuple[float, ...]
    reach_radius: float = 0.5

    def __post_init__(self) -> None:
        if len(self.waypoints) < 1 or len(self.lap_times) < 1:
            raise ConfigurationError("a route needs at least one waypoint and one lap time")
        pts = np.asarray(self.waypoints, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
            raise ConfigurationError(f"waypoints must be finite (x, y) pairs: {self.waypoints}")
        if not all(math.isfinite(v) and v > 0 for v in self.lap_times):
            raise ConfigurationError(f"lap times must be positive: {self.lap_times}")
        if not self.reach_radius > 0:
            raise ConfigurationError("reach_radius must be positive")


@dataclass(frozen=True, slots=True)
class LeaderConfig:
    """How a LEADER steers the robot it walks behind (thesis §5.3–5.4).

    The person knows the route, watches the robot (its centre and heading, seen after a
    visuomotor reaction delay), aims it at a point ``lookahead`` ahead along the route,
    kept ``robot_clearance`` clear of the furniture it knows, and turns and pushes the
    handle in proportion to what it sees (``UserConfig.turn_gesture_gain``,
    ``speed_gesture_gain``, ``gesture_limit``), with a slow hand tremor on top. Values are
    assumptions (the thesis reports only the lap times 120 s and 80 s, the 0.8 m distance
    and that the joystick's goal errors are large); ``docs/simulator-user.md`` states why.

    Attributes:
        reaction_delay: delay between the robot's motion and the hand's answer, s (a
            visuomotor steering delay; the gait-level ``UserConfig.reaction_delay`` is
            shorter because it is a reflex to the pull).
        lookahead: aim point ahead of the robot along the route, m.
        pass_radius: the robot counts as having passed a route point within this (at
            most the route's reach radius) or once it is past it, m.
        anchor_in_robot: where the lead's anchor sits on the robot, (forward, left) of the
            robot's centre, m: the person sees the robot, the hand feels the anchor (guide
            robot: the lead base 0.40 m behind and 0.15 m right of the centre).
        robot_clearance: centre-to-obstacle distance the leader keeps for the robot, m
            (robot radius 0.4 m plus a margin).
        max_detour: largest sideways shift of the aim point around an obstacle, m.
        detour_horizon: how far beyond the aim point the leader judges the robot's lane
            against the obstacles, m (a person sees the gap coming and lines the robot up
            before it; the robot needs about a metre to take up a sideways shift).
        cruise_limit: fastest pace the leader asks for, m/s.
        pace_margin: the most the leader hurries, as a multiple of the lap's planned pace
            (its path over its lap time): a person running late walks a little faster, it
            does not run.
        speed_anticipation: how far ahead (s) the leader judges the robot's speed from its
            acceleration, ``v + speed_anticipation · a``, when it pushes: a push changes the
            robot's acceleration, so pushing on the present speed alone overshoots through
            the delays (a person eases off as the robot speeds up).
        push_integral_time: how fast the leader learns how hard to push, s: on top of the
            proportional push, ``speed_gesture_gain · ∫ error dt / push_integral_time``
            (bounded by the gesture limit, reset when the robot is steered out of a stall),
            so the robot reaches the pace instead of settling below it, as a person pushes
            harder until the robot goes as fast as they want. (Proportional alone, the
            robot settles where the push balances the distance the user falls back,
            ``v = gain · pace / (gain + lag)``: 15 % under the lap's pace in the joystick
            experiment.) ``inf``: proportional only.
        brake_gesture_gain: the pull per unit speed excess when the robot runs ahead of
            the pace, m per m/s (firmer than ``UserConfig.speed_gesture_gain``, the push to
            speed it up: in a turn the user closes in on the lead and the distance control
            speeds the robot up, which the person has to hold back).
        escape_length: how far ahead the leader looks for a way out when it steers a
            stalled robot out of a stop, m.
        noise: 1σ of the hand's tremor on each gesture axis, m.
        noise_time: correlation time of that tremor, s.
        stall_speed: the robot counts as stopped below this speed, m/s.
        stall_time: after this long stopped while it should move the leader stops pushing
            and steers it out (turns toward the aim point, then creeps), s.
        recovery_push: the forward push while steering a stopped robot out, m.
        recovery_aligned: once the stopped robot faces within this of the way out (the
            escape heading, or the aim point where no furniture is known), rad, the
            leader pushes for the pace again: a person turns a stuck robot first and then
            walks on. (Pushing only ``recovery_push`` on, a robot that crawled below
            ``stall_speed`` because the push was too weak for the obstacle-slowed speed
            stayed "stopped", so the push stayed weak, for minutes.)
        corner_cut: how far past the coming corner the aim may lead, m (a person steering
            by eye rounds the corner; the more, the wider the robot passes the point); 0
            stops the aim at the point (collaboration: the robot drives to each point itself
            and the person only corrects it).
    """

    reaction_delay: float = 0.35
    lookahead: float = 0.9
    pass_radius: float = 0.25
    anchor_in_robot: tuple[float, float] = (-0.40, -0.15)
    robot_clearance: float = 0.62
    max_detour: float = 1.0
    detour_horizon: float = 1.5
    cruise_limit: float = 0.6
    pace_margin: float = 1.5
    speed_anticipation: float = 0.5
    push_integral_time: float = 4.0
    brake_gesture_gain: float = 0.6
    escape_length: float = 0.8
    noise: float = 0.003
    noise_time: float = 0.5
    stall_speed: float = 0.03
    stall_time: float = 1.5
    recovery_push: float = 0.03
    recovery_aligned: float = math.radians(20.0)
    corner_cut: float = 0.3

    def __post_init__(self) -> None:
        for name in (
            "lookahead",
            "pass_radius",
            "robot_clearance",
            "cruise_limit",
            "pace_margin",
            "escape_length",
            "noise_time",
            "stall_speed",
            "stall_time",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"LeaderConfig.{name} must be positive, got {value}")
        for name in (
            "reaction_delay",
            "speed_anticipation",
            "brake_gesture_gain",
            "max_detour",
            "detour_horizon",
            "noise",
            "recovery_push",
            "recovery_aligned",
            "corner_cut",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"LeaderConfig.{name} must be non-negative, got {value}")
        if not self.push_integral_time > 0:  # inf allowed: no integral
            raise ConfigurationError(
                f"LeaderConfig.push_integral_time must be positive, got {self.push_integral_time}"
            )


@dataclass(frozen=True, slots=True)
class UserConfig:
    """Anthropometry, gait and reflexes of the simulated user.

    Body-segment height ratios are Drillis & Contini's as tabulated in Winter,
    *Biomechanics and Motor Control of Human Movement* (4th ed., Fig. 4.1): shoulder
    0.818 H, hip (greater trochanter) 0.530 H, chin 0.870 H; the head joint is taken
    midway between chin and crown (0.936 H) and the OpenNI torso joint midway between
    hip and shoulders.

    Attributes:
        height: standing height H, m.
        shoulder_width: distance between the shoulder joints, m.
        upper_arm: L_UA, shoulder–elbow, m (thesis Table 4.1).
        forearm: L_LA, elbow–wrist, m.
        handedness: the hand on the handle.
        neutral_wrist_forward: comfortable grip, wrist ahead of its shoulder, m (body x).
        neutral_wrist_drop: comfortable grip, wrist below its shoulder, m. With the
            defaults D_SH = 0.397 m ≈ TRIM_SPEED (4.6) and θ_V ≈ 28° (gate open).
        step_frequency: steps per second at a walking pace, Hz.
        bob_amplitude: vertical torso bob at full pace (one cycle per step), m.
        sway_amplitude: lateral sway at full pace (one cycle per stride), m.
        max_speed: the user's speed limit, m/s (thesis guide mode: 1 m/s).
        comfortable_speed: pace the FOLLOWER keeps at most, m/s.
        over_speed: speed during an OVER_SPEED event, m/s.
        max_acceleration: planar acceleration limit, m/s².
        max_yaw_rate: body turn-rate limit, rad/s.
        position_gain: walking velocity per metre of felt pull (handle moved away from
            the wrist), 1/s; a steadily pulled user trails with a stretch of speed/gain.
        follow_distance: horizontal distance from the body centre to the lead's base that a
            FOLLOWER keeps when it feels the lead's anchor (about O_D = 0.8 m with the
            thesis robot's 1.0 m high lead base), m.
        follow_gain: how fast a FOLLOWER corrects that distance, 1/s.
        leader_follow_distance: the distance a LEADER keeps (it walks at the robot's pace,
            which it sets with its gestures), m.
        reaction_delay: delay of the pull (FOLLOWER) or the own-state error (LEADER
            gestures) the user reacts to, s.
        body_radius: the body's footprint radius for obstacle checks, m.
        bend_angle: torso pitch reached by a bend, rad (75° puts θ_V past 45°).
        bend_rate: how fast the torso bends, rad/s.
        gesture_amplitude: scripted push/pull/left/right wrist offset, m.
        speed_gesture_gain: LEADER push per unit speed error, m per m/s.
        turn_gesture_gain: LEADER sideways offset per unit heading error, m/rad.
        gesture_limit: largest LEADER gesture offset, m.
        stumble_speed_factor: speed multiplier while stumbling.
        stumble_jerk: wrist jerk amplitude of a stumble, m.
        leader: how a LEADER steers the robot (:class:`LeaderConfig`).
    """

    height: float = 1.70
    shoulder_width: float = 0.40
    upper_arm: float = DEFAULT_UPPER_ARM
    forearm: float = DEFAULT_FOREARM
    handedness: Handedness = Handedness.RIGHT
    neutral_wrist_forward: float = 0.35
    neutral_wrist_drop: float = 0.19
    step_frequency: float = 1.8
    bob_amplitude: float = 0.02
    sway_amplitude: float = 0.015
    max_speed: float = 1.0
    comfortable_speed: float = 0.8
    over_speed: float = 1.3
    max_acceleration: float = 1.0
    max_yaw_rate: float = 2.0
    position_gain: float = 4.0
    follow_distance: float = 0.69
    follow_gain: float = 1.0
    leader_follow_distance: float = 0.73
    reaction_delay: float = 0.2
    body_radius: float = 0.25
    bend_angle: float = math.radians(75.0)
    bend_rate: float = 1.5
    gesture_amplitude: float = 0.08
    speed_gesture_gain: float = 0.4
    turn_gesture_gain: float = 0.10
    gesture_limit: float = 0.10
    stumble_speed_factor: float = 0.2
    stumble_jerk: float = 0.05
    leader: LeaderConfig = field(default_factory=LeaderConfig)

    def __post_init__(self) -> None:
        values = {
            name: getattr(self, name)
            for name in (
                "height",
                "shoulder_width",
                "upper_arm",
                "forearm",
                "step_frequency",
                "max_speed",
                "comfortable_speed",
                "over_speed",
                "max_acceleration",
                "max_yaw_rate",
                "position_gain",
                "body_radius",
                "bend_rate",
                "gesture_limit",
            )
        }
        for name, value in values.items():
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"UserConfig.{name} must be positive, got {value}")
        for name in (
            "bob_amplitude",
            "sway_amplitude",
            "reaction_delay",
            "bend_angle",
            "gesture_amplitude",
            "speed_gesture_gain",
            "turn_gesture_gain",
            "stumble_speed_factor",
            "stumble_jerk",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"UserConfig.{name} must be non-negative, got {value}")
        if self.comfortable_speed > self.max_speed:
            raise ConfigurationError("comfortable_speed must not exceed max_speed")
        grip = math.hypot(self.neutral_wrist_forward, self.neutral_wrist_drop)
        if not (abs(self.upper_arm - self.forearm) < grip < self.upper_arm + self.forearm):
            raise ConfigurationError(
                f"neutral grip at {grip:.3f} m from the shoulder is outside the arm's reach "
                f"[{abs(self.upper_arm - self.forearm):.3f}, {self.upper_arm + self.forearm:.3f}]"
            )

    @property
    def shoulder_height(self) -> float:
        """Shoulder joint height when standing upright, m."""
        return 0.818 * self.height

    @property
    def hip_height(self) -> float:
        """Hip (bending pivot) height, m."""
        return 0.530 * self.height

    @property
    def head_height(self) -> float:
        """Head joint height, m."""
        return 0.936 * self.height

    @property
    def torso_height(self) -> float:
        """OpenNI torso joint height, m."""
        return 0.5 * (self.shoulder_height + self.hip_height)

    @property
    def arm_reach(self) -> tuple[float, float]:
        """Closest and farthest shoulder–wrist distance the arm allows, m."""
        margin = 1e-6
        return abs(self.upper_arm - self.forearm) + margin, self.upper_arm + self.forearm - margin


@dataclass(frozen=True, slots=True)
class UserStats:
    """Counters of what happened to the user so far.

    Attributes:
        steps: calls of :meth:`WalkingUser.step`.
        collisions: steps clipped because the body would have entered an obstacle.
        collision_episodes: separate contact episodes (onsets of clipping).
        pulled_steps: steps in which the lead pulled (or pushed) the body.
        forced_releases: grasps abandoned because the handle was out of the body's reach.
        distance_walked: path length of the body, m.
        max_speed_reached: largest planar speed, m/s.
    """

    steps: int = 0
    collisions: int = 0
    collision_episodes: int = 0
    pulled_steps: int = 0
    forced_releases: int = 0
    distance_walked: float = 0.0
    max_speed_reached: float = 0.0
