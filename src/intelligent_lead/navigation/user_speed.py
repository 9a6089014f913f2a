"""The user's walking speed estimated from the robot's speed and the lead's O_D (thesis §4.2).

The user walks behind the robot: with robot speed ``v`` and user speed ``u`` along the
robot's heading, ``dO_D/dt = v − u``, so ``u = v − dO_D/dt``. The derivative is a finite
difference over a short sliding ``window`` (the oldest valid sample within it; the robot
speed is averaged over the same samples, so both terms describe the same interval), then
low-pass filtered (first order, time constant ``time_constant``). A window of a few O_D
samples suppresses the skeleton's noise without the lag of a long filter: the estimate
follows a user speeding up with about ``window / 2 + time_constant`` of delay.
"""

from __future__ import annotations

import math
from collections import deque

from intelligent_lead.errors import ConfigurationError, TimestampError
from intelligent_lead.messages import LeadOutput, UserState

__all__ = ["UserSpeedEstimator", "has_user_distance", "lead_base_speed_from_user"]


def has_user_distance(lead: LeadOutput | None) -> bool:
    """True when ``lead`` carries a usable O_D (a user is there and O_D is finite)."""
    return (
        lead is not None and lead.state != UserState.NO_USER and math.isfinite(lead.user_distance)
    )


def lead_base_speed_from_user(
    user: tuple[float, float], lead_base_offset: tuple[float, float], v: float, w: float
) -> float:
    """The lead base's speed away from the user along the user–lead-base line, m/s.

    ``u = v − dO_D/dt`` holds only with the user straight behind the robot. Turned by β
    against the line from the user, the robot's forward speed moves the lead base away
    from the user by ``v cos β`` only, and its yaw rate swings the base (mounted off the
    axle) along the line too: the base's velocity in base_link is
    ``(v − ω·o_y, ω·o_x)``, and its part away from the user is that velocity projected on
    the unit vector from the user to the base. Without this, a robot turned across the
    user's line reads its own speed as the user's, and a feed-forward of it pushes the
    robot faster and faster (each km/h it gains is credited to the user).

    Args:
        user: the user's horizontal position in ``lead_base`` (x right, y forward), m: the
            point whose norm is O_D (4.9), the mean of the shoulders and torso (not the
            wrist: the hand holding the lead is off to the side of a user straight behind).
        lead_base_offset: (x, y) of the lead base in base_link, m.
        v, w: the robot's forward speed (m/s) and yaw rate (rad/s, CCW).

    Returns:
        The speed, m/s; ``v`` itself when the user sits on the base (no direction).
    """
    wx, wy = user
    ox, oy = lead_base_offset
    # lead_base (x right, y forward) → base_link (x forward, y left): the user relative to
    # the base is (wy, −wx); the unit vector from the user to the base is its opposite
    n = math.hypot(wx, wy)
    if not n > 1e-6:
        return v
    ex, ey = -wy / n, wx / n
    return (v - w * oy) * ex + (w * ox) * ey


class UserSpeedEstimator:
    """Filtered ``u = v − dO_D/dt``.

    Args:
        time_constant: low-pass time constant, s (0 = no filtering).
        max_gap: a gap between valid samples longer than this (s) restarts the estimate.
        window: baseline of the finite difference, s (0 = consecutive samples).
    """

    def __init__(
        self, time_constant: float = 0.3, max_gap: float = 0.5, window: float = 0.0
    ) -> None:
        if not (math.isfinite(time_constant) and time_constant >= 0):
            raise ConfigurationError(f"time_constant must be ≥ 0, got {time_constant}")
        if not (math.isfinite(max_gap) and max_gap > 0):
            raise ConfigurationError(f"max_gap must be positive, got {max_gap}")
        if not (math.isfinite(window) and window >= 0):
            raise ConfigurationError(f"window must be ≥ 0, got {window}")
        self.time_constant = time_constant
        self.max_gap = max_gap
        self.window = window
        self._samples: deque[tuple[float, float, float]] = deque()
        self._speed: float | None = None
        self._t: float | None = None

    @property
    def speed(self) -> float | None:
        """Latest estimate, m/s, or None before two valid samples."""
        return self._speed

    def reset(self) -> None:
        """Forget the history."""
        self._samples.clear()
        self._speed = None

    def update(
        self,
        t: float,
        user_distance: float,
        robot_speed: float,
        lead_base_speed: float = math.nan,
    ) -> float | None:
        """Fold in O_D (m) at time ``t`` (s) with the robot's speed away from the user:
        ``lead_base_speed`` (m/s, :func:`lead_base_speed_from_user`), or where that is NaN
        (unknown) the forward speed ``robot_speed``, which it is for a user straight behind.

        A non-finite O_D is skipped (the estimate is kept until ``max_gap``).
        """
        if math.isfinite(lead_base_speed):
            robot_speed = lead_base_speed
        if self._t is not None and t < self._t:
            raise TimestampError(f"user speed estimator: time went backwards ({t})")
        self._t = t
        samples = self._samples
        if not (math.isfinite(user_distance) and math.isfinite(robot_speed)):
            if samples and t - samples[-1][0] > self.max_gap:
                self.reset()
            return self._speed
        if not samples or t - samples[-1][0] > self.max_gap:
            self.reset()
            samples.append((t, user_distance, robot_speed))
            return None
        last_t = samples[-1][0]
        if t - last_t <= 0:
            return self._speed
        samples.append((t, user_distance, robot_speed))
        # keep the newest sample at or before t − window as the difference's base
        while len(samples) > 2 and t - samples[1][0] >= self.window - 1e-9:
            samples.popleft()
        t0, d0, _ = samples[0]
        mean_v = sum(s[2] for s in list(samples)[1:]) / (len(samples) - 1)
        raw = mean_v - (user_distance - d0) / (t - t0)  # u = v − dO_D/dt
        if self._speed is None:
            self._speed = raw
        else:
            dt = t - last_t
            k = dt / (self.time_constant + dt) if self.time_constant > 0 else 1.0
            self._speed += k * (raw - self._speed)
        return self._speed
