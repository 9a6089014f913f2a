"""Denavit–Hartenberg serial chains: forward kinematics, Jacobian, manipulability.

Thesis §2.3 (Fig. 2.1, (2.7)–(2.9)) and §3.4 ((3.46)). Two conventions (thesis §2.1–2.2):

* **standard** (Fu et al., the thesis's choice):
  ``A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)``; joint i turns about ``z_{i−1}``;
* **modified** (Craig): ``A_i = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i) Tz(d_i)``; joint i turns
  about ``z_i``. A table row then holds ``(a_{i−1}, α_{i−1}, d_i, θ_i)``.

The chain's pose is ``T = base · A_1(q_1) ⋯ A_n(q_n) · tool`` (2.7): it maps points of the
tool frame into the base frame. Lengths are metres, angles radians. Every function is
vectorised over the leading axes of ``q`` (``q`` of shape (..., n)). Errata followed: the
source writes atan in (2.9); atan2 is used (docs/errata.md E1).

Correspondence with Robotics Toolbox for Python (``roboticstoolbox``): a ``DHLink`` with
``joint_type=REVOLUTE`` is ``RevoluteDH(d=d, a=a, alpha=alpha, offset=theta+offset)``
(``RevoluteMDH`` for the modified convention), ``tool`` is ``DHRobot(..., tool=SE3(tool))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.geometry.rotations import dcm_to_euler
from intelligent_lead.kinematics._fk_kernels import revolute_frames, revolute_jacobian

__all__ = [
    "DHChain",
    "DHConvention",
    "DHLink",
    "JointType",
    "chain_reach",
    "forward_kinematics",
    "geometric_jacobian",
    "joint_transforms",
    "link_transform",
    "manipulability",
    "manipulability_batch",
    "pose_to_position_euler",
]

FloatArray = NDArray[np.float64]


class DHConvention(Enum):
    """Which D-H convention a chain's table follows (thesis Fig. 2.1)."""

    STANDARD = "standard"
    """Fu / distal: ``A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)``."""
    MODIFIED = "modified"
    """Craig / proximal: ``A_i = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i) Tz(d_i)``."""


class JointType(Enum):
    """The joint variable of a link."""

    REVOLUTE = "revolute"
    """``q`` adds to the joint angle θ (rad)."""
    PRISMATIC = "prismatic"
    """``q`` adds to the joint offset d (m)."""


@dataclass(frozen=True)
class DHLink:
    """One row of a D-H table.

    Attributes:
        a: link length in m (``a_i``; ``a_{i−1}`` in the modified convention).
        alpha: link twist in rad (``α_i``; ``α_{i−1}`` in the modified convention).
        d: link offset in m (``d_i``); the prismatic joint variable adds to it.
        theta: joint angle in rad (``θ_i``); the revolute joint variable adds to it.
        joint_type: which parameter the joint variable drives.
        offset: joint-variable zero: the parameter is ``theta + offset + q`` (revolute) or
            ``d + offset + q`` (prismatic), in rad or m.
    """

    a: float
    alpha: float
    d: float
    theta: float = 0.0
    joint_type: JointType = JointType.REVOLUTE
    offset: float = 0.0

    def __post_init__(self) -> None:
        values = (self.a, self.alpha, self.d, self.theta, self.offset)
        if not all(np.isfinite(v) for v in values):
            raise ConfigurationError(f"D-H parameters must be finite: {self}")
        if not isinstance(self.joint_type, JointType):
            raise ConfigurationError(f"joint_type must be a JointType, got {self.joint_type!r}")


def _identity4() -> FloatArray:
    return np.eye(4)


def _frozen_transform(t: ArrayLike, name: str) -> FloatArray:
    m = np.array(t, dtype=np.float64)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise ConfigurationError(f"{name} must be a finite 4×4 transform, got shape {m.shape}")
    r = m[:3, :3]
    if (
        np.max(np.abs(r @ r.T - np.eye(3))) > 1e-9
        or np.linalg.det(r) < 0
        or np.any(m[3] != [0.0, 0.0, 0.0, 1.0])
    ):
        raise ConfigurationError(f"{name} must be a rigid transform [[R, p], [0, 0, 0, 1]]")
    m.setflags(write=False)
    return m


@dataclass(frozen=True, eq=False)
class DHChain:
    """A serial chain of D-H links with fixed base and tool transforms.

    Attributes:
        links: the table rows, joint 1 first.
        convention: how the rows are read.
        tool: fixed transform of the tool (end) frame in the last link frame, 4×4 (m).
        base: fixed transform of frame 0 in the chain's base frame, 4×4 (m).
    """

    links: tuple[DHLink, ...]
    convention: DHConvention = DHConvention.STANDARD
    tool: FloatArray = field(default_factory=_identity4)
    base: FloatArray = field(default_factory=_identity4)
    _a: FloatArray = field(init=False, repr=False)
    _ca: FloatArray = field(init=False, repr=False)
    _sa: FloatArray = field(init=False, repr=False)
    _d: FloatArray = field(init=False, repr=False)
    _theta: FloatArray = field(init=False, repr=False)
    _revolute: NDArray[np.bool_] = field(init=False, repr=False)
    _all_revolute: bool = field(init=False, repr=False)
    _lk0: FloatArray = field(init=False, repr=False)
    _lkc: FloatArray = field(init=False, repr=False)
    _lks: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        links = tuple(self.links)
        if not links or not all(isinstance(k, DHLink) for k in links):
            raise ConfigurationError("a DHChain needs at least one DHLink")
        if not isinstance(self.convention, DHConvention):
            raise ConfigurationError(f"convention must be a DHConvention: {self.convention!r}")
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "tool", _frozen_transform(self.tool, "tool"))
        object.__setattr__(self, "base", _frozen_transform(self.base, "base"))
        alpha = np.array([k.alpha for k in links])
        revolute = np.array([k.joint_type is JointType.REVOLUTE for k in links])
        theta = np.array(
            [k.theta + (k.offset if k.joint_type is JointType.REVOLUTE else 0.0) for k in links]
        )
        d = np.array(
            [k.d + (k.offset if k.joint_type is JointType.PRISMATIC else 0.0) for k in links]
        )
        for name, value in (
            ("_a", np.array([k.a for k in links])),
            ("_ca", np.cos(alpha)),
            ("_sa", np.sin(alpha)),
            ("_d", d),
            ("_theta", theta),
            ("_revolute", revolute),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_all_revolute", bool(np.all(revolute)))
        # For revolute joints A_i is affine in (cos θ_i, sin θ_i): A_i = K0 + cos θ_i Kc +
        # sin θ_i Ks, each entry a single product, so the fast path of _link_matrices
        # gives exactly the general path's numbers.
        n = len(links)
        ca, sa, a = self._ca, self._sa, self._a
        k0, kc, ks = np.zeros((n, 4, 4)), np.zeros((n, 4, 4)), np.zeros((n, 4, 4))
        k0[:, 3, 3] = 1.0
        if self.convention is DHConvention.STANDARD:
            kc[:, 0, 0], ks[:, 0, 1], ks[:, 0, 2], kc[:, 0, 3] = 1.0, -ca, sa, a
            ks[:, 1, 0], kc[:, 1, 1], kc[:, 1, 2], ks[:, 1, 3] = 1.0, ca, -sa, a
            k0[:, 2, 1], k0[:, 2, 2], k0[:, 2, 3] = sa, ca, d
        else:
            kc[:, 0, 0], ks[:, 0, 1], k0[:, 0, 3] = 1.0, -1.0, a
            ks[:, 1, 0], kc[:, 1, 1], k0[:, 1, 2], k0[:, 1, 3] = ca, ca, -sa, -sa * d
            ks[:, 2, 0], kc[:, 2, 1], k0[:, 2, 2], k0[:, 2, 3] = sa, sa, ca, ca * d
        for name, value in (("_lk0", k0), ("_lkc", kc), ("_lks", ks)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_joints(self) -> int:
        """Number of joints (= links)."""
        return len(self.links)


def _check_q(chain: DHChain, q: ArrayLike) -> FloatArray:
    a = np.asarray(q, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != chain.n_joints:
        raise InvalidInputError(
            f"q must have {chain.n_joints} joint values in its last axis, got shape {a.shape}"
        )
    if not all_finite(a):
        raise InvalidInputError("joint values have a NaN or an infinity")
    return a


def _link_matrices(chain: DHChain, q: FloatArray) -> FloatArray:
    """``A_i(q_i)`` for every link, shape (..., n, 4, 4)."""
    if q.ndim == 1 and chain._all_revolute:
        # fast path (one configuration, revolute joints): A_i = K0 + cos θ_i Kc + sin θ_i Ks
        theta1 = chain._theta + q
        ct1 = np.cos(theta1)[:, None, None]
        st1 = np.sin(theta1)[:, None, None]
        fast: FloatArray = chain._lk0 + ct1 * chain._lkc
        fast += st1 * chain._lks
        return fast
    theta = chain._theta + np.where(chain._revolute, q, 0.0)
    d = chain._d + np.where(chain._revolute, 0.0, q)
    ct, st = np.cos(theta), np.sin(theta)
    ca = np.broadcast_to(chain._ca, theta.shape)
    sa = np.broadcast_to(chain._sa, theta.shape)
    a = np.broadcast_to(chain._a, theta.shape)
    out = np.zeros((*theta.shape, 4, 4))
    out[..., 3, 3] = 1.0
    if chain.convention is DHConvention.STANDARD:
        # Rz(θ) Tz(d) Tx(a) Rx(α)
        out[..., 0, 0] = ct
        out[..., 0, 1] = -st * ca
        out[..., 0, 2] = st * sa
        out[..., 0, 3] = a * ct
        out[..., 1, 0] = st
        out[..., 1, 1] = ct * ca
        out[..., 1, 2] = -ct * sa
        out[..., 1, 3] = a * st
        out[..., 2, 1] = sa
        out[..., 2, 2] = ca
        out[..., 2, 3] = d
    else:
        # Rx(α) Tx(a) Rz(θ) Tz(d)
        out[..., 0, 0] = ct
        out[..., 0, 1] = -st
        out[..., 0, 3] = a
        out[..., 1, 0] = st * ca
        out[..., 1, 1] = ct * ca
        out[..., 1, 2] = -sa
        out[..., 1, 3] = -sa * d
        out[..., 2, 0] = st * sa
        out[..., 2, 1] = ct * sa
        out[..., 2, 2] = ca
        out[..., 2, 3] = ca * d
    return out


def link_transform(chain: DHChain, q: ArrayLike) -> FloatArray:
    """The link matrices ``A_i(q_i)`` of thesis (2.7), shape (..., n, 4, 4).

    Args:
        chain: the chain.
        q: joint values (rad or m), shape (..., n).
    """
    return _link_matrices(chain, _check_q(chain, q))


def _cumulative(chain: DHChain, links: FloatArray) -> FloatArray:
    """``[base, base A_1, …, base A_1⋯A_n]``, shape (..., n+1, 4, 4)."""
    n = chain.n_joints
    out = np.empty((*links.shape[:-3], n + 1, 4, 4))
    if links.ndim == 3:
        out[0] = chain.base
        for i in range(n):
            np.matmul(out[i], links[i], out=out[i + 1])
        return out
    out[..., 0, :, :] = chain.base
    for i in range(n):
        out[..., i + 1, :, :] = out[..., i, :, :] @ links[..., i, :, :]
    return out


def joint_transforms(chain: DHChain, q: ArrayLike) -> FloatArray:
    """Poses of the link frames 0…n in the base frame (without the tool).

    Args:
        chain: the chain.
        q: joint values (rad or m), shape (..., n).

    Returns:
        ``[T_0, T_1, …, T_n]`` with ``T_0 = base`` and ``T_i = base A_1 ⋯ A_i``, shape
        (..., n+1, 4, 4).
    """
    return _frames(chain, _check_q(chain, q))


def _frames(chain: DHChain, q: FloatArray) -> FloatArray:
    """:func:`joint_transforms` of checked joint values (the IK's inner loop calls it)."""
    if q.ndim == 1 and chain._all_revolute:
        # one configuration of a revolute chain: one compiled call (2.7)
        frames: FloatArray = revolute_frames(
            chain._theta, q, chain._lk0, chain._lkc, chain._lks, chain.base
        )
        return frames
    return _cumulative(chain, _link_matrices(chain, q))


def forward_kinematics(chain: DHChain, q: ArrayLike) -> FloatArray:
    """Pose of the tool frame in the base frame, ``T = base A_1 ⋯ A_n tool`` (thesis (2.7)).

    Args:
        chain: the chain.
        q: joint values (rad or m), shape (..., n).

    Returns:
        ``T``, shape (..., 4, 4); the position (2.8) is ``T[..., :3, 3]`` in metres.
    """
    a = _check_q(chain, q)
    if a.ndim == 1 and chain._all_revolute:
        end = revolute_frames(chain._theta, a, chain._lk0, chain._lkc, chain._lks, chain.base)
        fk: FloatArray = end[-1] @ chain.tool  # (2.7)
        return fk
    links = _link_matrices(chain, a)
    if a.ndim == 1:
        t1 = chain.base
        for i in range(chain.n_joints):
            t1 = t1 @ links[i]  # (2.7)
        out1: FloatArray = t1 @ chain.tool
        return out1
    t = np.broadcast_to(chain.base, (*a.shape[:-1], 4, 4))
    for i in range(chain.n_joints):
        t = t @ links[..., i, :, :]  # (2.7)
    out: FloatArray = t @ chain.tool
    return out


def pose_to_position_euler(transform: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Position and roll/pitch/yaw of a pose ``T`` (thesis (2.8)–(2.9)).

    ``p = T[:3, 3]`` (2.8); with 1-based entries ``θ = atan2(−T31, √(T32² + T33²))``,
    ``ψ = atan2(T21, T11)``, ``φ = atan2(T32, T33)`` (2.9), i.e. ``R = Rz(ψ) Ry(θ) Rx(φ)``
    and ``Rᵀ = C_n^b(φ, θ, ψ)`` of (2.1): the NASA-airplane attitude of the tool frame in
    the base frame. Gimbal lock is handled as in :func:`~intelligent_lead.geometry.
    rotations.dcm_to_euler`.

    Args:
        transform: ``T``, shape (..., 4, 4).

    Returns:
        ``(position (..., 3) in m, [roll, pitch, yaw] (..., 3) in rad)``.
    """
    t = np.asarray(transform, dtype=np.float64)
    if t.ndim < 2 or t.shape[-2:] != (4, 4):
        raise InvalidInputError(f"transform must have shape (..., 4, 4), got {t.shape}")
    roll, pitch, yaw = dcm_to_euler(np.swapaxes(t[..., :3, :3], -1, -2))  # (2.9)
    position = t[..., :3, 3].copy()  # (2.8)
    return position, np.stack([roll, pitch, yaw], axis=-1)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` over the last axis (np.cross is several times slower on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _jacobian_from_frames(chain: DHChain, frames: FloatArray) -> FloatArray:
    """Geometric Jacobian (..., 6, n) from the link frames (..., n+1, 4, 4)."""
    n = chain.n_joints
    if frames.ndim == 3 and chain._all_revolute:
        # fast path (one configuration, revolute joints): the same operations as below,
        # the element-wise part in one compiled call (the IK asks at 250 Hz)
        end1 = frames[n] @ chain.tool
        jac1 = np.empty((6, n))
        revolute_jacobian(frames, end1, 0 if chain.convention is DHConvention.STANDARD else 1, jac1)
        return jac1
    end = frames[..., n, :, :] @ chain.tool
    p_end = end[..., :3, 3]
    # Joint i's axis: z of frame i−1 (standard) or of frame i (modified), through its origin.
    if chain.convention is DHConvention.STANDARD:
        axes = frames[..., :n, :, :]
    else:
        axes = frames[..., 1:, :, :]
    z = axes[..., :3, 2]
    o = axes[..., :3, 3]
    jac = np.empty((*frames.shape[:-3], 6, n))
    linear = _cross(z, p_end[..., None, :] - o)
    if chain._all_revolute:
        jac[..., :3, :] = np.swapaxes(linear, -1, -2)
        jac[..., 3:, :] = np.swapaxes(z, -1, -2)
    else:
        rev = chain._revolute[:, None]
        jac[..., :3, :] = np.swapaxes(np.where(rev, linear, z), -1, -2)
        jac[..., 3:, :] = np.swapaxes(np.where(rev, z, 0.0), -1, -2)
    return jac


def geometric_jacobian(chain: DHChain, q: ArrayLike) -> FloatArray:
    """Geometric Jacobian of the tool point, in the base frame.

    ``[v; ω] = J q'`` with ``v`` the tool-origin velocity (m/s) and ``ω`` the tool's
    angular velocity (rad/s), both in the base frame. Column i is ``[z × (p − o); z]`` for
    a revolute joint and ``[z; 0]`` for a prismatic one, with ``z``/``o`` joint i's axis
    and a point on it.

    Args:
        chain: the chain.
        q: joint values, shape (..., n).

    Returns:
        ``J``, shape (..., 6, n): rows 0–2 linear, rows 3–5 angular.
    """
    frames = joint_transforms(chain, q)
    return _jacobian_from_frames(chain, frames)


def manipulability(jacobian: ArrayLike) -> float:
    """Yoshikawa/Nakamura measure of manipulability ``√det(J Jᵀ)`` (thesis (3.46)).

    Computed as the product of the singular values of ``J`` (identical for an m×n ``J``
    with m ≤ n, better conditioned than the determinant); 0 when ``J`` has fewer than m
    independent columns. Units are those of the rows (mix of m and rad for a 6×n ``J``:
    pass ``J[:3]`` for the position-only measure).

    Args:
        jacobian: ``J``, shape (m, n).
    """
    j = np.asarray(jacobian, dtype=np.float64)
    if j.ndim != 2:
        raise InvalidInputError(
            f"jacobian must be 2-D, got shape {j.shape}; see manipulability_batch"
        )
    return float(manipulability_batch(j))


def manipulability_batch(jacobian: ArrayLike) -> FloatArray:
    """:func:`manipulability` over leading axes: ``J`` (..., m, n) → (...)."""
    j = np.asarray(jacobian, dtype=np.float64)
    if j.ndim < 2 or not np.all(np.isfinite(j)):
        raise InvalidInputError(f"jacobian must be finite with shape (..., m, n), got {j.shape}")
    m, n = j.shape[-2:]
    if m > n:
        return np.zeros(j.shape[:-2])
    sv = np.linalg.svd(j, compute_uv=False)
    out: FloatArray = np.prod(sv, axis=-1)  # (3.46)
    return out


def chain_reach(chain: DHChain) -> float:
    """Upper bound (m) of the tool's distance from the base-frame point ``base[:3, 3]``.

    The sum of the link translations ``√(a_i² + d_i²)`` (plus a prismatic joint's
    unbounded travel is not covered: such chains return ``inf``) and the tool offset.
    """
    return _chain_reach(chain)


@lru_cache(maxsize=64)
def _chain_reach(chain: DHChain) -> float:
    # chains are immutable and hash by identity: the IK asks for this at every solve
    if not np.all(chain._revolute):
        return float("inf")
    return float(np.sum(np.hypot(chain._a, chain._d)) + np.linalg.norm(chain.tool[:3, 3]))
