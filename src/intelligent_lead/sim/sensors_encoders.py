"""MAE2-A2-like absolute joint encoders of the lead (thesis §2.3).

US Digital MAE2-A2: magnetic absolute encoder, 12 bit (4096 counts per revolution,
0.088°), PWM period 4 ms (250 Hz); no homing. The model reads the true joint angles q of
the simulated lead (:class:`~intelligent_lead.sim.handle.LeadArmState`, physically
consistent with the handle pose), optionally adds electrical noise (Gaussian, in counts,
default 0: the datasheet gives only the ±0.088° resolution), and quantises:

* :attr:`Quantisation.ROUND` (default) — nearest count, as
  :func:`intelligent_lead.kinematics.encoder.angles_to_counts`, error within ±step/2;
* :attr:`Quantisation.FLOOR` — truncation toward −∞, error in [0, step) (a counter that
  reports the last edge passed).

Counts wrap into ``[0, counts_per_rev)``; ``counts_to_angles`` decodes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.kinematics.encoder import MAE2_A2, EncoderSpec
from intelligent_lead.messages import EncoderReading, Frame, check_time

__all__ = ["EncoderModel", "EncoderModelConfig", "Quantisation"]

FloatArray = NDArray[np.float64]


class Quantisation(Enum):
    """How an angle becomes a count."""

    ROUND = "round"
    FLOOR = "floor"


@dataclass(frozen=True, slots=True)
class EncoderModelConfig:
    """Encoder-bank parameters.

    Attributes:
        spec: the encoder (counts per revolution, rate).
        quantisation: ROUND or FLOOR.
        noise_counts_std: electrical noise before quantisation, 1σ in counts (≥ 0).
        n_joints: number of joints read (thesis lead: 8).
    """

    spec: EncoderSpec = field(default_factory=lambda: MAE2_A2)
    quantisation: Quantisation = Quantisation.ROUND
    noise_counts_std: float = 0.0
    n_joints: int = 8

    def __post_init__(self) -> None:
        if not (math.isfinite(self.noise_counts_std) and self.noise_counts_std >= 0):
            raise ConfigurationError("noise_counts_std must be finite and ≥ 0")
        if self.n_joints < 1:
            raise ConfigurationError("n_joints must be ≥ 1")


class EncoderModel:
    """The lead's encoder bank; :meth:`measure` at :attr:`rate_hz`."""

    def __init__(self, config: EncoderModelConfig, rng: np.random.Generator) -> None:
        """Create the bank.

        Args:
            config: parameters.
            rng: noise draws (unused when ``noise_counts_std`` is 0).
        """
        self.config = config
        self._rng = rng
        self._last_t = -math.inf

    @property
    def rate_hz(self) -> float:
        """Samples per second (MAE2-A2: 250 Hz)."""
        return self.config.spec.rate_hz

    def counts(self, joint_angles: FloatArray) -> NDArray[np.int64]:
        """Counts in ``[0, counts_per_rev)`` for ``joint_angles`` (rad), noise included."""
        cfg = self.config
        q = np.asarray(joint_angles, dtype=np.float64)
        if q.shape != (cfg.n_joints,) or not all_finite(q):
            raise InvalidInputError(
                f"joint_angles must be a finite ({cfg.n_joints},) vector, got {q.shape}"
            )
        raw = q / cfg.spec.step
        if cfg.noise_counts_std > 0:
            raw = raw + cfg.noise_counts_std * self._rng.standard_normal(raw.shape)
        quantised = np.rint(raw) if cfg.quantisation is Quantisation.ROUND else np.floor(raw)
        out: NDArray[np.int64] = np.mod(quantised.astype(np.int64), cfg.spec.counts_per_rev)
        return out

    def measure(self, t: float, joint_angles: FloatArray) -> EncoderReading:
        """One reading of all joints at ``t``.

        Args:
            t: time, s.
            joint_angles: true joint angles q, rad, (n_joints,).

        Raises:
            TimestampError: ``t`` earlier than the previous reading.
            InvalidInputError: wrong shape or non-finite angles.
        """
        t = check_time(t)
        if t < self._last_t:
            raise TimestampError(f"encoder time went backwards: {t} < {self._last_t}")
        self._last_t = t
        return EncoderReading(t=t, counts=self.counts(joint_angles), frame=Frame.LEAD_BASE)
