"""Walking with the robot: the user feels the lead's anchor and walks in the robot's track.

The passive lead's joint friction lets the hand feel where the robot's end of the lead
goes. The user matches the anchor's velocity (feed-forward) and corrects its spacing to a
target point: for a FOLLOWER (guide dog) the point ``follow_distance`` behind the anchor
along the robot's forward direction, like a person behind a guide dog; for a LEADER the
point of the anchor's own recent path ``distance`` away (its *breadcrumbs*), so a robot
turning on the spot does not swing the user wide. A LEADER never closes in on the anchor:
where the anchor is nearer than ``distance`` (the robot stopped or turned toward the user)
the point is at ``distance`` from the anchor, in the direction halfway between the way
from the anchor to the user and the way straight behind the robot: a person behind a
robot that stops or turns steps back to keep the lead at arm's length rather than walking
into it (the lead's gate needs the arm in front of the chest), and walks round to behind
the robot again. Stepping straight back alone left the user wherever the turn had swung
the anchor past them: beside the robot after a corner taken on the spot, or ahead of it
after a sharp one, out of the skeleton camera's view.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["TrackFollower"]

FloatArray = NDArray[np.float64]

_CRUMB_SPACING = 0.02
"""Spacing of the remembered anchor path, m."""
_CRUMBS_KEPT = 400
"""Most path points remembered (8 m at the spacing above)."""


class TrackFollower:
    """Walking velocity that keeps the user at a point of the robot's track."""

    def __init__(self, distance: float, gain: float, *, breadcrumbs: bool) -> None:
        """Create the follower.

        Args:
            distance: spacing kept from the anchor (horizontal), m.
            gain: how fast the spacing is corrected, 1/s.
            breadcrumbs: walk to the anchor's own path (LEADER) rather than to the point
                straight behind it (FOLLOWER).
        """
        self._distance = distance
        self._gain = gain
        self._breadcrumbs = breadcrumbs
        self._prev: tuple[float, FloatArray] | None = None
        self._crumbs: list[tuple[float, float]] = []  # the anchor's path, oldest first

    def velocity(self, t: float, anchor: FloatArray, position: FloatArray) -> FloatArray:
        """Planar walking velocity (world, m/s) toward the track point.

        Args:
            t: time the (delayed) anchor reading belongs to, s.
            anchor: (x, y, z, fx, fy, fz): the anchor (world, m) and the robot's forward
                direction there (zero when unknown).
            position: the user's floor position (world, m), (2,).
        """
        # the FOLLOWER's planar vectors in floats (250 Hz; numpy's per-call cost dominates)
        ax, ay, _, fx, fy, _ = anchor.tolist()
        vx = vy = 0.0
        prev = self._prev
        if prev is not None and t > prev[0]:
            span = t - prev[0]
            vx, vy = (ax - float(prev[1][0])) / span, (ay - float(prev[1][1])) / span
        self._prev = (t, anchor.copy())
        norm = math.sqrt(fx * fx + fy * fy)
        if norm > 1e-9:
            px, py = position.tolist()
            if not self._breadcrumbs:
                tx = ax - self._distance * fx / norm
                ty = ay - self._distance * fy / norm
                return np.array((vx + self._gain * (tx - px), vy + self._gain * (ty - py)))
            tx, ty = self._breadcrumb_xy(ax, ay, px, py)
            rx, ry = px - ax, py - ay
            gap = math.sqrt(rx * rx + ry * ry)
            if 1e-9 < gap < self._distance:
                # back to arm's length, and round toward behind the robot: the bisector
                # of the way to the user and the robot's backward direction
                ux, uy = rx / gap - fx / norm, ry / gap - fy / norm
                unit = math.sqrt(ux * ux + uy * uy)
                if unit < 1e-9:  # the user dead ahead of the anchor: straight away from it
                    ux, uy, unit = rx / gap, ry / gap, 1.0
                tx = ax + ux / unit * self._distance
                ty = ay + uy / unit * self._distance
            return np.array((vx + self._gain * (tx - px), vy + self._gain * (ty - py)))
        velocity = np.array((vx, vy))
        rel = anchor[:2] - position
        dist = float(np.linalg.norm(rel))
        if dist < 1e-9:
            return velocity
        out: FloatArray = velocity + self._gain * (dist - self._distance) * rel / dist
        return out

    def breadcrumb(self, anchor: FloatArray, position: FloatArray) -> FloatArray:
        """The newest point of the anchor's recent path that lies ``distance`` (m, straight
        line) from the anchor: where the user walks to follow the robot.

        Straight-line, not along the path: when the robot turns on the spot its anchor
        circles the robot, and a point measured along that circle would be inside it.
        """
        ax, ay = np.asarray(anchor, dtype=np.float64).tolist()
        px, py = np.asarray(position, dtype=np.float64).tolist()
        return np.array(self._breadcrumb_xy(ax, ay, px, py))

    def _breadcrumb_xy(self, ax: float, ay: float, px: float, py: float) -> tuple[float, float]:
        """:meth:`breadcrumb` of the anchor ``(ax, ay)`` and the user ``(px, py)`` in floats
        (the path is searched point by point: numpy's per-call cost would dominate)."""
        distance = self._distance
        crumbs = self._crumbs
        if crumbs:
            lx, ly = crumbs[-1]
            dx, dy = ax - lx, ay - ly
        if not crumbs or math.sqrt(dx * dx + dy * dy) > _CRUMB_SPACING:
            crumbs.append((ax, ay))
            if len(crumbs) > _CRUMBS_KEPT:
                del crumbs[: _CRUMBS_KEPT // 4]
        for cx, cy in reversed(crumbs):
            dx, dy = cx - ax, cy - ay
            gap = math.sqrt(dx * dx + dy * dy)
            if gap >= distance:
                k = distance / gap
                return (ax + dx * k, ay + dy * k)
        # no track that far back yet: keep the distance along the line to the user
        rx, ry = px - ax, py - ay
        norm = math.sqrt(rx * rx + ry * ry)
        if norm < 1e-9:
            return (ax, ay)
        return (ax + rx / norm * distance, ay + ry / norm * distance)
