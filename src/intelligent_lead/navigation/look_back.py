"""Looking back for a user the skeleton camera has lost while the lead is still held.

The skeleton camera sees about a third of what a person does (thesis §6.3 names a pan/tilt
mount as future work). After a sharp turn the user can stand outside its view while the
robot is stopped for USER_LOST, and nothing would change. The lead still knows where the
hand is (forward kinematics of the absolute encoders), so once the robot has stopped it
turns on the spot, slowly, until the hand is straight behind it and the tracker can find
the user again. A round robot turning on the spot sweeps no new floor.

The turn is an exception to the USER_LOST hold, and it is kept narrow:

* it starts only after the robot has stood still for ``delay`` s, so losing the user always
  stops the robot first, within the supervisor's latency;
* it runs only while nothing but USER_LOST (and the obstacle stop zone, which allows a turn
  on the spot) holds the robot: a released lead, a stale sensor or an operator stop keeps
  the robot still;
* its rate ramps up at ``angular_accel`` from standstill;
* it is **one look per loss**: it turns at most the hand's bearing error at its start plus
  ``tolerance`` (never more than half a turn), then the robot stays still until the user is
  found again. Encoders that do not follow the turn (a stuck encoder, a board that repeats
  its last frame) therefore cannot spin the robot for ever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import StopReason

__all__ = ["LOOK_BACK_ALLOWED", "LookBack", "LookBackConfig"]

LOOK_BACK_ALLOWED = frozenset({StopReason.USER_LOST, StopReason.OBSTACLE_IN_STOP_ZONE})
"""The stop reasons under which the look-back may turn the robot on the spot."""


@dataclass(frozen=True, slots=True)
class LookBackConfig:
    """Look-back parameters.

    Attributes:
        rate: turn rate on the spot, rad/s (0 disables the look-back).
        tolerance: the look ends once the hand is within this bearing of straight behind, rad.
        delay: standstill before the look starts, s.
        angular_accel: ramp of the turn rate from standstill, rad/s².
        standstill_speed: |v| (m/s) and |ω| (rad/s) below which the robot counts as still.
    """

    rate: float = 0.3
    tolerance: float = math.radians(10.0)
    delay: float = 0.5
    angular_accel: float = 1.0
    standstill_speed: float = 0.02

    def __post_init__(self) -> None:
        for name in ("rate", "tolerance", "delay", "angular_accel", "standstill_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigurationError(f"look-back {name} must be finite and ≥ 0, got {value}")
        if self.rate > 0.0 and (self.angular_accel == 0.0 or self.tolerance == 0.0):
            raise ConfigurationError("look-back angular_accel and tolerance must be > 0")


class LookBack:
    """One look per loss of the user; call :meth:`rate` every control tick."""

    def __init__(self, config: LookBackConfig) -> None:
        self.config = config
        self._t: float | None = None
        self._still_since: float | None = None
        self._started: float | None = None
        self._budget = 0.0
        self._turned = 0.0
        self._last_rate = 0.0
        self._spent = False

    def rate(
        self,
        t: float,
        lost: bool,
        held: frozenset[StopReason],
        velocity: tuple[float, float],
        error: float,
    ) -> float | None:
        """The turn rate on the spot at ``t`` (rad/s), or None to leave the robot to the
        controller and the supervisor.

        Args:
            t: control time, s.
            lost: the camera has lost the user while the lead is held and the hand's
                position is known (the caller checks the lead's state, the force sensor
                and fresh encoders).
            held: the safety supervisor's held stop reasons.
            velocity: measured (v, ω), m/s and rad/s.
            error: the hand's bearing from straight behind the robot, rad (positive:
                turning counter-clockwise brings it behind); NaN when unknown.
        """
        cfg = self.config
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        self._t = t
        # the angle turned since the last tick, at the rate commanded then
        self._turned += abs(self._last_rate) * dt
        self._last_rate = 0.0
        if not lost:
            # the user is back (or the lead is released): the next loss gets a new look
            self._reset()
            self._spent = False
            return None
        if cfg.rate == 0.0 or self._spent or not math.isfinite(error):
            self._reset()
            return None
        if StopReason.USER_LOST not in held or not held <= LOOK_BACK_ALLOWED:
            self._reset()
            return None
        if self._started is None:
            still = abs(velocity[0]) < cfg.standstill_speed and (
                abs(velocity[1]) < cfg.standstill_speed
            )
            if not still:
                self._still_since = None
                return None
            if self._still_since is None:
                self._still_since = t
            if t - self._still_since < cfg.delay:
                return None
            if abs(error) < cfg.tolerance:
                return None
            self._started = t
            self._budget = min(math.pi, abs(error) + cfg.tolerance)
            self._turned = 0.0
            return 0.0
        if abs(error) < 0.5 * cfg.tolerance or self._turned >= self._budget:
            self._spent = True
            self._reset()
            return 0.0
        ramp = cfg.angular_accel * (t - self._started)
        self._last_rate = math.copysign(min(cfg.rate, ramp, 1.5 * abs(error)), error)
        return self._last_rate

    def _reset(self) -> None:
        self._still_since = None
        self._started = None
