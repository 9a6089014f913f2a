"""The LEADER: a person who steers the robot from behind through the lead (thesis §5.3–5.4).

In the mobile-joystick and collaboration experiments the user walks behind the robot,
holding the lead, and steers the robot with the Fig. 4.1 gestures: wrist left = turn left,
wrist forward = faster. A person doing this watches the *robot*, not their own feet:

1. **Perception.** The robot's centre (the lead's anchor less its mounting offset
   :attr:`LeaderConfig.anchor_in_robot`) and heading are seen through a visuomotor delay
   (:attr:`LeaderConfig.reaction_delay`); the robot's speed is judged from that delayed
   motion (first-order smoothed).
2. **Route.** The person knows the route (the lap's points in order) and how long the lap
   should take. A point counts as passed when the robot's centre comes within
   :attr:`LeaderConfig.pass_radius` of it, goes past it, or came within the route's reach
   radius and moves away again (the metrics judge how near it passed).
3. **Steering.** The robot is aimed at a point :attr:`LeaderConfig.lookahead` ahead of
   its projection on the route (round the coming corner, at most ``corner_cut`` past it;
   0 stops the aim at the point), shifted sideways around furniture the person knows until the
   lane the robot's body will sweep, from its footprint to
   :attr:`LeaderConfig.detour_horizon` beyond the aim, is :attr:`LeaderConfig.robot_clearance`
   clear (the detour starts while the robot can still take it up). The wrist moves sideways in
   proportion to the bearing error, ``left = turn_gesture_gain · α``, and forward in
   proportion to the error of the speed the person expects a moment ahead,
   ``forward = speed_gesture_gain · (v_desired − (v + speed_anticipation · a))`` with ``a``
   the robot's judged acceleration (``brake_gesture_gain`` in place of the gain when the
   robot runs ahead of the pace: holding back is firmer than urging on), both clipped to
   ``gesture_limit``. A push changes the
   robot's *acceleration* (the controller adds the user's walking speed to its distance
   PD, and the user walks at the robot's pace), so the speed loop is an integrator behind
   about a second of delay: the small gain and the anticipation keep it from surging past
   the pace. The pace asked for is the lap's remaining path over the time left to the
   lap's deadline on the run's absolute schedule (lap k ends at the sum of the first k
   lap times), at most ``pace_margin`` times the lap's planned pace (its path over its
   time) and ``cruise_limit``, slowed by ``cos α`` in a turn.
4. **Noise.** A slow hand tremor (Ornstein–Uhlenbeck, :attr:`LeaderConfig.noise` 1σ,
   :attr:`LeaderConfig.noise_time`) rides on both axes.
5. **Recovery.** A robot that stands still for :attr:`LeaderConfig.stall_time` while it
   should move (a safety stop, an obstacle in its stop zone) is steered out: no push but
   :attr:`LeaderConfig.recovery_push`, and a turn toward the *escape heading*: of the
   headings nearest the bearing of the aim point (10° steps either way) the first whose
   straight lane ahead (:attr:`LeaderConfig.escape_length`) does not come nearer any known
   obstacle than the robot already is (or than ``robot_clearance``, where it is farther).
   A person turns a robot that faces a desk away from it before pushing on: once the
   robot faces within :attr:`LeaderConfig.recovery_aligned` of the way out the push for
   the pace comes back (a robot that only crawls is pushed on, not held to the recovery
   push, which would keep it crawling below the stall speed). The
   supervisor allows turning on the spot during an obstacle stop, and creeping once the
   obstacle is beside or behind the robot, which is what that heading gives; it still
   never lets the robot drive into an obstacle. The turn is proportional to the heading
   error (clipped), not a full-deflection bang-bang, which would limit-cycle through the
   delays around a heading.

Positions are world frame (m), angles rad counter-clockwise; gestures are the wrist offset
from the neutral grip in the user's body frame (x forward, y left, z up), m.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.sim.user_body import DelayLine, wrap_angle
from intelligent_lead.sim.user_config import ClearanceFn, LeaderRoute, UserConfig

__all__ = ["LeaderSteering"]

FloatArray = NDArray[np.float64]

_DETOUR_STEP = 0.05
"""Resolution of the sideways shift searched around obstacles, m."""
_DETOUR_TIME = 0.7
"""How fast the chosen detour is taken up (a person plans a steady arc), s."""
_REPLAN_TIME = 0.1
"""How often the detour is judged again, s (a person re-plans at a few hertz; the shift is
taken up over ``_DETOUR_TIME`` anyway, so a faster judgement changes nothing visible)."""
_SPEED_TIME = 0.5
"""Smoothing of the judged robot speed, s."""
_SAMPLE_STEP = 0.1
"""Spacing of the clearance checks along the lane the robot is steered along, m."""
_WENT_BY = 0.1
"""A point the robot came near counts as passed once it is this much farther again, m."""
_MIN_TIME_LEFT = 5.0
"""Remaining lap time below which the leader stops hurrying, s."""
_ACCEL_TIME = 0.5
"""Smoothing of the judged robot acceleration, s."""
_ESCAPE_STEP = math.radians(10.0)
"""Resolution of the headings searched for a way out of a stall, rad."""
_ESCAPE_TOLERANCE = 0.02
"""Lane clearance below the robot's present one still counted as not nearer, m (the
lane's samples do not fall on the robot's centre)."""


class LeaderSteering:
    """The LEADER's judgement and hand: from the robot it sees to the gesture it makes."""

    def __init__(self, route: LeaderRoute, config: UserConfig, rng: np.random.Generator) -> None:
        """Create the leader.

        Args:
            route: the lap's points, lap times and reach radius.
            config: the user (gesture gains and limit, :attr:`UserConfig.leader`).
            rng: the tremor's random source.
        """
        self._route = route
        self._config = config
        self._leader = config.leader
        self._rng = rng
        self._points = np.asarray(route.waypoints, dtype=np.float64)
        # the route's length after each waypoint, by the same numpy sum as before (asked
        # at every step, changing only when the next waypoint does)
        self._tail_length = [
            float(np.sum(np.linalg.norm(np.diff(self._points[i:], axis=0), axis=1)))
            if len(self._points) - i > 1
            else 0.0
            for i in range(len(self._points))
        ]
        self._seen = DelayLine(self._leader.reaction_delay)
        self._index = 0
        self._lap = 0
        self._lap_start: float | None = None
        self._run_start = 0.0
        self._lap_path = 0.0
        self._deadlines = np.cumsum(np.asarray(route.lap_times, dtype=np.float64))
        self._accel = 0.0
        self._previous: FloatArray | None = None
        self._closest = math.inf
        self._last: tuple[float, FloatArray] | None = None
        self._speed = 0.0
        self._detour = 0.0
        self._shift = 0.0
        self._planned_at: float | None = None
        self._stalled_for = 0.0
        self._escape: tuple[FloatArray, float] | None = None
        self._push_bias = 0.0
        """The integral part of the push, m (see ``LeaderConfig.push_integral_time``)."""
        self._noise = np.zeros(2)
        self._t: float | None = None

    # ------------------------------------------------------------------ state
    @property
    def waypoint_index(self) -> int:
        """Index of the route point the robot is being steered to."""
        return self._index

    @property
    def laps_completed(self) -> int:
        """Laps the robot has been steered round."""
        return self._lap

    @property
    def done(self) -> bool:
        """Every lap has been driven."""
        return self._lap >= len(self._route.lap_times)

    @property
    def recovering(self) -> bool:
        """The robot has stood still too long and is being steered out."""
        return self._stalled_for >= self._leader.stall_time

    @property
    def escaping(self) -> bool:
        """A stalled robot is being steered out along an escape heading (until it is
        ``robot_clearance`` clear or ``escape_length`` from where it stalled)."""
        return self._escape is not None

    def _update_escape(
        self, centre: FloatArray, bearing: float, clearance: ClearanceFn | None
    ) -> None:
        """Start, keep or end the escape from a stall. The heading is chosen when the
        stall is noticed and kept (a person picks a way out and takes it; re-choosing it
        as the aim point swings would turn the robot back and forth)."""
        lead = self._leader
        if clearance is None:
            self._escape = None
            return
        if self.recovering and self._escape is None:
            self._escape = (centre.copy(), self.escape_heading(centre, bearing, clearance))
        if self._escape is None:
            return
        here = float(np.asarray(clearance(centre[None, :]), dtype=np.float64)[0])
        gone = float(np.linalg.norm(centre - self._escape[0]))
        if here >= lead.robot_clearance or gone >= lead.escape_length:
            self._escape = None

    # ------------------------------------------------------------------ perception
    def observe(self, t: float, anchor: FloatArray) -> None:
        """What the eyes see now: the lead's anchor and the robot's forward direction.

        Args:
            t: time, s.
            anchor: (x, y, z, fx, fy, fz), world: the lead's anchor on the robot and the
                robot's forward direction there.
        """
        forward = anchor[3:5]
        norm = float(np.linalg.norm(forward))
        if norm < 1e-9:
            return
        heading = math.atan2(float(forward[1]), float(forward[0]))
        fx, fy = float(forward[0]) / norm, float(forward[1]) / norm
        ax, ay = self._leader.anchor_in_robot
        # the robot's centre: back from the anchor by its mounting offset (forward, left)
        centre = anchor[:2] - np.array([ax * fx - ay * fy, ax * fy + ay * fx])
        self._seen.push(t, np.array([centre[0], centre[1], heading]))

    def _perceive(self, t: float, dt: float) -> FloatArray | None:
        seen = self._seen.read(t)
        if seen is None:
            return None
        last = self._last
        if last is not None and t > last[0]:
            step = float(np.linalg.norm(seen[:2] - last[1][:2]))
            moved = step / dt if dt > 0 else 0.0
            before = self._speed
            self._speed += (moved - self._speed) * (1.0 - math.exp(-dt / _SPEED_TIME))
            rate = (self._speed - before) / dt if dt > 0 else 0.0
            self._accel += (rate - self._accel) * (1.0 - math.exp(-dt / _ACCEL_TIME))
        self._last = (t, seen)
        return seen

    # ------------------------------------------------------------------ route
    def _segment(self) -> tuple[FloatArray, FloatArray]:
        prev = self._previous
        target = self._points[self._index]
        return (target if prev is None else prev), target

    def _advance(self, t: float, centre: FloatArray) -> None:
        """Count the current point as passed when the robot is at it or alongside it."""
        lead = self._leader
        radius = min(lead.pass_radius, self._route.reach_radius)
        start, target = self._segment()
        d = float(np.linalg.norm(target - centre))
        seg = target - start
        length = float(np.linalg.norm(seg))
        beyond = length > 1e-9 and float(np.dot(centre - start, seg)) / length >= length
        # alongside or past it counts too: a person does not turn the robot round for a
        # point it went by (the metrics report how near it passed)
        # ... or went by it: came within the reach radius and is moving away again
        self._closest = min(self._closest, d)
        went_by = self._closest < self._route.reach_radius and d > self._closest + _WENT_BY
        if d < radius or beyond or went_by:
            self._closest = math.inf
            self._previous = target.copy()
            self._index += 1
            if self._index >= len(self._points):
                self._index = 0
                self._lap += 1
                self._lap_start = t
                self._lap_path = self._remaining_path(centre)

    def _remaining_path(self, centre: FloatArray) -> float:
        """Path left in this lap from the robot's centre, m."""
        rest = float(np.linalg.norm(self._points[self._index] - centre))
        if len(self._points) - self._index > 1:
            rest += self._tail_length[self._index]
        return rest

    def _polyline_ahead(self, centre: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The aim point ``lookahead`` ahead of the robot's projection on the route, the
        unit direction of the route there and the start of that stretch of route."""
        lead = self._leader
        start, target = self._segment()
        seg = target - start
        length = float(np.linalg.norm(seg))
        if length < 1e-9:
            direction = target - centre
            norm = float(np.linalg.norm(direction))
            unit = direction / norm if norm > 1e-9 else np.array([1.0, 0.0])
            return target.copy(), unit, target.copy()
        unit = seg / length
        s = min(max(float(np.dot(centre - start, unit)), 0.0), length)
        ahead = s + lead.lookahead
        if ahead <= length or lead.corner_cut <= 0.0 or self._is_last_point():
            aim: FloatArray = start + unit * min(ahead, length)
            return aim, unit, start
        nxt = self._points[(self._index + 1) % len(self._points)]
        seg2 = nxt - target
        length2 = float(np.linalg.norm(seg2))
        if length2 < 1e-9:
            return target.copy(), unit, start
        unit2 = seg2 / length2
        # round the corner no wider than corner_cut past it, so the robot passes near it
        out: FloatArray = target + unit2 * min(ahead - length, length2, lead.corner_cut)
        return out, unit2, target.copy()

    def _stretch_end(self, origin: FloatArray, unit: FloatArray) -> float:
        """Length of the route stretch from ``origin`` along ``unit`` (to its next point)."""
        pts = self._points
        for point in (pts[self._index], pts[(self._index + 1) % len(pts)]):
            along = float(np.dot(point - origin, unit))
            if along > 1e-9 and float(np.linalg.norm(origin + along * unit - point)) < 1e-6:
                return along
        return 0.0

    def _is_last_point(self) -> bool:
        return self._index == len(self._points) - 1 and self._lap == len(self._route.lap_times) - 1

    def _detour_for(
        self,
        centre: FloatArray,
        origin: FloatArray,
        unit: FloatArray,
        clearance: ClearanceFn | None,
    ) -> float:
        """Sideways shift (m, + = left of the route) of the lane the robot is steered along.

        The person judges the lane the robot's body will sweep, not the line from its
        centre to the aim: the stretch of route from one robot radius behind the robot's
        projection (its footprint) to ``lookahead + detour_horizon`` ahead (clipped to the
        stretch's end), shifted sideways, must stay ``robot_clearance`` (the robot's radius
        plus a margin beyond the stop zone) from every obstacle. Looking that far ahead the
        detour starts while the robot can still take it up; the least shift that clears
        wins, and where none does, the one with the most room.
        """
        lead = self._leader
        if clearance is None:
            return 0.0
        normal = np.array([-unit[1], unit[0]])
        s = float(np.dot(centre - origin, unit))
        back = s - lead.robot_clearance
        end = self._stretch_end(origin, unit)
        front = s + lead.lookahead + lead.detour_horizon
        if end > 0.0:
            front = min(front, end)
        front = max(front, back + _SAMPLE_STEP)
        along = np.linspace(back, front, max(2, int((front - back) / _SAMPLE_STEP) + 1))
        lane = origin[None, :] + along[:, None] * unit[None, :]
        steps = round(lead.max_detour / _DETOUR_STEP)
        offsets = [0.0]
        for k in range(1, steps + 1):
            offsets += [k * _DETOUR_STEP, -k * _DETOUR_STEP]
        shifts = np.asarray(offsets)[:, None, None] * normal[None, None, :]
        candidates = (lane[None, :, :] + shifts).reshape(-1, 2)
        worst = np.asarray(clearance(candidates), dtype=np.float64).reshape(len(offsets), -1)
        low = worst.min(axis=1)
        clear = np.flatnonzero(low >= lead.robot_clearance)
        if clear.size:
            return float(offsets[int(clear[0])])
        return float(offsets[int(np.argmax(low))])

    # ------------------------------------------------------------------ the hand
    def gesture(self, t: float, clearance: ClearanceFn | None) -> FloatArray:
        """The wrist offset the leader makes at ``t`` (body frame, m, (3,))."""
        cfg, lead = self._config, self._leader
        dt = 0.0 if self._t is None else max(t - self._t, 0.0)
        self._t = t
        self._tremor(dt)
        seen = self._perceive(t, dt)
        if seen is None:
            return np.array([self._noise[0], self._noise[1], 0.0])
        centre, heading = seen[:2], float(seen[2])
        if self._lap_start is None:
            self._lap_start = self._run_start = t
            self._previous = centre.copy()
            self._lap_path = self._remaining_path(centre)
        if not self.done:
            self._advance(t, centre)
        if self.done:
            forward = -cfg.speed_gesture_gain * self._speed
            left = 0.0
            self._stalled_for = 0.0
        else:
            aim, unit, origin = self._polyline_ahead(centre)
            planned = self._planned_at
            if planned is None or t - planned >= _REPLAN_TIME - 1e-9:
                self._shift = self._detour_for(centre, origin, unit, clearance)
                self._planned_at = t
            self._detour += (self._shift - self._detour) * (1.0 - math.exp(-dt / _DETOUR_TIME))
            aim = aim + self._detour * np.array([-unit[1], unit[0]])
            delta = aim - centre
            alpha = wrap_angle(math.atan2(float(delta[1]), float(delta[0])) - heading)
            desired = self.pace(t, centre)
            # stalled: standing although the lap's pace asks for motion (before slowing
            # for the turn, which a robot facing the wrong way needs most)
            if self._speed < lead.stall_speed and desired > lead.stall_speed:
                self._stalled_for += dt
            else:
                self._stalled_for = 0.0
            desired *= max(0.25, math.cos(min(abs(alpha), math.pi / 2)))
            left = cfg.turn_gesture_gain * alpha
            self._update_escape(centre, heading + alpha, clearance)
            if self.recovering or self._escape is not None:
                self._push_bias = 0.0  # a stall is steered out afresh, not pushed through
                off = alpha
                if self._escape is not None:
                    off = wrap_angle(self._escape[1] - heading)
                    left = cfg.turn_gesture_gain * off
                # turn it first, then walk on
                forward = lead.recovery_push
                if abs(off) <= lead.recovery_aligned:
                    forward = max(forward, self.push(desired))
            else:
                forward = self.push(desired)
                self._learn_push(desired, forward, dt)
        limit = cfg.gesture_limit
        forward = float(np.clip(forward, -limit, limit)) + self._noise[0]
        left = float(np.clip(left, -limit, limit)) + self._noise[1]
        return np.array([forward, left, 0.0])

    def push(self, desired: float) -> float:
        """The forward wrist offset (m, unclipped) that asks the robot for ``desired`` m/s.

        Proportional to the error of the speed expected ``speed_anticipation`` s ahead,
        ``desired − (v + speed_anticipation · a)``: gently (``speed_gesture_gain``) to speed
        the robot up, firmly (``LeaderConfig.brake_gesture_gain``) to hold back a robot that
        runs ahead of the pace, as a person holds a dog that pulls; plus what the leader has
        learned the robot needs (:meth:`_learn_push`).
        """
        cfg, lead = self._config, self._leader
        error = self._pace_error(desired)
        gain = cfg.speed_gesture_gain if error >= 0.0 else lead.brake_gesture_gain
        return gain * error + self._push_bias

    def _pace_error(self, desired: float) -> float:
        """``desired`` less the speed expected ``speed_anticipation`` s ahead, m/s."""
        return desired - (self._speed + self._leader.speed_anticipation * self._accel)

    def _learn_push(self, desired: float, forward: float, dt: float) -> None:
        """Integrate the speed error into the push (``LeaderConfig.push_integral_time``),
        bounded by the gesture limit and held while the push is already at it."""
        cfg, lead = self._config, self._leader
        if not math.isfinite(lead.push_integral_time):
            return
        error = self._pace_error(desired)
        limit = cfg.gesture_limit
        if (forward >= limit and error > 0.0) or (forward <= -limit and error < 0.0):
            return
        step = cfg.speed_gesture_gain * error * dt / lead.push_integral_time
        self._push_bias = float(np.clip(self._push_bias + step, -limit, limit))

    def pace(self, t: float, centre: FloatArray) -> float:
        """The speed the leader asks for at ``t`` with the robot's centre at ``centre``, m/s.

        The lap's remaining path over the time left to its deadline on the absolute schedule
        (the run's start plus the first ``lap + 1`` lap times; at least ``_MIN_TIME_LEFT``),
        capped at ``pace_margin`` times the lap's planned pace and at ``cruise_limit``: a
        person running late hurries a little, not at any speed.
        """
        lead = self._leader
        if self.done or self._lap_start is None:
            return 0.0
        lap = self._lap
        time_left = self._run_start + float(self._deadlines[lap]) - t
        planned = self._lap_path / self._route.lap_times[lap]
        wanted = self._remaining_path(centre) / max(time_left, _MIN_TIME_LEFT)
        return min(wanted, lead.pace_margin * planned, lead.cruise_limit)

    def escape_heading(self, centre: FloatArray, bearing: float, clearance: ClearanceFn) -> float:
        """The heading (rad) nearest ``bearing`` along which the robot gets no nearer an obstacle.

        Headings ``bearing ± k·10°`` are tried in order of ``k``; the lane along one, sampled
        every ``_SAMPLE_STEP`` out to ``escape_length``, must keep at least the robot's
        present clearance (capped at ``robot_clearance``, less ``_ESCAPE_TOLERANCE``). With
        no such heading the one whose lane keeps the most room wins.
        """
        lead = self._leader
        here = float(np.asarray(clearance(centre[None, :]), dtype=np.float64)[0])
        need = min(here, lead.robot_clearance) - _ESCAPE_TOLERANCE
        steps = round(math.pi / _ESCAPE_STEP)
        offsets = [0.0]
        for k in range(1, steps + 1):
            offsets += [k * _ESCAPE_STEP, -k * _ESCAPE_STEP]
        headings = bearing + np.asarray(offsets)
        count = max(1, round(lead.escape_length / _SAMPLE_STEP))
        along = _SAMPLE_STEP * np.arange(1, count + 1)
        units = np.stack([np.cos(headings), np.sin(headings)], axis=1)
        lanes = centre[None, None, :] + along[None, :, None] * units[:, None, :]
        room = np.asarray(clearance(lanes.reshape(-1, 2)), dtype=np.float64)
        low = room.reshape(len(offsets), count).min(axis=1)
        ok = np.flatnonzero(low >= need)
        best = int(ok[0]) if ok.size else int(np.argmax(low))
        return wrap_angle(float(headings[best]))

    def _tremor(self, dt: float) -> None:
        """Advance the hand's Ornstein–Uhlenbeck tremor by ``dt`` s."""
        lead = self._leader
        if dt <= 0.0 or lead.noise == 0.0:
            return
        a = math.exp(-dt / lead.noise_time)
        self._noise = a * self._noise + lead.noise * math.sqrt(1.0 - a * a) * (
            self._rng.standard_normal(2)
        )
