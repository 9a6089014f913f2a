"""Heading and distance control of the guide robot, four drive modes (thesis §4.2, Fig. 4.5).

* (4.10) heading error ``h_e = (h_vfh + O_T) − h_c`` (wrapped to (−π, π]); ``h_c`` is the
  robot's heading from the pose source.
* (4.11) distance error ``p_e = (p_d + O_S) − O_D``, ``p_d = 0.8 m``. The user is *behind*
  the robot: when the user lags (``O_D > p_d``) ``p_e < 0`` and the robot slows down; a
  push on the handle (``O_S > 0``) speeds it up.
* Two PD controllers: ``h_e`` → yaw rate, ``p_e`` → forward speed (the thesis uses PD).
  A PD alone leaves a steady-state distance error ``u/K_p`` while the user walks at ``u``;
  ``feedforward=True`` adds the user's estimated walking speed
  (:class:`~intelligent_lead.navigation.user_speed.UserSpeedEstimator`) so that error
  goes to zero. In GUIDE_DOG the robot leads at ``cruise_speed`` and the PD slows it when
  the user lags.

Modes (thesis Fig. 5.13, :class:`~intelligent_lead.messages.DriveMode`):

* AUTONOMOUS — VFH+ and pose to the waypoint, no user; ``v = cruise · speed factor``.
* MOBILE_JOYSTICK — O_S/O_T and distance keeping, no pose: ``h_vfh := h_c`` so ``h_e = O_T``.
* COLLABORATION — all inputs; without a pose it behaves as MOBILE_JOYSTICK. VFH+'s speed
  factor scales the user-driven speed (``ObstacleSlowing.SCALE``) or bounds it at
  ``factor · cruise_speed`` (``ObstacleSlowing.LIMIT``).
* GUIDE_DOG — VFH+, pose and O_D; O_S/O_T ignored.

A mode change (:meth:`MotionController.set_mode`) resets the derivative terms and ramps
the command from the measured velocity, so it is safe at any time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import (
    DriveMode,
    LeadOutput,
    Pose2D,
    VelocityCommand,
    WheelCommand,
)
from intelligent_lead.navigation.user_speed import UserSpeedEstimator, has_user_distance
from intelligent_lead.navigation.vfh import VFHResult

__all__ = [
    "DEFAULT_DESIRED_DISTANCE",
    "ControlInputs",
    "ControlOutput",
    "ControllerConfig",
    "DiffDriveKinematics",
    "MotionController",
    "ObstacleSlowing",
    "PDGains",
    "target_direction",
]

DEFAULT_DESIRED_DISTANCE = 0.8
"""p_d of (4.11), m: the user distance the controller holds (thesis §4.4)."""


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ConfigurationError(f"{name} must be positive, got {value}")


@dataclass(frozen=True, slots=True)
class PDGains:
    """PD gains: ``u = kp e + kd de/dt``."""

    kp: float
    kd: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.kp) and self.kp >= 0 and math.isfinite(self.kd)):
            raise ConfigurationError(f"PD gains must be finite with kp ≥ 0: {self}")
        if self.kd < 0:
            raise ConfigurationError(f"kd must be ≥ 0, got {self.kd}")


@dataclass(frozen=True, slots=True)
class DiffDriveKinematics:
    """Differential drive: wheel rim speeds ↔ body velocity, with wheel limits.

    Attributes:
        wheel_base: distance between the wheels' contact points, m.
        max_wheel_speed: |rim speed| limit, m/s.
        max_wheel_accel: |rim acceleration| limit, m/s².
    """

    wheel_base: float = 0.5
    max_wheel_speed: float = 1.5
    max_wheel_accel: float = 2.0

    def __post_init__(self) -> None:
        _positive("wheel_base", self.wheel_base)
        _positive("max_wheel_speed", self.max_wheel_speed)
        _positive("max_wheel_accel", self.max_wheel_accel)

    def to_wheels(self, linear: float, angular: float) -> tuple[float, float]:
        """(v m/s, ω rad/s) → (left, right) rim speeds, m/s."""
        half = 0.5 * self.wheel_base * angular
        return (linear - half, linear + half)

    def to_body(self, left: float, right: float) -> tuple[float, float]:
        """(left, right) rim speeds → (v m/s, ω rad/s)."""
        return (0.5 * (left + right), (right - left) / self.wheel_base)

    def limit(
        self, left: float, right: float, previous: tuple[float, float], dt: float
    ) -> tuple[float, float]:
        """Apply the speed limit (scaling both wheels: curvature kept), then the
        acceleration limit from ``previous`` over ``dt`` s (scaling the change: its
        direction kept)."""
        peak = max(abs(left), abs(right))
        if peak > self.max_wheel_speed:
            s = self.max_wheel_speed / peak
            left, right = left * s, right * s
        dl, dr = left - previous[0], right - previous[1]
        step = max(abs(dl), abs(dr))
        allowed = self.max_wheel_accel * max(dt, 0.0)
        if step > allowed:
            s = allowed / step
            left, right = previous[0] + s * dl, previous[1] + s * dr
        return (left, right)


class ObstacleSlowing(Enum):
    """How VFH+'s speed factor slows the COLLABORATION mode's user-driven speed."""

    SCALE = "scale"
    """``v = (û + PD) · factor``: the factor scales the user's request."""
    LIMIT = "limit"
    """``v = min(û + PD, factor · cruise_speed)``: the factor bounds the speed, as VFH+'s
    own speed rule ``v_max · factor`` does. Scaling compounds through the user: the user
    walks at the robot's pace, the feed-forward ``û`` carries that pace into the next
    command, so each tick scales the robot's own speed by the factor again and near an
    obstacle (a factor of 0.2 in a 1.3 m gap) the speed settles at
    ``factor / (1 − factor) · K_p · p_e``: a few cm/s however hard the user pushes."""


@dataclass(frozen=True, slots=True)
class ControllerConfig:
    """Motion-controller parameters.

    Attributes:
        desired_distance: p_d of (4.11), m [0.8].
        heading_gains: PD of h_e (rad) → yaw rate (rad/s).
        distance_gains: PD of p_e (m) → forward speed (m/s).
        feedforward: add the user's estimated walking speed to the distance PD.
        cruise_speed: forward speed in AUTONOMOUS and GUIDE_DOG, m/s.
        max_linear, min_linear: forward-speed bounds, m/s (min 0: no reversing).
        max_angular: |yaw rate| bound, rad/s.
        max_linear_accel, max_angular_accel: command ramps, m/s² and rad/s².
        derivative_time_constant: low-pass of the error derivatives, s (0 = raw).
        turn_slowdown: in AUTONOMOUS/GUIDE_DOG scale v by (1 − |ω|/max_angular) (VFH rule).
        max_curvature: in the modes with a user behind (GUIDE_DOG, COLLABORATION) bound
            |ω| by ``max_curvature · v`` (1/m; inf = off) so the robot turns on arcs the
            walking user can follow and stays in the skeleton camera's view; replaces the
            turn slowdown in those modes.
        min_turn_rate: |ω| always allowed under ``max_curvature``, rad/s (turning slowly on
            the spot when the robot must).
        user_speed_time_constant: filter of the user speed estimate, s.
        kinematics: the drive.
        obstacle_slowing: how the VFH+ speed factor acts in COLLABORATION.
    """

    desired_distance: float = DEFAULT_DESIRED_DISTANCE
    heading_gains: PDGains = field(default_factory=lambda: PDGains(1.5, 0.05))
    distance_gains: PDGains = field(default_factory=lambda: PDGains(1.2, 0.05))
    feedforward: bool = False
    cruise_speed: float = 0.5
    max_linear: float = 1.0
    min_linear: float = 0.0
    max_angular: float = 1.5
    max_linear_accel: float = 1.0
    max_angular_accel: float = 3.0
    derivative_time_constant: float = 0.05
    turn_slowdown: bool = True
    max_curvature: float = math.inf
    min_turn_rate: float = 0.3
    user_speed_time_constant: float = 0.3
    kinematics: DiffDriveKinematics = field(default_factory=DiffDriveKinematics)
    obstacle_slowing: ObstacleSlowing = ObstacleSlowing.SCALE

    def __post_init__(self) -> None:
        for name in (
            "desired_distance",
            "max_linear",
            "max_angular",
            "max_linear_accel",
            "max_angular_accel",
        ):
            _positive(name, float(getattr(self, name)))
        if not (math.isfinite(self.cruise_speed) and 0 <= self.cruise_speed <= self.max_linear):
            raise ConfigurationError(
                f"cruise_speed must be in [0, max_linear], got {self.cruise_speed}"
            )
        if not (math.isfinite(self.min_linear) and self.min_linear <= 0):
            raise ConfigurationError(f"min_linear must be ≤ 0, got {self.min_linear}")
        if not (
            math.isfinite(self.derivative_time_constant) and self.derivative_time_constant >= 0
        ):
            raise ConfigurationError("derivative_time_constant must be ≥ 0")


@dataclass(frozen=True, slots=True)
class ControlInputs:
    """One controller tick's inputs.

    Attributes:
        t: time, s.
        pose: robot pose (world), or None (MOBILE_JOYSTICK has none).
        lead: the lead's outputs, or None.
        vfh: the VFH+ decision for this tick, or None.
        target: current waypoint (world x, y) m, or None.
        measured_velocity: (v m/s, ω rad/s) of the robot, base_link.
        speed_limit: |v| bound from the safety supervisor, m/s (inf = none). It clamps the
            ramped command directly, so the controller's ``max_linear_accel`` ramp never
            slows an emergency stop: while the limit binds, the wheel-acceleration ramp of
            :class:`DiffDriveKinematics` is skipped too (the drive's servos limit the
            braking), so the supervisor's profile reaches the wheels undelayed.
        turn_limit: |ω| bound from the safety supervisor, rad/s
            (:attr:`~intelligent_lead.navigation.safety.SafetyStatus.turn_limit`: turning in
            place allowed during an obstacle stop, 0 for a standstill). None: |ω| is bounded
            in proportion to the speed limit (``max_angular · limit / max_linear``), so a
            stop also stops turning.
        lead_base_speed: the lead base's speed away from the user along their line, m/s
            (:func:`~intelligent_lead.navigation.user_speed.lead_base_speed_from_user`);
            the user-speed feed-forward subtracts dO_D/dt from it. NaN: unknown, the
            forward speed stands in (the user straight behind).
    """

    t: float
    pose: Pose2D | None = None
    lead: LeadOutput | None = None
    vfh: VFHResult | None = None
    target: tuple[float, float] | None = None
    measured_velocity: tuple[float, float] = (0.0, 0.0)
    speed_limit: float = math.inf
    turn_limit: float | None = None
    lead_base_speed: float = math.nan


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One controller tick's outputs and diagnostics.

    Attributes:
        t: time, s.
        wheels: wheel set-points after all limits.
        velocity: body velocity those wheels give.
        mode: the mode that produced it.
        heading_error: h_e (4.10), rad (NaN when unused).
        distance_error: p_e (4.11), m (NaN when unused).
        heading_reference: h_vfh, world rad (NaN when unused).
        user_speed: the estimated user walking speed, m/s (NaN when unknown).
        blocked: VFH+ found no free direction.
        idle: a needed input (pose, target, user) is missing: commanded to stop.
    """

    t: float
    wheels: WheelCommand
    velocity: VelocityCommand
    mode: DriveMode
    heading_error: float
    distance_error: float
    heading_reference: float
    user_speed: float
    blocked: bool
    idle: bool


def target_direction(pose: Pose2D, target: tuple[float, float] | None) -> float:
    """World direction from the robot to ``target`` (rad); the current heading without one."""
    if target is None:
        return pose.yaw
    dx, dy = target[0] - pose.x, target[1] - pose.y
    if dx == 0 and dy == 0:
        return pose.yaw
    return math.atan2(dy, dx)


class _Derivative:
    """Filtered finite-difference derivative; resets to 0."""

    def __init__(self, tau: float) -> None:
        self.tau = tau
        self.last: float | None = None
        self.value = 0.0

    def reset(self) -> None:
        self.last = None
        self.value = 0.0

    def update(self, e: float, dt: float, angular: bool) -> float:
        if self.last is None:
            self.last = e
            return 0.0
        if dt <= 0:
            return self.value
        de = _wrap(e - self.last) if angular else e - self.last
        raw = de / dt
        k = 1.0 if self.tau == 0 else dt / (self.tau + dt)
        self.value += k * (raw - self.value)
        self.last = e
        return self.value


class MotionController:
    """PD heading/distance controller with four drive modes.

    Args:
        config: parameters.
        mode: initial drive mode.
    """

    def __init__(
        self, config: ControllerConfig | None = None, mode: DriveMode = DriveMode.AUTONOMOUS
    ) -> None:
        self.config = config if config is not None else ControllerConfig()
        self._mode = DriveMode(mode)
        self._dh = _Derivative(self.config.derivative_time_constant)
        self._dp = _Derivative(self.config.derivative_time_constant)
        self._user = UserSpeedEstimator(self.config.user_speed_time_constant)
        self._t: float | None = None
        self._command: tuple[float, float] | None = None
        self._wheels: tuple[float, float] | None = None
        self._restart = True

    @property
    def mode(self) -> DriveMode:
        """The current drive mode."""
        return self._mode

    def set_mode(self, mode: DriveMode, t: float) -> None:
        """Switch mode at time ``t`` (s): derivatives reset, the command ramps from the
        measured velocity of the next :meth:`step`."""
        if self._t is not None and t < self._t:
            raise TimestampError(f"set_mode at {t} is before the last step {self._t}")
        self._mode = DriveMode(mode)
        self._dh.reset()
        self._dp.reset()
        self._restart = True

    def step(self, inputs: ControlInputs) -> ControlOutput:
        """One control tick (see the module docstring for each mode's wiring)."""
        cfg = self.config
        t = inputs.t
        if not math.isfinite(t):
            raise InvalidInputError(f"control time must be finite, got {t}")
        if self._t is not None and t < self._t:
            raise TimestampError(f"control time went backwards: {t} < {self._t}")
        if not math.isfinite(inputs.speed_limit) and inputs.speed_limit != math.inf:
            raise InvalidInputError(f"speed_limit must be finite or inf, got {inputs.speed_limit}")
        if inputs.turn_limit is not None and math.isnan(inputs.turn_limit):
            raise InvalidInputError("turn_limit must not be NaN")
        v_meas, w_meas = (float(x) for x in inputs.measured_velocity)
        if not (math.isfinite(v_meas) and math.isfinite(w_meas)):
            raise InvalidInputError("measured velocity must be finite")
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        if self._restart or self._command is None or self._wheels is None:
            self._command = (v_meas, w_meas)
            self._wheels = cfg.kinematics.to_wheels(v_meas, w_meas)
            self._restart = False

        lead = inputs.lead
        lead_ok = has_user_distance(lead)
        user_speed = math.nan
        if lead is not None:
            o_d = lead.user_distance if lead_ok else math.nan
            est = self._user.update(lead.t, o_d, v_meas, inputs.lead_base_speed)
            user_speed = math.nan if est is None else est
        o_s = lead.speed_command if lead_ok and lead is not None and lead.gate_open else 0.0
        o_t = lead.turn_command if lead_ok and lead is not None and lead.gate_open else 0.0

        mode = self._mode
        h_e = p_e = h_ref = math.nan
        blocked = idle = False
        v_ref = w_ref = 0.0
        pose = inputs.pose
        vfh = inputs.vfh
        factor = 1.0
        if mode in (DriveMode.AUTONOMOUS, DriveMode.GUIDE_DOG, DriveMode.COLLABORATION) and (
            pose is not None
        ):
            if vfh is not None:
                blocked = vfh.chosen is None
                h_ref = pose.yaw if vfh.chosen is None else vfh.chosen
                factor = vfh.speed_factor
            else:
                h_ref = target_direction(pose, inputs.target)
        if mode == DriveMode.AUTONOMOUS:
            if pose is None or inputs.target is None:
                idle = True
            else:
                h_e = _wrap(h_ref - pose.yaw)  # (4.10) with O_T = 0
                v_ref = cfg.cruise_speed * factor
        elif mode == DriveMode.MOBILE_JOYSTICK:
            if not lead_ok or lead is None:
                idle = True
            else:
                h_e = o_t  # (4.10) with h_vfh := h_c
                p_e = (cfg.desired_distance + o_s) - lead.user_distance  # (4.11)
        elif mode == DriveMode.COLLABORATION:
            if not lead_ok or lead is None:
                idle = True
            else:
                # (4.10); without a pose h_vfh := h_c as in MOBILE_JOYSTICK.
                h_e = o_t if pose is None else _wrap((h_ref + o_t) - pose.yaw)  # (4.10)
                p_e = (cfg.desired_distance + o_s) - lead.user_distance  # (4.11)
        else:  # GUIDE_DOG
            if not lead_ok or lead is None or pose is None or inputs.target is None:
                idle = True
            else:
                h_e = _wrap(h_ref - pose.yaw)  # (4.10), O_T ignored
                p_e = cfg.desired_distance - lead.user_distance  # (4.11), O_S ignored

        if idle or blocked:
            self._dh.reset()
            self._dp.reset()
            if blocked and not idle and pose is not None and inputs.target is not None:
                # VFH+ found no valley: turn on the spot toward the target (a round robot
                # sweeps no new floor) so the masked histogram can reopen, instead of
                # standing still for ever
                to_target = _wrap(target_direction(pose, inputs.target) - pose.yaw)
                w_ref = math.copysign(min(cfg.min_turn_rate, abs(to_target)), to_target)
        else:
            g = cfg.heading_gains
            w_ref = g.kp * h_e + g.kd * self._dh.update(h_e, dt, angular=True)
            if not math.isnan(p_e):
                d = cfg.distance_gains
                pd = d.kp * p_e + d.kd * self._dp.update(p_e, dt, angular=False)
                if mode == DriveMode.GUIDE_DOG:
                    base = cfg.cruise_speed
                elif cfg.feedforward and math.isfinite(user_speed):
                    base = user_speed
                else:
                    base = 0.0
                v_ref = base + pd
                if mode == DriveMode.COLLABORATION and pose is not None:
                    if cfg.obstacle_slowing is ObstacleSlowing.LIMIT:
                        v_ref = min(v_ref, factor * cfg.cruise_speed)
                    else:
                        v_ref *= factor
                if mode == DriveMode.GUIDE_DOG:
                    v_ref = max(0.0, v_ref) * factor
        w_ref = min(cfg.max_angular, max(-cfg.max_angular, w_ref))
        curving = math.isfinite(cfg.max_curvature) and mode in (
            DriveMode.GUIDE_DOG,
            DriveMode.COLLABORATION,
        )
        if curving:
            if math.isfinite(h_e):
                # slow into a sharp turn instead of overshooting it on a wide arc
                v_ref *= max(0.1, math.cos(min(abs(h_e), math.pi / 2)))
            w_cap = max(cfg.min_turn_rate, cfg.max_curvature * max(v_ref, v_meas, 0.0))
            w_ref = min(w_cap, max(-w_cap, w_ref))
        elif cfg.turn_slowdown and mode in (DriveMode.AUTONOMOUS, DriveMode.GUIDE_DOG):
            v_ref *= max(0.0, 1.0 - abs(w_ref) / cfg.max_angular)
        v_ref = min(cfg.max_linear, max(cfg.min_linear, v_ref))

        # Ramps from the previous command.
        v_prev, w_prev = self._command
        dv = cfg.max_linear_accel * dt
        dw = cfg.max_angular_accel * dt
        v = min(v_prev + dv, max(v_prev - dv, v_ref))
        w = min(w_prev + dw, max(w_prev - dw, w_ref))
        limit = max(0.0, inputs.speed_limit)
        braking = abs(v) > limit
        if braking:
            v = math.copysign(limit, v)
        if inputs.turn_limit is None:
            w_lim = cfg.max_angular * min(1.0, limit / cfg.max_linear)
        else:
            w_lim = min(cfg.max_angular, max(0.0, inputs.turn_limit))
        w = min(w_lim, max(-w_lim, w))
        self._command = (v, w)

        kin = cfg.kinematics
        # Braking to a safety limit: the wheel servos' own acceleration limit brakes the
        # robot; the controller's wheel ramp would only add its lag to the stop.
        left, right = kin.limit(*kin.to_wheels(v, w), self._wheels, math.inf if braking else dt)
        self._wheels = (left, right)
        v_out, w_out = kin.to_body(left, right)
        return ControlOutput(
            t=t,
            wheels=WheelCommand(t, left, right),
            velocity=VelocityCommand(t, v_out, w_out),
            mode=mode,
            heading_error=h_e,
            distance_error=p_e,
            heading_reference=h_ref,
            user_speed=user_speed,
            blocked=blocked,
            idle=idle,
        )
