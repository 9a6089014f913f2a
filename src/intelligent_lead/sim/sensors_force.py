"""Force sensor at the lead's base: is the user holding the lead? (thesis §3.4).

The thesis puts a force sensor at the base of the link; below a threshold the link is
taken as released and its measurements are dropped. Model: while the user holds the
handle the sensor reads a grip preload plus the lead's tension (from
:class:`~intelligent_lead.sim.handle.LeadArmSample`), released it reads zero, both with
Gaussian noise; ``attached`` uses a Schmitt trigger (attach above ``attach_threshold``,
release below ``release_threshold``) so noise does not make it chatter. The preload (5 N),
thresholds (2 N / 1 N), noise (0.3 N) and 100 Hz rate are assumed: the thesis prints no
force values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import ForceReading, check_time

__all__ = ["ForceSensor", "ForceSensorConfig"]


@dataclass(frozen=True, slots=True)
class ForceSensorConfig:
    """Force-sensor parameters (assumed values, see the module docstring).

    Attributes:
        rate_hz: readings per second.
        grip_preload: force while the handle is merely held, N.
        noise_std: 1σ noise, N.
        attach_threshold: reading above which the lead counts as attached, N.
        release_threshold: reading below which it counts as released, N.
    """

    rate_hz: float = 100.0
    grip_preload: float = 5.0
    noise_std: float = 0.3
    attach_threshold: float = 2.0
    release_threshold: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ConfigurationError("rate_hz must be positive")
        if not (self.grip_preload >= 0 and self.noise_std >= 0):
            raise ConfigurationError("grip_preload and noise_std must be ≥ 0")
        if not (0 <= self.release_threshold <= self.attach_threshold):
            raise ConfigurationError("need 0 ≤ release_threshold ≤ attach_threshold")


class ForceSensor:
    """Simulated base force sensor; :meth:`measure` at :attr:`rate_hz`."""

    def __init__(self, config: ForceSensorConfig, rng: np.random.Generator) -> None:
        """Create the sensor (initially released).

        Args:
            config: parameters.
            rng: noise draws.
        """
        self.config = config
        self._rng = rng
        self._attached = False
        self._last_t = -math.inf

    @property
    def rate_hz(self) -> float:
        """Readings per second."""
        return self.config.rate_hz

    def measure(self, t: float, holding: bool, tension: float = 0.0) -> ForceReading:
        """One reading at ``t``.

        Args:
            t: time, s.
            holding: whether the user's hand is on the handle.
            tension: extra pull along the lead when it is stretched, N (≥ 0).

        Raises:
            TimestampError: ``t`` earlier than the previous reading.
            InvalidInputError: ``tension`` negative or not finite.
        """
        t = check_time(t)
        if t < self._last_t:
            raise TimestampError(f"force time went backwards: {t} < {self._last_t}")
        if not (math.isfinite(tension) and tension >= 0):
            raise InvalidInputError(f"tension must be finite and ≥ 0, got {tension}")
        self._last_t = t
        cfg = self.config
        true_force = cfg.grip_preload + tension if holding else 0.0
        force = true_force + cfg.noise_std * float(self._rng.standard_normal())
        if self._attached and force < cfg.release_threshold:
            self._attached = False
        elif not self._attached and force > cfg.attach_threshold:
            self._attached = True
        return ForceReading(t=t, force=force, attached=self._attached)
