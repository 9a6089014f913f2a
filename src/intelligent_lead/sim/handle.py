"""State of the simulated lead arm: the passive serial link follows the user's hand.

The thesis's lead (§2.3, Table 2.4) is a passive 8-joint chain from the robot's rear to
the handle. In the simulator the user's hand moves the handle, so the lead's joint angles
come from inverse kinematics: each tick :class:`LeadArmState` solves a position-only,
warm-started damped-least-squares IK (:func:`intelligent_lead.kinematics.ik.solve_ik`)
from the robot's *actual* (terrain-shaken) ``lead_base`` pose to the user's desired wrist.
The resulting q is what the encoders read, and ``T_world_S = T_world_B · FK(q)`` is the
handle pose the IMU feels — encoders, IMU and user are consistent by construction.

When the wrist is beyond the lead's reach (a sphere of radius ``chain_reach`` minus the
first link, about the second joint) the target is projected onto a sphere ``reach_margin``
inside it. The sphere is an outer bound: Table 2.4's first 0.2 m link swings in the
horizontal plane, so points high above the second joint are not reachable although inside
it; there the IK stops at the closest configuration it finds. Either way the lead is
stretched, the handle stays on the boundary, and
:meth:`~intelligent_lead.sim.user.WalkingUser.grasp` pulls the user after it (the guide-dog
coupling). The shortfall times ``pull_stiffness`` is the lead's tension, which the force
sensor (:mod:`intelligent_lead.sim.sensors_force`) reads. When the user lets go, the
joints keep their last values relative to the base (the released lead hangs rigidly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import ConfigurationError, InvalidInputError, OutOfReachError
from intelligent_lead.kinematics.dh import (
    DHChain,
    chain_reach,
    forward_kinematics,
    joint_transforms,
)
from intelligent_lead.kinematics.ik import IKResult, _solve_revolute_position, solve_ik
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.messages import check_time, check_vector
from intelligent_lead.sim.user import ClearanceFn, SupportsClearance, WalkingUser
from intelligent_lead.sim.user_body import clearance_of

__all__ = [
    "DEFAULT_INITIAL_Q",
    "LeadArmConfig",
    "LeadArmSample",
    "LeadArmState",
    "LeadArmStats",
    "couple_user_and_lead",
]

FloatArray = NDArray[np.float64]

DEFAULT_INITIAL_Q: tuple[float, ...] = (0.0, 0.0, 0.3, 0.6, 0.0, 0.6, 0.0, 0.3)
"""A bent, well-conditioned pose of the thesis lead to warm-start the first IK, rad."""


@dataclass(frozen=True, slots=True)
class LeadArmConfig:
    """Lead-arm simulation parameters.

    Attributes:
        chain: the lead (thesis Table 2.4 by default), lengths in m.
        initial_q: joint angles before the first solve, rad.
        reach_margin: how far inside the reach sphere an unreachable target is put, m.
        ik_tolerance: IK position tolerance, m (well below the 1 mm the tests ask).
        ik_max_iter: IK iteration limit per solve (10 at most for a projected target).
        pull_stiffness: tension per metre of shortfall of a stretched lead, N/m (assumed).
    """

    chain: DHChain = field(default_factory=lambda: THESIS_LEAD)
    initial_q: tuple[float, ...] = DEFAULT_INITIAL_Q
    reach_margin: float = 0.02
    ik_tolerance: float = 1e-5
    ik_max_iter: int = 30
    pull_stiffness: float = 200.0

    def __post_init__(self) -> None:
        if len(self.initial_q) != self.chain.n_joints:
            raise ConfigurationError(
                f"initial_q has {len(self.initial_q)} values, the chain {self.chain.n_joints}"
            )
        if not all(math.isfinite(v) for v in self.initial_q):
            raise ConfigurationError("initial_q must be finite")
        if not (self.reach_margin >= 0 and self.ik_tolerance > 0 and self.ik_max_iter >= 1):
            raise ConfigurationError("need reach_margin ≥ 0, ik_tolerance > 0, ik_max_iter ≥ 1")
        if not (math.isfinite(self.pull_stiffness) and self.pull_stiffness >= 0):
            raise ConfigurationError("pull_stiffness must be ≥ 0")


@dataclass(frozen=True, slots=True, eq=False)
class LeadArmSample:
    """The lead's state after one tick.

    Attributes:
        t: time, s.
        q: joint angles, rad, (n,) — what ideal encoders read.
        handle_pose_world: ``T_world_S`` 4×4 (S = lead_sensor, the handle).
        handle_pose_base: ``T_B_S`` 4×4 = FK(q) in ``lead_base``.
        reached: the desired wrist was reached (within the IK tolerance).
        shortfall: distance from the desired wrist to the handle, m (0 when reached).
        tension: pull of the stretched lead, N (``pull_stiffness · shortfall``).
        holding: whether a wrist target was given (the user holds the handle).
    """

    t: float
    q: FloatArray
    handle_pose_world: FloatArray
    handle_pose_base: FloatArray
    reached: bool
    shortfall: float
    tension: float
    holding: bool

    @property
    def handle_position_world(self) -> FloatArray:
        """Handle position, world frame, m, (3,)."""
        out: FloatArray = self.handle_pose_world[:3, 3].copy()
        return out


@dataclass(frozen=True, slots=True)
class LeadArmStats:
    """Counters: solves, targets out of reach (projected onto the boundary), and IK
    failures (a target inside the reach sphere not reached to the tolerance)."""

    solves: int = 0
    out_of_reach: int = 0
    ik_failures: int = 0


def _check_pose(value: FloatArray) -> FloatArray:
    tf = np.asarray(value, dtype=np.float64)
    if tf.shape != (4, 4) or not all_finite(tf):
        raise InvalidInputError("lead_base_pose_world must be a finite 4x4 transform")
    return tf


class LeadArmState:
    """Joint angles of the passive lead, tracking the user's wrist by IK."""

    def __init__(self, config: LeadArmConfig) -> None:
        """Start at ``config.initial_q``.

        Args:
            config: parameters.
        """
        self.config = config
        chain = config.chain
        self._q = np.asarray(config.initial_q, dtype=np.float64)
        self._initial_q = self._q.copy()
        frames = joint_transforms(chain, np.zeros(chain.n_joints))
        # the first joint's link is a fixed offset to the shoulder of the chain
        self._center = np.asarray(frames[1][:3, 3], dtype=np.float64)
        self._center_xyz: tuple[float, float, float] = tuple(self._center.tolist())
        first = float(math.hypot(chain.links[0].a, chain.links[0].d))
        self._radius = chain_reach(chain) - first
        self._solves = 0
        self._out_of_reach = 0
        self._ik_failures = 0
        self._fk_cache: tuple[FloatArray, FloatArray] | None = None  # (q, FK(q))

    def _solve(self, target: FloatArray, q0: FloatArray, iterations: int) -> IKResult:
        chain = self.config.chain
        if chain._all_revolute:
            # the target and q0 are this class's own finite (3,) and (n,) arrays
            return _solve_revolute_position(
                chain,
                target,
                q0,
                max_iter=iterations,
                tol=self.config.ik_tolerance,
                raise_on_failure=False,
            )
        return solve_ik(
            self.config.chain,
            target,
            q0,
            position_only=True,
            max_iter=iterations,
            tol=self.config.ik_tolerance,
            raise_on_failure=False,
        )

    @property
    def q(self) -> FloatArray:
        """Current joint angles, rad."""
        return self._q.copy()

    @property
    def reach_center(self) -> FloatArray:
        """Centre of the reach sphere in ``lead_base``, m."""
        return self._center.copy()

    @property
    def reach_radius(self) -> float:
        """Radius of the reach sphere, m."""
        return self._radius

    @property
    def stats(self) -> LeadArmStats:
        """A snapshot of the counters."""
        return LeadArmStats(self._solves, self._out_of_reach, self._ik_failures)

    def _fk(self) -> FloatArray:
        """``T_B_S = FK(q)`` of the current q (cached until q changes; do not modify)."""
        cache = self._fk_cache
        if cache is not None and cache[0] is self._q:
            return cache[1]
        fk = np.asarray(forward_kinematics(self.config.chain, self._q), dtype=np.float64)
        self._fk_cache = (self._q, fk)
        return fk

    def handle_pose_world(self, lead_base_pose_world: FloatArray) -> FloatArray:
        """``T_world_S`` for the current q and the given base pose (4×4)."""
        out: FloatArray = _check_pose(lead_base_pose_world) @ self._fk()
        return out

    def track(
        self, t: float, lead_base_pose_world: FloatArray, wrist_world: FloatArray | None
    ) -> LeadArmSample:
        """Move the lead so its handle is at ``wrist_world`` (or as close as it reaches).

        The handle pose is the forward kinematics of thesis (2.7) on the moved base.

        Args:
            t: time, s.
            lead_base_pose_world: ``T_world_B`` 4×4, the robot's actual lead base.
            wrist_world: desired handle position, world, m, (3,); None when released
                (q is kept).

        Returns:
            The lead's state after the move.
        """
        wrist = None if wrist_world is None else check_vector("wrist_world", wrist_world, 3)
        return self._track(check_time(t), _check_pose(lead_base_pose_world), wrist)

    def _track(self, t: float, base: FloatArray, wrist: FloatArray | None) -> LeadArmSample:
        """:meth:`track` of checked values: a finite time, 4×4 and (3,) wrist."""
        cfg = self.config
        reached, shortfall = True, 0.0
        if wrist is not None:
            # 3-vectors in floats (the same products and sums as numpy's on them)
            (r00, r01, r02, bx), (r10, r11, r12, by), (r20, r21, r22, bz), _ = base.tolist()
            wx, wy, wz = wrist.tolist()
            vx, vy, vz = wx - bx, wy - by, wz - bz
            # the wrist in lead_base: Rᵀ (wrist − base origin)
            tx = r00 * vx + r10 * vy + r20 * vz
            ty = r01 * vx + r11 * vy + r21 * vz
            tz = r02 * vx + r12 * vy + r22 * vz
            limit = self._radius - cfg.reach_margin
            cx, cy, cz = self._center_xyz
            ox, oy, oz = tx - cx, ty - cy, tz - cz
            distance = math.sqrt(ox * ox + oy * oy + oz * oz)
            iterations = cfg.ik_max_iter
            if distance > limit:
                self._out_of_reach += 1
                k = limit / distance
                tx, ty, tz = cx + ox * k, cy + oy * k, cz + oz * k
                # near the stretched (singular) pose DLS converges slowly; the boundary
                # point needs no sub-millimetre accuracy, so spend fewer iterations on it
                iterations = min(iterations, 10)
            target = np.array((tx, ty, tz))
            self._solves += 1
            try:
                result = self._solve(target, self._q, iterations)
                if not result.converged and distance <= limit:
                    # a jump the warm start cannot follow: retry from the bent initial pose
                    retry = self._solve(target, self._initial_q, cfg.ik_max_iter)
                    if retry.position_error < result.position_error:
                        result = retry
            except OutOfReachError:
                self._ik_failures += 1  # cannot happen after the projection; q is kept
            else:
                # the best configuration found is where the passive lead goes, converged
                # or not (the error only decreases from the starting q)
                self._q = np.asarray(result.q, dtype=np.float64)
                if result.tool_pose is not None:
                    self._fk_cache = (self._q, result.tool_pose)
                if not result.converged and distance <= limit:
                    self._ik_failures += 1
            handle_base = self._fk().copy()
            handle_world = base @ handle_base  # (2.7): T_world_S = T_world_B T_S^B(q)
            hx, hy, hz = handle_world[:3, 3].tolist()
            gx, gy, gz = hx - wx, hy - wy, hz - wz
            shortfall = math.sqrt(gx * gx + gy * gy + gz * gz)
            reached = shortfall <= max(10.0 * cfg.ik_tolerance, 1e-4)
            if reached:
                shortfall = 0.0
        else:
            handle_base = self._fk().copy()
            handle_world = base @ handle_base  # (2.7): T_world_S = T_world_B T_S^B(q)
        return LeadArmSample(
            t=t,
            q=self._q.copy(),
            handle_pose_world=handle_world,
            handle_pose_base=handle_base,
            reached=reached,
            shortfall=shortfall,
            tension=cfg.pull_stiffness * shortfall,
            holding=wrist is not None,
        )


def couple_user_and_lead(
    user: WalkingUser,
    arm: LeadArmState,
    t: float,
    dt: float,
    lead_base_pose_world: FloatArray,
    world: SupportsClearance | ClearanceFn | None = None,
    body_world: SupportsClearance | ClearanceFn | None = None,
) -> LeadArmSample:
    """One coupled tick of user and lead (see the module docstring).

    1. the user steps, perceiving the handle where the current q puts it on the moved
       base; 2. the lead's IK tracks the user's desired wrist; 3. the user's wrist is put
    on the actual handle (pulling the body after a stretched lead).

    Args:
        user: the walking user.
        arm: the lead's state.
        t: time at the end of the tick, s.
        dt: tick length, s.
        lead_base_pose_world: ``T_world_B`` 4×4 at ``t``.
        world: obstacle clearance for the user.
        body_world: what the user's body walks round (None: ``world``; see
            ``WalkingUser.step``).

    Returns:
        The lead's state at ``t``.
    """
    clearance = clearance_of(world)
    body = clearance if body_world is None else clearance_of(body_world)
    return _couple(user, arm, check_time(t), dt, _check_pose(lead_base_pose_world), clearance, body)


def _couple(
    user: WalkingUser,
    arm: LeadArmState,
    t: float,
    dt: float,
    base: FloatArray,
    clearance: ClearanceFn | None,
    body: ClearanceFn | None,
) -> LeadArmSample:
    """:func:`couple_user_and_lead` of a finite time and 4×4 base pose, with the clearance
    functions resolved (the simulator's physics step calls this on its own values)."""
    # what the tick computes from its inputs (the handle from FK, the wrist the user
    # decides) goes to the user and the lead unchecked
    handle_now = (base @ arm._fk())[:3, 3]
    # the anchor and the robot's forward direction (lead_base y) as the hand feels them
    felt = np.concatenate([base[:3, 3], base[:3, 1]])
    user._step_coupled(t, dt, handle_now, felt, clearance, body)
    sample = arm._track(t, base, user.desired_wrist_world)
    if user.holding and sample.holding:
        user._grasp(sample.handle_position_world, body)
    return sample
