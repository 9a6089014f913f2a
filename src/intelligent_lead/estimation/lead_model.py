"""The lead EKF's models: forward kinematics, the (3.34)/(3.38)/(3.39) dynamics and the
moving base (thesis §3.3, docs/errata.md E7).

The thesis treats ``lead_base`` as locally inertial. On a guide robot it is not: the
robot drives, turns and shakes under the lead, and the handle IMU feels all of it. Here
the filter's frame N (``lead_base``, or a gravity-aligned frame that follows the robot's
heading) may move: :class:`BaseMotion` holds its angular velocity ``Ω``, angular
acceleration ``Ω̇`` and the acceleration ``a_0`` of its origin (inertial, expressed in N,
gravity excluded). In N the handle's relative motion obeys the rotating-frame law

    ``r̈ = C_b^n f + g_n − a_0 − Ω̇ × r − Ω × (Ω × r) − 2 Ω × ṙ``,

and its rate relative to N is ``ω − C_n^b Ω``. Substituting the *compensated* inputs
(:func:`compensate_imu`)

    ``f_c = f − C_n^b (a_0 + Ω̇ × r + Ω × (Ω × r) + 2 Ω × ṙ)``,   ``ω_c = ω − C_n^b Ω``

into (3.38) and (3.39) gives exactly the relative-motion model, so (3.34)–(3.44) keep their
form with ``f → f_c``, ``ω → ω_c``. :func:`base_motion_jacobian` is the extra part of A
that the compensation adds through r and v (the q-dependence of the compensation is
second order in Ω and is left to the process noise). A zero :class:`BaseMotion` is the
thesis's inertial frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead._jit import Kernel
from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation import _quat
from intelligent_lead.estimation._lead_kernels import (
    _compensate,
    _cross3,
    _example_compensate,
    _half_xi_dcm,
    propagate,
)
from intelligent_lead.kinematics._fk_kernels import revolute_wrist
from intelligent_lead.kinematics.dh import DHChain, DHConvention, JointType, joint_transforms

__all__ = [
    "BaseMotion",
    "WristKinematics",
    "base_motion_jacobian",
    "compensate",
    "compensate_imu",
    "lead_dynamics",
    "lead_jacobian",
    "propagate_step",
    "wrist_kinematics",
]

FloatArray = NDArray[np.float64]

_NO_BASE = np.zeros((3, 6))


def _vec3(name: str, value: ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not all_finite(arr):
        raise InvalidInputError(f"{name} must be a finite (3,) vector, got {value!r}")
    return arr


@dataclass(frozen=True, slots=True, eq=False)
class BaseMotion:
    """Motion of the filter's frame N relative to an inertial frame, expressed in N.

    Attributes:
        angular_velocity: ``Ω``, rad/s (a base gyro, or the odometry's yaw rate on z).
        angular_acceleration: ``Ω̇``, rad/s².
        linear_acceleration: ``a_0``, acceleration of N's origin, m/s², gravity excluded
            (odometry: ``[0, v̇, 0]`` forward plus the centripetal ``Ω × v``).
    """

    angular_velocity: FloatArray
    angular_acceleration: FloatArray
    linear_acceleration: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "angular_velocity", _vec3("angular_velocity", self.angular_velocity)
        )
        object.__setattr__(
            self, "angular_acceleration", _vec3("angular_acceleration", self.angular_acceleration)
        )
        object.__setattr__(
            self, "linear_acceleration", _vec3("linear_acceleration", self.linear_acceleration)
        )

    @classmethod
    def _of_finite(
        cls,
        angular_velocity: FloatArray,
        angular_acceleration: FloatArray,
        linear_acceleration: FloatArray,
    ) -> BaseMotion:
        """Private: a motion from finite float64 (3,) arrays the caller just computed (the
        constructor's checks skipped; the arrays are kept, not copied)."""
        out = object.__new__(cls)
        object.__setattr__(out, "angular_velocity", angular_velocity)
        object.__setattr__(out, "angular_acceleration", angular_acceleration)
        object.__setattr__(out, "linear_acceleration", linear_acceleration)
        return out

    @staticmethod
    def still() -> BaseMotion:
        """An inertial frame (the thesis's model)."""
        return BaseMotion(np.zeros(3), np.zeros(3), np.zeros(3))

    @property
    def is_still(self) -> bool:
        """True when every term is zero."""
        # any() of the three floats each: NaN counts as non-zero, as for ndarray.any
        return not (
            any(self.angular_velocity.tolist())
            or any(self.angular_acceleration.tolist())
            or any(self.linear_acceleration.tolist())
        )


def compensate_imu(
    x: FloatArray, omega: FloatArray, specific_force: FloatArray, motion: BaseMotion
) -> tuple[FloatArray, FloatArray]:
    """IMU inputs relative to the moving frame N (module docstring): ``(ω_c, f_c)``.

    Args:
        x: state ``[p_n (m), v_b (m/s), q]`` (10,).
        omega: gyro reading (3,), rad/s, ``lead_sensor``.
        specific_force: accelerometer reading (3,), m/s², ``lead_sensor``.
        motion: the frame's motion.
    """
    r, v, q = x[:3], x[3:6], x[6:]
    C_nb = _quat.dcm_nb(q)
    W = motion.angular_velocity
    v_n = C_nb.T @ v  # ṙ in N
    cross = _quat.cross
    a_frame = (
        motion.linear_acceleration
        + cross(motion.angular_acceleration, r)
        + cross(W, cross(W, r))
        + 2.0 * cross(W, v_n)
    )
    return omega - C_nb @ W, specific_force - C_nb @ a_frame


def base_motion_jacobian(x: FloatArray, motion: BaseMotion) -> FloatArray:
    """What the frame's motion adds to ``∂v'/∂[p, v]`` (3, 6) beyond :func:`lead_jacobian`.

    With ``f_c`` and ``ω_c`` of :func:`compensate_imu` in (3.38) (and ``lead_jacobian``
    evaluated at ``ω_c``): ``∂v'/∂p = −C_n^b (S(Ω̇) + S(Ω)²)`` and
    ``∂v'/∂v = −2 C_n^b S(Ω) C_b^n = −2 S(C_n^b Ω)`` (the Coriolis term).
    """
    C_nb = _quat.dcm_nb(x[6:])
    W = motion.angular_velocity
    S_w = _quat.skew(W)
    out = np.empty((3, 6))
    out[:, :3] = -C_nb @ (_quat.skew(motion.angular_acceleration) + S_w @ S_w)
    out[:, 3:] = -2.0 * _quat.skew(C_nb @ W)
    return out


def _compensate_np(
    x: FloatArray,
    w: FloatArray,
    f: FloatArray,
    W: FloatArray,
    W_dot: FloatArray,
    a0: FloatArray,
    dt: float,
    w_out: FloatArray,
    f_out: FloatArray,
    B_out: FloatArray,
) -> None:
    motion = BaseMotion(W, W_dot, a0)
    w_out[:], f_out[:] = compensate_imu(x, w, f, motion)
    B_out[:] = dt * base_motion_jacobian(x, motion)


compensate = Kernel(_compensate, _compensate_np, helpers=(_cross3,), examples=_example_compensate)
"""``compensate(x, ω, f, Ω, Ω̇, a₀, dt, ω_out, f_out, B_out)``: :func:`compensate_imu`'s
``(ω_c, f_c)`` and ``dt`` × :func:`base_motion_jacobian` of the motion ``(Ω, Ω̇, a₀)``, in
one compiled call that writes the three outputs (the filter runs it for every IMU sample
while the base moves)."""


@dataclass(frozen=True, slots=True, eq=False)
class WristKinematics:
    """Forward kinematics of the lead at one joint vector.

    Attributes:
        transform: ``T_S^B`` (4, 4), handle frame in ``lead_base`` (2.7).
        jacobian: geometric Jacobian (6, n) at the handle, rows linear then angular.
        manipulability: ``√det(J_v J_vᵀ)`` (3.46), m³.
    """

    transform: FloatArray
    jacobian: FloatArray
    manipulability: float


def wrist_kinematics(
    chain: DHChain, joint_angles: FloatArray, revolute: NDArray[np.bool_] | None = None
) -> WristKinematics:
    """FK pose, geometric Jacobian and MOM from one :func:`joint_transforms` call.

    Args:
        chain: the chain.
        joint_angles: joint values (n,), rad (m for prismatic joints).
        revolute: which joints are revolute (n,), when the caller has it cached.
    """
    n = chain.n_joints
    if chain._all_revolute and joint_angles.shape == (n,):
        kin = revolute_wrist_kinematics(chain, joint_angles)
        if kin is not None:  # else a bad angle: joint_transforms says which
            return kin
    frames = joint_transforms(chain, joint_angles)
    T = frames[n] @ chain.tool  # (2.7)
    axes = frames[:n] if chain.convention is DHConvention.STANDARD else frames[1:]
    z = axes[:, :3, 2]
    d = T[:3, 3] - axes[:, :3, 3]
    if revolute is None:
        revolute = np.array([link.joint_type is JointType.REVOLUTE for link in chain.links])
    J = np.empty((6, n))
    # Column i: [z_i × (p − o_i); z_i] (revolute) or [z_i; 0] (prismatic).
    zx, zy, zz = z[:, 0], z[:, 1], z[:, 2]
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    J[0] = zy * dz - zz * dy
    J[1] = zz * dx - zx * dz
    J[2] = zx * dy - zy * dx
    J[3:] = z.T
    if not revolute.all():
        pris = ~revolute
        J[:3, pris] = z[pris].T
        J[3:, pris] = 0.0
    Jv = J[:3]
    (a, b, c), (e, f, g), (h, i, k) = (Jv @ Jv.T).tolist()
    det = a * (f * k - g * i) - b * (e * k - g * h) + c * (e * i - f * h)
    mom = math.sqrt(max(0.0, det))  # (3.46)
    return WristKinematics(T, J, mom)


def revolute_wrist_kinematics(chain: DHChain, joint_angles: FloatArray) -> WristKinematics | None:
    """:func:`wrist_kinematics` of an all-revolute chain in one compiled call; None when
    an angle is not finite (the caller checks the shape, (n,))."""
    T, J = np.empty((4, 4)), np.empty((6, chain.n_joints))
    det = revolute_wrist(
        chain._theta,
        joint_angles,
        chain._lk0,
        chain._lkc,
        chain._lks,
        chain.base,
        chain.tool,
        0 if chain.convention is DHConvention.STANDARD else 1,
        T,
        J,
    )
    if not math.isfinite(det):
        return None
    return WristKinematics(T, J, math.sqrt(max(0.0, det)))  # (3.46)


def lead_dynamics(
    x: FloatArray, omega: FloatArray, specific_force: FloatArray, g_n: FloatArray
) -> FloatArray:
    """Continuous model ``x' = f(x, u)`` of thesis (3.34), (3.38), (3.39).

    Args:
        x: state ``[p_n (m), v_b (m/s), q]`` (10,).
        omega: body rate (3,), rad/s, ``lead_sensor``.
        specific_force: accelerometer reading (3,), m/s², ``lead_sensor``.
        g_n: gravity in ``lead_base`` (3,), m/s².

    Returns:
        ``x'`` (10,).
    """
    v, q = x[3:6], x[6:]
    C_nb = _quat.dcm_nb(q)
    out = np.empty(10)
    out[:3] = C_nb.T @ v  # (3.34)
    out[3:6] = specific_force + C_nb @ g_n - _quat.cross(omega, v)  # (3.38)
    out[6:] = 0.5 * (_quat.xi(q) @ omega)  # (3.39)
    return out


def lead_jacobian(
    x: FloatArray, omega: FloatArray, g_n: FloatArray, C_nb: FloatArray | None = None
) -> FloatArray:
    """Jacobian ``A = ∂f/∂x`` (10, 10) of :func:`lead_dynamics`, thesis (3.42)/(3.44).

    ``A = [[0, C_b^n, ∂(C_b^n v)/∂q], [0, −S(ω), ∂(C_n^b g_n)/∂q], [0, 0, ½ Ω(ω)]]``.
    ``C_nb`` (= ``C_n^b(q)``) may be passed when the caller has it.
    """
    v, q = x[3:6], x[6:]
    A = np.zeros((10, 10))
    A[:3, 3:6] = (_quat.dcm_nb(q) if C_nb is None else C_nb).T  # (3.42)
    A[:3, 6:] = _quat.rotate_jacobian(q, v)  # (3.44)
    A[3:6, 3:6] = -_quat.skew(omega)
    A[3:6, 6:] = _quat.rotate_inverse_jacobian(q, g_n)  # (3.44)
    w0, w1, w2 = omega.tolist()
    A[6:, 6:] = 0.5 * _quat.right_matrix(np.array((0.0, w0, w1, w2)))  # ½ Ω(ω): q ⊗ [0, ω]
    return A


def half_xi_dcm(q: FloatArray) -> FloatArray:
    """``½ Ξ(q) C_n^b(q)`` (4, 3) in plain floats: maps a base-frame rotation error to q
    (the compiled FK innovation's own helper, called as plain Python)."""
    return _half_xi_dcm(*q.tolist())


def propagate_step(
    x: FloatArray,
    P_in: FloatArray,
    omega: FloatArray,
    f: FloatArray,
    g_n: FloatArray,
    dt: float,
    var_a: float,
    var_g: float,
    base: BaseMotion | None,
    var_base: float,
) -> tuple[FloatArray, FloatArray]:
    """One Euler step of (3.34), (3.38), (3.39) and ``P = Φ P Φᵀ + Q_d`` (docs/errata.md E7).

    The compiled :data:`~intelligent_lead.estimation._lead_kernels.propagate`: the same
    model as :func:`lead_dynamics` and :func:`lead_jacobian` (a test checks them against
    each other). ``omega`` and ``f`` are the (compensated) IMU inputs; with ``base`` its
    :func:`base_motion_jacobian` is added to Φ and ``var_base`` to the velocity noise.
    Returns the new state and the symmetric covariance.
    """
    if base is None:
        B, var_v = _NO_BASE, var_a
    else:
        B, var_v = dt * base_motion_jacobian(x, base), var_a + var_base
    x_out, P_out = np.empty(10), np.empty((10, 10))
    propagate(x, P_in, omega, f, g_n, dt, var_v, var_g, B, x_out, P_out)
    return x_out, P_out
