"""Recovery behaviours of an autonomous run: back up, rotate toward the path, replan.

When the progress watch (:class:`~intelligent_lead.navigation.replanning.ProgressWatch`)
reports a stall — VFH+ blocked, or dithering in front of a gap — the robot runs one
:class:`Recovery` manoeuvre before the caller replans from the new pose:

1. **Back up** ``back_up_distance`` m straight back at ``back_up_speed`` m/s, when the
   footprint swept backwards stays clear on the known map inflated by the robot radius
   plus ``rear_margin`` (the scanner sees 270°, not behind the robot; the map is the
   robot's knowledge of that floor). Skipped when the floor behind is not clear.
2. **Rotate** on the spot at ``rotate_rate`` rad/s toward ``face`` (the direction of the
   new path), until within ``rotate_tolerance``. A round robot turning on the spot sweeps
   no new floor.

Each phase ends after ``phase_timeout`` s at the latest. The manoeuvre gives body
velocity commands ``(v, ω)``; the caller turns them into wheel commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import Pose2D
from intelligent_lead.navigation.occupancy import OccupancyGrid, inflate_footprint

__all__ = ["Recovery", "RecoveryConfig", "RecoveryPhase", "rear_is_clear"]


class RecoveryPhase(Enum):
    """Where a recovery manoeuvre is."""

    BACK_UP = "back_up"
    ROTATE = "rotate"
    DONE = "done"


@dataclass(frozen=True, slots=True)
class RecoveryConfig:
    """Recovery parameters (m, s, rad).

    Attributes:
        back_up_distance: how far to reverse, m.
        back_up_speed: reversing speed, m/s.
        rear_margin: clearance kept beyond the robot radius while reversing, m.
        rotate_rate: turning rate on the spot, rad/s.
        rotate_tolerance: the rotation ends this close to the direction, rad.
        phase_timeout: longest duration of one phase, s.
    """

    back_up_distance: float = 0.3
    back_up_speed: float = 0.15
    rear_margin: float = 0.05
    rotate_rate: float = 0.8
    rotate_tolerance: float = math.radians(10.0)
    phase_timeout: float = 4.0

    def __post_init__(self) -> None:
        for name in (
            "back_up_distance",
            "back_up_speed",
            "rotate_rate",
            "rotate_tolerance",
            "phase_timeout",
        ):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"{name} must be positive, got {v}")
        if not (math.isfinite(self.rear_margin) and self.rear_margin >= 0):
            raise ConfigurationError(f"rear_margin must be ≥ 0, got {self.rear_margin}")


def rear_is_clear(
    inflated: OccupancyGrid, pose: Pose2D, distance: float, step: float | None = None
) -> bool:
    """True when the base origin can move ``distance`` m straight back from ``pose``
    through cells free in ``inflated`` (the map grown by the robot radius and a margin)."""
    step = inflated.resolution / 2 if step is None else step
    s = np.arange(0.0, distance + 1e-9, step)
    pts = np.stack([pose.x - s * math.cos(pose.yaw), pose.y - s * math.sin(pose.yaw)], axis=1)
    inside = inflated.contains(inflated.world_to_cell(pts))
    return bool(np.all(inside)) and not bool(np.any(inflated.is_occupied(pts)))


class Recovery:
    """One back-up-and-rotate manoeuvre (module docstring).

    Args:
        config: parameters.
        grid: the known map (bare); blocked here where the disc of ``robot_radius +
            rear_margin`` would overlap an obstacle cell.
        robot_radius: footprint radius, m.
    """

    def __init__(self, config: RecoveryConfig, grid: OccupancyGrid, robot_radius: float) -> None:
        self.config = config
        self._inflated = inflate_footprint(grid, robot_radius + config.rear_margin)
        self.phase = RecoveryPhase.DONE
        self._face = 0.0
        self._phase_t = 0.0
        self._origin = (0.0, 0.0)
        self.count = 0

    @property
    def active(self) -> bool:
        """True while a manoeuvre runs."""
        return self.phase is not RecoveryPhase.DONE

    def start(self, t: float, pose: Pose2D, face: float) -> None:
        """Begin a manoeuvre at ``t`` from ``pose``, ending facing ``face`` (world rad)."""
        self.count += 1
        self._face = face
        self._phase_t = t
        self._origin = (pose.x, pose.y)
        clear = rear_is_clear(self._inflated, pose, self.config.back_up_distance)
        self.phase = RecoveryPhase.BACK_UP if clear else RecoveryPhase.ROTATE

    def command(self, t: float, pose: Pose2D) -> tuple[float, float] | None:
        """Body velocity ``(v m/s, ω rad/s)`` at ``t``, or None once the manoeuvre is over."""
        cfg = self.config
        if self.phase is RecoveryPhase.BACK_UP:
            moved = math.dist(self._origin, (pose.x, pose.y))
            if moved < cfg.back_up_distance and t - self._phase_t < cfg.phase_timeout:
                return (-cfg.back_up_speed, 0.0)
            self.phase, self._phase_t = RecoveryPhase.ROTATE, t
        if self.phase is RecoveryPhase.ROTATE:
            error = math.remainder(self._face - pose.yaw, 2.0 * math.pi)
            if abs(error) > cfg.rotate_tolerance and t - self._phase_t < cfg.phase_timeout:
                return (0.0, math.copysign(cfg.rotate_rate, error))
            self.phase = RecoveryPhase.DONE
        return None
