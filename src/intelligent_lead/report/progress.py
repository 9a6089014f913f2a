"""Progress metrics of a run: time spent without progress (stalls) and the BARN score.

* **Stalls.** A run's progress is a distance still to go, sampled over time (the geodesic
  distance to the goal, or the route length left). Progress is made each time it falls
  ``progress`` m below its best value so far; a *stall* is a stretch between two such
  moments (or from the last one to the end) longer than ``threshold`` s. Driving at
  0.1 m/s makes progress every second, so the default threshold of 1 s counts a robot
  that turns on the spot, dithers or stands still, never one that drives slowly.
  :func:`stalls` returns the total and the longest.
* **BARN score** (Perille et al., "Benchmarking Metric Ground Navigation", SSRR 2020;
  the-barn-challenge's ``run.py``): ``success × T_opt / clip(T, 2 T_opt, 8 T_opt)`` with
  ``T_opt`` = reference path length / maximum speed. A perfect run scores 0.5 (it cannot
  beat twice the optimal time), a failed one 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import InvalidInputError

__all__ = ["StallSummary", "barn_score", "route_remaining", "stalls"]


@dataclass(frozen=True, slots=True)
class StallSummary:
    """Stretches without progress (s).

    Attributes:
        total: summed duration of the stalls, s.
        longest: the longest stretch without progress (0 when none is over the threshold), s.
        count: number of stalls.
    """

    total: float
    longest: float
    count: int


def stalls(
    times: Sequence[float],
    remaining: Sequence[float],
    progress: float = 0.1,
    threshold: float = 1.0,
) -> StallSummary:
    """Stalls of a distance-to-go series (see the module docstring).

    Args:
        times: sample times, s, non-decreasing.
        remaining: distance still to go at each time, m (NaN samples are skipped).
        progress: the decrease that counts as progress, m.
        threshold: stretches up to this long are not stalls, s.

    Raises:
        InvalidInputError: lengths differ, times go backwards, bad parameters.
    """
    if len(times) != len(remaining):
        raise InvalidInputError("times and remaining must have the same length")
    if not (math.isfinite(progress) and progress > 0):
        raise InvalidInputError(f"progress must be positive, got {progress}")
    if not (math.isfinite(threshold) and threshold >= 0):
        raise InvalidInputError(f"threshold must be ≥ 0, got {threshold}")
    if not times:
        return StallSummary(0.0, 0.0, 0)
    best = math.inf
    since = float(times[0])
    total = longest = 0.0
    count = 0
    previous = -math.inf
    for t_raw, d_raw in zip(times, remaining, strict=True):
        t, d = float(t_raw), float(d_raw)
        if t < previous:
            raise InvalidInputError("times must not decrease")
        previous = t
        if math.isnan(d):
            continue
        if d < best - progress or (best == math.inf and math.isfinite(d)):
            stretch = t - since
            if stretch > threshold:
                total += stretch
                longest = max(longest, stretch)
                count += 1
            best, since = d, t
    stretch = float(times[-1]) - since
    if stretch > threshold:
        total += stretch
        longest = max(longest, stretch)
        count += 1
    return StallSummary(total, longest, count)


def route_remaining(
    t: ArrayLike,
    x: ArrayLike,
    y: ArrayLike,
    waypoints: Sequence[tuple[float, float]],
    reached_times: Sequence[float | None],
) -> NDArray[np.float64]:
    """Distance still to go along a waypoint route at each sample, m.

    At time ``t`` the target is the first waypoint not yet reached (``reached_times[k]``
    None or later than ``t``); the distance to go is the straight distance to it plus the
    legs between the waypoints after it. NaN once every waypoint is reached.

    Args:
        t, x, y: samples (s; world m).
        waypoints: the route in driving order (laps unrolled), m.
        reached_times: when each waypoint was reached, s (None: never).
    """
    ta = np.asarray(t, dtype=np.float64)
    xa, ya = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if not (ta.shape == xa.shape == ya.shape) or ta.ndim != 1:
        raise InvalidInputError("t, x and y must be 1-D arrays of one length")
    if len(reached_times) != len(waypoints):
        raise InvalidInputError("one reached time per waypoint")
    n = len(waypoints)
    pts = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    legs = np.hypot(*np.diff(pts, axis=0).T) if n > 1 else np.zeros(0)
    after = np.concatenate([np.cumsum(legs[::-1])[::-1], [0.0]]) if n else np.zeros(0)
    times = np.array([math.inf if r is None else r for r in reached_times], dtype=np.float64)
    # the target at t: the number of waypoints reached by then (reach times in order)
    target = np.searchsorted(np.maximum.accumulate(times) if n else times, ta, side="right")
    out = np.full(ta.shape, np.nan)
    live = target < n
    k = target[live]
    out[live] = np.hypot(xa[live] - pts[k, 0], ya[live] - pts[k, 1]) + after[k]
    return out


def barn_score(success: bool, time: float, optimal_time: float) -> float:
    """``success × T_opt / clip(T, 2 T_opt, 8 T_opt)`` (module docstring); 0 on failure.

    Raises:
        InvalidInputError: ``optimal_time`` not positive and finite.
    """
    if not (math.isfinite(optimal_time) and optimal_time > 0):
        raise InvalidInputError(f"optimal time must be positive, got {optimal_time}")
    if not success:
        return 0.0
    clipped = min(max(time, 2.0 * optimal_time), 8.0 * optimal_time)
    return optimal_time / clipped
