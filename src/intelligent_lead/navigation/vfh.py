"""VFH+ obstacle avoidance (Ulrich & Borenstein, ICRA 1998) as used by thesis §4.2.

Stages (thesis §4.2), each a pure function on arrays so that it can be tested and plotted:

1. **Certainty grid** of the active window: ``window_cells`` × ``window_cells`` cells
   (33 × 33 of 0.1 m in the thesis), world-axis aligned, centred on the robot's cell and
   shifted by whole cells as the robot moves. Each scan adds ``certainty_increment`` to the
   cells holding a beam end point and subtracts ``certainty_decrement`` from the cells a
   beam passed through (HIMM-style, clipped to ``[0, certainty_max]``). Only beams inside
   ``scan_fov`` are used (the thesis uses −90°…+90° of the 270° scanner).
2. **Obstacle vectors**: ``m = c² (a − b d²)`` with ``a − b d_max² = 1``, direction ``β``
   from the robot's cell to the cell (VFH+ eq. 1–2).
3. **Primary polar histogram** ``H^p_k = Σ m h'`` with each cell enlarged by
   ``r_{r+s}`` = robot radius + safety distance: ``h' = 1`` when ``kα ∈ [β − γ, β + γ]``,
   ``γ = asin(r_{r+s}/d)`` (VFH+ eq. 3–5); a cell closer than ``r_{r+s}`` gets γ = 90°.
4. **Binary histogram** with hysteresis ``τ_low``/``τ_high`` (VFH+ eq. 6).
5. **Masked histogram**: sectors behind obstacles that intersect the left/right minimum
   turning circles (radius ``v/ω_max`` at the current speed) are blocked (VFH+ eq. 7–9).
6. **Valleys and candidates**: wide openings (border difference > ``S_max``) give
   ``k_r + S_max/2``, ``k_l − S_max/2`` and the target sector when it lies between; narrow
   ones their centre. **Cost** ``g = μ1 Δ(c, k_t) + μ2 Δ(c, θ/α) + μ3 Δ(c, k_{n,i−1})``
   (VFH+ eq. 10; thesis μ1 = 5, μ2 = 1, μ3 = 0.5).

Sectors are numbered counter-clockwise in the **world** frame: sector ``k`` is the direction
``k α`` with ``α = 2π/sectors``. Errata followed: the thesis prints θ_i for both the target
and the current heading in the cost; the three references are target, current heading,
previous choice (thesis §4.2). The thesis labels the wide-valley candidates ``c_l = k_r +
S_max/2``, ``c_r = k_l − S_max/2``; the set is the same, we name them after the border they
hug. The robot sits at the centre of its window cell (quantisation ≤ ``resolution/√2``), as
in VFH+. Speed reduction follows VFH (Borenstein & Koren 1991): ``1 − min(H^p_c, h_m)/h_m``,
combined with the clearance to the nearest confirmed obstacle ahead of the chosen direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, FrameError, InvalidInputError
from intelligent_lead.messages import Frame, LaserScan, Pose2D

__all__ = [
    "Candidate",
    "CandidateKind",
    "VFHConfig",
    "VFHPlus",
    "VFHResult",
    "Valley",
    "WindowGeometry",
    "binary_histogram",
    "candidate_sectors",
    "find_valleys",
    "masked_histogram",
    "obstacle_magnitudes",
    "primary_histogram",
    "sector_distance",
    "select_candidate",
    "turning_limits",
    "window_geometry",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

_A = TypeVar("_A", FloatArray, BoolArray)

_EPS = 1e-9
"""Tolerance (in sectors) so that a sector exactly on an enlargement border counts."""


def _wrap(a: float) -> float:
    """Angle into (−π, π]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@dataclass(frozen=True, slots=True)
class VFHConfig:
    """Parameters of VFH+ (units in brackets; defaults from the thesis where it gives them).

    Attributes:
        window_cells: active-window edge, cells (odd) [33].
        resolution: cell edge, m [0.1].
        sectors: number of polar sectors n; α = 2π/n [72, α = 5°].
        robot_radius: r_r, m [0.4: the thesis robot is 0.8 m].
        safety_distance: d_s, m; r_{r+s} = r_r + d_s.
        magnitude_a: a of m = c²(a − b d²); b follows from a − b d_max² = 1.
        certainty_max, certainty_increment, certainty_decrement: HIMM-style certainty.
        threshold_low, threshold_high: τ_low, τ_high of the binary histogram.
        mask_threshold: certainty above which a cell can block a turning circle (τ of VFH+).
        max_yaw_rate: ω_max, rad/s; turning radius r = v/ω_max.
        wide_valley_sectors: S_max, sectors [16].
        mu_target, mu_heading, mu_previous: μ1, μ2, μ3 [5, 1, 0.5], μ1 > μ2 + μ3.
        scan_fov: (min, max) beam angle used, rad, in the laser frame [−π/2, π/2].
        speed_histogram_max: h_m of the speed reduction.
        slow_clearance, stop_clearance: clearance (m, beyond the robot radius) of the nearest
            confirmed obstacle ahead where slowing starts / the factor reaches 0.
        gap_safety_distance: d_s used for a second, gap-aware evaluation when the full
            enlargement closes the way on (None: plain VFH+; see
            :mod:`~intelligent_lead.navigation.vfh_gap`), m.
        spot_turn_speed: at or below this forward speed the turning circles of the mask
            (stage 5) are those of a turn on the spot (radius 0): a differential-drive
            robot this slow stops within the safety distance and turns in place, so a
            target beside an obstacle is not masked off in favour of a valley on the far
            side (None: plain VFH+, radius ``v/ω_max`` at every speed), m/s.
    """

    window_cells: int = 33
    resolution: float = 0.1
    sectors: int = 72
    robot_radius: float = 0.4
    safety_distance: float = 0.1
    magnitude_a: float = 2.0
    certainty_max: float = 15.0
    certainty_increment: float = 3.0
    certainty_decrement: float = 1.0
    threshold_low: float = 100.0
    threshold_high: float = 250.0
    mask_threshold: float = 5.0
    max_yaw_rate: float = 1.0
    wide_valley_sectors: int = 16
    mu_target: float = 5.0
    mu_heading: float = 1.0
    mu_previous: float = 0.5
    scan_fov: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    speed_histogram_max: float = 250.0
    slow_clearance: float = 1.0
    stop_clearance: float = 0.05
    gap_safety_distance: float | None = None
    spot_turn_speed: float | None = None

    def __post_init__(self) -> None:
        if self.window_cells < 3 or self.window_cells % 2 == 0:
            raise ConfigurationError(f"window_cells must be odd and ≥ 3, got {self.window_cells}")
        positive = {
            "resolution": self.resolution,
            "robot_radius": self.robot_radius,
            "certainty_max": self.certainty_max,
            "certainty_increment": self.certainty_increment,
            "max_yaw_rate": self.max_yaw_rate,
            "speed_histogram_max": self.speed_histogram_max,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be positive, got {value}")
        non_negative = {
            "safety_distance": self.safety_distance,
            "certainty_decrement": self.certainty_decrement,
            "threshold_low": self.threshold_low,
            "mask_threshold": self.mask_threshold,
            "mu_target": self.mu_target,
            "mu_heading": self.mu_heading,
            "mu_previous": self.mu_previous,
            "stop_clearance": self.stop_clearance,
        }
        for name, value in non_negative.items():
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"{name} must be non-negative, got {value}")
        if self.sectors < 8:
            raise ConfigurationError(f"sectors must be ≥ 8, got {self.sectors}")
        if not 1 <= self.wide_valley_sectors < self.sectors:
            raise ConfigurationError(
                f"wide_valley_sectors must be in [1, sectors), got {self.wide_valley_sectors}"
            )
        if not self.magnitude_a >= 1.0:
            raise ConfigurationError(f"magnitude_a must be ≥ 1 (b ≥ 0), got {self.magnitude_a}")
        if not self.threshold_low <= self.threshold_high:
            raise ConfigurationError("threshold_low must not exceed threshold_high")
        if not self.mu_target > self.mu_heading + self.mu_previous:
            raise ConfigurationError(
                "VFH+ weights need μ1 > μ2 + μ3 (goal-oriented), got "
                f"{self.mu_target} ≤ {self.mu_heading} + {self.mu_previous}"
            )
        lo, hi = self.scan_fov
        if not -math.pi <= lo < hi <= math.pi:
            raise ConfigurationError(
                f"scan_fov must satisfy −π ≤ min < max ≤ π, got {self.scan_fov}"
            )
        gap = self.gap_safety_distance
        if gap is not None and not (math.isfinite(gap) and 0.0 <= gap < self.safety_distance):
            raise ConfigurationError(
                f"gap_safety_distance must be in [0, safety_distance), got {gap}"
            )
        if not self.slow_clearance > self.stop_clearance:
            raise ConfigurationError("slow_clearance must exceed stop_clearance")
        spot = self.spot_turn_speed
        if spot is not None and not (math.isfinite(spot) and spot >= 0.0):
            raise ConfigurationError(f"spot_turn_speed must be non-negative, got {spot}")

    @property
    def enlargement_radius(self) -> float:
        """r_{r+s} = robot radius + safety distance, m."""
        return self.robot_radius + self.safety_distance

    @property
    def sector_width(self) -> float:
        """α, rad."""
        return 2.0 * math.pi / self.sectors


@dataclass(frozen=True, slots=True, eq=False)
class WindowGeometry:
    """Per-cell lookup tables of the active window, relative to the centre cell's centre.

    All arrays are flattened row-major over ``[row = y, col = x]`` (length w²).

    Attributes:
        dx, dy: offset of each cell centre from the robot's cell centre (world axes), m.
        distance: d, m; direction: β, rad (world, CCW); enlargement: γ, rad.
        distance_term: a − b d² of the magnitude.
        lo, hi_plus: first sector and one-past-last sector (mod n) of each cell's enlarged span.
        valid: False for the centre cell (the robot) and cells covering no sector sample.
        wraps: True when a cell's span crosses sector 0.
    """

    dx: FloatArray
    dy: FloatArray
    distance: FloatArray
    direction: FloatArray
    enlargement: FloatArray
    distance_term: FloatArray
    lo: IntArray
    hi_plus: IntArray
    valid: BoolArray
    wraps: BoolArray


def window_geometry(config: VFHConfig) -> WindowGeometry:
    """Lookup tables of β, d, γ and the sector span of every active-window cell (VFH+ eq. 1–5)."""
    w = config.window_cells
    c = w // 2
    res = config.resolution
    rows, cols = np.mgrid[0:w, 0:w]
    dx = ((cols - c) * res).ravel().astype(np.float64)
    dy = ((rows - c) * res).ravel().astype(np.float64)
    d = np.hypot(dx, dy)
    beta = np.arctan2(dy, dx)  # (VFH+ 1)
    rrs = config.enlargement_radius
    with np.errstate(divide="ignore"):
        ratio = np.where(d > 0, rrs / np.where(d > 0, d, 1.0), np.inf)
    gamma = np.where(ratio >= 1.0, math.pi / 2, np.arcsin(np.minimum(ratio, 1.0)))  # (VFH+ 4)
    d_max = math.sqrt(2.0) * c * res
    b = (config.magnitude_a - 1.0) / d_max**2  # a − b d_max² = 1
    distance_term = config.magnitude_a - b * d**2  # (VFH+ 2)
    alpha = config.sector_width
    lo = np.ceil((beta - gamma) / alpha - _EPS).astype(np.int64)
    hi = np.floor((beta + gamma) / alpha + _EPS).astype(np.int64)
    n = config.sectors
    valid = (d > 0) & (hi >= lo)
    lo_mod = np.mod(lo, n)
    hi_mod = np.mod(hi, n)
    wraps = valid & (hi_mod < lo_mod)
    return WindowGeometry(
        dx=dx,
        dy=dy,
        distance=d,
        direction=beta,
        enlargement=gamma,
        distance_term=distance_term,
        lo=lo_mod,
        hi_plus=hi_mod + 1,
        valid=valid,
        wraps=wraps,
    )


def obstacle_magnitudes(certainty: FloatArray, geometry: WindowGeometry) -> FloatArray:
    """Obstacle-vector magnitudes ``m = c² (a − b d²)`` (VFH+ eq. 2), flattened; 0 at the robot."""
    c = np.asarray(certainty, dtype=np.float64).ravel()
    m: FloatArray = np.where(geometry.valid, c * c * geometry.distance_term, 0.0)  # (VFH+ 2)
    return m


def primary_histogram(certainty: FloatArray, geometry: WindowGeometry, sectors: int) -> FloatArray:
    """Primary polar histogram ``H^p_k = Σ m h'`` over enlarged cells (VFH+ eq. 5).

    A difference array over each cell's sector span, summed by ``bincount`` and
    ``cumsum``; a span crossing sector 0 adds its magnitude to the base level.
    """
    m = obstacle_magnitudes(certainty, geometry)
    diff = np.bincount(geometry.lo, weights=m, minlength=sectors + 1)
    diff -= np.bincount(geometry.hi_plus, weights=m, minlength=sectors + 1)
    h: FloatArray = np.asarray(
        np.cumsum(diff[:sectors]) + float(m[geometry.wraps].sum()), dtype=np.float64
    )  # (VFH+ 5)
    h[np.abs(h) < 1e-9 * max(1.0, float(m.max(initial=0.0)))] = 0.0
    return h


def binary_histogram(
    primary: FloatArray, previous: BoolArray, low: float, high: float
) -> BoolArray:
    """Binary histogram with hysteresis (VFH+ eq. 6): True = blocked.

    Blocked above ``high``, free below ``low``, else the previous decision's value.
    """
    out: BoolArray = np.where(
        primary > high, True, np.where(primary < low, False, previous)
    )  # (VFH+ 6)
    return out


def turning_limits(
    certainty: FloatArray,
    geometry: WindowGeometry,
    heading: float,
    radius: float,
    enlargement_radius: float,
    threshold: float,
) -> tuple[float, float]:
    """Right and left limit angles φ_r, φ_l relative to ``heading`` (VFH+ eq. 7–9), rad.

    The trajectory circles of radius ``radius`` have centres ``r (sin θ, −cos θ)`` (right)
    and ``r (−sin θ, cos θ)`` (left) from the robot. A cell with certainty above
    ``threshold`` within ``r + r_{r+s}`` of a centre blocks that side from its direction
    backwards. Returns (φ_r − θ ∈ [−π, 0], φ_l − θ ∈ [0, π]).
    """
    c = np.asarray(certainty, dtype=np.float64).ravel()
    sel = (c > threshold) & (geometry.distance > 0)
    if not sel.any():
        return (-math.pi, math.pi)
    dx, dy = geometry.dx[sel], geometry.dy[sel]
    s, co = math.sin(heading), math.cos(heading)
    reach2 = (radius + enlargement_radius) ** 2
    right = (radius * s - dx) ** 2 + (-radius * co - dy) ** 2 < reach2  # (VFH+ 7)
    left = (-radius * s - dx) ** 2 + (radius * co - dy) ** 2 < reach2  # (VFH+ 8)
    rel = np.mod(geometry.direction[sel] - heading + math.pi, 2.0 * math.pi) - math.pi
    r_sel = rel[right & (rel <= 0)]
    l_sel = rel[left & (rel >= 0)]
    phi_r = float(r_sel.max()) if r_sel.size else -math.pi  # (VFH+ 9)
    phi_l = float(l_sel.min()) if l_sel.size else math.pi
    return (phi_r, phi_l)


def masked_histogram(
    binary: BoolArray, heading: float, phi_right: float, phi_left: float
) -> BoolArray:
    """Masked histogram: blocked where the binary one is, or outside [φ_r, φ_l] around θ.

    ``phi_right``/``phi_left`` are relative to ``heading`` (see :func:`turning_limits`).
    """
    n = binary.size
    alpha = 2.0 * math.pi / n
    rel = np.mod(np.arange(n) * alpha - heading + math.pi, 2.0 * math.pi) - math.pi
    if phi_right <= -math.pi + _EPS and phi_left >= math.pi - _EPS:
        allowed = np.ones(n, dtype=bool)
    else:
        allowed = (rel >= phi_right - _EPS) & (rel <= phi_left + _EPS)
        if phi_right <= -math.pi + _EPS or phi_left >= math.pi - _EPS:
            # Straight behind (±π) is reachable from whichever side is not limited.
            allowed |= np.abs(rel) >= math.pi - _EPS
    out: BoolArray = binary | ~allowed
    return out


@dataclass(frozen=True, slots=True)
class Valley:
    """A run of free sectors: ``right`` border (lowest, clockwise end) to ``left``, inclusive.

    ``width`` is the number of free sectors (``sectors`` for an all-free histogram).
    """

    right: int
    left: int
    width: int


def find_valleys(masked: BoolArray) -> tuple[Valley, ...]:
    """Openings of the masked histogram (circular runs of free sectors)."""
    blocked = [bool(b) for b in masked.tolist()]
    n = len(blocked)
    if all(blocked):
        return ()
    if not any(blocked):
        return (Valley(0, n - 1, n),)
    start = blocked.index(True)
    out = []
    run_begin = -1
    # Walk once around the circle starting at a blocked sector, so no run is split.
    for step in range(1, n + 1):
        k = (start + step) % n
        if not blocked[k]:
            if run_begin < 0:
                run_begin = step
        elif run_begin >= 0:
            out.append(Valley((start + run_begin) % n, (start + step - 1) % n, step - run_begin))
            run_begin = -1
    return tuple(out)


def sector_distance(a: float, b: float, sectors: int) -> float:
    """Δ(a, b): shortest circular distance between two (fractional) sectors."""
    d = abs(a - b) % sectors
    return min(d, sectors - d)


class CandidateKind(Enum):
    """Where a candidate direction comes from."""

    WIDE_RIGHT = "wide_right"
    """k_r + S_max/2 of a wide valley (next to its right border)."""
    WIDE_LEFT = "wide_left"
    """k_l − S_max/2 of a wide valley."""
    TARGET = "target"
    """The target sector, inside a wide valley's candidate range or an all-free histogram."""
    NARROW = "narrow"
    """The centre of a narrow valley."""


@dataclass(frozen=True, slots=True)
class Candidate:
    """A candidate steering direction and its cost."""

    sector: float
    direction: float
    cost: float
    kind: CandidateKind


def candidate_sectors(
    valleys: tuple[Valley, ...], target_sector: float, s_max: int, sectors: int
) -> list[tuple[float, CandidateKind]]:
    """Candidate sectors of every valley (VFH+ §2.4), fractional sectors in [0, n)."""
    out: list[tuple[float, CandidateKind]] = []
    for v in valleys:
        if v.width >= sectors:
            out.append((target_sector % sectors, CandidateKind.TARGET))
            continue
        span = v.width - 1
        if span > s_max:
            c_r = v.right + s_max / 2
            c_l = v.right + span - s_max / 2
            out.append((c_r % sectors, CandidateKind.WIDE_RIGHT))
            out.append((c_l % sectors, CandidateKind.WIDE_LEFT))
            t_rel = (target_sector - v.right) % sectors
            if s_max / 2 < t_rel < span - s_max / 2:
                out.append((target_sector % sectors, CandidateKind.TARGET))
        else:
            out.append(((v.right + span / 2) % sectors, CandidateKind.NARROW))
    return out


def select_candidate(
    candidates: list[tuple[float, CandidateKind]],
    target_sector: float,
    heading_sector: float,
    previous_sector: float,
    config: VFHConfig,
) -> list[Candidate]:
    """Cost of every candidate (VFH+ eq. 10), in the candidates' order."""
    n = config.sectors
    alpha = config.sector_width
    out = []
    for sector, kind in candidates:
        g = (
            config.mu_target * sector_distance(sector, target_sector, n)
            + config.mu_heading * sector_distance(sector, heading_sector, n)
            + config.mu_previous * sector_distance(sector, previous_sector, n)
        )  # (VFH+ 10)
        out.append(Candidate(sector, _wrap(sector * alpha), g, kind))
    return out


@dataclass(frozen=True, slots=True, eq=False)
class VFHResult:
    """Everything one VFH+ decision computed (read-only arrays).

    Attributes:
        t: time of the scan, s.
        chosen: steering direction, world rad (−π, π], or None when every sector is blocked.
        speed_factor: 0..1, multiplies the forward speed.
        grid: certainty of the active window, [row = y, col = x].
        window_origin: world (x, y) of the window's cell (0, 0) outer corner, m.
        resolution: cell edge, m.
        primary: H^p (n,); binary, masked: True = blocked (n,).
        phi_right, phi_left: turning limits relative to ``heading``, rad.
        valleys: openings of the masked histogram.
        candidates: candidate directions with their cost.
        target_direction, heading: world rad; turning_radius: m.
        nearest_obstacle: distance from the robot to the nearest confirmed cell ahead of the
            chosen direction, m (inf when none).
    """

    t: float
    chosen: float | None
    speed_factor: float
    grid: FloatArray
    window_origin: tuple[float, float]
    resolution: float
    primary: FloatArray
    binary: BoolArray
    masked: BoolArray
    phi_right: float
    phi_left: float
    valleys: tuple[Valley, ...]
    candidates: tuple[Candidate, ...]
    target_direction: float
    heading: float
    turning_radius: float
    nearest_obstacle: float

    @property
    def blocked(self) -> bool:
        """True when no direction is free."""
        return self.chosen is None

    def sector_angles(self) -> FloatArray:
        """Direction of every sector, world rad."""
        n = self.primary.size
        out: FloatArray = np.arange(n, dtype=np.float64) * (2.0 * math.pi / n)
        return out


def _frozen(a: _A) -> _A:
    b = a.copy()
    b.flags.writeable = False
    return b


class VFHPlus:
    """The VFH+ method with its moving certainty window and hysteresis state.

    Args:
        config: parameters.
    """

    def __init__(self, config: VFHConfig | None = None) -> None:
        self.config = config if config is not None else VFHConfig()
        self.geometry = window_geometry(self.config)
        w = self.config.window_cells
        self._certainty = np.zeros((w, w), dtype=np.float64)
        self._centre: tuple[int, int] | None = None
        self._binary = np.zeros(self.config.sectors, dtype=bool)
        self._previous: float | None = None
        self._beam_key: tuple[float, float, int] | None = None
        self._beam_cos = np.zeros(0)
        self._beam_sin = np.zeros(0)
        self._beam_fov = np.zeros(0, dtype=bool)

    def reset(self) -> None:
        """Forget the grid, the hysteresis state and the previous choice."""
        self._certainty[:] = 0.0
        self._centre = None
        self._binary[:] = False
        self._previous = None

    @property
    def certainty(self) -> FloatArray:
        """A copy of the active window's certainty, [row = y, col = x]."""
        return self._certainty.copy()

    def _recentre(self, x: float, y: float) -> None:
        res = self.config.resolution
        new = (math.floor(y / res), math.floor(x / res))
        if self._centre is None:
            self._centre = new
            return
        di, dj = new[0] - self._centre[0], new[1] - self._centre[1]
        if di == 0 and dj == 0:
            return
        w = self.config.window_cells
        if abs(di) >= w or abs(dj) >= w:
            self._certainty[:] = 0.0
        else:
            g = np.roll(self._certainty, (-di, -dj), axis=(0, 1))
            if di > 0:
                g[w - di :, :] = 0.0
            elif di < 0:
                g[:-di, :] = 0.0
            if dj > 0:
                g[:, w - dj :] = 0.0
            elif dj < 0:
                g[:, :-dj] = 0.0
            self._certainty = g
        self._centre = new

    def _beams(self, scan: LaserScan) -> None:
        key = (scan.angle_min, scan.angle_increment, scan.ranges.size)
        if key == self._beam_key:
            return
        a = scan.angles
        self._beam_cos = np.cos(a)
        self._beam_sin = np.sin(a)
        lo, hi = self.config.scan_fov
        self._beam_fov = (a >= lo - _EPS) & (a <= hi + _EPS)
        self._beam_key = key

    def update_grid(
        self, scan: LaserScan, pose: Pose2D, laser_pose_in_base: tuple[float, float, float]
    ) -> None:
        """Move the window to the robot's cell and fold ``scan`` into the certainty grid."""
        if pose.frame != Frame.WORLD:
            raise FrameError(f"VFH+ needs the robot pose in the world frame, got {pose.frame}")
        cfg = self.config
        self._recentre(pose.x, pose.y)
        self._beams(scan)
        assert self._centre is not None
        w = cfg.window_cells
        half = w // 2
        res = cfg.resolution
        cy, cx = self._centre
        # Laser pose in the world.
        cyaw, syaw = math.cos(pose.yaw), math.sin(pose.yaw)
        lpx, lpy, lpyaw = laser_pose_in_base
        lx = pose.x + cyaw * lpx - syaw * lpy
        ly = pose.y + syaw * lpx + cyaw * lpy
        lyaw = pose.yaw + lpyaw
        cl, sl = math.cos(lyaw), math.sin(lyaw)
        r = scan.ranges
        usable = self._beam_fov & (r >= scan.range_min)
        hit = usable & (r < scan.range_max)
        rh = np.where(hit, r, 0.0)
        # World end points: rotate the beam unit vectors by the laser yaw.
        ux = cl * self._beam_cos - sl * self._beam_sin
        uy = sl * self._beam_cos + cl * self._beam_sin
        x0 = (cx - half) * res
        y0 = (cy - half) * res
        col = np.floor((lx + rh * ux - x0) / res).astype(np.int64)
        row = np.floor((ly + rh * uy - y0) / res).astype(np.int64)
        inside = hit & (col >= 0) & (col < w) & (row >= 0) & (row < w)
        hits = np.bincount(row[inside] * w + col[inside], minlength=w * w) > 0
        # Free cells: the beam toward a cell centre reached beyond it.
        geo = self.geometry
        ex = (cx + 0.5) * res + geo.dx - lx
        ey = (cy + 0.5) * res + geo.dy - ly
        dist = np.hypot(ex, ey)
        ang = np.arctan2(ey, ex) - lyaw
        ang = np.mod(ang - scan.angle_min, 2.0 * math.pi)  # from the first beam, CCW
        k = np.rint(ang / scan.angle_increment).astype(np.int64)
        ok = (k >= 0) & (k < r.size)
        kk = np.where(ok, k, 0)
        reach = np.minimum(r[kk], scan.range_max)
        free = ok & usable[kk] & (dist < reach - res) & ~hits
        g = self._certainty.ravel()
        g[free] -= cfg.certainty_decrement
        g[hits] += cfg.certainty_increment
        np.clip(g, 0.0, cfg.certainty_max, out=g)

    def decide(
        self,
        scan: LaserScan,
        pose: Pose2D,
        laser_pose_in_base: tuple[float, float, float],
        target_direction: float,
        speed: float,
        target_distance: float = math.inf,
    ) -> VFHResult:
        """One VFH+ decision.

        Args:
            scan: laser scan (any beam count and angular range).
            pose: robot pose in the world frame.
            laser_pose_in_base: (x, y, yaw) of the laser in base_link, m and rad.
            target_direction: direction to the target, world rad.
            speed: current forward speed, m/s (sets the turning radius v/ω_max).
            target_distance: distance to the target, m (see :meth:`evaluate`).

        Returns:
            The chosen direction (world rad, or None when blocked) and every stage.
        """
        self.update_grid(scan, pose, laser_pose_in_base)
        return self.evaluate(scan.t, pose.yaw, target_direction, speed, target_distance)

    def evaluate(
        self,
        t: float,
        heading: float,
        target_direction: float,
        speed: float,
        target_distance: float = math.inf,
    ) -> VFHResult:
        """Run stages 2–6 on the current grid (no new scan).

        A target nearer than the window's edge may lie in front of an obstacle that blocks
        its sector (a waypoint 1 m from a wall). VFH+ does not say what to do then; here
        the target sector is also offered as a candidate when it is free in the histograms
        built from the cells nearer than ``target_distance + r_{r+s}`` only (obstacles
        beyond the target cannot obstruct the straight run to it).
        """
        cfg = self.config
        n = cfg.sectors
        alpha = cfg.sector_width
        geo = self.geometry
        grid = self._certainty
        primary = primary_histogram(grid, geo, n)
        binary = binary_histogram(primary, self._binary, cfg.threshold_low, cfg.threshold_high)
        self._binary = binary
        spot = cfg.spot_turn_speed
        radius = 0.0 if spot is not None and abs(speed) <= spot else abs(speed) / cfg.max_yaw_rate
        phi_r, phi_l = turning_limits(
            grid, geo, heading, radius, cfg.enlargement_radius, cfg.mask_threshold
        )
        masked = masked_histogram(binary, heading, phi_r, phi_l)
        valleys = find_valleys(masked)
        target_sector = (target_direction / alpha) % n
        heading_sector = (heading / alpha) % n
        previous = self._previous if self._previous is not None else heading_sector
        raw = candidate_sectors(valleys, target_sector, cfg.wide_valley_sectors, n)
        near_limit = target_distance + cfg.enlargement_radius
        speed_histogram = primary
        if near_limit < float(geo.distance.max()) and not any(
            k == CandidateKind.TARGET for _, k in raw
        ):
            near = np.where(geo.distance.reshape(grid.shape) < near_limit, grid, 0.0)
            near_primary = primary_histogram(near, geo, n)
            k_t = round(target_sector) % n
            near_r, near_l = turning_limits(
                near, geo, heading, radius, cfg.enlargement_radius, cfg.mask_threshold
            )
            near_masked = masked_histogram(
                near_primary > cfg.threshold_low, heading, near_r, near_l
            )
            if not near_masked[k_t]:
                raw.append((target_sector, CandidateKind.TARGET))
                speed_histogram = near_primary
        cands = select_candidate(raw, target_sector, heading_sector, previous, cfg)
        chosen: float | None = None
        factor = 0.0
        nearest = math.inf
        if cands:
            best = min(cands, key=lambda c: c.cost)
            chosen = best.direction
            self._previous = best.sector
            hist = speed_histogram if best.kind == CandidateKind.TARGET else primary
            h_c = float(hist[round(best.sector) % n])
            f_hist = 1.0 - min(h_c, cfg.speed_histogram_max) / cfg.speed_histogram_max
            confirmed = np.flatnonzero((grid.ravel() > cfg.mask_threshold) & geo.valid)
            if confirmed.size:
                ahead = np.cos(geo.direction[confirmed] - chosen) > 0
                if ahead.any():
                    nearest = float(geo.distance[confirmed[ahead]].min())
            clearance = nearest - cfg.robot_radius
            f_dist = (clearance - cfg.stop_clearance) / (cfg.slow_clearance - cfg.stop_clearance)
            factor = float(min(f_hist, min(1.0, max(0.0, f_dist))))
        half = cfg.window_cells // 2
        cy, cx = self._centre if self._centre is not None else (0, 0)
        return VFHResult(
            t=t,
            chosen=chosen,
            speed_factor=factor,
            grid=_frozen(grid),
            window_origin=((cx - half) * cfg.resolution, (cy - half) * cfg.resolution),
            resolution=cfg.resolution,
            primary=_frozen(primary),
            binary=_frozen(binary),
            masked=_frozen(masked),
            phi_right=phi_r,
            phi_left=phi_l,
            valleys=valleys,
            candidates=tuple(cands),
            target_direction=target_direction,
            heading=heading,
            turning_radius=radius,
            nearest_obstacle=nearest,
        )

    def set_certainty(self, certainty: FloatArray, centre_cell: tuple[int, int]) -> None:
        """Replace the window's certainty (for tests and replays).

        Args:
            certainty: (w, w) values in [0, certainty_max], [row = y, col = x].
            centre_cell: global (row, col) of the robot's cell (floor(y/res), floor(x/res)).
        """
        arr = np.asarray(certainty, dtype=np.float64)
        w = self.config.window_cells
        if arr.shape != (w, w) or not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"certainty must be a finite ({w}, {w}) array")
        self._certainty = np.clip(arr, 0.0, self.config.certainty_max)
        self._centre = (int(centre_cell[0]), int(centre_cell[1]))
