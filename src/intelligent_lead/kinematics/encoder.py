"""Absolute joint encoders of the serial link (thesis §2.3: US Digital MAE2-A2).

Magnetic absolute encoders with 4096 counts per revolution (0.088°) and a 4 ms PWM
period (250 Hz); no homing. Count 0 is joint angle 0; counts wrap around at one
revolution, so ``counts_per_rev − 1`` is one step *below* zero. The quantisation error
is uniform over one step, hence a standard deviation of ``step/√12`` per joint, which maps
to the handle through the position Jacobian: ``Σ_p = J_v Σ_θ J_vᵀ`` (docs/errata.md E9, the
principled weight ``R = J Σ_θ Jᵀ``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.geometry.rotations import wrap_angle
from intelligent_lead.kinematics.dh import DHChain, geometric_jacobian

__all__ = [
    "MAE2_A2",
    "EncoderSpec",
    "angles_to_counts",
    "counts_to_angles",
    "handle_position_covariance",
    "quantisation_std",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EncoderSpec:
    """An absolute rotary encoder.

    Attributes:
        counts_per_rev: counts in one revolution (MAE2-A2: 4096, 12 bit).
        rate_hz: sample rate in Hz (MAE2-A2 PWM period 4 ms: 250 Hz).
    """

    counts_per_rev: int = 4096
    rate_hz: float = 250.0

    def __post_init__(self) -> None:
        if isinstance(self.counts_per_rev, bool) or not isinstance(self.counts_per_rev, int):
            raise ConfigurationError(f"counts_per_rev must be an int, got {self.counts_per_rev!r}")
        if self.counts_per_rev < 2:
            raise ConfigurationError(f"counts_per_rev must be ≥ 2, got {self.counts_per_rev}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ConfigurationError(f"rate_hz must be positive, got {self.rate_hz}")

    @property
    def step(self) -> float:
        """Angle of one count, rad."""
        return 2.0 * math.pi / self.counts_per_rev


MAE2_A2 = EncoderSpec(counts_per_rev=4096, rate_hz=250.0)
"""The thesis's encoder."""


def counts_to_angles(counts: ArrayLike, spec: EncoderSpec = MAE2_A2) -> FloatArray:
    """Joint angles (rad, in (−π, π]) of raw counts; counts wrap at ``counts_per_rev``.

    Args:
        counts: integer counts, any shape (any integer: taken modulo one revolution).
        spec: the encoder.

    Raises:
        InvalidInputError: non-integer counts.
    """
    c = np.asarray(counts)
    if not np.issubdtype(c.dtype, np.integer):
        raise InvalidInputError(f"encoder counts must be integers, got dtype {c.dtype}")
    wrapped = np.mod(c.astype(np.int64), spec.counts_per_rev)
    return wrap_angle(wrapped * spec.step)


def angles_to_counts(angles: ArrayLike, spec: EncoderSpec = MAE2_A2) -> NDArray[np.int64]:
    """Counts (int64 in ``[0, counts_per_rev)``) an ideal encoder reads at ``angles`` (rad).

    Rounds to the nearest count, so the quantisation error is within ±step/2.
    """
    a = np.asarray(angles, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise InvalidInputError("angles have a NaN or an infinity")
    counts = np.rint(a / spec.step).astype(np.int64)
    out: NDArray[np.int64] = np.mod(counts, spec.counts_per_rev)
    return out


def quantisation_std(spec: EncoderSpec = MAE2_A2) -> float:
    """Standard deviation (rad) of the rounding error, uniform over one step: step/√12."""
    return spec.step / math.sqrt(12.0)


def handle_position_covariance(chain: DHChain, q: ArrayLike, sigma_theta: ArrayLike) -> FloatArray:
    """Covariance (m²) of the tool position from joint-angle errors: ``J_v Σ_θ J_vᵀ``.

    Args:
        chain: the chain (lengths in m).
        q: joint values, shape (n,) (or (..., n): batched result).
        sigma_theta: joint-angle error as a scalar standard deviation (rad, every joint), a
            vector (n,) of standard deviations, or a full (n, n) covariance (rad²).

    Returns:
        the position covariance in the chain's base frame, shape (..., 3, 3).
    """
    n = chain.n_joints
    s = np.asarray(sigma_theta, dtype=np.float64)
    if not np.all(np.isfinite(s)):
        raise InvalidInputError("sigma_theta has a NaN or an infinity")
    if s.ndim == 0 or s.shape == (n,):
        if np.any(s < 0):
            raise InvalidInputError("standard deviations must be non-negative")
        cov = np.diag(np.broadcast_to(s * s, (n,)))
    elif s.shape == (n, n):
        if not np.allclose(s, s.T) or np.min(np.linalg.eigvalsh(s)) < -1e-12 * max(
            1.0, float(np.max(np.abs(s)))
        ):
            raise InvalidInputError(
                "sigma_theta covariance must be symmetric positive semidefinite"
            )
        cov = s
    else:
        raise InvalidInputError(
            f"sigma_theta must be a scalar, ({n},) or ({n}, {n}), got {s.shape}"
        )
    jv = geometric_jacobian(chain, q)[..., :3, :]
    out: FloatArray = jv @ cov @ np.swapaxes(jv, -1, -2)
    return out
