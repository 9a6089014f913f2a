"""Safety supervisor: when the robot must stop, why, and how fast it brakes.

Stop conditions (:class:`~intelligent_lead.messages.StopReason`):

* USER_TOO_FAST — the user's walking speed ``u = v − dO_D/dt`` (filtered) exceeds
  ``max_user_speed`` (1 m/s in the thesis's guide mode).
* USER_LOST — ``UserState.NO_USER`` (at once: the lead pipeline applied its own timeout),
  or no valid O_D for ``user_lost_timeout`` s.
* LEAD_RELEASED — the lead reports ``GateReason.LEAD_RELEASED`` or the force sensor says
  the handle is not held.
* SENSOR_STALE — a source the mode needs is older than its maximum age (never seen = stale:
  a laser that sends no frames), or the laser is *blind*. Blindness is what a covered,
  dazzled or failed scanner reports, never the absence of echoes: a beam with no echo
  (``inf``) is free space out to the sensor's range (a hall, a car park, outdoors). A scan
  is *blind* when fewer than ``laser_min_valid_fraction`` of its beams are usable — a
  usable beam is an echo within ``[range_min, range_max)`` or a clean no-echo; an error
  code or a range below ``range_min`` (a Hokuyo reports its error codes 0–19 mm as
  ranges under its minimum, REP 117's "too close to measure") is not. A scanner is also
  blind when it repeats a bit-identical frame that holds echoes for longer than
  ``laser_frozen_timeout`` (a real scan is never noise-free; a frame with no echo at
  all, or only a handful, is legitimately the same each time, so it never counts as
  frozen). Blind scans for longer than ``laser_blind_timeout`` stop the robot.
* OBSTACLE_IN_STOP_ZONE — a laser point inside the robot's radius plus ``stop_margin``, or
  in the corridor ahead as long as the braking distance ``v²/(2 a)``.
* USER_PATH_BLOCKED — the user's predicted path is obstructed. **Model** (the thesis has
  none): the user walks behind the lead-base point along the track it left, like a
  follow-the-leader trailer. The supervisor dead-reckons that track from the measured
  velocity; the user's corridor is the track from the lead base back to path distance
  ``O_D + user_path_margin`` (the user's present position and everything the user will
  walk through). It is blocked when a laser point, or an obstacle of the optional static
  map, lies within ``user_radius`` of it. It catches obstacles that moved in behind the
  robot and the lead base swinging sideways while the robot turns on the spot.
  With ``user_path = UserPathModel.PURSUIT`` the user is modelled as a person who walks
  *straight* toward the lead base's recent track (a pursuer, as a person keeps a lead at
  arm's length: see ``docs/simulator-user.md``), not along it: the user stands at the
  newest track point ``O_D`` from the lead base in a straight line, and the corridor is
  the chord from the lead base to there, then the track on for ``user_path_margin``. The
  arc the lead base swept while the robot turned on the spot lies inside that chord's
  circle; a person never walks it, and an obstacle beside that arc (the robot turned
  beside a pillar) held the TRACK model's stop for ever, robot and user each waiting for
  the other.
* OPERATOR — an explicit stop request.

Each reason holds the stop from the moment it becomes active until it has been clear for
``resume_delay`` s; a :class:`~intelligent_lead.messages.SafetyEvent` is emitted at both
moments. While stopped, the speed limit falls from the speed at the stop's onset at
``deceleration`` m/s² to 0 (default 1.5 m/s², the guide robot's wheel acceleration limit:
an emergency stop brakes as hard as the wheels allow). The first limit of a stop is
already one tick of braking below the onset speed (the command holds for the coming
tick, as the wheel limiter's ramp does), so the decision is not followed by a tick of
full speed, and the profile leads by ``stop_lead_time`` (the wheel servo's lag, 0.08 s on
the guide robot): a command that trails the servo by its lag keeps the servo braking at
its limit, where a command that merely follows the profile would be reached one lag
late.

**Turning while stopped** (:attr:`SafetyStatus.turn_limit`). A stop held *only* by
OBSTACLE_IN_STOP_ZONE bounds the linear speed but allows turning in place at
``obstacle_turn_rate`` rad/s: a round robot turning on the spot sweeps no new floor, and a
robot facing an obstacle must be able to turn away from it. With
``obstacle_creep_speed`` > 0 it may also *creep* forward at that speed while every point
inside the stop zone lies behind the robot's centre or farther to the side than its
radius (the obstacle is beside or behind it, so driving on moves away from it): a
robot stopped next to a wall can be steered out instead of standing for ever. Every
other stop (user lost or too fast, lead released, stale sensors, the user's path
blocked, operator) brings the yaw rate down with the same profile as the speed: the
robot stands still.

**Slowing for a stale pose** (:attr:`SafetyConfig.slow_sources`). A source listed there
(by default the landmark camera: 10 Hz, slow after 0.2 s = two missed fixes) that is
older than its age but not older than its ``required_sources`` age does not stop the
robot: it limits the speed to
``slow_speed`` (the pose is dead-reckoned on odometry meanwhile). Landmark fixes drop out
legitimately for a few frames when the base tilts or the tracker hands over between
landmarks; stopping that early would stop the robot in the normal run, driving on for 1 s
at full speed would drive on stale data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import (
    DriveMode,
    GateReason,
    LaserScan,
    LeadOutput,
    Pose2D,
    SafetyEvent,
    Source,
    StopReason,
    UserState,
)
from intelligent_lead.navigation.occupancy import OccupancyGrid, inflate
from intelligent_lead.navigation.user_speed import UserSpeedEstimator, has_user_distance

__all__ = [
    "STANDSTILL_EXEMPT",
    "SafetyConfig",
    "SafetyInputs",
    "SafetyStatus",
    "SafetySupervisor",
    "UserPathModel",
    "default_required_sources",
    "default_slow_sources",
]

FloatArray = NDArray[np.float64]

_USER_MODES = frozenset({DriveMode.MOBILE_JOYSTICK, DriveMode.COLLABORATION, DriveMode.GUIDE_DOG})


_CREEP_SIDE_MARGIN = 0.02
"""Points this much farther to the side than the robot's radius never block a creep, m."""


_FROZEN_MIN_ECHOES = 10
"""Echoes a frame needs before its repetition means a frozen scanner: a handful of
echoes (one distant pole) can repeat by chance at a scanner's 1 mm resolution, ten
independent 1σ = 30 mm readings cannot."""


class UserPathModel(Enum):
    """How the supervisor predicts where the user walks (see the module docstring)."""

    TRACK = "track"
    """Along the lead base's dead-reckoned track (a trailer), swing arcs included."""
    PURSUIT = "pursuit"
    """Straight toward the track, at ``O_D`` from the lead base (a person at arm's length)."""


STANDSTILL_EXEMPT = frozenset({StopReason.OBSTACLE_IN_STOP_ZONE})
"""Stop reasons that still allow turning in place (see the module docstring)."""


def default_slow_sources() -> dict[DriveMode, dict[Source, float]]:
    """Per-mode sources that slow the robot (not stop it) when older than the age, s."""
    pose = {Source.LANDMARK: 0.2}
    return {
        DriveMode.AUTONOMOUS: dict(pose),
        DriveMode.COLLABORATION: dict(pose),
        DriveMode.GUIDE_DOG: dict(pose),
    }


def default_required_sources() -> dict[DriveMode, dict[Source, float]]:
    """Per-mode required sources with their maximum ages, s."""
    lead = {Source.ENCODERS: 0.1, Source.IMU: 0.1}
    base = {Source.LASER: 0.1, Source.ODOMETRY: 0.1}
    pose = {Source.LANDMARK: 1.0}
    return {
        DriveMode.AUTONOMOUS: {**base, **pose},
        DriveMode.MOBILE_JOYSTICK: {**base, **lead},
        DriveMode.COLLABORATION: {**base, **lead, **pose},
        DriveMode.GUIDE_DOG: {**base, **lead, **pose},
    }


@dataclass(frozen=True, slots=True)
class SafetyConfig:
    """Safety supervisor parameters (m, s, m/s, m/s²).

    Attributes:
        deceleration: braking rate of the stop profile, m/s² (the wheels' limit).
        stop_lead_time: how far the profile leads the wheels (their servo lag), s.
        max_user_speed: user walking-speed limit, m/s [1.0].
        user_speed_time_constant: filter of the user speed estimate, s.
        user_speed_window: finite-difference baseline of that estimate, s.
        user_lost_timeout: how long O_D may be invalid before USER_LOST, s.
        resume_delay: how long a condition must stay clear before it releases, s.
        required_sources: per mode, source → maximum age, s (older: SENSOR_STALE).
        slow_sources: per mode, source → age, s, beyond which the speed is limited to
            ``slow_speed`` (until the ``required_sources`` age stops the robot).
        slow_speed: that limit, m/s.
        laser_min_valid_fraction: a scan with a smaller fraction of usable beams (an echo
            in [range_min, range_max) or a no-echo ``inf``; not an error reading below
            ``range_min``) over all its beams is *blind*.
        laser_blind_timeout: blind scans for longer than this → stale, s.
        laser_frozen_timeout: bit-identical frames with echoes for longer than this → blind, s.
        obstacle_turn_rate: |ω| allowed while only an obstacle holds the stop, rad/s.
        obstacle_creep_speed: forward speed allowed while only an obstacle holds the stop
            and nothing of it lies ahead of the robot's body, m/s (0: none).
        angular_deceleration: fall of the yaw-rate bound during the other stops, rad/s².
        user_modes: modes that need a user (USER_LOST, LEAD_RELEASED, USER_PATH_BLOCKED).
        speed_check_modes: modes where USER_TOO_FAST applies.
        robot_radius, stop_margin: stop-zone circle radius = their sum, m.
        lead_base_offset: (x, y) of the lead base in base_link, m.
        user_radius: half-width of the user's corridor, m.
        user_path_margin: path length checked beyond O_D, m.
        track_spacing: spacing of the dead-reckoned track, m.
        user_path: how the user's corridor is predicted from the track.
    """

    deceleration: float = 1.5
    stop_lead_time: float = 0.08
    max_user_speed: float = 1.0
    user_speed_time_constant: float = 0.1
    user_speed_window: float = 0.2
    user_lost_timeout: float = 0.5
    resume_delay: float = 1.0
    required_sources: Mapping[DriveMode, Mapping[Source, float]] = field(
        default_factory=default_required_sources
    )
    user_modes: frozenset[DriveMode] = _USER_MODES
    speed_check_modes: frozenset[DriveMode] = _USER_MODES
    robot_radius: float = 0.4
    stop_margin: float = 0.1
    lead_base_offset: tuple[float, float] = (-0.45, 0.0)
    user_radius: float = 0.3
    user_path_margin: float = 0.2
    track_spacing: float = 0.05
    user_path: UserPathModel = UserPathModel.TRACK
    slow_sources: Mapping[DriveMode, Mapping[Source, float]] = field(
        default_factory=default_slow_sources
    )
    slow_speed: float = 0.3
    laser_min_valid_fraction: float = 0.1
    laser_blind_timeout: float = 0.05
    laser_frozen_timeout: float = 0.25
    obstacle_turn_rate: float = 0.5
    obstacle_creep_speed: float = 0.0
    angular_deceleration: float = 3.0

    def __post_init__(self) -> None:
        for name in (
            "deceleration",
            "angular_deceleration",
            "max_user_speed",
            "robot_radius",
            "user_radius",
            "track_spacing",
        ):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"{name} must be positive, got {v}")
        for name in (
            "user_lost_timeout",
            "resume_delay",
            "stop_margin",
            "user_path_margin",
            "slow_speed",
            "stop_lead_time",
            "laser_blind_timeout",
            "laser_frozen_timeout",
            "obstacle_turn_rate",
            "obstacle_creep_speed",
            "user_speed_window",
        ):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ConfigurationError(f"{name} must be ≥ 0, got {v}")
        for mode, sources in self.required_sources.items():
            for source, age in sources.items():
                if not (math.isfinite(age) and age > 0):
                    raise ConfigurationError(f"max age of {source} in {mode} must be positive")
        for mode, sources in self.slow_sources.items():
            for source, age in sources.items():
                if not (math.isfinite(age) and age > 0):
                    raise ConfigurationError(f"slow age of {source} in {mode} must be positive")
        f = float(self.laser_min_valid_fraction)
        if not (math.isfinite(f) and 0 <= f <= 1):
            raise ConfigurationError(f"laser_min_valid_fraction must be in [0, 1], got {f}")


@dataclass(frozen=True, slots=True)
class SafetyInputs:
    """One supervisor tick's inputs.

    Attributes:
        t: time, s.
        mode: the drive mode.
        measured_velocity: (v m/s, ω rad/s) of the robot.
        lead: latest lead output, or None.
        scan: latest laser scan, or None.
        laser_pose_in_base: (x, y, yaw) of the laser in base_link.
        last_seen: time each source last delivered, s.
        lead_attached: force sensor's verdict (None = unknown).
        pose: world pose, for the static map check (optional).
        operator_stop: an explicit stop request.
        lead_base_speed: the lead base's speed away from the user along their line, m/s
            (:func:`~intelligent_lead.navigation.user_speed.lead_base_speed_from_user`),
            for the user-speed check; NaN: the forward speed stands in.
    """

    t: float
    mode: DriveMode
    measured_velocity: tuple[float, float] = (0.0, 0.0)
    lead: LeadOutput | None = None
    scan: LaserScan | None = None
    laser_pose_in_base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    last_seen: Mapping[Source, float] = field(default_factory=dict)
    lead_attached: bool | None = None
    pose: Pose2D | None = None
    operator_stop: bool = False
    lead_base_speed: float = math.nan


@dataclass(frozen=True, slots=True)
class SafetyStatus:
    """The supervisor's verdict.

    Attributes:
        stop: the robot must stop.
        reasons: reasons holding the stop (active or within their resume delay).
        events: events emitted this tick.
        speed_limit: |v| bound, m/s (inf when free, falling to 0 while stopping).
        user_speed: estimated user speed, m/s (NaN unknown).
        turn_limit: |ω| bound, rad/s (inf when free; ``obstacle_turn_rate`` while only an
            obstacle holds the stop; falling to 0 with the speed otherwise).
        slowed: sources whose age limits the speed to ``slow_speed``.
    """

    stop: bool
    reasons: frozenset[StopReason]
    events: list[SafetyEvent]
    speed_limit: float
    user_speed: float = math.nan
    turn_limit: float = math.inf
    slowed: frozenset[Source] = frozenset()


class SafetySupervisor:
    """Stateful supervisor; call :meth:`evaluate` every control tick.

    Args:
        config: parameters.
        grid: optional static map for the user-path check (needs ``pose`` in the inputs).
    """

    def __init__(
        self, config: SafetyConfig | None = None, grid: OccupancyGrid | None = None
    ) -> None:
        self.config = config if config is not None else SafetyConfig()
        self._grid = inflate(grid, self.config.user_radius) if grid is not None else None
        self._user = UserSpeedEstimator(
            self.config.user_speed_time_constant, window=self.config.user_speed_window
        )
        self._t: float | None = None
        self._held: set[StopReason] = set()
        self._clear_since: dict[StopReason, float] = {}
        self._invalid_since: float | None = None
        self._profile: tuple[float, float, float] | None = None
        self._laser_good_t: float | None = None
        self._laser_is_blind = False
        self._laser_frozen_since: float | None = None
        self._last_ranges: FloatArray | None = None
        self._last_scan_t = -math.inf
        self._pose = np.zeros(3)
        self._track: list[tuple[float, float, float]] = []

    def _integrate(self, v: float, w: float, dt: float) -> None:
        x, y, yaw = self._pose
        mid = yaw + 0.5 * w * dt
        self._pose = np.array(
            [x + v * math.cos(mid) * dt, y + v * math.sin(mid) * dt, yaw + w * dt]
        )
        lead = self._lead_point(self._pose)
        if not self._track or math.dist(self._track[-1][:2], lead) >= self.config.track_spacing:
            self._track.append((lead[0], lead[1], float(self._pose[2])))
            if len(self._track) > 200:
                self._track = self._track[-200:]

    def _lead_point(self, pose: FloatArray) -> tuple[float, float]:
        ox, oy = self.config.lead_base_offset
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return (float(pose[0] + c * ox - s * oy), float(pose[1] + s * ox + c * oy))

    def user_corridor(self, user_distance: float) -> FloatArray:
        """Predicted user corridor in the current base_link frame, (N, 2) m (see module)."""
        world = None
        if self.config.user_path is UserPathModel.PURSUIT:
            world = self._pursuit_corridor(user_distance)
        if world is None:
            world = self._track_corridor(user_distance)
        x, y, yaw = self._pose
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = world[:, 0] - x, world[:, 1] - y
        out: FloatArray = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)
        return out

    def _pursuit_corridor(self, user_distance: float) -> FloatArray | None:
        """The PURSUIT corridor in the dead-reckoned frame: the chord from the lead base to
        the newest track point ``user_distance`` from it in a straight line (the user's
        place), then the track on for ``user_path_margin``; None while the track is that
        short (the TRACK corridor, which extends it straight back, stands in)."""
        cfg = self.config
        base = np.asarray(self._lead_point(self._pose), dtype=np.float64)
        track = self._track
        if not track or not user_distance > 0.0:
            return None
        xy = np.asarray(track, dtype=np.float64)[:, :2]
        far = np.flatnonzero(np.hypot(xy[:, 0] - base[0], xy[:, 1] - base[1]) >= user_distance)
        if far.size == 0:
            return None
        j = int(far[-1])
        gap = float(np.linalg.norm(xy[j] - base))
        user = base + (xy[j] - base) * (user_distance / gap)
        steps = max(1, math.ceil(user_distance / cfg.track_spacing))
        pts = [base + (user - base) * (k / steps) for k in range(steps + 1)]
        travelled = 0.0
        for point in xy[j::-1]:
            step = float(np.linalg.norm(point - pts[-1]))
            if step == 0.0:
                continue
            travelled += step
            pts.append(point)
            if travelled >= cfg.user_path_margin:
                break
        return np.asarray(pts, dtype=np.float64)

    def _track_corridor(self, user_distance: float) -> FloatArray:
        """The TRACK corridor in the dead-reckoned frame (see the module docstring)."""
        cfg = self.config
        length = user_distance + cfg.user_path_margin
        pts = [self._lead_point(self._pose)]
        travelled = 0.0
        for x, y, _ in reversed(self._track):
            step = math.dist(pts[-1], (x, y))
            if step == 0:
                continue
            travelled += step
            pts.append((x, y))
            if travelled >= length:
                break
        if travelled < length:
            # Not enough history: extend straight back along the oldest heading.
            yaw = self._track[0][2] if self._track else float(self._pose[2])
            bx, by = pts[-1]
            extra = np.arange(cfg.track_spacing, length - travelled + 1e-9, cfg.track_spacing)
            pts.extend((bx - d * math.cos(yaw), by - d * math.sin(yaw)) for d in extra)
        return np.asarray(pts, dtype=np.float64)

    @staticmethod
    def _scan_points(scan: LaserScan, laser_pose: tuple[float, float, float]) -> FloatArray:
        r = scan.ranges
        ok = (r >= scan.range_min) & (r < scan.range_max) & np.isfinite(r)
        a = scan.angles[ok] + laser_pose[2]
        out: FloatArray = np.stack(
            [laser_pose[0] + r[ok] * np.cos(a), laser_pose[1] + r[ok] * np.sin(a)], axis=1
        )
        return out

    def evaluate(self, inputs: SafetyInputs) -> SafetyStatus:
        """One supervisor tick."""
        cfg = self.config
        t = inputs.t
        if not math.isfinite(t):
            raise InvalidInputError(f"time must be finite, got {t}")
        if self._t is not None and t < self._t:
            raise TimestampError(f"safety time went backwards: {t} < {self._t}")
        v, w = (float(x) for x in inputs.measured_velocity)
        if not (math.isfinite(v) and math.isfinite(w)):
            raise InvalidInputError("measured velocity must be finite")
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        self._integrate(v, w, dt)
        mode = DriveMode(inputs.mode)
        raw: dict[StopReason, str] = {}

        lead = inputs.lead
        valid = has_user_distance(lead)
        user_speed = math.nan
        if lead is not None:
            o_d = lead.user_distance if valid else math.nan
            est = self._user.update(lead.t, o_d, v, inputs.lead_base_speed)
            user_speed = math.nan if est is None else est
        if mode in cfg.user_modes:
            released = inputs.lead_attached is False or (
                lead is not None and lead.reason == GateReason.LEAD_RELEASED
            )
            if released:
                raw[StopReason.LEAD_RELEASED] = "lead released"
            if valid:
                self._invalid_since = None
            else:
                if self._invalid_since is None:
                    self._invalid_since = t
                if lead is not None and lead.state == UserState.NO_USER:
                    # The lead pipeline has already waited out its own timeout.
                    raw[StopReason.USER_LOST] = "lead reports NO_USER"
                elif t - self._invalid_since >= cfg.user_lost_timeout:
                    raw[StopReason.USER_LOST] = f"no valid O_D for {t - self._invalid_since:.2f} s"
        else:
            self._invalid_since = None
        if mode in cfg.speed_check_modes and user_speed > cfg.max_user_speed:
            raw[StopReason.USER_TOO_FAST] = f"user {user_speed:.2f} m/s > {cfg.max_user_speed} m/s"

        stale = [
            str(src)
            for src, age in cfg.required_sources.get(mode, {}).items()
            if inputs.last_seen.get(src) is None or t - inputs.last_seen[src] > age
        ]
        slowed = frozenset(
            src
            for src, age in cfg.slow_sources.get(mode, {}).items()
            if str(src) not in stale
            and (inputs.last_seen.get(src) is None or t - inputs.last_seen[src] > age)
        )
        if self._laser_blind(inputs.scan) and Source.LASER in cfg.required_sources.get(mode, {}):
            stale.append("laser (blind)")
        if stale:
            raw[StopReason.SENSOR_STALE] = "stale: " + ", ".join(sorted(stale))

        creep_ok = True
        pts = (
            self._scan_points(inputs.scan, inputs.laser_pose_in_base)
            if inputs.scan is not None
            else np.zeros((0, 2))
        )
        if pts.size:
            radius = cfg.robot_radius + cfg.stop_margin
            brake = max(v, 0.0) ** 2 / (2.0 * cfg.deceleration)
            circle = np.hypot(pts[:, 0], pts[:, 1]) < radius
            # The stop disc swept along the braking distance (a capsule), not a box:
            # the box's corners would stop a round robot in a gap it fits through.
            ahead = ((pts[:, 0] >= 0) & (pts[:, 0] <= brake) & (np.abs(pts[:, 1]) < radius)) | (
                np.hypot(pts[:, 0] - brake, pts[:, 1]) < radius
            )
            if np.any(circle | ahead):
                raw[StopReason.OBSTACLE_IN_STOP_ZONE] = "obstacle in the stop zone"
            # driving straight on sweeps the corridor |y| < robot_radius ahead of the centre
            creep_ok = not bool(
                np.any(
                    (circle | ahead)
                    & (pts[:, 0] > 0.0)
                    & (np.abs(pts[:, 1]) < cfg.robot_radius + _CREEP_SIDE_MARGIN)
                )
            )
        if mode in cfg.user_modes and valid and lead is not None:
            corridor = self.user_corridor(lead.user_distance)
            hit = False
            if pts.size:
                # only points within the corridor's box grown by the radius can hit it:
                # the pairwise test then runs on a handful of points, not the whole scan
                lo = corridor.min(axis=0) - cfg.user_radius
                hi = corridor.max(axis=0) + cfg.user_radius
                near = pts[((pts >= lo) & (pts <= hi)).all(axis=1)]
                d2 = ((corridor[:, None, :] - near[None, :, :]) ** 2).sum(axis=2)
                hit = bool(np.any(d2 < cfg.user_radius**2))
            if not hit and self._grid is not None and inputs.pose is not None:
                p = inputs.pose
                c, s = math.cos(p.yaw), math.sin(p.yaw)
                world = np.stack(
                    [
                        p.x + c * corridor[:, 0] - s * corridor[:, 1],
                        p.y + s * corridor[:, 0] + c * corridor[:, 1],
                    ],
                    axis=1,
                )
                hit = bool(np.any(self._grid.is_occupied(world)))
            if hit:
                raw[StopReason.USER_PATH_BLOCKED] = "the user's path is blocked"
        if inputs.operator_stop:
            raw[StopReason.OPERATOR] = "operator stop"

        events: list[SafetyEvent] = []
        for reason in StopReason:
            if reason in raw:
                self._clear_since.pop(reason, None)
                if reason not in self._held:
                    self._held.add(reason)
                    events.append(SafetyEvent(t, reason, True, raw[reason]))
            elif reason in self._held:
                since = self._clear_since.setdefault(reason, t)
                if t - since >= cfg.resume_delay:
                    self._held.discard(reason)
                    del self._clear_since[reason]
                    events.append(SafetyEvent(t, reason, False, f"clear for {t - since:.2f} s"))
        stop = bool(self._held)
        turn_limit = math.inf
        if stop:
            if self._profile is None:
                # the first limit already brakes for one tick (the command holds for it)
                # and leads the wheels by the servo lag
                self._profile = (t - dt - cfg.stop_lead_time, abs(v), abs(w))
            t0, v0, w0 = self._profile
            fall = cfg.deceleration * (t - t0)
            limit = max(0.0, v0 - fall)
            if self._held <= STANDSTILL_EXEMPT:
                turn_limit = cfg.obstacle_turn_rate
                if creep_ok and cfg.obstacle_creep_speed > 0.0:
                    limit = max(limit, cfg.obstacle_creep_speed)
            else:
                turn_limit = max(0.0, w0 - cfg.angular_deceleration * (t - t0))
        else:
            self._profile = None
            limit = math.inf
        if slowed:
            limit = min(limit, cfg.slow_speed)
        return SafetyStatus(
            stop, frozenset(self._held), events, limit, user_speed, turn_limit, slowed
        )

    def _laser_blind(self, scan: LaserScan | None) -> bool:
        """Track the scans; True while the laser is blind past its timeout (see module)."""
        cfg = self.config
        if scan is None:
            return False
        if scan.t > self._last_scan_t:
            self._last_scan_t = scan.t
            r = scan.ranges
            n = r.size
            # ranges are never NaN or negative (LaserScan checks); below range_min is an
            # error code, inf a clean no-echo
            usable = int(np.count_nonzero(r >= scan.range_min))
            echoes = int(np.count_nonzero(np.isfinite(r) & (r >= scan.range_min)))
            previous = self._last_ranges
            if (
                echoes >= _FROZEN_MIN_ECHOES
                and previous is not None
                and np.array_equal(previous, r)
            ):
                if self._laser_frozen_since is None:
                    self._laser_frozen_since = scan.t
            else:
                self._laser_frozen_since = None
            self._last_ranges = r
            frozen = (
                self._laser_frozen_since is not None
                and scan.t - self._laser_frozen_since > cfg.laser_frozen_timeout
            )
            self._laser_is_blind = not (n and usable >= cfg.laser_min_valid_fraction * n) or frozen
            if not self._laser_is_blind or self._laser_good_t is None:
                # a scanner blind from its first frame: the timeout runs from that frame
                self._laser_good_t = scan.t
        return (
            self._laser_is_blind
            and self._laser_good_t is not None
            and self._last_scan_t - self._laser_good_t > cfg.laser_blind_timeout
        )
