"""Pieces of the user model: the reaction-delay line, the two-segment arm, planar helpers.

The elbow follows the triangle of thesis (4.2); the delay line is the user's reaction time
(see ``docs/simulator-user.md``).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.sim.user_config import ClearanceFn, SupportsClearance

__all__ = ["DelayLine", "clearance_of", "planar_rotation", "solve_elbow", "wrap_angle"]

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]


class DelayLine:
    """A pure transport delay on a time-stamped vector signal (the user's reaction time).

    :meth:`read` returns the newest value pushed at or before ``t − delay``; before any
    value is that old it returns the oldest one (the user has not reacted yet).
    """

    def __init__(self, delay: float) -> None:
        """Create the line.

        Args:
            delay: transport delay, s, ≥ 0.
        """
        if not (math.isfinite(delay) and delay >= 0):
            raise ConfigurationError(f"delay must be non-negative, got {delay}")
        self._delay = delay
        self._buffer: deque[tuple[float, FloatArray]] = deque()

    def push(self, t: float, value: FloatArray) -> None:
        """Append ``value`` observed at ``t`` (s); times must not go backwards."""
        self._push_owned(t, np.array(value, dtype=np.float64))

    def _push_owned(self, t: float, value: FloatArray) -> None:
        """:meth:`push` of a float64 array the caller hands over (kept, not copied)."""
        if self._buffer and t < self._buffer[-1][0]:
            raise TimestampError(f"delay line time went backwards: {t} < {self._buffer[-1][0]}")
        self._buffer.append((t, value))

    def read(self, t: float) -> FloatArray | None:
        """The value seen ``delay`` seconds before ``t``; None if nothing was pushed."""
        value = self._peek(t)
        return None if value is None else value.copy()

    def _peek(self, t: float) -> FloatArray | None:
        """:meth:`read` without the copy (the caller must not modify the array)."""
        if not self._buffer:
            return None
        cutoff = t - self._delay
        while len(self._buffer) > 1 and self._buffer[1][0] <= cutoff + 1e-12:
            self._buffer.popleft()
        return self._buffer[0][1]

    def clear(self) -> None:
        """Forget everything (e.g. when the signal disappears)."""
        self._buffer.clear()


def solve_elbow(
    shoulder: FloatArray,
    wrist: FloatArray,
    upper_arm: float,
    forearm: float,
    preferred: FloatArray,
) -> FloatArray:
    """Elbow position of a two-segment arm with both ends given (world frame, m).

    The elbow lies on the circle of points at ``upper_arm`` from the shoulder and
    ``forearm`` from the wrist; the point chosen is the one toward ``preferred`` (e.g.
    down and outward). Law of cosines on the shoulder–elbow–wrist triangle of thesis
    (4.2): along the shoulder→wrist axis at ``a = (L_UA² − L_LA² + d²) / (2 d)``, off it
    by ``√(L_UA² − a²)``.

    Args:
        shoulder: shoulder joint, (3,), m.
        wrist: wrist joint, (3,), m.
        upper_arm: L_UA, m.
        forearm: L_LA, m.
        preferred: direction (3,) the elbow should point toward.

    Returns:
        The elbow, (3,), m.

    Raises:
        InvalidInputError: the distance is outside ``[|L_UA − L_LA|, L_UA + L_LA]``.
    """
    elbow = _elbow_xyz(_xyz(shoulder), _xyz(wrist), upper_arm, forearm, _xyz(preferred))
    return np.array(elbow)


def _xyz(v: FloatArray) -> Vec3:
    x, y, z = np.asarray(v, dtype=np.float64).tolist()
    return (x, y, z)


def _elbow_xyz(
    shoulder: Vec3, wrist: Vec3, upper_arm: float, forearm: float, preferred: Vec3
) -> Vec3:
    """:func:`solve_elbow` in floats: numpy's element-wise operations and 3-term dot
    products in the same order, so the same bits."""
    sx, sy, sz = shoulder
    rx, ry, rz = wrist[0] - sx, wrist[1] - sy, wrist[2] - sz
    d = math.sqrt(rx * rx + ry * ry + rz * rz)
    if not (abs(upper_arm - forearm) - 1e-12 <= d <= upper_arm + forearm + 1e-12) or d == 0.0:
        raise InvalidInputError(
            f"shoulder–wrist distance {d:.4f} m outside the arm's range "
            f"[{abs(upper_arm - forearm):.4f}, {upper_arm + forearm:.4f}]"
        )
    ax, ay, az = rx / d, ry / d, rz / d
    a = (upper_arm**2 - forearm**2 + d**2) / (2.0 * d)  # (4.2)'s triangle
    h = math.sqrt(max(upper_arm**2 - a**2, 0.0))
    px, py, pz = _off_axis(preferred, ax, ay, az)
    norm = math.sqrt(px * px + py * py + pz * pz)
    if norm < 1e-9:
        # preferred along the arm: any perpendicular will do; pick one deterministically
        trial = (1.0, 0.0, 0.0) if abs(ax) < 0.9 else (0.0, 1.0, 0.0)
        px, py, pz = _off_axis(trial, ax, ay, az)
        norm = math.sqrt(px * px + py * py + pz * pz)
    px, py, pz = px / norm, py / norm, pz / norm
    return (sx + a * ax + h * px, sy + a * ay + h * py, sz + a * az + h * pz)


def _off_axis(v: Vec3, ax: float, ay: float, az: float) -> Vec3:
    """``v − (v · a) a`` for a unit axis ``a``."""
    k = v[0] * ax + v[1] * ay + v[2] * az
    return (v[0] - k * ax, v[1] - k * ay, v[2] - k * az)


def clearance_of(world: SupportsClearance | ClearanceFn | None) -> ClearanceFn | None:
    """The clearance function of a ``World`` (its ``clearance``), a callable, or None."""
    if world is None:
        return None
    method = getattr(world, "clearance", None)
    if callable(method):
        return method  # type: ignore[no-any-return]
    if callable(world):
        return world
    raise InvalidInputError(f"world must have .clearance or be callable, got {type(world)}")


def planar_rotation(yaw: float) -> FloatArray:
    """3×3 rotation about z by ``yaw`` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to (−π, π], rad."""
    return math.atan2(math.sin(angle), math.cos(angle))
