"""The plant of ``ilead navigate``: the simulator with ideal localisation, the recovery
override of the wheel commands, and the start/goal checks on the map."""

from __future__ import annotations

import math

import numpy as np

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.messages import InputMessage, LandmarkFix, Pose2D, WheelCommand
from intelligent_lead.navigation.control import DiffDriveKinematics
from intelligent_lead.navigation.occupancy import OccupancyGrid
from intelligent_lead.navigation.recovery import Recovery
from intelligent_lead.sim.simulation import Simulation
from intelligent_lead.sim.world import World

__all__ = ["IdealLocalisationPlant", "RecoveringPlant", "check_endpoints"]

Point = tuple[float, float]


class IdealLocalisationPlant:
    """The simulator plus a perfect pose fix every ``1/rate_hz`` s (ideal localisation).

    Satisfies :class:`~intelligent_lead.runtime.loop.Plant`. Fixes are due at ``k/rate_hz``
    (k = 0, 1, …); an :meth:`advance` that reaches a due instant ends with the true pose at
    its ``until``, stamped ``until`` (so the one due at 0 goes out with the first call). It
    stands in for the ceiling-landmark camera.

    Args:
        sim: the simulator (built without landmarks).
        rate_hz: fix rate, Hz.
    """

    def __init__(self, sim: Simulation, rate_hz: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ConfigurationError(f"fix rate must be positive, got {rate_hz}")
        self.sim = sim
        self.period = 1.0 / rate_hz
        self._next = 0.0

    def advance(self, until: float) -> list[InputMessage]:
        """Sensor messages up to ``until`` (s), then a true-pose fix when one is due."""
        out = self.sim.advance(until)
        if until + 1e-9 >= self._next:
            pose = self.sim.truth().robot
            out.append(LandmarkFix(t=until, x=pose.x, y=pose.y, yaw=pose.yaw))
            while self._next <= until + 1e-9:
                self._next += self.period
        return out

    def apply(self, command: WheelCommand) -> None:
        """Hold the wheel set-points."""
        self.sim.apply(command)


class RecoveringPlant:
    """The plant, with the wheel commands replaced while a recovery manoeuvre runs."""

    def __init__(
        self, plant: IdealLocalisationPlant, recovery: Recovery, kinematics: DiffDriveKinematics
    ) -> None:
        self.plant = plant
        self.recovery = recovery
        self.kinematics = kinematics

    def advance(self, until: float) -> list[InputMessage]:
        return self.plant.advance(until)

    def apply(self, command: WheelCommand) -> None:
        sim = self.plant.sim
        if self.recovery.active:
            v_w = self.recovery.command(command.t, sim.truth().robot)
            if v_w is not None:
                left, right = self.kinematics.to_wheels(*v_w)
                command = WheelCommand(command.t, left, right)
        self.plant.apply(command)


def check_endpoints(grid: OccupancyGrid, start: Pose2D, goal: Point, robot_radius: float) -> None:
    """Refuse a start or goal outside the map, a goal on an obstacle cell and a start whose
    footprint (radius ``robot_radius`` m) overlaps an obstacle.

    Raises:
        InvalidInputError: with a message naming the point and the problem.
    """
    world = World.from_occupancy(grid)
    for name, (x, y) in (("start", (start.x, start.y)), ("goal", goal)):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidInputError(f"{name} must be finite, got ({x}, {y})")
        cell = grid.world_to_cell(np.array([x, y]))
        if not bool(grid.contains(cell)):
            x0, y0, x1, y1 = world.bounds
            raise InvalidInputError(
                f"{name} ({x}, {y}) is outside the map [{x0:g}, {x1:g}] × [{y0:g}, {y1:g}] m"
            )
        if bool(grid.is_occupied(np.array([x, y]))):
            raise InvalidInputError(f"{name} ({x}, {y}) is inside an obstacle (or unknown cell)")
    if not math.isfinite(start.yaw):
        raise InvalidInputError(f"start yaw must be finite, got {start.yaw}")
    clear = float(world.clearance(np.array([start.x, start.y]))[0])
    if clear < robot_radius:
        raise InvalidInputError(
            f"start ({start.x}, {start.y}) is inside an obstacle for a robot of radius "
            f"{robot_radius} m: the nearest obstacle is {clear:.3f} m away"
        )
