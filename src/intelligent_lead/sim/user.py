"""A walking user holding the lead: anthropometry, gait, behaviours and events.

The user is a kinematic model (no dynamics) of the person of thesis §4.1 and chapter 5:
a body that walks on the floor (planar position, velocity and yaw, speed and acceleration
limited), an upper body that bobs and sways with the gait and can bend forward about the
hip, and two arms of fixed segment lengths L_UA, L_LA (thesis §4.1, Table 4.1). One hand
(the thesis's user is right-handed) holds the handle: **the wrist is the handle**.

Coupling with the lead (see :mod:`intelligent_lead.sim.handle` and ``docs/simulator-user.md``):

1. :meth:`WalkingUser.step` moves the body from what the user perceives (the handle
   position through a reaction-delay line) and decides a *desired* wrist position
   :attr:`WalkingUser.desired_wrist_world` (neutral grip plus the behaviour's gesture).
2. The passive lead follows the hand: :class:`~intelligent_lead.sim.handle.LeadArmState`
   solves the lead's IK from its (shaking) base to the desired wrist. If the wrist is out
   of the lead's reach the handle stays on the reachable boundary.
3. :meth:`WalkingUser.grasp` puts the wrist on the actual handle and re-solves the elbow;
   if the handle is beyond the arm's reach the body is pulled after it (the guide-dog
   coupling: the lead pulls the user).

Gestures follow thesis Fig. 4.1 and the README's sign conventions: pushing the wrist
forward asks the robot to go faster, moving it to the user's left asks for a left turn.

All positions are in the ``world`` frame (z up), metres; yaw is counter-clockwise from
world x, radians.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.lead.gestures import experiment_5_1_schedule
from intelligent_lead.lead.outputs import DEFAULT_FOREARM, DEFAULT_UPPER_ARM
from intelligent_lead.messages import Handedness, Joint, Pose2D, check_time, check_vector

__all__ = [
    "ClearanceFn",
    "DelayLine",
    "Gesture",
    "GestureSegment",
    "Handedness",
    "LeaderRoute",
    "ScheduledEvent",
    "SupportsClearance",
    "UserBehaviour",
    "UserConfig",
    "UserEvent",
    "UserStats",
    "WalkingUser",
    "experiment_5_1_script",
    "solve_elbow",
]

FloatArray = NDArray[np.float64]
ClearanceFn = Callable[[FloatArray], FloatArray]
"""Distance (m) from each point of an (N, 2) world array to the nearest obstacle surface."""

_UP = np.array([0.0, 0.0, 1.0])
_YAW_GAIN = 2.0
"""Rate (1/s) at which the body turns toward its walking direction (first-order)."""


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
    speed_gesture_gain: float = 0.6
    turn_gesture_gain: float = 0.10
    gesture_limit: float = 0.10
    stumble_speed_factor: float = 0.2
    stumble_jerk: float = 0.05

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


class DelayLine:
    """A pure transport delay on a time-stamped vector signal (the user's reaction time).

    :meth:`read` returns the newest value pushed at or before ``t − delay``; before any
    value is that old it returns the oldest one (the user has not reacted yet).
    """

    def __init__(self, delay: float) -> None:
        """Create the line.

        Args:
            delay: transport delay, s, ≥ 0.
        """
        if not (math.isfinite(delay) and delay >= 0):
            raise ConfigurationError(f"delay must be non-negative, got {delay}")
        self._delay = delay
        self._buffer: deque[tuple[float, FloatArray]] = deque()

    def push(self, t: float, value: FloatArray) -> None:
        """Append ``value`` observed at ``t`` (s); times must not go backwards."""
        if self._buffer and t < self._buffer[-1][0]:
            raise TimestampError(f"delay line time went backwards: {t} < {self._buffer[-1][0]}")
        self._buffer.append((t, np.array(value, dtype=np.float64)))

    def read(self, t: float) -> FloatArray | None:
        """The value seen ``delay`` seconds before ``t``; None if nothing was pushed."""
        if not self._buffer:
            return None
        cutoff = t - self._delay
        while len(self._buffer) > 1 and self._buffer[1][0] <= cutoff + 1e-12:
            self._buffer.popleft()
        return self._buffer[0][1].copy()

    def clear(self) -> None:
        """Forget everything (e.g. when the signal disappears)."""
        self._buffer.clear()


def solve_elbow(
    shoulder: FloatArray,
    wrist: FloatArray,
    upper_arm: float,
    forearm: float,
    preferred: FloatArray,
) -> FloatArray:
    """Elbow position of a two-segment arm with both ends given (world frame, m).

    The elbow lies on the circle of points at ``upper_arm`` from the shoulder and
    ``forearm`` from the wrist; the point chosen is the one toward ``preferred`` (e.g.
    down and outward). Law of cosines on the shoulder–elbow–wrist triangle of thesis
    (4.2): along the shoulder→wrist axis at ``a = (L_UA² − L_LA² + d²) / (2 d)``, off it
    by ``√(L_UA² − a²)``.

    Args:
        shoulder: shoulder joint, (3,), m.
        wrist: wrist joint, (3,), m.
        upper_arm: L_UA, m.
        forearm: L_LA, m.
        preferred: direction (3,) the elbow should point toward.

    Returns:
        The elbow, (3,), m.

    Raises:
        InvalidInputError: the distance is outside ``[|L_UA − L_LA|, L_UA + L_LA]``.
    """
    r = wrist - shoulder
    d = float(np.linalg.norm(r))
    if not (abs(upper_arm - forearm) - 1e-12 <= d <= upper_arm + forearm + 1e-12) or d == 0.0:
        raise InvalidInputError(
            f"shoulder–wrist distance {d:.4f} m outside the arm's range "
            f"[{abs(upper_arm - forearm):.4f}, {upper_arm + forearm:.4f}]"
        )
    axis = r / d
    a = (upper_arm**2 - forearm**2 + d**2) / (2.0 * d)  # (4.2)'s triangle
    h = math.sqrt(max(upper_arm**2 - a**2, 0.0))
    perp = preferred - float(np.dot(preferred, axis)) * axis
    if float(np.linalg.norm(perp)) < 1e-9:
        # preferred along the arm: any perpendicular will do; pick one deterministically
        trial = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        perp = trial - float(np.dot(trial, axis)) * axis
    perp = perp / float(np.linalg.norm(perp))
    result: FloatArray = shoulder + a * axis + h * perp
    return result


def experiment_5_1_script(start: float = 2.0, hold: float = 3.0) -> tuple[GestureSegment, ...]:
    """The gesture sequence of thesis experiment 5.1 (robot still), on the one schedule
    :func:`~intelligent_lead.lead.gestures.experiment_5_1_schedule`.

    Speed-up, slow-down, left, right, then a forward bend past 45° and a lowered wrist,
    each held ``hold`` seconds with a ``hold``-long rest between.

    Args:
        start: time of the first gesture, s.
        hold: duration of each gesture and of each rest, s.
    """
    return tuple(
        GestureSegment(p.start, p.end - p.start, Gesture(p.name))
        for p in experiment_5_1_schedule(start, hold)
    )


def _clearance_of(world: SupportsClearance | ClearanceFn | None) -> ClearanceFn | None:
    if world is None:
        return None
    method = getattr(world, "clearance", None)
    if callable(method):
        return method  # type: ignore[no-any-return]
    if callable(world):
        return world
    raise InvalidInputError(f"world must have .clearance or be callable, got {type(world)}")


def _planar_rotation(yaw: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


@dataclass(slots=True)
class _Counters:
    steps: int = 0
    collisions: int = 0
    collision_episodes: int = 0
    pulled_steps: int = 0
    forced_releases: int = 0
    distance_walked: float = 0.0
    max_speed_reached: float = 0.0
    in_contact: bool = False


class WalkingUser:
    """A walking, lead-holding user (see the module docstring for the coupling).

    Call order per simulation tick: :meth:`step`, then the lead solves its IK to
    :attr:`desired_wrist_world`, then :meth:`grasp` with the actual handle position
    (:func:`intelligent_lead.sim.handle.couple_user_and_lead` does all three).
    """

    def __init__(
        self,
        config: UserConfig,
        behaviour: UserBehaviour,
        start: Pose2D,
        rng: np.random.Generator,
        *,
        route: LeaderRoute | None = None,
        script: Sequence[GestureSegment] | None = None,
        events: Sequence[ScheduledEvent] = (),
    ) -> None:
        """Place the user.

        Args:
            config: anthropometry and gait.
            behaviour: FOLLOWER, LEADER or GESTURES.
            start: initial floor position and heading, world frame.
            rng: random source (stumble jerk directions).
            route: the LEADER's route (required for LEADER).
            script: the GESTURES sequence (default :func:`experiment_5_1_script`).
            events: scheduled disturbances.

        Raises:
            ConfigurationError: LEADER without a route.
        """
        if behaviour is UserBehaviour.LEADER and route is None:
            raise ConfigurationError("a LEADER user needs a route")
        self._config = config
        self._behaviour = behaviour
        self._rng = rng
        self._route = route
        self._script = tuple(script) if script is not None else experiment_5_1_script()
        self._events = tuple(events)
        self._t = check_time(start.t)
        self._position = np.array([start.x, start.y], dtype=np.float64)
        if not np.all(np.isfinite(self._position)) or not math.isfinite(start.yaw):
            raise InvalidInputError(f"start pose must be finite: {start}")
        self._velocity = np.zeros(2)
        self._yaw = float(start.yaw)
        self._bend = 0.0
        self._phase = 0.0
        self._holding = True
        self._pull_delay = DelayLine(config.reaction_delay)
        self._anchor_delay = DelayLine(config.reaction_delay)
        self._anchor_prev: tuple[float, FloatArray] | None = None
        self._crumbs: list[FloatArray] = []
        self._gesture_delay = DelayLine(config.reaction_delay)
        self._gesture = np.zeros(3)
        self._jerk = np.zeros(3)
        self._jerk_target = np.zeros(3)
        self._stumbling = False
        self._waypoint = 0
        self._lap = 0
        self._lap_start: float | None = None
        self._counters = _Counters()
        self._desired_wrist = self._neutral_wrist()
        self._wrist = self._desired_wrist.copy()

    # ------------------------------------------------------------------ properties
    @property
    def config(self) -> UserConfig:
        """The user's configuration."""
        return self._config

    @property
    def behaviour(self) -> UserBehaviour:
        """What the user does."""
        return self._behaviour

    @property
    def t(self) -> float:
        """Time of the last step, s."""
        return self._t

    @property
    def pose(self) -> Pose2D:
        """Floor position (between the feet) and heading, world frame."""
        return Pose2D(self._t, float(self._position[0]), float(self._position[1]), self._yaw)

    @property
    def velocity(self) -> FloatArray:
        """Planar body velocity, world frame, m/s, (2,)."""
        return self._velocity.copy()

    @property
    def speed(self) -> float:
        """Planar walking speed, m/s."""
        return float(np.linalg.norm(self._velocity))

    @property
    def holding(self) -> bool:
        """True while the hand is on the handle."""
        return self._holding

    @property
    def bend(self) -> float:
        """Torso pitch forward about the hip, rad."""
        return self._bend

    @property
    def wrist_world(self) -> FloatArray:
        """The holding hand's wrist (= the handle while holding), world, m."""
        return self._wrist.copy()

    @property
    def desired_wrist_world(self) -> FloatArray | None:
        """Where the user wants the wrist (IK target of the lead); None when not holding."""
        return self._desired_wrist.copy() if self._holding else None

    @property
    def gesture_offset(self) -> FloatArray:
        """Current gesture offset of the wrist from its neutral grip, body frame
        (x forward, y left, z up), m."""
        return self._gesture + self._jerk

    @property
    def stats(self) -> UserStats:
        """A snapshot of the counters."""
        c = self._counters
        return UserStats(
            c.steps,
            c.collisions,
            c.collision_episodes,
            c.pulled_steps,
            c.forced_releases,
            c.distance_walked,
            c.max_speed_reached,
        )

    # ------------------------------------------------------------------ geometry
    def _side(self) -> float:
        """+1 when the holding shoulder is on the body's left, −1 on its right."""
        return -1.0 if self._config.handedness is Handedness.RIGHT else 1.0

    def _gait_offsets(self) -> tuple[float, float]:
        cfg = self._config
        scale = min(self.speed / cfg.comfortable_speed, 1.0)
        bob = cfg.bob_amplitude * scale * math.sin(2.0 * self._phase)  # one cycle per step
        sway = cfg.sway_amplitude * scale * math.sin(self._phase)  # one cycle per stride
        return bob, sway

    def _upper_body_point(
        self, forward: float, left: float, height: float, gait: bool = True
    ) -> FloatArray:
        """World position of an upper-body point given upright body coordinates (m);
        ``gait=False`` leaves out the bob and sway."""
        cfg = self._config
        bob, sway = self._gait_offsets() if gait else (0.0, 0.0)
        up = height - cfg.hip_height
        cb, sb = math.cos(self._bend), math.sin(self._bend)
        local = np.array(
            [forward * cb + up * sb, left + sway, cfg.hip_height + bob + up * cb - forward * sb]
        )
        world: FloatArray = _planar_rotation(self._yaw) @ local
        world[:2] += self._position
        return world

    def _shoulder(self, side: float, gait: bool = True) -> FloatArray:
        cfg = self._config
        return self._upper_body_point(
            0.0, side * 0.5 * cfg.shoulder_width, cfg.shoulder_height, gait
        )

    def _neutral_wrist(self) -> FloatArray:
        return self._wrist_from_offset(np.zeros(3))

    def _wrist_from_offset(self, offset: FloatArray) -> FloatArray:
        """Desired wrist: the holding shoulder + neutral grip + ``offset`` (body frame).

        The hand is held steady while the torso bobs and sways (the shoulder used here
        leaves the gait out), so the gait does not shake the handle."""
        cfg = self._config
        shoulder = self._shoulder(self._side(), gait=False)
        local = np.array([cfg.neutral_wrist_forward, 0.0, -cfg.neutral_wrist_drop]) + offset
        wrist: FloatArray = shoulder + _planar_rotation(self._yaw) @ local
        return self._clip_to_arm(shoulder, wrist)

    def _clip_to_arm(self, shoulder: FloatArray, wrist: FloatArray) -> FloatArray:
        cfg = self._config
        lo, hi = cfg.arm_reach
        # keep the gait's bob and sway within the arm's range
        margin = cfg.bob_amplitude + cfg.sway_amplitude
        lo, hi = lo + margin, hi - margin
        r = wrist - shoulder
        d = float(np.linalg.norm(r))
        if d < 1e-9:
            r, d = _planar_rotation(self._yaw)[:, 0], 1.0
        clipped: FloatArray = shoulder + r / d * min(max(d, lo), hi)
        return clipped

    def _elbow_preference(self, side: float) -> FloatArray:
        outward = _planar_rotation(self._yaw)[:, 1] * side
        pref: FloatArray = -_UP + 0.5 * outward
        return pref

    def skeleton_world(self) -> dict[Joint, FloatArray]:
        """Head, shoulders, torso, elbows and wrists, world frame, m (OpenNI joints)."""
        cfg = self._config
        side = self._side()
        joints: dict[Joint, FloatArray] = {
            Joint.HEAD: self._upper_body_point(0.0, 0.0, cfg.head_height),
            Joint.TORSO: self._upper_body_point(0.0, 0.0, cfg.torso_height),
        }
        names = {
            1.0: (Joint.LEFT_SHOULDER, Joint.LEFT_ELBOW, Joint.LEFT_WRIST),
            -1.0: (Joint.RIGHT_SHOULDER, Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST),
        }
        for arm_side, (j_shoulder, j_elbow, j_wrist) in names.items():
            shoulder = self._shoulder(arm_side)
            if arm_side == side and self._holding:
                wrist = self._wrist
                elbow = solve_elbow(
                    shoulder, wrist, cfg.upper_arm, cfg.forearm, self._elbow_preference(arm_side)
                )
            else:
                elbow, wrist = self._hanging_arm(shoulder, arm_side)
            joints[j_shoulder] = shoulder
            joints[j_elbow] = elbow
            joints[j_wrist] = wrist
        return joints

    def _hanging_arm(self, shoulder: FloatArray, side: float) -> tuple[FloatArray, FloatArray]:
        rot = _planar_rotation(self._yaw)
        upper_dir = -_UP + 0.1 * side * rot[:, 1]
        fore_dir = -_UP + 0.2 * rot[:, 0]
        elbow = shoulder + self._config.upper_arm * upper_dir / np.linalg.norm(upper_dir)
        wrist = elbow + self._config.forearm * fore_dir / np.linalg.norm(fore_dir)
        return elbow, wrist

    # ------------------------------------------------------------------ behaviour
    def _active(self, t: float, event: UserEvent) -> bool:
        return any(e.event is event and e.active(t) for e in self._events)

    def _script_gesture(self, t: float) -> tuple[FloatArray, bool, bool]:
        """(wrist offset in body frame, bending, lowering) of the script at ``t``."""
        cfg = self._config
        amp = cfg.gesture_amplitude
        for seg in self._script:
            if seg.start <= t < seg.start + seg.duration:
                # smooth ramp in/out over 0.3 s so the handle is never teleported
                ramp = min(1.0, (t - seg.start) / 0.3, (seg.start + seg.duration - t) / 0.3)
                g = seg.gesture
                if g is Gesture.SPEED_UP:
                    return np.array([amp * ramp, 0.0, 0.0]), False, False
                if g is Gesture.SLOW_DOWN:
                    return np.array([-amp * ramp, 0.0, 0.0]), False, False
                if g is Gesture.LEFT:
                    return np.array([0.0, amp * ramp, 0.0]), False, False
                if g is Gesture.RIGHT:
                    return np.array([0.0, -amp * ramp, 0.0]), False, False
                if g is Gesture.BEND:
                    return np.zeros(3), True, False
                return self._lowered_offset() * ramp, False, True
        return np.zeros(3), False, False

    def _lowered_offset(self) -> FloatArray:
        """Offset from the neutral grip that lets the forearm hang: wrist 0.1 m ahead of
        and 0.38 m below the shoulder (below the torso joint, 0.144 H below the shoulders,
        for any stature under 2.6 m)."""
        cfg = self._config
        return np.array([0.10 - cfg.neutral_wrist_forward, 0.0, cfg.neutral_wrist_drop - 0.38])

    def _leader_gesture(self, t: float) -> FloatArray:
        """LEADER: push/pull from the speed error, sideways from the heading error."""
        cfg = self._config
        route = self._route
        if route is None:
            return np.zeros(3)
        if self._lap_start is None:
            self._lap_start = t
        pts = np.asarray(route.waypoints, dtype=np.float64)
        if self._lap >= len(route.lap_times):
            desired_speed, heading_error = 0.0, 0.0
        else:
            if float(np.linalg.norm(pts[self._waypoint] - self._position)) < route.reach_radius:
                self._waypoint += 1
                if self._waypoint >= len(pts):
                    self._waypoint = 0
                    self._lap += 1
                    self._lap_start = t
            if self._lap >= len(route.lap_times):
                desired_speed, heading_error = 0.0, 0.0
            else:
                remaining = float(np.linalg.norm(pts[self._waypoint] - self._position))
                path = np.vstack([pts[self._waypoint :], pts[:1]])
                remaining += float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
                time_left = route.lap_times[self._lap] - (t - self._lap_start)
                desired_speed = min(remaining / max(time_left, 1.0), cfg.max_speed)
                delta = pts[self._waypoint] - self._position
                heading_error = _wrap(math.atan2(delta[1], delta[0]) - self._yaw)
        forward = np.clip(
            cfg.speed_gesture_gain * (desired_speed - self.speed),
            -cfg.gesture_limit,
            cfg.gesture_limit,
        )
        left = np.clip(cfg.turn_gesture_gain * heading_error, -cfg.gesture_limit, cfg.gesture_limit)
        return np.array([forward, left, 0.0])

    # ------------------------------------------------------------------ stepping
    def step(
        self,
        t: float,
        dt: float,
        handle_world: FloatArray | None,
        world: SupportsClearance | ClearanceFn | None = None,
        anchor_world: FloatArray | None = None,
        anchor_forward: FloatArray | None = None,
    ) -> None:
        """Advance the user by ``dt`` to time ``t``.

        Args:
            t: time at the end of the step, s.
            dt: step length, s (> 0).
            handle_world: where the handle is now (world, m), or None if unknown.
            world: obstacle clearance (a ``World`` or a callable on (N, 2) points);
                None means open floor.
            anchor_world: where the lead is fixed to the robot (world, m), as the hand
                feels it through the passive lead's joint friction; a FOLLOWER walks with
                it (delayed by the reaction time) and keeps ``follow_distance`` to it.
            anchor_forward: the robot's forward direction at the anchor (world, unit), as the
                handle's orientation shows it; a FOLLOWER then walks in the robot's track,
                ``follow_distance`` behind the anchor, like a person behind a guide dog.

        Raises:
            InvalidInputError: non-finite input or dt ≤ 0.
            TimestampError: ``t`` earlier than the previous step.
        """
        t = check_time(t)
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be positive, got {dt}")
        if t < self._t:
            raise TimestampError(f"user time went backwards: {t} < {self._t}")
        handle = None if handle_world is None else check_vector("handle_world", handle_world, 3)
        clearance = _clearance_of(world)
        cfg = self._config
        self._counters.steps += 1

        if self._active(t, UserEvent.LET_GO):
            if self._holding:
                self._holding = False
                self._pull_delay.clear()
        elif not self._holding:
            # grasps again once the release is over and the handle is within arm's reach
            lo, hi = cfg.arm_reach
            if handle is None:
                self._holding = True
                self._wrist = self._neutral_wrist()
            elif lo <= float(np.linalg.norm(handle - self._shoulder(self._side()))) <= hi:
                self._holding = True
                self._wrist = handle.copy()
                self._desired_wrist = handle.copy()
        if handle is not None and self._holding:
            # the pull the hand feels: how far the lead has moved the handle from where
            # the user put the wrist (zero while the lead is slack and the robot still)
            self._pull_delay.push(t, handle - self._desired_wrist)
        if anchor_world is not None and self._holding:
            anchor = check_vector("anchor_world", anchor_world, 3)
            forward = (
                np.zeros(3)
                if anchor_forward is None
                else check_vector("anchor_forward", anchor_forward, 3)
            )
            self._anchor_delay.push(t, np.concatenate([anchor, forward]))

        # gestures and events
        bending = self._active(t, UserEvent.BEND_FORWARD)
        if self._behaviour is UserBehaviour.GESTURES:
            gesture, bend_script, lowering = self._script_gesture(t)
            bending = bending or bend_script
        elif self._behaviour is UserBehaviour.LEADER:
            self._gesture_delay.push(t, self._leader_gesture(t))
            delayed = self._gesture_delay.read(t)
            gesture = np.zeros(3) if delayed is None else delayed
            lowering = False
        else:
            gesture, lowering = np.zeros(3), False
        self._gesture = gesture
        bend_target = cfg.bend_angle if bending else 0.0
        step_bend = cfg.bend_rate * dt
        self._bend += float(np.clip(bend_target - self._bend, -step_bend, step_bend))

        stumbling = self._active(t, UserEvent.STUMBLE)
        if stumbling and not self._stumbling:
            direction = self._rng.normal(size=3)
            self._jerk_target = (
                cfg.stumble_jerk * direction / max(float(np.linalg.norm(direction)), 1e-9)
            )
        if stumbling:
            # the hand is thrown toward the jerk within ~50 ms (no step in position)
            self._jerk += (self._jerk_target - self._jerk) * (1.0 - math.exp(-dt / 0.05))
        else:
            self._jerk *= math.exp(-dt / 0.1)  # the arm recovers within ~0.1 s
        self._stumbling = stumbling

        # walking
        over_speed = self._active(t, UserEvent.OVER_SPEED)
        speed_limit = cfg.over_speed if over_speed else cfg.max_speed
        pull = self._pull_delay.read(t) if self._holding else None
        rot = _planar_rotation(self._yaw)
        if over_speed:
            desired_velocity = cfg.over_speed * rot[:2, 0]
        elif self._behaviour is UserBehaviour.GESTURES or pull is None:
            desired_velocity = np.zeros(2)
        else:
            # walk so as to cancel the (delayed) pull: the wrist back at its neutral grip
            desired_velocity = cfg.position_gain * pull[:2]
            felt = self._anchor_delay.read(t)
            # FOLLOWER and LEADER both walk in the robot's track; the LEADER steers it with
            # gestures (its route sets them), the FOLLOWER only follows
            if felt is not None:
                desired_velocity = desired_velocity + self._follow_anchor(t, felt)
            norm = float(np.linalg.norm(desired_velocity))
            if norm > cfg.comfortable_speed:
                desired_velocity *= cfg.comfortable_speed / norm
        if stumbling:
            desired_velocity = desired_velocity * cfg.stumble_speed_factor
        dv = desired_velocity - self._velocity
        dv_norm = float(np.linalg.norm(dv))
        if dv_norm > cfg.max_acceleration * dt:
            dv *= cfg.max_acceleration * dt / dv_norm
        velocity = self._velocity + dv
        speed = float(np.linalg.norm(velocity))
        if speed > speed_limit:
            velocity *= speed_limit / speed

        # heading: people face the way they walk; standing still they keep their heading
        if speed > 0.2 and not over_speed:
            turn = _wrap(math.atan2(velocity[1], velocity[0]) - self._yaw)
            rate = float(np.clip(_YAW_GAIN * turn, -cfg.max_yaw_rate, cfg.max_yaw_rate))
            self._yaw = _wrap(self._yaw + rate * dt)

        self._velocity = self._move(velocity * dt, clearance) / dt
        self._counters.max_speed_reached = max(self._counters.max_speed_reached, self.speed)
        scale = min(self.speed / cfg.comfortable_speed, 1.0)
        self._phase = (self._phase + math.pi * cfg.step_frequency * scale * dt) % (2.0 * math.pi)
        self._t = t

        offset = gesture + self._jerk
        if lowering:
            self._desired_wrist = self._wrist_from_offset(offset)
        elif self._bend > 0.0:
            # the arm keeps its direction in the world while the chest tilts (it hangs
            # from the shoulder), so θ_V grows with the bend
            shoulder = self._shoulder(self._side(), gait=False)
            local = np.array([cfg.neutral_wrist_forward, 0.0, -cfg.neutral_wrist_drop]) + offset
            self._desired_wrist = self._clip_to_arm(
                shoulder, shoulder + _planar_rotation(self._yaw) @ local
            )
        else:
            self._desired_wrist = self._wrist_from_offset(offset)
        if self._holding:
            self._wrist = self._desired_wrist.copy()
        else:
            _, self._wrist = self._hanging_arm(self._shoulder(self._side()), self._side())

    def _follow_anchor(self, t: float, anchor: FloatArray) -> FloatArray:
        """FOLLOWER: walk with the (delayed) lead anchor and keep ``follow_distance``.

        The passive lead's joint friction lets the hand feel where the robot's end of the
        lead goes; the user matches its velocity (feed-forward) and corrects the spacing.
        """
        cfg = self._config
        velocity = np.zeros(2)
        prev = self._anchor_prev
        if prev is not None and t > prev[0]:
            velocity = (anchor[:2] - prev[1][:2]) / (t - prev[0])
        self._anchor_prev = (t, anchor.copy())
        forward = anchor[3:5]
        norm = float(np.linalg.norm(forward))
        if norm > 1e-9:
            # walk in the robot's track: the point follow_distance behind the anchor
            target = anchor[:2] - cfg.follow_distance * forward / norm
            if self._behaviour is UserBehaviour.LEADER:
                # the leader keeps a little more room (it steers, the robot keeps pace) and
                # walks where the anchor went, so a turn on the spot does not swing it wide
                target = self._breadcrumb(anchor[:2], cfg.leader_follow_distance)
            track: FloatArray = velocity + cfg.follow_gain * (target - self._position)
            return track
        rel = anchor[:2] - self._position
        dist = float(np.linalg.norm(rel))
        if dist < 1e-9:
            return velocity
        out: FloatArray = velocity + cfg.follow_gain * (dist - cfg.follow_distance) * rel / dist
        return out

    def _breadcrumb(self, anchor: FloatArray, distance: float) -> FloatArray:
        """The newest point of the anchor's recent path (its track) that lies ``distance``
        (m, straight line) from the anchor: where the user walks to follow the robot.

        Straight-line, not along the path: when the robot turns on the spot its anchor
        circles the robot, and a point measured along that circle would be inside it.
        """
        crumbs = self._crumbs
        if not crumbs or float(np.linalg.norm(anchor - crumbs[-1])) > 0.02:
            crumbs.append(anchor.copy())
            if len(crumbs) > 400:
                del crumbs[:100]
        for point in reversed(crumbs):
            gap = float(np.linalg.norm(point - anchor))
            if gap >= distance:
                out: FloatArray = anchor + (point - anchor) * (distance / gap)
                return out
        # no track that far back yet: keep the distance along the line to the user
        rel = self._position - anchor
        norm = float(np.linalg.norm(rel))
        back: FloatArray = anchor if norm < 1e-9 else anchor + rel / norm * distance
        return back

    def _move(self, displacement: FloatArray, clearance: ClearanceFn | None) -> FloatArray:
        """Move the body by ``displacement`` (world, m) unless it would enter an
        obstacle; slides along the free axis, else stays. Returns the actual move."""
        actual = displacement.copy()
        if clearance is not None and float(np.linalg.norm(displacement)) > 0.0:
            candidates = np.array(
                [displacement, [displacement[0], 0.0], [0.0, displacement[1]], [0.0, 0.0]]
            )
            points = self._position + candidates
            free = np.asarray(clearance(points), dtype=np.float64) >= self._config.body_radius
            if not free[0]:
                self._counters.collisions += 1
                if not self._counters.in_contact:
                    self._counters.collision_episodes += 1
                self._counters.in_contact = True
                # an axis slide is allowed only if it does not go deeper into contact
                actual = next(
                    (candidates[i] for i in (1, 2) if free[i]), np.zeros(2, dtype=np.float64)
                )
            else:
                self._counters.in_contact = False
        self._position = self._position + actual
        self._counters.distance_walked += float(np.linalg.norm(actual))
        return actual

    def grasp(
        self, handle_world: FloatArray, world: SupportsClearance | ClearanceFn | None = None
    ) -> None:
        """Put the wrist on the actual handle; pull the body after it if out of arm's reach.

        The body is moved horizontally (subject to obstacles) just enough that the
        shoulder–wrist distance is inside the arm's range; if that is impossible (the
        handle too high/low, or an obstacle in the way) the user lets go.

        Args:
            handle_world: handle position, world frame, m, (3,).
            world: obstacle clearance, as for :meth:`step`.
        """
        if not self._holding:
            return
        handle = check_vector("handle_world", handle_world, 3)
        cfg = self._config
        lo, hi = cfg.arm_reach
        shoulder = self._shoulder(self._side())
        r = handle - shoulder
        d = float(np.linalg.norm(r))
        if not (lo <= d <= hi):
            rz = float(r[2])
            rho = float(np.hypot(r[0], r[1]))
            rho_max2 = hi**2 - rz**2
            if rho_max2 <= 0.0:
                self._release_forced()
                return
            rho_target = min(
                max(rho, math.sqrt(max(lo**2 - rz**2, 0.0)) + 1e-9), math.sqrt(rho_max2) - 1e-9
            )
            direction = r[:2] / rho if rho > 1e-9 else _planar_rotation(self._yaw)[:2, 0]
            shift = (rho - rho_target) * direction
            moved = self._move(shift, _clearance_of(world))
            self._counters.pulled_steps += 1
            if float(np.linalg.norm(moved - shift)) > 1e-12:
                self._release_forced()
                return
            shoulder = self._shoulder(self._side())
            if not (lo <= float(np.linalg.norm(handle - shoulder)) <= hi):
                self._release_forced()
                return
        self._wrist = handle.copy()

    def _release_forced(self) -> None:
        self._counters.forced_releases += 1
        self._holding = False
        self._pull_delay.clear()
        _, self._wrist = self._hanging_arm(self._shoulder(self._side()), self._side())
