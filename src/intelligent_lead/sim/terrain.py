"""Ground roughness: roll, pitch and heave of the robot base along its path.

The thesis notes that the ceiling-landmark localiser fails or jumps when the robot tilts
(thesis §4.3, events "E1"/"D1") and that the laser and the lead ride on the same shaking
base. We model the floor as a band-limited random field sampled along the distance
travelled ``s``: each of roll, pitch and heave is a sum of sinusoids

    x(s) = Σ_k a_k sin(2π s / λ_k + φ_k),   a_k ∝ sqrt(S(1/λ_k) Δn),   S(n) ∝ n^(−2)

with wavelengths λ_k log-spaced in [λ_min, λ_max], random phases φ_k from the generator,
and the spectral density S of ISO 8608 road profiles (waviness w = 2). The amplitudes are
scaled so that the RMS of each channel equals its configured value exactly (the RMS of a
sum of sinusoids with distinct wavelengths is sqrt(Σ a_k² / 2)); all three scale linearly
with ``roughness``. A smooth floor (``roughness = 0``) gives identically zero.

A speed-dependent vibration (caster and gear rumble) can be added: a sinusoid in *time*
at ``vibration_hz`` with amplitude ``vibration_per_speed · |v|``.

Sign convention: angles are the README's (φ, θ, ψ) of ``C_n^b = Rx(φ) Ry(θ) Rz(ψ)`` applied
to the z-up ``base_link``; a positive pitch therefore lowers the robot's nose (right-hand
rule about y = left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError

__all__ = ["GroundRoughness", "TerrainConfig"]


@dataclass(frozen=True, slots=True)
class TerrainConfig:
    """Floor roughness.

    Attributes:
        roughness: dimensionless scale; 0 = smooth floor, 1 = the reference values below.
        heave_rms: RMS heave at roughness 1, m (default 3 mm: tiles and thresholds).
        roll_rms: RMS roll at roughness 1, rad (default 0.5°).
        pitch_rms: RMS pitch at roughness 1, rad (default 0.5°).
        wavelength_min: shortest floor wavelength, m.
        wavelength_max: longest floor wavelength, m.
        n_components: number of sinusoids per channel.
        vibration_per_speed: vibration amplitude per m/s of speed, rad/(m/s) on roll and pitch.
        vibration_hz: vibration frequency, Hz.
    """

    roughness: float = 0.0
    heave_rms: float = 0.003
    roll_rms: float = math.radians(0.5)
    pitch_rms: float = math.radians(0.5)
    wavelength_min: float = 0.2
    wavelength_max: float = 5.0
    n_components: int = 24
    vibration_per_speed: float = 0.0
    vibration_hz: float = 8.0

    def __post_init__(self) -> None:
        values = (
            self.roughness,
            self.heave_rms,
            self.roll_rms,
            self.pitch_rms,
            self.vibration_per_speed,
        )
        if not all(math.isfinite(v) and v >= 0 for v in values):
            raise ConfigurationError(f"terrain amplitudes must be finite and ≥ 0: {self}")
        if not (0 < self.wavelength_min <= self.wavelength_max):
            raise ConfigurationError("need 0 < wavelength_min ≤ wavelength_max")
        if self.n_components < 1:
            raise ConfigurationError("n_components must be ≥ 1")
        if not (self.vibration_hz > 0 and math.isfinite(self.vibration_hz)):
            raise ConfigurationError("vibration_hz must be positive")


class GroundRoughness:
    """Deterministic (for a seed) roll/pitch/heave field along the path.

    Args:
        config: the roughness.
        rng: draws the phases (and only at construction).
    """

    def __init__(self, config: TerrainConfig, rng: np.random.Generator) -> None:
        self.config = config
        n = config.n_components
        if n == 1:
            wavelengths = np.array([config.wavelength_min])
        else:
            wavelengths = np.geomspace(config.wavelength_min, config.wavelength_max, n)
        spatial_freq = 1.0 / wavelengths  # cycles/m
        # Δn of each log-spaced bin is ∝ n, so a_k² ∝ S(n)·Δn ∝ n^(−2)·n = 1/n.
        base = np.sqrt(1.0 / spatial_freq)
        base = base / math.sqrt(float(np.sum(base**2)) / 2.0)  # RMS of the unit sum = 1
        self._k = 2.0 * np.pi * spatial_freq  # rad/m
        self._phases = rng.uniform(0.0, 2.0 * np.pi, size=(3, n))
        self._vib_phase = rng.uniform(0.0, 2.0 * np.pi, size=2)
        r = config.roughness
        rms = np.array([config.roll_rms, config.pitch_rms, config.heave_rms]) * r
        self._amp: NDArray[np.float64] = rms[:, None] * base[None, :]

    def sample(
        self, distance: float, t: float = 0.0, speed: float = 0.0
    ) -> tuple[float, float, float]:
        """Base (roll, pitch, heave) in rad, rad, m.

        Args:
            distance: path length travelled, m.
            t: time, s (only for the speed-dependent vibration).
            speed: forward speed, m/s (only for the vibration).
        """
        if self.config.roughness == 0.0 and self.config.vibration_per_speed == 0.0:
            return (0.0, 0.0, 0.0)
        vals = np.sum(self._amp * np.sin(self._k * distance + self._phases), axis=1)
        roll, pitch, heave = float(vals[0]), float(vals[1]), float(vals[2])
        vib = self.config.vibration_per_speed * abs(speed)
        if vib > 0.0:
            w = 2.0 * math.pi * self.config.vibration_hz * t
            roll += vib * math.sin(w + float(self._vib_phase[0]))
            pitch += vib * math.sin(w + float(self._vib_phase[1]))
        return (roll, pitch, heave)
