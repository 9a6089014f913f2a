"""Six-degree-of-freedom rigid body (thesis §3.1, (3.1)–(3.20)).

Generalised position ``P = [p; ρ]`` (inertial position in m, NASA-airplane Euler angles
ρ = [φ, θ, ψ] in rad) and body velocity ``V = [v; ω]`` (m/s, rad/s, body frame):

* (3.1) ``P' = J V`` with ``J = diag(C_b^n, R)``, ``R`` the Euler-rate matrix (2.2);
* (3.7) ``M V' + N V = Λ``, ``M = diag(m I₃, I)``, ``N = [[0, −m S(v)], [0, −S(I ω)]]``,
  ``Λ = [Σf; Στ]`` the body-frame force and torque (N, N·m);
* (3.14) Newton–Euler: ``m v' + ω × m v = Σf``, ``I ω' + ω × I ω = Στ``;
* (3.15) attitude by quaternion, ``q' = ½ q ⊗ [0, ω]`` (no singularity), used for
  propagation; Euler angles are only an output;
* (3.18) ``p'' = C_b^n Σf / m`` (inertial acceleration);
* (3.19) ``ρ'' = R ω' + R' ω`` — **erratum** (docs/errata.md E4): the source drops ``R' ω``;
  :func:`euler_acceleration` keeps it.

:func:`propagate` integrates the body under a constant body-frame wrench (plus an
optional uniform gravity) with classical RK4 over one step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.geometry.quaternion import quat_derivative, quat_normalize, quat_rotate
from intelligent_lead.geometry.rotations import euler_rate_matrix, euler_to_dcm, quat_to_dcm, skew

__all__ = [
    "RigidBodyParams",
    "RigidBodyState",
    "body_acceleration",
    "coriolis_matrix",
    "euler_acceleration",
    "euler_rate_matrix_derivative",
    "kinematic_matrix",
    "mass_matrix",
    "propagate",
    "state_derivative",
]

FloatArray = NDArray[np.float64]


def _vec(x: ArrayLike, size: int, name: str) -> FloatArray:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (size,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be a finite ({size},) vector, got {a.shape}")
    return a


@dataclass(frozen=True, eq=False)
class RigidBodyParams:
    """Mass properties.

    Attributes:
        mass: m in kg (> 0).
        inertia: I about the centre of mass in body axes, kg·m², symmetric positive
            definite (3, 3).
    """

    mass: float
    inertia: FloatArray
    _inertia_inv: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ConfigurationError(f"mass must be positive, got {self.mass}")
        i = np.array(self.inertia, dtype=np.float64)
        if i.shape != (3, 3) or not np.all(np.isfinite(i)) or not np.allclose(i, i.T):
            raise ConfigurationError("inertia must be a finite symmetric 3×3 matrix")
        if np.min(np.linalg.eigvalsh(i)) <= 0:
            raise ConfigurationError("inertia must be positive definite")
        i.setflags(write=False)
        inv = np.linalg.inv(i)
        inv.setflags(write=False)
        object.__setattr__(self, "inertia", i)
        object.__setattr__(self, "_inertia_inv", inv)


@dataclass(frozen=True, eq=False)
class RigidBodyState:
    """State of the body.

    Attributes:
        position: centre of mass in the navigation frame, m (3,).
        quaternion: attitude (body in navigation), scalar first (4,).
        velocity: ``v``, velocity of the centre of mass in body axes, m/s (3,).
        angular_velocity: ``ω``, body rate in body axes, rad/s (3,).
    """

    position: FloatArray
    quaternion: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec(self.position, 3, "position"))
        object.__setattr__(
            self, "quaternion", quat_normalize(_vec(self.quaternion, 4, "quaternion"))
        )
        object.__setattr__(self, "velocity", _vec(self.velocity, 3, "velocity"))
        object.__setattr__(
            self, "angular_velocity", _vec(self.angular_velocity, 3, "angular_velocity")
        )


def kinematic_matrix(euler: ArrayLike) -> FloatArray:
    """``J = diag(C_b^n, R)`` of thesis (3.1), 6×6: ``P' = J V``.

    Args:
        euler: ``[φ, θ, ψ]`` (rad), NASA airplane.

    Raises:
        SingularityError: at θ = ±90° (the Euler-rate block (2.2)).
    """
    rho = _vec(euler, 3, "euler")
    jac = np.zeros((6, 6))
    jac[:3, :3] = euler_to_dcm(*rho).T  # C_b^n (3.5)
    jac[3:, 3:] = euler_rate_matrix(rho[0], rho[1])  # (2.2)
    return jac  # (3.1)


def mass_matrix(params: RigidBodyParams) -> FloatArray:
    """``M = diag(m I₃, I)`` of thesis (3.7), 6×6."""
    m = np.zeros((6, 6))
    m[:3, :3] = params.mass * np.eye(3)
    m[3:, 3:] = params.inertia
    return m  # (3.7)


def coriolis_matrix(params: RigidBodyParams, body_velocity: ArrayLike) -> FloatArray:
    """``N(V) = [[0, −m S(v)], [0, −S(I ω)]]`` of thesis (3.7), 6×6 (uses (3.10))."""
    v6 = _vec(body_velocity, 6, "body_velocity")
    n = np.zeros((6, 6))
    n[:3, 3:] = -params.mass * skew(v6[:3])
    n[3:, 3:] = -skew(params.inertia @ v6[3:])
    return n  # (3.7)


def body_acceleration(
    params: RigidBodyParams, body_velocity: ArrayLike, wrench: ArrayLike
) -> FloatArray:
    """``V' = M⁻¹ (Λ − N V)`` (thesis (3.7) = Newton–Euler (3.14)), shape (6,).

    Args:
        params: mass properties.
        body_velocity: ``V = [v; ω]`` (m/s, rad/s, body axes).
        wrench: ``Λ = [Σf; Στ]`` (N, N·m, body axes, about the centre of mass).
    """
    v6 = _vec(body_velocity, 6, "body_velocity")
    lam = _vec(wrench, 6, "wrench")
    v, w = v6[:3], v6[3:]
    dv = lam[:3] / params.mass - np.cross(w, v)  # (3.14)
    dw = params._inertia_inv @ (lam[3:] - np.cross(w, params.inertia @ w))  # (3.14)
    return np.concatenate([dv, dw])


def state_derivative(
    params: RigidBodyParams,
    state: RigidBodyState,
    force_body: ArrayLike,
    torque_body: ArrayLike,
    gravity: ArrayLike = (0.0, 0.0, 0.0),
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Time derivatives ``(p', q', v', ω')`` of a state.

    ``p' = C_b^n v`` (3.1), ``q' = ½ q ⊗ ω`` (3.15), Newton–Euler (3.14) with the gravity
    force ``m C_n^b g`` added in body axes.

    Args:
        params: mass properties.
        state: the state.
        force_body: Σf without gravity, N, body axes.
        torque_body: Στ about the centre of mass, N·m, body axes.
        gravity: uniform gravitational acceleration in the navigation frame, m/s².
    """
    f = _vec(force_body, 3, "force_body")
    tau = _vec(torque_body, 3, "torque_body")
    g = _vec(gravity, 3, "gravity")
    c_nb = quat_to_dcm(state.quaternion)
    total_force = f + params.mass * (c_nb @ g)
    acc = body_acceleration(
        params,
        np.concatenate([state.velocity, state.angular_velocity]),
        np.concatenate([total_force, tau]),
    )
    p_dot = quat_rotate(state.quaternion, state.velocity)  # (3.1)
    q_dot = quat_derivative(state.quaternion, state.angular_velocity)  # (3.15)
    return p_dot, q_dot, acc[:3], acc[3:]


def propagate(
    params: RigidBodyParams,
    state: RigidBodyState,
    force_body: ArrayLike,
    torque_body: ArrayLike,
    dt: float,
    gravity: ArrayLike = (0.0, 0.0, 0.0),
) -> RigidBodyState:
    """One classical RK4 step of length ``dt`` (s) under a constant body-frame wrench.

    The quaternion is renormalised after the step. Arguments as in
    :func:`state_derivative`.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidInputError(f"dt must be positive and finite, got {dt}")

    def deriv(x: FloatArray) -> FloatArray:
        s = RigidBodyState(x[0:3], x[3:7], x[7:10], x[10:13])
        return np.concatenate(state_derivative(params, s, force_body, torque_body, gravity))

    x0 = np.concatenate([state.position, state.quaternion, state.velocity, state.angular_velocity])
    k1 = deriv(x0)
    k2 = deriv(x0 + 0.5 * dt * k1)
    k3 = deriv(x0 + 0.5 * dt * k2)
    k4 = deriv(x0 + dt * k3)
    x1 = x0 + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return RigidBodyState(x1[0:3], x1[3:7], x1[7:10], x1[10:13])


def euler_rate_matrix_derivative(
    roll: float, pitch: float, roll_rate: float, pitch_rate: float
) -> FloatArray:
    """``R'`` = d/dt of the Euler-rate matrix (2.2), 3×3 (1/s).

    Raises:
        SingularityError: at θ = ±90°.
    """
    euler_rate_matrix(roll, pitch)  # raises at the singularity
    cf, sf = np.cos(roll), np.sin(roll)
    ct, st = np.cos(pitch), np.sin(pitch)
    tt = st / ct
    d_roll = np.array([[0, cf * tt, -sf * tt], [0, -sf, -cf], [0, cf / ct, -sf / ct]])
    d_pitch = np.array([[0, sf / ct**2, cf / ct**2], [0, 0, 0], [0, sf * tt / ct, cf * tt / ct]])
    out: FloatArray = roll_rate * d_roll + pitch_rate * d_pitch
    return out


def euler_acceleration(
    params: RigidBodyParams, euler: ArrayLike, angular_velocity: ArrayLike, torque_body: ArrayLike
) -> FloatArray:
    """``ρ'' = R I⁻¹ (Στ − ω × I ω) + R' ω`` (thesis (3.19) with its erratum), rad/s².

    Args:
        params: mass properties.
        euler: ``[φ, θ, ψ]`` (rad).
        angular_velocity: ω (rad/s, body axes).
        torque_body: Στ (N·m, body axes).

    Raises:
        SingularityError: at θ = ±90°.
    """
    rho = _vec(euler, 3, "euler")
    w = _vec(angular_velocity, 3, "angular_velocity")
    tau = _vec(torque_body, 3, "torque_body")
    r = euler_rate_matrix(rho[0], rho[1])
    rho_dot = r @ w  # (2.2)
    w_dot = params._inertia_inv @ (tau - np.cross(w, params.inertia @ w))  # (3.14)
    r_dot = euler_rate_matrix_derivative(
        float(rho[0]), float(rho[1]), float(rho_dot[0]), float(rho_dot[1])
    )
    out: FloatArray = r @ w_dot + r_dot @ w  # (3.19), erratum: + R' ω
    return out
