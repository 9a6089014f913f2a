"""A walking user holding the lead: body, gait, the step of each tick and the grasp.

The user is a kinematic model (no dynamics) of the person of thesis §4.1 and chapter 5:
a body that walks on the floor (planar position, velocity and yaw, speed and acceleration
limited), an upper body that bobs and sways with the gait and can bend forward about the
hip, and two arms of fixed segment lengths L_UA, L_LA (thesis §4.1, Table 4.1). One hand
(the thesis's user is right-handed) holds the handle: **the wrist is the handle**.

Coupling with the lead (see :mod:`intelligent_lead.sim.handle` and ``docs/simulator-user.md``):

1. :meth:`WalkingUser.step` moves the body from what the user perceives (the handle
   position through a reaction-delay line) and decides a *desired* wrist position
   :attr:`WalkingUser.desired_wrist_world` (neutral grip plus the behaviour's gesture).
2. The passive lead follows the hand: :class:`~intelligent_lead.sim.handle.LeadArmState`
   solves the lead's IK from its (shaking) base to the desired wrist. If the wrist is out
   of the lead's reach the handle stays on the reachable boundary.
3. :meth:`WalkingUser.grasp` puts the wrist on the actual handle and re-solves the elbow;
   if the handle is beyond the arm's reach the body is pulled after it (the guide-dog
   coupling: the lead pulls the user).

Each behaviour is its own unit: the values in :mod:`~intelligent_lead.sim.user_config`,
the scripted gestures of experiment 5.1 in :mod:`~intelligent_lead.sim.user_gestures`,
walking in the robot's track in :mod:`~intelligent_lead.sim.user_track`, the LEADER's
steering in :mod:`~intelligent_lead.sim.user_leader`.

Gestures follow thesis Fig. 4.1 and the README's sign conventions: pushing the wrist
forward asks the robot to go faster, moving it to the user's left asks for a left turn.

All positions are in the ``world`` frame (z up), metres; yaw is counter-clockwise from
world x, radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import Joint, Pose2D, check_time, check_vector
from intelligent_lead.sim.user_body import (
    DelayLine,
    Vec3,
    _elbow_xyz,
    clearance_of,
    planar_rotation,
    solve_elbow,
    wrap_angle,
)
from intelligent_lead.sim.user_config import (
    ClearanceFn,
    Gesture,
    GestureSegment,
    Handedness,
    LeaderConfig,
    LeaderRoute,
    ScheduledEvent,
    SupportsClearance,
    UserBehaviour,
    UserConfig,
    UserEvent,
    UserStats,
)
from intelligent_lead.sim.user_gestures import experiment_5_1_script, script_gesture
from intelligent_lead.sim.user_leader import LeaderSteering
from intelligent_lead.sim.user_track import TrackFollower

__all__ = [
    "ClearanceFn",
    "DelayLine",
    "Gesture",
    "GestureSegment",
    "Handedness",
    "LeaderConfig",
    "LeaderRoute",
    "LeaderSteering",
    "ScheduledEvent",
    "SupportsClearance",
    "UserBehaviour",
    "UserConfig",
    "UserEvent",
    "UserStats",
    "WalkingUser",
    "experiment_5_1_script",
    "solve_elbow",
]

FloatArray = NDArray[np.float64]

_YAW_GAIN = 2.0
"""Rate (1/s) at which the body turns toward its walking direction (first-order)."""
_FACING_SPEED = 0.2
"""Below this walking speed the body keeps its heading (people turn to walk), m/s."""


@dataclass(slots=True)
class _Counters:
    steps: int = 0
    collisions: int = 0
    collision_episodes: int = 0
    pulled_steps: int = 0
    forced_releases: int = 0
    distance_walked: float = 0.0
    max_speed_reached: float = 0.0
    in_contact: bool = False


class WalkingUser:
    """A walking, lead-holding user (see the module docstring for the coupling).

    Call order per simulation tick: :meth:`step`, then the lead solves its IK to
    :attr:`desired_wrist_world`, then :meth:`grasp` with the actual handle position
    (:func:`intelligent_lead.sim.handle.couple_user_and_lead` does all three).
    """

    def __init__(
        self,
        config: UserConfig,
        behaviour: UserBehaviour,
        start: Pose2D,
        rng: np.random.Generator,
        *,
        route: LeaderRoute | None = None,
        script: Sequence[GestureSegment] | None = None,
        events: Sequence[ScheduledEvent] = (),
    ) -> None:
        """Place the user.

        Args:
            config: anthropometry and gait.
            behaviour: FOLLOWER, LEADER or GESTURES.
            start: initial floor position and heading, world frame.
            rng: random source (stumble jerk directions).
            route: the LEADER's route (required for LEADER).
            script: the GESTURES sequence (default :func:`experiment_5_1_script`).
            events: scheduled disturbances.

        Raises:
            ConfigurationError: LEADER without a route.
        """
        if behaviour is UserBehaviour.LEADER and route is None:
            raise ConfigurationError("a LEADER user needs a route")
        self._config = config
        self._behaviour = behaviour
        self._rng = rng
        self._route = route
        self._script = tuple(script) if script is not None else experiment_5_1_script()
        self._events = tuple(events)
        self._t = check_time(start.t)
        self._position = np.array([start.x, start.y], dtype=np.float64)
        if not np.all(np.isfinite(self._position)) or not math.isfinite(start.yaw):
            raise InvalidInputError(f"start pose must be finite: {start}")
        self._velocity = np.zeros(2)
        self._speed = 0.0  # |velocity|, kept with it (read several times per step)
        self._yaw = 0.0
        self._cos_yaw, self._sin_yaw = 1.0, 0.0
        self._rotation_now: FloatArray | None = None
        self._set_yaw(float(start.yaw))
        self._bend = 0.0
        self._phase = 0.0
        self._gait = (0.0, 0.0)  # (bob, sway) of the current phase and speed, m
        self._holding = True
        self._pull_delay = DelayLine(config.reaction_delay)
        self._anchor_delay = DelayLine(config.reaction_delay)
        self._track = TrackFollower(
            config.leader_follow_distance
            if behaviour is UserBehaviour.LEADER
            else config.follow_distance,
            config.follow_gain,
            breadcrumbs=behaviour is UserBehaviour.LEADER,
        )
        self._leader = (
            LeaderSteering(route, config, rng)
            if behaviour is UserBehaviour.LEADER and route is not None
            else None
        )
        self._gesture_delay = DelayLine(config.reaction_delay)
        self._gesture = np.zeros(3)
        self._jerk = np.zeros(3)
        self._jerk_target = np.zeros(3)
        self._jerk_thrown = False  # the jerk is exactly zero until the first stumble
        self._stumbling = False
        self._counters = _Counters()
        self._desired_wrist = self._neutral_wrist()
        self._wrist = self._desired_wrist.copy()

    # ------------------------------------------------------------------ properties
    @property
    def config(self) -> UserConfig:
        """The user's configuration."""
        return self._config

    @property
    def behaviour(self) -> UserBehaviour:
        """What the user does."""
        return self._behaviour

    @property
    def t(self) -> float:
        """Time of the last step, s."""
        return self._t

    @property
    def pose(self) -> Pose2D:
        """Floor position (between the feet) and heading, world frame."""
        return Pose2D(self._t, float(self._position[0]), float(self._position[1]), self._yaw)

    @property
    def position(self) -> tuple[float, float]:
        """Floor position (x, y), world frame, m (:attr:`pose` without the heading)."""
        x, y = self._position.tolist()
        return (x, y)

    @property
    def velocity(self) -> FloatArray:
        """Planar body velocity, world frame, m/s, (2,)."""
        return self._velocity.copy()

    @property
    def speed(self) -> float:
        """Planar walking speed, m/s."""
        return self._speed

    @property
    def holding(self) -> bool:
        """True while the hand is on the handle."""
        return self._holding

    @property
    def bend(self) -> float:
        """Torso pitch forward about the hip, rad."""
        return self._bend

    @property
    def wrist_world(self) -> FloatArray:
        """The holding hand's wrist (= the handle while holding), world, m."""
        return self._wrist.copy()

    @property
    def desired_wrist_world(self) -> FloatArray | None:
        """Where the user wants the wrist (IK target of the lead); None when not holding."""
        return self._desired_wrist.copy() if self._holding else None

    @property
    def gesture_offset(self) -> FloatArray:
        """Current gesture offset of the wrist from its neutral grip, body frame
        (x forward, y left, z up), m."""
        return self._gesture + self._jerk

    @property
    def stats(self) -> UserStats:
        """A snapshot of the counters."""
        c = self._counters
        return UserStats(
            c.steps,
            c.collisions,
            c.collision_episodes,
            c.pulled_steps,
            c.forced_releases,
            c.distance_walked,
            c.max_speed_reached,
        )

    @property
    def leader(self) -> LeaderSteering | None:
        """The LEADER's steering (route progress, laps), None for other behaviours."""
        return self._leader

    # ------------------------------------------------------------------ geometry
    def _side(self) -> float:
        """+1 when the holding shoulder is on the body's left, −1 on its right."""
        return -1.0 if self._config.handedness is Handedness.RIGHT else 1.0

    def _set_yaw(self, yaw: float) -> None:
        """Set the heading, its cosine and sine (read by every body point of the step)."""
        self._yaw = yaw
        self._cos_yaw, self._sin_yaw = math.cos(yaw), math.sin(yaw)
        self._rotation_now = None

    @property
    def _rotation(self) -> FloatArray:
        """``Rz(yaw)`` 3×3, read-only; made when first asked for after a turn (the
        skeleton and the hanging arm ask at their own rates, the walk not at all)."""
        rotation = self._rotation_now
        if rotation is None:
            rotation = planar_rotation(self._yaw)
            rotation.setflags(write=False)
            self._rotation_now = rotation
        return rotation

    def _update_gait(self) -> None:
        """Recompute the bob and sway after the phase or the speed changed."""
        cfg = self._config
        scale = min(self._speed / cfg.comfortable_speed, 1.0)
        bob = cfg.bob_amplitude * scale * math.sin(2.0 * self._phase)  # one cycle per step
        sway = cfg.sway_amplitude * scale * math.sin(self._phase)  # one cycle per stride
        self._gait = (bob, sway)

    def _gait_offsets(self) -> tuple[float, float]:
        """(bob, sway) of the gait now, m."""
        return self._gait

    def _upper_body_point(
        self, forward: float, left: float, height: float, gait: bool = True
    ) -> FloatArray:
        """World position of an upper-body point given upright body coordinates (m);
        ``gait=False`` leaves out the bob and sway."""
        return np.array(self._upper_body_xyz(forward, left, height, gait))

    def _upper_body_xyz(
        self, forward: float, left: float, height: float, gait: bool = True
    ) -> tuple[float, float, float]:
        """:meth:`_upper_body_point` as floats (the per-step geometry avoids tiny arrays)."""
        cfg = self._config
        bob, sway = self._gait if gait else (0.0, 0.0)
        up = height - cfg.hip_height
        cb, sb = math.cos(self._bend), math.sin(self._bend)
        lx, ly = forward * cb + up * sb, left + sway
        c, s = self._cos_yaw, self._sin_yaw
        px, py = self._position.tolist()
        return (
            c * lx - s * ly + px,
            s * lx + c * ly + py,
            cfg.hip_height + bob + up * cb - forward * sb,
        )

    def _shoulder(self, side: float, gait: bool = True) -> FloatArray:
        return np.array(self._shoulder_xyz(side, gait))

    def _shoulder_xyz(self, side: float, gait: bool = True) -> tuple[float, float, float]:
        cfg = self._config
        return self._upper_body_xyz(0.0, side * 0.5 * cfg.shoulder_width, cfg.shoulder_height, gait)

    def _neutral_wrist(self) -> FloatArray:
        return self._wrist_from_offset(np.zeros(3))

    def _wrist_from_offset(self, offset: FloatArray) -> FloatArray:
        """Desired wrist: the holding shoulder + neutral grip + ``offset`` (body frame).

        The hand is held steady while the torso bobs and sways (the shoulder used here
        leaves the gait out), so the gait does not shake the handle."""
        cfg = self._config
        sx, sy, sz = self._shoulder_xyz(self._side(), gait=False)
        o0, o1, o2 = offset.tolist()
        l0, l1, l2 = cfg.neutral_wrist_forward + o0, 0.0 + o1, -cfg.neutral_wrist_drop + o2
        c, s = self._cos_yaw, self._sin_yaw
        # the grip turned with the body: shoulder + Rz(yaw) · local, in floats
        rx, ry, rz = c * l0 - s * l1, s * l0 + c * l1, l2
        # keep the gait's bob and sway within the arm's range
        lo, hi = cfg.arm_reach
        margin = cfg.bob_amplitude + cfg.sway_amplitude
        lo, hi = lo + margin, hi - margin
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
        if d < 1e-9:
            rx, ry, rz, d = c, s, 0.0, 1.0
        m = min(max(d, lo), hi)
        return np.array((sx + rx / d * m, sy + ry / d * m, sz + rz / d * m))

    def _elbow_preference(self, side: float) -> Vec3:
        """Down and outward: ``−up + 0.5 side · (body left)``."""
        c, s = self._cos_yaw, self._sin_yaw
        # each component as numpy adds the two 3-vectors (−up = (−0, −0, −1))
        return (-0.0 + 0.5 * (-s * side), -0.0 + 0.5 * (c * side), -1.0 + 0.5 * (0.0 * side))

    def skeleton_world(self) -> dict[Joint, FloatArray]:
        """Head, shoulders, torso, elbows and wrists, world frame, m (OpenNI joints)."""
        cfg = self._config
        side = self._side()
        joints: dict[Joint, FloatArray] = {
            Joint.HEAD: self._upper_body_point(0.0, 0.0, cfg.head_height),
            Joint.TORSO: self._upper_body_point(0.0, 0.0, cfg.torso_height),
        }
        names = {
            1.0: (Joint.LEFT_SHOULDER, Joint.LEFT_ELBOW, Joint.LEFT_WRIST),
            -1.0: (Joint.RIGHT_SHOULDER, Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST),
        }
        for arm_side, (j_shoulder, j_elbow, j_wrist) in names.items():
            shoulder = self._shoulder_xyz(arm_side)
            if arm_side == side and self._holding:
                wrist = self._wrist
                wx, wy, wz = wrist.tolist()
                pref = self._elbow_preference(arm_side)
                elbow = np.array(
                    _elbow_xyz(shoulder, (wx, wy, wz), cfg.upper_arm, cfg.forearm, pref)
                )
            else:
                elbow, wrist = self._hanging_arm(np.array(shoulder), arm_side)
            joints[j_shoulder] = np.array(shoulder)
            joints[j_elbow] = elbow
            joints[j_wrist] = wrist
        return joints

    def _hanging_arm(self, shoulder: FloatArray, side: float) -> tuple[FloatArray, FloatArray]:
        """Elbow and wrist of an arm hanging from ``shoulder``, slightly out and forward."""
        cfg = self._config
        c, s = self._cos_yaw, self._sin_yaw
        # −up + 0.1 side · (body left) and −up + 0.2 · (body forward), as numpy adds them
        k = 0.1 * side
        ux, uy, uz = -0.0 + k * -s, -0.0 + k * c, -1.0 + k * 0.0
        fx, fy, fz = -0.0 + 0.2 * c, -0.0 + 0.2 * s, -1.0 + 0.2 * 0.0
        u = math.sqrt(ux * ux + uy * uy + uz * uz)
        f = math.sqrt(fx * fx + fy * fy + fz * fz)
        sx, sy, sz = shoulder.tolist()
        ua, fa = cfg.upper_arm, cfg.forearm
        ex, ey, ez = sx + ua * ux / u, sy + ua * uy / u, sz + ua * uz / u
        return np.array((ex, ey, ez)), np.array(
            (ex + fa * fx / f, ey + fa * fy / f, ez + fa * fz / f)
        )

    # ------------------------------------------------------------------ behaviour
    def _active(self, t: float, event: UserEvent) -> bool:
        if not self._events:
            return False  # the usual run: four questions a tick, none to look at
        return any(e.event is event and e.active(t) for e in self._events)

    # ------------------------------------------------------------------ stepping
    def step(
        self,
        t: float,
        dt: float,
        handle_world: FloatArray | None,
        world: SupportsClearance | ClearanceFn | None = None,
        anchor_world: FloatArray | None = None,
        anchor_forward: FloatArray | None = None,
        body_world: SupportsClearance | ClearanceFn | None = None,
    ) -> None:
        """Advance the user by ``dt`` to time ``t``.

        One tick in order: hold or release the handle and feel the lead
        (:meth:`_feel`), decide the gesture (:meth:`_decide_gesture`), bend and stumble
        (:meth:`_update_posture`), walk (:meth:`_walk`) and place the wrist
        (:meth:`_place_wrist`).

        Args:
            t: time at the end of the step, s.
            dt: step length, s (> 0).
            handle_world: where the handle is now (world, m), or None if unknown.
            world: obstacle clearance (a ``World`` or a callable on (N, 2) points);
                None means open floor.
            anchor_world: where the lead is fixed to the robot (world, m), as the hand
                feels it through the passive lead's joint friction; the user walks with
                it (delayed by the reaction time) in the robot's track.
            anchor_forward: the robot's forward direction at the anchor (world, unit), as the
                handle's orientation shows it (and a LEADER sees the robot's heading).
            body_world: what the body itself walks round (None: ``world``). The
                simulator adds the robot's footprint: a person following the lead base
                round a sharp corner walks round the robot, not through it, while a
                LEADER's steering looks at ``world`` alone (the robot's own footprint is
                not an obstacle on the robot's way).

        Raises:
            InvalidInputError: non-finite input or dt ≤ 0.
            TimestampError: ``t`` earlier than the previous step.
        """
        t = check_time(t)
        self._check_step(t, dt)
        handle = None if handle_world is None else check_vector("handle_world", handle_world, 3)
        clearance = clearance_of(world)
        body = clearance if body_world is None else clearance_of(body_world)
        self._counters.steps += 1
        self._feel(t, handle)
        if anchor_world is not None and self._holding:
            anchor = check_vector("anchor_world", anchor_world, 3)
            forward = (
                np.zeros(3)
                if anchor_forward is None
                else check_vector("anchor_forward", anchor_forward, 3)
            )
            self._feel_anchor(t, np.concatenate([anchor, forward]))
        self._act(t, dt, clearance, body)

    def _step_coupled(
        self,
        t: float,
        dt: float,
        handle: FloatArray,
        felt: FloatArray,
        clearance: ClearanceFn | None,
        body: ClearanceFn | None,
    ) -> None:
        """:meth:`step` of the lead coupling, on values it checked or computed itself.

        Args:
            t: time at the end of the step (finite), s.
            dt: step length, s.
            handle: the handle now, world, m, (3,), finite.
            felt: the anchor and the robot's forward direction, (6,), finite (kept).
            clearance: the world's clearance function.
            body: what the body walks round.
        """
        self._check_step(t, dt)
        self._counters.steps += 1
        self._feel(t, handle)
        if self._holding:
            self._feel_anchor(t, felt)
        self._act(t, dt, clearance, body)

    def _check_step(self, t: float, dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be positive, got {dt}")
        if t < self._t:
            raise TimestampError(f"user time went backwards: {t} < {self._t}")

    def _act(
        self, t: float, dt: float, clearance: ClearanceFn | None, body: ClearanceFn | None
    ) -> None:
        """The step after feeling the lead: gesture, posture, walk and wrist."""
        gesture, bending, lowering = self._decide_gesture(t, clearance)
        self._gesture = gesture
        self._update_posture(t, dt, bending)
        self._walk(t, dt, body)
        self._t = t
        self._place_wrist(gesture + self._jerk, lowering)

    def _feel(self, t: float, handle: FloatArray | None) -> None:
        """Let go or grasp again, and feed the handle's pull into its delay line."""
        cfg = self._config
        if self._active(t, UserEvent.LET_GO):
            if self._holding:
                self._holding = False
                self._pull_delay.clear()
        elif not self._holding:
            # grasps again once the release is over and the handle is within arm's reach
            lo, hi = cfg.arm_reach
            if handle is None:
                self._holding = True
                self._wrist = self._neutral_wrist()
            elif lo <= float(np.linalg.norm(handle - self._shoulder(self._side()))) <= hi:
                self._holding = True
                self._wrist = handle.copy()
                self._desired_wrist = handle.copy()
        if handle is not None and self._holding:
            # the pull the hand feels: how far the lead has moved the handle from where
            # the user put the wrist (zero while the lead is slack and the robot still)
            self._pull_delay._push_owned(t, handle - self._desired_wrist)

    def _feel_anchor(self, t: float, felt: FloatArray) -> None:
        """Feed the anchor and the robot's forward direction, (6,), into the delay line
        (and the LEADER's eyes); ``felt`` is kept."""
        self._anchor_delay._push_owned(t, felt)
        if self._leader is not None:
            self._leader.observe(t, felt)

    def _decide_gesture(
        self, t: float, clearance: ClearanceFn | None
    ) -> tuple[FloatArray, bool, bool]:
        """(wrist offset in the body frame m, bending, lowering) of the behaviour at ``t``."""
        bending = self._active(t, UserEvent.BEND_FORWARD)
        if self._behaviour is UserBehaviour.GESTURES:
            gesture, bend_script, lowering = script_gesture(self._script, t, self._config)
            return gesture, bending or bend_script, lowering
        if self._leader is not None:
            # the hand answers what the eyes saw through the motor part of the delay
            self._gesture_delay.push(t, self._leader.gesture(t, clearance))
            delayed = self._gesture_delay.read(t)
            return (np.zeros(3) if delayed is None else delayed), bending, False
        return np.zeros(3), bending, False

    def _update_posture(self, t: float, dt: float, bending: bool) -> None:
        """Bend toward the bend target; throw and recover the stumble's wrist jerk."""
        cfg = self._config
        bend_target = cfg.bend_angle if bending else 0.0
        step_bend = cfg.bend_rate * dt
        self._bend += min(max(bend_target - self._bend, -step_bend), step_bend)
        stumbling = self._active(t, UserEvent.STUMBLE)
        if stumbling and not self._stumbling:
            direction = self._rng.normal(size=3)
            self._jerk_target = (
                cfg.stumble_jerk * direction / max(float(np.linalg.norm(direction)), 1e-9)
            )
        if stumbling:
            # the hand is thrown toward the jerk within ~50 ms (no step in position)
            self._jerk += (self._jerk_target - self._jerk) * (1.0 - math.exp(-dt / 0.05))
            self._jerk_thrown = True
        elif self._jerk_thrown:
            self._jerk *= math.exp(-dt / 0.1)  # the arm recovers within ~0.1 s
        self._stumbling = stumbling

    def _desired_velocity(self, t: float, over_speed: bool) -> tuple[float, float]:
        """Where the user wants to walk (world, m/s) before the acceleration limit."""
        cfg = self._config
        pull = self._pull_delay._peek(t) if self._holding else None
        if over_speed:
            return (cfg.over_speed * self._cos_yaw, cfg.over_speed * self._sin_yaw)
        if self._behaviour is UserBehaviour.GESTURES or pull is None:
            return (0.0, 0.0)
        # walk so as to cancel the (delayed) pull: the wrist back at its neutral grip
        gain = cfg.position_gain
        dx, dy = gain * float(pull[0]), gain * float(pull[1])
        felt = self._anchor_delay._peek(t)
        # FOLLOWER and LEADER both walk in the robot's track; the LEADER steers it with
        # gestures (its route sets them), the FOLLOWER only follows
        if felt is not None:
            tx, ty = self._track.velocity(t, felt, self._position).tolist()
            dx, dy = dx + tx, dy + ty
        norm = math.sqrt(dx * dx + dy * dy)
        if norm > cfg.comfortable_speed:
            k = cfg.comfortable_speed / norm
            dx, dy = dx * k, dy * k
        return (dx, dy)

    def _walk(self, t: float, dt: float, clearance: ClearanceFn | None) -> None:
        """Accelerate toward the desired velocity, face the walking direction, move."""
        cfg = self._config
        over_speed = self._active(t, UserEvent.OVER_SPEED)
        speed_limit = cfg.over_speed if over_speed else cfg.max_speed
        desired_x, desired_y = self._desired_velocity(t, over_speed)
        if self._stumbling:
            desired_x *= cfg.stumble_speed_factor
            desired_y *= cfg.stumble_speed_factor
        # planar vectors in floats: numpy's per-call cost exceeds this arithmetic
        v0x, v0y = self._velocity.tolist()
        dvx, dvy = desired_x - v0x, desired_y - v0y
        dv_norm = math.sqrt(dvx * dvx + dvy * dvy)
        if dv_norm > cfg.max_acceleration * dt:
            k = cfg.max_acceleration * dt / dv_norm
            dvx, dvy = dvx * k, dvy * k
        vx, vy = v0x + dvx, v0y + dvy
        speed = math.sqrt(vx * vx + vy * vy)
        if speed > speed_limit:
            k = speed_limit / speed
            vx, vy = vx * k, vy * k
        # heading: people face the way they walk; standing still they keep their heading,
        # except a LEADER, who turns to face the robot it steers (a robot turning on the
        # spot swings the lead's anchor sideways; a person keeps the handle in front)
        facing: float | None = None
        if speed > _FACING_SPEED and not over_speed:
            facing = math.atan2(vy, vx)
        elif self._leader is not None and not over_speed:
            facing = self._facing_anchor(t)
        if facing is not None:
            turn = wrap_angle(facing - self._yaw)
            rate = min(max(_YAW_GAIN * turn, -cfg.max_yaw_rate), cfg.max_yaw_rate)
            self._set_yaw(wrap_angle(self._yaw + rate * dt))
        mx, my = self._move_xy(vx * dt, vy * dt, clearance)
        mx, my = mx / dt, my / dt
        self._velocity = np.array((mx, my))
        self._speed = math.sqrt(mx * mx + my * my)
        self._counters.max_speed_reached = max(self._counters.max_speed_reached, self._speed)
        scale = min(self._speed / cfg.comfortable_speed, 1.0)
        self._phase = (self._phase + math.pi * cfg.step_frequency * scale * dt) % (2.0 * math.pi)
        self._update_gait()

    def _facing_anchor(self, t: float) -> float | None:
        """Bearing (world, rad) of the lead's anchor as the hand feels it, or None."""
        felt = self._anchor_delay.read(t) if self._holding else None
        if felt is None:
            return None
        rel = felt[:2] - self._position
        if float(np.linalg.norm(rel)) < 1e-6:
            return None
        return math.atan2(float(rel[1]), float(rel[0]))

    def _place_wrist(self, offset: FloatArray, lowering: bool) -> None:
        """The desired wrist from the gesture ``offset``; the wrist itself while holding."""
        # bent (and not lowering) the arm keeps its direction in the world while the chest
        # tilts (it hangs from the shoulder), so θ_V grows with the bend: the grip is then
        # the upright one, which is what _wrist_from_offset gives in every case
        del lowering
        self._desired_wrist = self._wrist_from_offset(offset)
        if self._holding:
            self._wrist = self._desired_wrist.copy()
        else:
            _, self._wrist = self._hanging_arm(self._shoulder(self._side()), self._side())

    def _move(self, displacement: FloatArray, clearance: ClearanceFn | None) -> FloatArray:
        """Move the body by ``displacement`` (world, m) unless it would enter an
        obstacle; slides along the free axis, else stays. Returns the actual move."""
        dx, dy = displacement.tolist()
        out: FloatArray = np.array(self._move_xy(dx, dy, clearance))
        return out

    def _move_xy(self, dx: float, dy: float, clearance: ClearanceFn | None) -> tuple[float, float]:
        """:meth:`_move` of the displacement ``(dx, dy)`` in floats."""
        px, py = self._position.tolist()
        ax, ay = dx, dy
        if clearance is not None and dx * dx + dy * dy > 0.0:
            radius = self._config.body_radius
            # the slides are looked at only when the full move is blocked (the rare case)
            ahead = np.asarray(clearance(np.array(((px + dx, py + dy),))), dtype=np.float64)
            if not float(ahead.reshape(-1)[0]) >= radius:
                self._counters.collisions += 1
                if not self._counters.in_contact:
                    self._counters.collision_episodes += 1
                self._counters.in_contact = True
                # an axis slide is allowed only if it does not go deeper into contact
                slides = ((dx, 0.0), (0.0, dy))
                points = np.array([(px + sx, py + sy) for sx, sy in slides])
                free = np.asarray(clearance(points), dtype=np.float64) >= radius
                ax, ay = next((slides[i] for i in (0, 1) if free[i]), (0.0, 0.0))
            else:
                self._counters.in_contact = False
        self._position = np.array((px + ax, py + ay))
        self._counters.distance_walked += math.sqrt(ax * ax + ay * ay)
        return (ax, ay)

    def grasp(
        self, handle_world: FloatArray, world: SupportsClearance | ClearanceFn | None = None
    ) -> None:
        """Put the wrist on the actual handle; pull the body after it if out of arm's reach.

        The body is moved horizontally (subject to obstacles) just enough that the
        shoulder–wrist distance is inside the arm's range; if that is impossible (the
        handle too high/low, or an obstacle in the way) the user lets go.

        Args:
            handle_world: handle position, world frame, m, (3,).
            world: obstacle clearance, as for :meth:`step`.
        """
        if not self._holding:
            return
        self._grasp(check_vector("handle_world", handle_world, 3), world)

    def _grasp(self, handle: FloatArray, world: SupportsClearance | ClearanceFn | None) -> None:
        """:meth:`grasp` of a finite (3,) handle while holding."""
        cfg = self._config
        lo, hi = cfg.arm_reach
        sx, sy, sz = self._shoulder_xyz(self._side())
        hx, hy, hz = handle.tolist()
        rx, ry, rz = hx - sx, hy - sy, hz - sz
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
        if not (lo <= d <= hi):
            r = np.array((rx, ry, rz))
            rho = float(np.hypot(r[0], r[1]))
            rho_max2 = hi**2 - rz**2
            if rho_max2 <= 0.0:
                self._release_forced()
                return
            rho_target = min(
                max(rho, math.sqrt(max(lo**2 - rz**2, 0.0)) + 1e-9), math.sqrt(rho_max2) - 1e-9
            )
            direction = r[:2] / rho if rho > 1e-9 else self._rotation[:2, 0]
            shift = (rho - rho_target) * direction
            moved = self._move(shift, clearance_of(world))
            self._counters.pulled_steps += 1
            if float(np.linalg.norm(moved - shift)) > 1e-12:
                self._release_forced()
                return
            shoulder = self._shoulder(self._side())
            if not (lo <= float(np.linalg.norm(handle - shoulder)) <= hi):
                self._release_forced()
                return
        self._wrist = handle.copy()

    def _release_forced(self) -> None:
        self._counters.forced_releases += 1
        self._holding = False
        self._pull_delay.clear()
        _, self._wrist = self._hanging_arm(self._shoulder(self._side()), self._side())
