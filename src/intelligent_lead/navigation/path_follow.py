"""VFH+ with a fallback that follows the global path through gaps VFH+ rejects.

VFH+ (:mod:`~intelligent_lead.navigation.vfh`, thesis §4.2) enlarges every certainty cell
by ``r_{r+s}`` and quantises the window into 0.1 m cells and 5° sectors; a gap narrower
than about ``2 r_{r+s}`` plus a cell shows as blocked, although the robot disc fits
through it. In dense clutter (the BARN benchmark: cylinders of 0.075 m radius on a
0.15 m lattice) such gaps are the only way through, and plain VFH+ turns away from them
or stops. :class:`PathFallbackVFH` keeps VFH+ as the local method and adds one rule,
decided on the actual gap geometry of the newest scan rather than on the histogram:

* The A* path of the known map (:func:`~intelligent_lead.navigation.replanning.
  plan_with_fallbacks`, cell centres) is the reference. Its **lookahead point** is
  ``lookahead`` m along the path from the path point nearest to the robot.
* VFH+ is asked for a direction toward the lookahead point. When its choice lies within
  ``agree_tolerance`` of that direction, VFH+ steers (the thesis's behaviour).
* Otherwise, when the straight **corridor** from the robot to the lookahead point — the
  robot disc swept along it, ``robot_radius`` wide on each side (the footprint itself) —
  holds fewer than ``min_points`` laser end points, the robot follows the path instead:
  the chosen direction is the lookahead direction and the speed factor falls with the gap
  margin, from 1 at ``slow_margin`` to ``min_speed_factor`` at contact. The gap margin is
  the ``min_points``-th smallest distance of an end point from the corridor's centre
  line, less the robot radius: up to ``min_points − 1`` stray points (range noise on a
  gap's edge) neither close a gap the robot fits nor count toward its margin, and a gap
  narrower than the footprint is refused (an obstacle of the scanner's resolution is hit
  by many beams).
* When the corridor is not clear either, VFH+'s own decision stands (possibly blocked:
  the controller turns on the spot toward the target and the run's progress watch
  starts a recovery).
* **Admissible speed**, whichever steers: the robot moves along its current heading
  while it turns toward the chosen direction and needs ``v² / 2a`` to stop. The free
  travel of the footprint straight along the heading and along the chosen direction
  (:func:`sweep_distance`, robust to the same stray points) less ``stop_buffer`` and the
  distance covered in ``reaction_time`` caps the speed at ``√(2 a d)`` (the dynamic
  window's admissible velocities), so the footprint never grazes an obstacle while the
  robot swings onto the path.

**Known obstacles.** Up to ``min_points − 1`` laser points are taken for noise, so an
obstacle that reaches into the footprint's band by a few millimetres — a cell corner
seen by one or two beams — would be ignored. With a map (:meth:`PathFallbackVFH.
set_known_obstacles`, the outline of its obstacle cells,
:func:`~intelligent_lead.navigation.occupancy.obstacle_outline`) both tests also take
every outline point near the robot, without noise and none ignored: the laser adds the
obstacles the map does not hold, the map keeps the footprint clear of the ones it does.

:attr:`PathFallbackVFH.fallback_ticks` counts the decisions the fallback made.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.messages import LaserScan, Pose2D
from intelligent_lead.navigation.vfh import VFHConfig, VFHPlus, VFHResult

__all__ = [
    "PathFallbackVFH",
    "PathFollowConfig",
    "corridor_margin",
    "lookahead_point",
    "sweep_distance",
]

Point = tuple[float, float]
FloatArray = NDArray[np.float64]

_KNOWN_REACH = 1.0
"""m beyond lookahead + radius within which known outline points are tested (the
admissible speed of 1 m/s at 1 m/s² needs 0.5 m)."""


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@dataclass(frozen=True, slots=True)
class PathFollowConfig:
    """Parameters of the path fallback (m, rad, s).

    Attributes:
        lookahead: distance along the path to the point followed, m.
        agree_tolerance: VFH+ steers while its choice is this close to the path, rad.
        min_points: end points inside the footprint's corridor that close it (fewer are
            taken for range noise).
        slow_margin: gap margin from which on the fallback drives at full speed, m.
        min_speed_factor: speed factor at zero margin.
        search_window: path points searched ahead of the last nearest one.
        cruise_speed: the speed a speed factor of 1 commands, m/s.
        deceleration: braking deceleration of the drive, m/s².
        stop_buffer: clearance the admissible speed keeps when stopped, m.
        reaction_time: time from a decision to the drive braking, s.
    """

    lookahead: float = 0.35
    agree_tolerance: float = math.radians(10.0)
    min_points: int = 3
    slow_margin: float = 0.3
    min_speed_factor: float = 0.2
    search_window: int = 60
    cruise_speed: float = 0.5
    deceleration: float = 1.0
    stop_buffer: float = 0.03
    reaction_time: float = 0.1

    def __post_init__(self) -> None:
        for name in (
            "lookahead",
            "slow_margin",
            "min_speed_factor",
            "cruise_speed",
            "deceleration",
        ):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"{name} must be positive, got {v}")
        if not (0 <= self.agree_tolerance <= math.pi):
            raise ConfigurationError("agree_tolerance must be in [0, π]")
        for name in ("stop_buffer", "reaction_time"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ConfigurationError(f"{name} must be ≥ 0, got {v}")
        if self.min_points < 1 or self.search_window < 1:
            raise ConfigurationError("min_points and search_window must be ≥ 1")
        if self.min_speed_factor > 1:
            raise ConfigurationError("min_speed_factor must be ≤ 1")

    def admissible_factor(self, free: float, speed: float) -> float:
        """Speed factor ``√(2 a d) / cruise_speed`` (≤ 1) for a free travel of ``free`` m
        at the current ``speed`` (m/s): ``d = free − stop_buffer − |speed| ·
        reaction_time``, 0 when that is not positive."""
        if not math.isfinite(free):
            return 1.0
        d = free - self.stop_buffer - abs(speed) * self.reaction_time
        if d <= 0:
            return 0.0
        return min(1.0, math.sqrt(2.0 * self.deceleration * d) / self.cruise_speed)


def lookahead_point(
    path: FloatArray, position: Point, lookahead: float, start_index: int = 0, window: int = 0
) -> tuple[Point, int]:
    """The point ``lookahead`` m along ``path`` (N×2) from the vertex nearest to
    ``position``, and that vertex's index.

    The nearest vertex is searched in ``[start_index, start_index + window]`` (the whole
    path from ``start_index`` when ``window`` is 0), so a path that passes near itself is
    not short-cut. The path's last point when it ends sooner.
    """
    n = path.shape[0]
    if n == 0:
        raise InvalidInputError("path must not be empty")
    lo = min(max(0, start_index), n - 1)
    hi = n if window <= 0 else min(n, lo + window + 1)
    seg = path[lo:hi]
    k = lo + int(np.argmin(np.hypot(seg[:, 0] - position[0], seg[:, 1] - position[1])))
    left = lookahead
    i = k
    while i < n - 1:
        step = float(np.hypot(*(path[i + 1] - path[i])))
        if step >= left:
            f = left / step if step > 0 else 0.0
            p = path[i] + f * (path[i + 1] - path[i])
            return (float(p[0]), float(p[1])), k
        left -= step
        i += 1
    return (float(path[-1, 0]), float(path[-1, 1])), k


def _kth(values: FloatArray, k: int) -> float:
    """The ``k``-th smallest of ``values`` (1-based), ``inf`` with fewer."""
    if values.size < k:
        return math.inf
    return float(np.partition(values, k - 1)[k - 1])


def corridor_margin(
    points: FloatArray, start: Point, end: Point, half_width: float, min_points: int
) -> float:
    """Gap margin of the straight corridor from ``start`` to ``end`` among ``points`` (N×2).

    Returns the ``min_points``-th smallest distance of a point from the segment, less
    ``half_width`` (the ``min_points − 1`` nearer ones are taken for noise), or ``-inf``
    when ``min_points`` or more points lie within ``half_width`` of the segment (the
    corridor is closed); ``inf`` with fewer than ``min_points`` points.
    """
    if points.shape[0] == 0:
        return math.inf
    a = np.asarray(start, dtype=np.float64)
    b = np.asarray(end, dtype=np.float64)
    ab = b - a
    denom = float(ab @ ab)
    rel = points - a
    s = np.clip(rel @ ab / denom, 0.0, 1.0) if denom > 0 else np.zeros(points.shape[0])
    d = np.hypot(rel[:, 0] - s * ab[0], rel[:, 1] - s * ab[1])
    kth = _kth(d, min_points)
    if kth < half_width:
        return -math.inf
    return kth - half_width


def sweep_distance(
    points: FloatArray, origin: Point, direction: float, radius: float, min_points: int
) -> float:
    """How far a disc of ``radius`` at ``origin`` moves straight along ``direction``
    (world rad) before it touches the ``min_points``-th of ``points`` (N×2), m.

    A point at ``a`` m along the direction and ``l`` m to its side (``|l| < radius``) is
    touched after ``a − √(radius² − l²)`` (0 when the disc already overlaps it and it
    does not lie wholly behind); points the disc passes by or has left behind do not
    count. ``inf`` when fewer than ``min_points`` points are in the way.
    """
    if points.shape[0] == 0:
        return math.inf
    ux, uy = math.cos(direction), math.sin(direction)
    rx = points[:, 0] - origin[0]
    ry = points[:, 1] - origin[1]
    along = rx * ux + ry * uy
    side = -rx * uy + ry * ux
    half = np.sqrt(np.maximum(radius * radius - side * side, 0.0))
    in_way = (np.abs(side) < radius) & (along + half > 0.0)
    touch = np.maximum(along[in_way] - half[in_way], 0.0)
    return _kth(touch, min_points)


class PathFallbackVFH(VFHPlus):
    """VFH+ that follows the global path through gaps VFH+ rejects (module docstring).

    Args:
        config: VFH+ parameters (its ``robot_radius`` is the footprint the corridor sweeps).
        follow: fallback parameters.
    """

    def __init__(self, config: VFHConfig, follow: PathFollowConfig | None = None) -> None:
        super().__init__(config)
        self.follow = follow if follow is not None else PathFollowConfig()
        self._path: FloatArray | None = None
        self._index = 0
        self._points = np.zeros((0, 2))
        self._position: Point | None = None
        self.fallback_ticks = 0
        self.decisions = 0
        self._known: FloatArray | None = None
        self._near_known = np.zeros((0, 2))

    def set_known_obstacles(self, points: FloatArray | None) -> None:
        """Outline points (N×2, world, m) of the known obstacles; None: the laser only."""
        if points is None:
            self._known = None
            return
        arr = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError("known obstacle points must be finite")
        self._known = arr

    def _nearby_known(self) -> None:
        """The known outline points within reach of this tick's tests."""
        if self._known is None or self._position is None:
            self._near_known = np.zeros((0, 2))
            return
        reach = self.follow.lookahead + self.config.robot_radius + _KNOWN_REACH
        px, py = self._position
        k = self._known
        near = (np.abs(k[:, 0] - px) < reach) & (np.abs(k[:, 1] - py) < reach)
        self._near_known = k[near]

    def set_path(self, path: Sequence[Point] | None) -> None:
        """Follow ``path`` (world (x, y) points, m) from now on; None: plain VFH+."""
        if path is None or len(path) == 0:
            self._path = None
        else:
            arr = np.asarray(path, dtype=np.float64).reshape(-1, 2)
            if not np.all(np.isfinite(arr)):
                raise InvalidInputError("path points must be finite")
            self._path = arr
        self._index = 0

    def update_grid(
        self, scan: LaserScan, pose: Pose2D, laser_pose_in_base: tuple[float, float, float]
    ) -> None:
        """VFH+'s grid update; also keeps the scan's end points in the world frame."""
        super().update_grid(scan, pose, laser_pose_in_base)
        r = scan.ranges
        ok = np.isfinite(r) & (r >= scan.range_min) & (r < scan.range_max)
        lx, ly, lyaw = laser_pose_in_base
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        ox = pose.x + c * lx - s * ly
        oy = pose.y + s * lx + c * ly
        a = scan.angles[ok] + pose.yaw + lyaw
        self._points = np.stack([ox + r[ok] * np.cos(a), oy + r[ok] * np.sin(a)], axis=1)
        self._position = (pose.x, pose.y)

    def evaluate(
        self,
        t: float,
        heading: float,
        target_direction: float,
        speed: float,
        target_distance: float = math.inf,
    ) -> VFHResult:
        """VFH+ toward the path's lookahead point, or the path itself (module docstring)."""
        if self._path is None or self._position is None:
            return super().evaluate(t, heading, target_direction, speed, target_distance)
        f = self.follow
        look, self._index = lookahead_point(
            self._path, self._position, f.lookahead, self._index, f.search_window
        )
        px, py = self._position
        dist = math.dist(look, (px, py))
        if dist < 1e-6:
            return super().evaluate(t, heading, target_direction, speed, target_distance)
        along = math.atan2(look[1] - py, look[0] - px)
        self._nearby_known()
        result = super().evaluate(t, heading, along, speed, dist)
        self.decisions += 1
        if result.chosen is not None and abs(_wrap(result.chosen - along)) <= f.agree_tolerance:
            return self._admissible(result, heading, speed)
        radius = self.config.robot_radius
        margin = min(
            corridor_margin(self._points, (px, py), look, radius, f.min_points),
            corridor_margin(self._near_known, (px, py), look, radius, 1),
        )
        if not math.isfinite(margin) and margin < 0:
            return self._admissible(result, heading, speed)
        factor = min(1.0, max(f.min_speed_factor, margin / f.slow_margin))
        self.fallback_ticks += 1
        return self._admissible(
            replace(result, chosen=_wrap(along), speed_factor=factor), heading, speed
        )

    def _admissible(self, result: VFHResult, heading: float, speed: float) -> VFHResult:
        """``result`` with its speed factor capped by the admissible speed (module
        docstring)."""
        if self._position is None or result.chosen is None:
            return result
        f = self.follow
        radius = self.config.robot_radius
        free = math.inf
        directions = (
            (heading,)
            if abs(_wrap(result.chosen - heading)) <= 1e-6
            else (
                heading,
                result.chosen,
            )
        )
        for direction in directions:
            free = min(
                free,
                sweep_distance(self._points, self._position, direction, radius, f.min_points),
                sweep_distance(self._near_known, self._position, direction, radius, 1),
            )
        cap = f.admissible_factor(free, speed)
        if cap >= result.speed_factor:
            return result
        return replace(result, speed_factor=cap)
