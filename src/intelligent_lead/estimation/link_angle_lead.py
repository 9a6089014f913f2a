"""The link-angle version of the lead as an estimator (thesis §2.4, (2.16); docs/errata.md E2, E9).

Each of the K links carries an AHRS unit (gyro, accelerometer, magnetometer; the
project's :class:`~intelligent_lead.estimation.ahrs.QuaternionAHRS`) and the handle its
own; every unit estimates its attitude ``Q_k`` in the gravity-aligned navigation frame
(ENU here). The chain end is (2.16), with the handle's offset from the last joint point:

    ``P = p₀ + Σ_k C_b^n(Q_k) [d_k, 0, 0]ᵀ + C_b^n(Q_h) b_h``   (2.16)

(**erratum** of (2.16) followed: the body→navigation matrix, the transpose of (2.17)).
The joint angles are the relative rotations ``Q_{k−1}* ⊗ Q_k`` of successive links
(spherical joints, three angles each); the 9-axis manipulability is
``√det(J Jᵀ)`` (3.46) of the spherical chain's 6 × 3K Jacobian
(:func:`~intelligent_lead.kinematics.link_angle.spherical_chain_jacobian`).

The estimator needs no encoder and no base-motion model: each AHRS refers its unit to
gravity and magnetic north directly. Its errors are the AHRS's: tilt errors while the
links accelerate (the accelerometer is no gravity reference then) and heading errors of
the magnetometer, each multiplied by the link's length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.estimation.ahrs import AHRSConfig, QuaternionAHRS
from intelligent_lead.geometry.quaternion import (
    quat_conjugate,
    quat_multiply,
    quat_rotate,
    quat_to_rotation_vector,
)
from intelligent_lead.kinematics.link_angle import link_chain_end, spherical_chain_jacobian
from intelligent_lead.messages import Frame

__all__ = ["LinkAngleLead", "LinkAngleLeadConfig"]

FloatArray = NDArray[np.float64]


def _enu_ahrs() -> AHRSConfig:
    return AHRSConfig(frame=Frame.ENU)


@dataclass(frozen=True, slots=True)
class LinkAngleLeadConfig:
    """Geometry and AHRS of the link-angle lead.

    Attributes:
        lengths: link lengths ``d_k`` (K,), m (thesis 9-axis version: three links).
        handle_offset: last joint point → handle in the handle's body frame, m (3,).
        ahrs: configuration of every AHRS unit (navigation frame ENU).
    """

    lengths: tuple[float, ...] = (0.2, 0.2, 0.2)
    handle_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ahrs: AHRSConfig = field(default_factory=_enu_ahrs)

    def __post_init__(self) -> None:
        if len(self.lengths) < 1 or not all(math.isfinite(d) and d > 0 for d in self.lengths):
            raise ConfigurationError("lengths must be positive and finite")
        if not all(math.isfinite(v) for v in self.handle_offset):
            raise ConfigurationError("handle_offset must be finite")


class LinkAngleLead:
    """K link AHRS units and a handle unit → wrist position by (2.16)."""

    def __init__(self, config: LinkAngleLeadConfig | None = None) -> None:
        self._cfg = config if config is not None else LinkAngleLeadConfig()
        k = len(self._cfg.lengths)
        self._units = [QuaternionAHRS(self._cfg.ahrs) for _ in range(k + 1)]
        self._lengths = np.asarray(self._cfg.lengths, dtype=np.float64)
        self._offset = np.asarray(self._cfg.handle_offset, dtype=np.float64)

    @property
    def n_links(self) -> int:
        """K."""
        return int(self._lengths.size)

    @property
    def aligned(self) -> bool:
        """True once every unit finished its initial alignment."""
        return all(u.aligned for u in self._units)

    def update(self, t: float, gyro: ArrayLike, accel: ArrayLike, mag: ArrayLike) -> None:
        """One sample of every unit (links first, the handle last).

        Args:
            t: time, s (strictly increasing).
            gyro: (K+1, 3) rad/s, each unit's body frame.
            accel: (K+1, 3) specific force, m/s².
            mag: (K+1, 3) magnetic field, any unit.

        Raises:
            InvalidInputError: wrong shapes (or what the AHRS rejects).
        """
        shape = (self.n_links + 1, 3)
        g, a, m = (np.asarray(v, dtype=np.float64) for v in (gyro, accel, mag))
        if g.shape != shape or a.shape != shape or m.shape != shape:
            raise InvalidInputError(f"gyro, accel and mag must have shape {shape}")
        for k, unit in enumerate(self._units):
            unit.update(t, g[k], a[k], m[k])

    def update_unit(
        self, unit: int, t: float, gyro: ArrayLike, accel: ArrayLike, mag: ArrayLike
    ) -> None:
        """One sample of one unit (0 … K − 1 the links, K the handle), as it arrives.

        Raises:
            InvalidInputError: no such unit (or what the AHRS rejects).
        """
        if not 0 <= unit <= self.n_links:
            raise InvalidInputError(f"unit must be in [0, {self.n_links}], got {unit}")
        self._units[unit].update(t, gyro, accel, mag)

    def quaternions(self) -> FloatArray:
        """``Q_k`` of the links and the handle (K+1, 4), ``C_n^b`` of (2.17)."""
        return np.stack([u.estimate().q for u in self._units])

    def wrist(self, origin: ArrayLike) -> FloatArray:
        """Handle position (2.16) from the first joint point ``origin`` (navigation frame), m."""
        q = self.quaternions()
        end = link_chain_end(q[:-1], self._lengths, origin)  # (2.16)
        out: FloatArray = end + quat_rotate(q[-1], self._offset)
        return out

    def joint_rotations(self) -> FloatArray:
        """Joint angles: rotation vectors of ``Q_{k−1}* ⊗ Q_k`` (K−1, 3), rad, body k−1."""
        q = self.quaternions()[:-1]
        rel = quat_multiply(quat_conjugate(q[:-1]), q[1:])
        out: FloatArray = quat_to_rotation_vector(rel)
        return out

    def manipulability(self) -> float:
        """``√det(J Jᵀ)`` (3.46) of the 6 × 3K spherical-chain Jacobian (9-axis for K = 3)."""
        J = spherical_chain_jacobian(self.quaternions()[:-1], self._lengths)
        return math.sqrt(max(0.0, float(np.linalg.det(J @ J.T))))  # (3.46)
