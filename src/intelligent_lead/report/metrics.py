"""Numbers of a run (thesis ch. 5): distance keeping, goals, safety, path, effort, gate.

Pure functions on arrays (no drawing, no simulator): each takes time series of a
:class:`~intelligent_lead.report.trace.RunTrace` or plain arrays and returns a frozen value.
NaN samples (no user, no pose, no output) are left out of every statistic; a statistic of
nothing is NaN, and :func:`to_jsonable` writes it as ``null``.

What is measured:

* user distance: mean/max/min/std of the true O_D (4.9), of the reported O_D and of the
  estimation error O_D − truth (thesis Figs. 5.7, 5.9, 5.12 report mean/max/min);
* goals: for each waypoint in order, the first time the true robot position comes within
  the reach radius and the smallest distance to it (the goal error), searched from the
  time the previous waypoint was reached (or passed closest);
* path: length ``∫ ds``, total heading change ``∫|ω| dt`` and mean ``|dω/dt|`` (smoothness);
* the user's command effort ``∫|O_S| dt`` (m·s) and ``∫|O_T| dt`` (rad·s): the thesis
  claims the collaboration mode needs less than the joystick mode (§5.4);
* gate correctness (§5.1): the fraction of gated samples whose O_S and O_T are exactly 0,
  and the fraction of samples with a valid O_D (it must be output throughout);
* repeatability (§5.2): two tracks resampled at equal arc length, mean/max distance;
* progress, for any experiment that drives a route: the fraction of the run under a safety
  stop (:func:`stop_time_fraction`), the fraction of the route's length the robot covered
  in order (:func:`route_fraction_covered`); the longest stretch without progress is
  :func:`intelligent_lead.report.progress.stalls` — a robot parked by a stop makes the
  other statistics meaningless, these say so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, is_dataclass, replace
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import InvalidInputError

__all__ = [
    "SCHEMA_VERSION",
    "GateCheck",
    "GestureCheck",
    "PathMetrics",
    "Stats",
    "TrackDifference",
    "WaypointResult",
    "WaypointVisit",
    "command_effort",
    "gate_check",
    "gesture_checks",
    "path_metrics",
    "resample_by_arc_length",
    "route_fraction_covered",
    "stop_time_fraction",
    "summary_stats",
    "time_fraction",
    "to_jsonable",
    "track_difference",
    "waypoint_results",
    "waypoint_visits",
]

SCHEMA_VERSION = 1
"""Version of the ``metrics.json`` layout (docs/metrics-format.md)."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Stats:
    """Summary of the finite samples of a signal (NaN when there are none).

    Attributes:
        mean, max, min, std: in the signal's unit (std: population, ddof = 0).
        rms: root mean square.
        n: number of finite samples used.
    """

    mean: float
    max: float
    min: float
    std: float
    rms: float
    n: int


def summary_stats(values: ArrayLike) -> Stats:
    """Mean, max, min, std and RMS of the finite entries of ``values``."""
    arr = np.asarray(values, dtype=np.float64).ravel()
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        nan = math.nan
        return Stats(nan, nan, nan, nan, nan, 0)
    return Stats(
        mean=float(np.mean(arr)),
        max=float(np.max(arr)),
        min=float(np.min(arr)),
        std=float(np.std(arr)),
        rms=float(np.sqrt(np.mean(arr * arr))),
        n=int(arr.size),
    )


def _xy(x: ArrayLike, y: ArrayLike) -> FloatArray:
    pts = np.column_stack([np.asarray(x, np.float64), np.asarray(y, np.float64)])
    return pts[np.all(np.isfinite(pts), axis=1)]


@dataclass(frozen=True, slots=True)
class PathMetrics:
    """Length and smoothness of a planar track.

    Attributes:
        length: ∫ ds, m.
        heading_change: ∫ |ω| dt, rad (total turning).
        mean_angular_acceleration: mean |dω/dt|, rad/s² (lower = smoother).
        mean_speed: length / elapsed time, m/s.
    """

    length: float
    heading_change: float
    mean_angular_acceleration: float
    mean_speed: float


def path_metrics(t: ArrayLike, x: ArrayLike, y: ArrayLike, omega: ArrayLike) -> PathMetrics:
    """Path length and smoothness from positions (m) and the yaw rate (rad/s) over time (s).

    Raises:
        InvalidInputError: the arrays differ in length or time does not increase.
    """
    ta = np.asarray(t, np.float64)
    wa = np.asarray(omega, np.float64)
    xa, ya = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if not (ta.shape == wa.shape == xa.shape == ya.shape) or ta.ndim != 1:
        raise InvalidInputError("t, x, y and omega must be 1-D arrays of one length")
    if ta.size < 2:
        return PathMetrics(0.0, 0.0, math.nan, math.nan)
    dt = np.diff(ta)
    if np.any(dt <= 0):
        raise InvalidInputError("time must increase strictly")
    pts = _xy(xa, ya)
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
    w = np.where(np.isfinite(wa), wa, 0.0)
    heading = float(np.sum(0.5 * (np.abs(w[1:]) + np.abs(w[:-1])) * dt))
    accel = float(np.mean(np.abs(np.diff(w)) / dt))
    elapsed = float(ta[-1] - ta[0])
    return PathMetrics(length, heading, accel, length / elapsed)


def command_effort(t: ArrayLike, values: ArrayLike) -> float:
    """∫|u| dt over time (trapezoidal), NaN samples counted as 0; unit of u times s."""
    ta = np.asarray(t, np.float64)
    ua = np.abs(np.asarray(values, np.float64))
    if ta.shape != ua.shape or ta.ndim != 1:
        raise InvalidInputError("t and values must be 1-D arrays of one length")
    if ta.size < 2:
        return 0.0
    ua = np.where(np.isfinite(ua), ua, 0.0)
    return float(np.sum(0.5 * (ua[1:] + ua[:-1]) * np.diff(ta)))


def time_fraction(t: ArrayLike, flags: ArrayLike) -> float:
    """Seconds during which ``flags`` holds (sample-and-hold from each sample), s."""
    ta = np.asarray(t, np.float64)
    fa = np.asarray(flags).astype(bool)
    if ta.shape != fa.shape or ta.size < 2:
        return 0.0
    return float(np.sum(np.diff(ta)[fa[:-1]]))


def stop_time_fraction(t: ArrayLike, flags: ArrayLike) -> float:
    """Fraction (0–1) of the run's time during which ``flags`` holds (a safety stop);
    NaN for a run shorter than two samples."""
    ta = np.asarray(t, np.float64)
    if ta.size < 2 or not ta[-1] > ta[0]:
        return math.nan
    return time_fraction(ta, flags) / float(ta[-1] - ta[0])


def route_fraction_covered(
    x: ArrayLike,
    y: ArrayLike,
    route: Sequence[tuple[float, float]],
    corridor: float = 0.5,
    spacing: float = 0.05,
    max_gap: float = 2.0,
) -> float:
    """Fraction (0–1) of a route's length the track covered, in order.

    The route is the polyline through ``route``; it is sampled every ``spacing`` m and
    walked from its start: a sample counts as covered when the track comes within
    ``corridor`` of it at or after the time it covered the sample before. Samples the
    track never came near are passed over while a later one within ``max_gap`` m of
    route is covered in order (a detour round an obstacle standing on the straight line
    between two waypoints); a longer uncovered stretch ends the count. The fraction is
    the route length up to the last sample covered (a robot stopped halfway covers half
    the route, even if it went near later parts of it out of order).

    Args:
        x, y: the track, world m (NaN samples ignored).
        route: the polyline's points, world m (at least two).
        corridor: how near the track must pass a route sample, m.
        spacing: sample spacing along the route, m.
        max_gap: the longest stretch of route left uncovered between two covered
            samples, m.
    """
    if len(route) < 2:
        raise InvalidInputError("a route needs at least two points")
    if not (corridor > 0 and spacing > 0 and max_gap >= 0):
        raise InvalidInputError("corridor and spacing must be positive, max_gap ≥ 0")
    track = _xy(x, y)
    pts = np.asarray(route, dtype=np.float64)
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    total = float(np.sum(lengths))
    if total <= 0.0:
        raise InvalidInputError("the route has no length")
    if track.shape[0] == 0:
        return 0.0
    samples = [pts[:1]]
    for p0, d, length in zip(pts[:-1], seg, lengths, strict=True):
        n = max(1, math.ceil(length / spacing))
        frac = np.arange(1, n + 1) / n
        samples.append(p0 + frac[:, None] * d)
    along = np.vstack(samples)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(along, axis=0).T))])
    k = 0
    covered = 0.0
    for i, point in enumerate(along):
        near = np.flatnonzero(np.hypot(*(track[k:] - point).T) < corridor)
        if near.size == 0:
            if arc[i] - covered > max_gap:
                break
            continue
        k += int(near[0])
        covered = float(arc[i])
    return min(1.0, covered / total)


@dataclass(frozen=True, slots=True)
class WaypointResult:
    """How the robot did at one waypoint of the sequence.

    Attributes:
        index: position in the sequence (laps unrolled).
        x, y: the waypoint, world, m.
        reached: the true robot position came within the reach radius.
        time: first time within the radius, s (None when never reached).
        error: smallest distance to the waypoint after the previous one, m (goal error),
            searched to the end of the run.
        closest_time: when that smallest distance occurred, s.
        visit_error: smallest distance during this visit alone, m (see
            :func:`waypoint_results`; NaN when the run ended before the visit began). On a
            route that comes back to a point (laps) ``error`` is the best of this and every
            later visit, ``visit_error`` is this visit's.
        visit_closest_time: when ``visit_error`` occurred, s.
        visit_start, visit_end: the visit's stretch of the run, s.
        visit_reached: ``visit_error`` is within the reach radius (``reached`` may come
            from a later visit).
    """

    index: int
    x: float
    y: float
    reached: bool
    time: float | None
    error: float
    closest_time: float
    visit_error: float = math.nan
    visit_closest_time: float = math.nan
    visit_start: float = math.nan
    visit_end: float = math.nan
    visit_reached: bool = False


def _track_arrays(
    t: ArrayLike, x: ArrayLike, y: ArrayLike, reach_radius: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The checked inputs of the waypoint functions: t, x, y as float arrays."""
    if not (math.isfinite(reach_radius) and reach_radius > 0):
        raise InvalidInputError("reach_radius must be positive")
    ta = np.asarray(t, np.float64)
    xa, ya = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if not (ta.shape == xa.shape == ya.shape) or ta.ndim != 1:
        raise InvalidInputError("t, x and y must be 1-D arrays of one length")
    return ta, xa, ya


def waypoint_results(
    t: ArrayLike,
    x: ArrayLike,
    y: ArrayLike,
    waypoints: Sequence[tuple[float, float]],
    reach_radius: float,
) -> list[WaypointResult]:
    """Time to each waypoint and its goal error, in sequence order.

    The search for waypoint k starts where waypoint k − 1 was reached (or, if it never
    was, where the robot passed closest to it), so a route that revisits a point counts
    each visit once. The error is measured until the end of the run.

    Each waypoint's *visit* (``visit_error``, :func:`waypoint_visits`) is bounded on both
    sides, so that a miss on one lap is not covered by a pass on the next.

    Args:
        t: times, s.
        x, y: true robot position, world, m (NaN samples are skipped).
        waypoints: (x, y) in driving order, laps unrolled, m.
        reach_radius: reached within this distance, m (> 0).
    """
    ta, xa, ya = _track_arrays(t, x, y, reach_radius)
    out: list[WaypointResult] = []
    start = 0
    for k, (wx, wy) in enumerate(waypoints):
        d = np.hypot(xa[start:] - wx, ya[start:] - wy)
        d = np.where(np.isfinite(d), d, np.inf)
        if d.size == 0 or not np.any(np.isfinite(d)):
            out.append(WaypointResult(k, wx, wy, False, None, math.nan, math.nan))
            continue
        closest = int(np.argmin(d))
        inside = np.flatnonzero(d <= reach_radius)
        if inside.size:
            first = int(inside[0])
            out.append(
                WaypointResult(
                    k,
                    wx,
                    wy,
                    True,
                    float(ta[start + first]),
                    float(d[closest]),
                    float(ta[start + closest]),
                )
            )
            start += first
        else:
            out.append(
                WaypointResult(
                    k, wx, wy, False, None, float(d[closest]), float(ta[start + closest])
                )
            )
            start += closest
    visits = waypoint_visits(ta, xa, ya, waypoints, reach_radius)
    return [
        replace(
            w,
            visit_error=visit.error,
            visit_closest_time=visit.closest_time,
            visit_start=visit.start,
            visit_end=visit.end,
            visit_reached=bool(visit.error <= reach_radius),
        )
        for w, visit in zip(out, visits, strict=True)
    ]


@dataclass(frozen=True, slots=True)
class WaypointVisit:
    """One waypoint's visit: the stretch of the run in which it was the robot's goal.

    Attributes:
        start, end: the stretch, s (NaN when the run ended before it began).
        error: the smallest distance to the waypoint in it, m (NaN likewise).
        closest_time: when that occurred, s.
    """

    start: float
    end: float
    error: float
    closest_time: float


def _visit_direction(
    waypoints: Sequence[tuple[float, float]], k: int, first: FloatArray
) -> FloatArray:
    """Unit normal of the line that ends the visit to waypoint k: the bisector of the
    corner there (mean of the incoming and outgoing directions), the incoming direction
    at a U-turn or the last point; the incoming leg of waypoint 0 starts at ``first``."""
    here = np.asarray(waypoints[k], np.float64)
    before = first if k == 0 else np.asarray(waypoints[k - 1], np.float64)

    def unit(v: FloatArray) -> FloatArray | None:
        n = float(np.linalg.norm(v))
        return v / n if n > 1e-9 else None

    u_in = unit(here - before)
    u_out = (
        unit(np.asarray(waypoints[k + 1], np.float64) - here) if k + 1 < len(waypoints) else None
    )
    if u_in is None:
        return u_out if u_out is not None else np.zeros(2)
    if u_out is None:
        return u_in
    mean = unit(u_in + u_out)
    return u_in if mean is None else mean


def waypoint_visits(
    t: ArrayLike,
    x: ArrayLike,
    y: ArrayLike,
    waypoints: Sequence[tuple[float, float]],
    reach_radius: float,
) -> list[WaypointVisit]:
    """Each waypoint's visit, in sequence order, and its goal error.

    Visit k begins where visit k − 1 ended (the first sample for k = 0) and ends at the
    first later sample where the robot

    * has crossed the line through the waypoint normal to the corner's bisector (the
      mean of the directions from the previous waypoint and to the next one; the
      incoming direction at a U-turn or the last waypoint; for waypoint 0 the incoming
      leg starts at the robot's first position), or
    * has been within ``reach_radius`` of it and left that disc again, or
    * is farther from it than twice its nearest approach so far plus ``reach_radius``
      (it went by and on),

    and it runs on while the distance still falls (so the nearest approach is in it). The
    last waypoint's visit runs to the end of the run. A robot that cuts a corner still
    crosses the bisector; one that stops short of a U-turn's point and turns back leaves
    by the third rule.

    Args: as :func:`waypoint_results`.
    """
    ta, xa, ya = _track_arrays(t, x, y, reach_radius)
    ok = np.isfinite(xa) & np.isfinite(ya)
    out: list[WaypointVisit] = []
    if not np.any(ok):
        return [WaypointVisit(math.nan, math.nan, math.nan, math.nan) for _ in waypoints]
    first = np.array([xa[ok][0], ya[ok][0]])
    n = ta.size
    start = int(np.flatnonzero(ok)[0])
    for k, (wx, wy) in enumerate(waypoints):
        if start >= n:
            out.append(WaypointVisit(math.nan, math.nan, math.nan, math.nan))
            continue
        d = np.where(ok[start:], np.hypot(xa[start:] - wx, ya[start:] - wy), np.inf)
        end = n - 1
        if k + 1 < len(waypoints):
            normal = _visit_direction(waypoints, k, first)
            crossed = (xa[start:] - wx) * normal[0] + (ya[start:] - wy) * normal[1] >= 0.0
            nearest = np.minimum.accumulate(d)
            was_in = np.maximum.accumulate(d <= reach_radius)
            left = was_in & (d > reach_radius)
            gone = d > 2.0 * nearest + reach_radius
            done = np.flatnonzero(ok[start:] & (crossed | left | gone))
            if done.size:
                end = start + int(done[0])
                # d is inf where a sample is missing: the run-on stops there
                while end + 1 < n and d[end + 1 - start] < d[end - start]:
                    end += 1
        window = d[: end - start + 1]
        closest = int(np.argmin(window))
        error = float(window[closest])
        out.append(
            WaypointVisit(
                float(ta[start]),
                float(ta[end]),
                error if math.isfinite(error) else math.nan,
                float(ta[start + closest]) if math.isfinite(error) else math.nan,
            )
        )
        start = end + 1 if k + 1 < len(waypoints) else n
    return out


@dataclass(frozen=True, slots=True)
class GateCheck:
    """Gate correctness of thesis §5.1.

    Attributes:
        samples: lead outputs looked at.
        gated_samples: outputs with the gate closed.
        gated_zero_fraction: of those, the fraction with O_S = O_T = 0 exactly (must be 1).
        distance_valid_fraction: fraction of outputs with a finite O_D (must be 1 while
            a user is tracked: O_D is output gate or not).
        gated_fraction: gated_samples / samples.
    """

    samples: int
    gated_samples: int
    gated_zero_fraction: float
    distance_valid_fraction: float
    gated_fraction: float


def gate_check(
    gate_open: ArrayLike, speed_command: ArrayLike, turn_command: ArrayLike, distance: ArrayLike
) -> GateCheck:
    """Check that gated outputs carry zero commands and that O_D is always output.

    Samples whose O_S is NaN (no lead output at all) are not counted.
    """
    g = np.asarray(gate_open).astype(bool)
    s = np.asarray(speed_command, np.float64)
    r = np.asarray(turn_command, np.float64)
    d = np.asarray(distance, np.float64)
    if not (g.shape == s.shape == r.shape == d.shape):
        raise InvalidInputError("gate, commands and distance must have one shape")
    have = ~np.isnan(s)
    n = int(np.count_nonzero(have))
    gated = have & ~g
    n_gated = int(np.count_nonzero(gated))
    zero = int(np.count_nonzero(gated & (s == 0.0) & (r == 0.0)))
    return GateCheck(
        samples=n,
        gated_samples=n_gated,
        gated_zero_fraction=zero / n_gated if n_gated else math.nan,
        distance_valid_fraction=(
            int(np.count_nonzero(have & np.isfinite(d))) / n if n else math.nan
        ),
        gated_fraction=n_gated / n if n else math.nan,
    )


@dataclass(frozen=True, slots=True)
class GestureCheck:
    """What the lead reported during one scripted gesture of §5.1.

    Attributes:
        label: the gesture's name.
        start, end: the window looked at (the middle of the gesture), s.
        expect: "speed+", "speed-", "turn+", "turn-" or "gated".
        mean_speed_command: mean O_S in the window, m.
        mean_turn_command: mean O_T in the window, rad.
        gate_open_fraction: fraction of the window with the gate open.
        passed: the expected sign (commands) or a closed gate (gated gestures) held.
    """

    label: str
    start: float
    end: float
    expect: str
    mean_speed_command: float
    mean_turn_command: float
    gate_open_fraction: float
    passed: bool


def gesture_checks(
    t: ArrayLike,
    gate_open: ArrayLike,
    speed_command: ArrayLike,
    turn_command: ArrayLike,
    windows: Sequence[tuple[str, float, float, str]],
    *,
    min_gated_fraction: float = 0.9,
) -> list[GestureCheck]:
    """Check each scripted gesture: the sign of O_S / O_T, or a closed gate.

    Args:
        t: times, s.
        gate_open: gate flag per sample.
        speed_command, turn_command: O_S (m), O_T (rad).
        windows: (label, start, end, expect) with expect one of "speed+", "speed-",
            "turn+", "turn-", "gated".
        min_gated_fraction: a gated gesture passes when at least this fraction of its
            window is gated.
    """
    ta = np.asarray(t, np.float64)
    g = np.asarray(gate_open).astype(bool)
    s = np.asarray(speed_command, np.float64)
    r = np.asarray(turn_command, np.float64)
    out: list[GestureCheck] = []
    for label, start, end, expect in windows:
        sel = (ta >= start) & (ta <= end) & ~np.isnan(s)
        if not np.any(sel):
            out.append(GestureCheck(label, start, end, expect, math.nan, math.nan, math.nan, False))
            continue
        ms, mt = float(np.mean(s[sel])), float(np.mean(r[sel]))
        open_fraction = float(np.mean(g[sel]))
        passed = {
            "speed+": ms > 0.0 and open_fraction > 0.5,
            "speed-": ms < 0.0 and open_fraction > 0.5,
            "turn+": mt > 0.0 and open_fraction > 0.5,
            "turn-": mt < 0.0 and open_fraction > 0.5,
            "gated": 1.0 - open_fraction >= min_gated_fraction,
        }.get(expect)
        if passed is None:
            raise InvalidInputError(f"unknown expectation {expect!r}")
        out.append(GestureCheck(label, start, end, expect, ms, mt, open_fraction, passed))
    return out


def resample_by_arc_length(x: ArrayLike, y: ArrayLike, n: int) -> FloatArray:
    """``n`` points equally spaced in arc length along the polyline (x, y), (n, 2), m.

    Raises:
        InvalidInputError: fewer than 2 finite points, zero length, or n < 2.
    """
    if n < 2:
        raise InvalidInputError("need n ≥ 2 samples")
    pts = _xy(x, y)
    if len(pts) < 2:
        raise InvalidInputError("a track needs at least two finite points")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        raise InvalidInputError("the track has zero length")
    keep = np.concatenate([[True], seg > 0])
    s, pts = s[keep], pts[keep]
    grid = np.linspace(0.0, float(s[-1]), n)
    return np.column_stack([np.interp(grid, s, pts[:, 0]), np.interp(grid, s, pts[:, 1])])


@dataclass(frozen=True, slots=True)
class TrackDifference:
    """Distance between two tracks at equal fractions of their arc length, m."""

    mean: float
    max: float
    rms: float
    length_a: float
    length_b: float
    samples: int


def track_difference(
    a_xy: tuple[ArrayLike, ArrayLike], b_xy: tuple[ArrayLike, ArrayLike], n: int = 500
) -> TrackDifference:
    """Repeatability of two runs (§5.2): both tracks resampled at ``n`` equal arc-length
    fractions, then the point-to-point distances' mean, max and RMS."""
    a = resample_by_arc_length(a_xy[0], a_xy[1], n)
    b = resample_by_arc_length(b_xy[0], b_xy[1], n)
    d = np.hypot(*(a - b).T)
    la = float(np.sum(np.hypot(*np.diff(_xy(*a_xy), axis=0).T)))
    lb = float(np.sum(np.hypot(*np.diff(_xy(*b_xy), axis=0).T)))
    return TrackDifference(
        float(np.mean(d)), float(np.max(d)), float(np.sqrt(np.mean(d * d))), la, lb, n
    )


def to_jsonable(value: object) -> object:
    """A JSON-ready copy: dataclasses → dicts, enums → values, NaN/inf → None, numpy → float."""
    if is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(asdict(value))
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    return value
