"""Gap-aware VFH+: a second look with a smaller safety distance when the way on is closed.

VFH+ enlarges every cell by ``r_{r+s}`` = robot radius + safety distance (VFH+ eq. 4). A
straight ray is free only when it passes every cell centre of the window by ``r_{r+s}``;
with 0.1 m cells and 5° sectors that closes gaps the robot fits through with room to
spare: the thesis's 0.8 m robot in the 1.3 m gap between a cylinder and a desk (experiment
5.2) sees no valley toward its target, while a near-target candidate (see
:meth:`VFHPlus.evaluate`) appears and disappears as the scan window turns with the robot,
and the choice flips between the target and a wide valley behind it: the robot turns on
the spot for a minute.

:class:`GapAwareVFH` keeps the thesis's VFH+ decision whenever it offers a straight run to
the target. Otherwise it evaluates the same certainty grid once more with the enlargement
``robot radius + gap_safety_distance`` (the valley width tied to the gap the robot's body
actually needs) and takes that decision when it costs less (eq. 10: nearer the target).
Once taken, the gap decision is kept (hysteresis) until the full enlargement opens a free
run to the target again or the gap look finds no direction at all, so the choice cannot
flip between the two views every tick. The speed reduction of the gap decision uses the
measured clearance ahead (VFH's distance factor), so the robot slows in the gap.

**No reversal while the way on is open.** Both looks quantise the scene: 0.1 m cells, 5°
sectors, the robot placed at its cell's centre, and a cell in front of a surface filled by
the scanner's range noise. In a gap a few centimetres wider than ``2 r_{r+s}`` the last
valley toward the gap closes and reopens as the robot crosses a cell border or a noisy
end point lands one cell short; each time the choice swings to a valley behind the robot
and the robot turns half a circle on the spot (at the guide robot's 0.6 rad/s, 5 s) to
turn back when the valley reopens. So a decision that would turn the robot by more than
``reversal`` from its previous choice is checked on the scan's end points themselves:
when the footprint grown by the safety distance (the disc of ``r_{r+s}``, exactly, from
the robot's position) can still travel ``hold_distance`` along the previous direction —
the ``hold_points``-th nearest end point decides, so stray noisy points do not — the
previous direction is kept, slowed by VFH's distance factor on that corridor's clearance.
The reversal goes ahead only once the way on is closed by the scan itself. A decision with
a free straight run to the target (full enlargement) is never held back: it is the way on,
and at a waypoint the route itself may turn by more than ``reversal`` (holding the old
leg's direction there turned the robot away from the next point for seconds).

**Down the middle of the gap.** A valley's direction is quantised to 5° and placed by
cells, so in the gap the robot may run along one side, within the noise of the safety
supervisor's stop zone (``r_{r+s}`` around the robot). While the gap look (or a kept
direction) steers, the direction is refined on the scan: within ``centre_window`` of it,
the direction whose straight corridor of ``hold_distance`` lies farthest from the
``hold_points``-th nearest end point is taken (:func:`corridor_clearances`), which steers
the robot toward the middle of the gap.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import LaserScan, Pose2D
from intelligent_lead.navigation.path_follow import corridor_margin
from intelligent_lead.navigation.vfh import (
    VFHConfig,
    VFHPlus,
    VFHResult,
    window_geometry,
)

__all__ = ["GapAwareVFH", "corridor_clearances", "make_vfh"]


def _best_cost(result: VFHResult) -> float:
    return min((c.cost for c in result.candidates), default=math.inf)


def _free_run_to_target(result: VFHResult) -> bool:
    """True when the target sector is free in the full masked histogram (a straight run
    to the target, not only the near-target view of :meth:`VFHPlus.evaluate`)."""
    n = result.masked.size
    k = round(result.target_direction / (2.0 * math.pi / n)) % n
    return result.chosen is not None and not bool(result.masked[k])


def corridor_clearances(
    points: NDArray[np.float64],
    origin: tuple[float, float],
    directions: NDArray[np.float64],
    length: float,
    k: int,
) -> NDArray[np.float64]:
    """For each direction (world rad), the ``k``-th smallest distance of ``points`` (N×2)
    from the segment of ``length`` m from ``origin`` along it, m (``inf`` with fewer than
    ``k`` points)."""
    if points.shape[0] < k:
        return np.full(directions.shape, np.inf)
    ux, uy = np.cos(directions)[:, None], np.sin(directions)[:, None]
    rx = (points[:, 0] - origin[0])[None, :]
    ry = (points[:, 1] - origin[1])[None, :]
    along = np.clip(rx * ux + ry * uy, 0.0, length)
    d = np.hypot(rx - along * ux, ry - along * uy)
    out: NDArray[np.float64] = np.partition(d, k - 1, axis=1)[:, k - 1]
    return out


class GapAwareVFH(VFHPlus):
    """VFH+ with a gap-aware second evaluation (see the module docstring).

    Args:
        config: parameters; ``gap_safety_distance`` must be set.
        reversal: a change of choice larger than this is checked on the scan, rad.
        hold_distance: free travel along the previous direction that keeps it, m.
        hold_points: end points inside that corridor that close it.
        centre_window: the gap direction is refined within this of VFH's choice, rad.
    """

    def __init__(
        self,
        config: VFHConfig,
        reversal: float = math.pi / 2,
        hold_distance: float = 0.5,
        hold_points: int = 3,
        centre_window: float = math.radians(15.0),
    ) -> None:
        super().__init__(config)
        if config.gap_safety_distance is None:
            raise ConfigurationError("GapAwareVFH needs gap_safety_distance")
        if not (0.0 < reversal <= math.pi):
            raise ConfigurationError(f"reversal must be in (0, π], got {reversal}")
        if not (math.isfinite(hold_distance) and hold_distance > 0):
            raise ConfigurationError(f"hold_distance must be positive, got {hold_distance}")
        if hold_points < 1:
            raise ConfigurationError(f"hold_points must be ≥ 1, got {hold_points}")
        self.reversal = reversal
        self.hold_distance = hold_distance
        self.hold_points = hold_points
        if not (0.0 <= centre_window < math.pi / 2):
            raise ConfigurationError(f"centre_window must be in [0, π/2), got {centre_window}")
        self.centre_window = centre_window
        self._points: NDArray[np.float64] | None = None
        self._position: tuple[float, float] | None = None
        self._last_choice: float | None = None
        self.holds = 0
        self._full_config = config
        self._full_geometry = self.geometry
        self._gap_config = replace(
            config, safety_distance=config.gap_safety_distance, gap_safety_distance=None
        )
        self._gap_geometry = window_geometry(self._gap_config)
        self._gap_binary = self._binary.copy()
        self._in_gap = False

    def reset(self) -> None:
        """Forget the grid, both hysteresis states and the previous choice."""
        super().reset()
        self._gap_binary[:] = False
        self._in_gap = False
        self._last_choice = None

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

    @property
    def in_gap(self) -> bool:
        """True while the gap-aware decision is the one in use."""
        return self._in_gap

    def evaluate(
        self,
        t: float,
        heading: float,
        target_direction: float,
        speed: float,
        target_distance: float = math.inf,
    ) -> VFHResult:
        """One decision: VFH+ with the full enlargement, or the gap look (module docstring)."""
        full = super().evaluate(t, heading, target_direction, speed, target_distance)
        full_previous = self._previous
        if _free_run_to_target(full):
            # a straight run to the target is the way on itself: no earlier direction is
            # kept against it (after a waypoint switch the route may turn by 90° or more)
            self._in_gap = False
            self._last_choice = full.chosen
            return full
        full_binary = self._binary
        self.config, self.geometry, self._binary = (
            self._gap_config,
            self._gap_geometry,
            self._gap_binary,
        )
        try:
            gap = super().evaluate(t, heading, target_direction, speed, target_distance)
        finally:
            self._gap_binary = self._binary
            self.config, self.geometry, self._binary = (
                self._full_config,
                self._full_geometry,
                full_binary,
            )
        if gap.chosen is None:
            self._in_gap = False
        elif self._in_gap or full.chosen is None or _best_cost(gap) < _best_cost(full):
            self._in_gap = True
        if self._in_gap:
            return self._no_reversal(gap, centre=True)
        self._previous = full_previous
        return self._no_reversal(full, centre=False)

    def _centred(self, result: VFHResult) -> VFHResult:
        """``result`` steered down the middle of the gap (module docstring)."""
        if result.chosen is None or self._points is None or self.centre_window <= 0:
            return result
        assert self._position is not None
        offsets = np.linspace(-self.centre_window, self.centre_window, 31)
        clear = corridor_clearances(
            self._points,
            self._position,
            result.chosen + offsets,
            self.hold_distance,
            self.hold_points,
        )
        if not np.isfinite(clear).any():
            return result
        # the widest corridor; of equal ones the nearest to VFH's own choice
        best = int(np.lexsort((np.abs(offsets), -clear))[0])
        chosen = math.remainder(result.chosen + float(offsets[best]), 2.0 * math.pi)
        return replace(result, chosen=chosen)

    def _no_reversal(self, result: VFHResult, centre: bool) -> VFHResult:
        """``result``, or the previous direction while the scan keeps its way open
        (module docstring); refined toward the gap's middle when ``centre``."""
        last = self._last_choice
        turn = (
            math.pi
            if result.chosen is None or last is None
            else abs(math.remainder(result.chosen - last, 2.0 * math.pi))
        )
        if last is None or turn <= self.reversal or self._points is None:
            if centre:
                result = self._centred(result)
            self._last_choice = result.chosen
            return result
        assert self._position is not None
        cfg = self.config
        px, py = self._position
        end = (px + self.hold_distance * math.cos(last), py + self.hold_distance * math.sin(last))
        margin = corridor_margin(
            self._points, (px, py), end, cfg.enlargement_radius, self.hold_points
        )
        if margin < 0:
            self._last_choice = result.chosen
            return result
        self.holds += 1
        # VFH's distance factor on the corridor's clearance beyond the robot radius
        clearance = margin + cfg.safety_distance
        f = (clearance - cfg.stop_clearance) / (cfg.slow_clearance - cfg.stop_clearance)
        self._previous = (last / cfg.sector_width) % cfg.sectors
        held = self._centred(
            replace(result, chosen=last, speed_factor=float(min(1.0, max(0.0, f))))
        )
        self._last_choice = held.chosen
        return held


def make_vfh(config: VFHConfig) -> VFHPlus:
    """The thesis's VFH+, or :class:`GapAwareVFH` when ``config.gap_safety_distance`` is set."""
    if config.gap_safety_distance is None:
        return VFHPlus(config)
    return GapAwareVFH(config)
