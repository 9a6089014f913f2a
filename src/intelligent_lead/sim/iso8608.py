"""Floor profiles of ISO 8608 road classes and the base shake they give a wheeled robot.

ISO 8608 (1995/2016) classifies a profile by its displacement power spectral density
``G_d(n) = G_d(n₀) (n / n₀)^(−2)`` (waviness 2) with ``n₀ = 0.1`` cycles/m. The class
geometric means of ``G_d(n₀)`` are A 16, B 64, C 256, D 1024, E 4096 (× 10⁻⁶ m³); each
class spans a factor 4 (two classes per factor 16). A profile is a sum of cosines,

    ``z(s) = Σ_k √(2 G_d(n_k) Δn_k) cos(2π n_k s + φ_k)``,

with ``n_k`` log-spaced over the band the wheels follow (default 0.1–3 cycles/m: longer
waves lift the whole robot slowly, shorter ones are bridged by a 13-inch wheel) and
random phases. Its variance is ``G_d(n₀) n₀² (1/n_min − 1/n_max)`` (class C, default
band: 5.0 mm RMS).

A robot with two wheel tracks (``track`` apart) and two contact lines (``wheelbase``
apart) on independent left and right profiles shakes as (``lead_base`` axes: x right,
y forward, z up)

    heave = mean of the four contact heights,
    pitch (about x, nose up +) = (front − rear) / wheelbase,
    roll (about y, right side down +) = (left − right) / track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import ConfigurationError

__all__ = ["BaseShake", "FloorProfile", "RoadClass", "road_class_psd"]

FloatArray = NDArray[np.float64]

REFERENCE_FREQUENCY = 0.1
"""``n₀`` of ISO 8608, cycles/m."""


class RoadClass(StrEnum):
    """ISO 8608 road classes (A smoothest)."""

    A = "A"
    B = "B"
    C = "C"
    D = "D"
    E = "E"


_CLASS_GD0 = {
    RoadClass.A: 16e-6,
    RoadClass.B: 64e-6,
    RoadClass.C: 256e-6,
    RoadClass.D: 1024e-6,
    RoadClass.E: 4096e-6,
}


def road_class_psd(road_class: RoadClass, n: ArrayLike) -> FloatArray:
    """``G_d(n)`` of the class's geometric mean, m³ (n in cycles/m, > 0)."""
    nn = np.asarray(n, dtype=np.float64)
    out: FloatArray = _CLASS_GD0[road_class] * (nn / REFERENCE_FREQUENCY) ** -2.0
    return out


@dataclass(frozen=True, slots=True)
class FloorProfile:
    """One random profile of an ISO 8608 class.

    Attributes:
        road_class: the class.
        n_min: lowest spatial frequency, cycles/m.
        n_max: highest spatial frequency, cycles/m.
        n_components: number of cosines.
    """

    road_class: RoadClass = RoadClass.C
    n_min: float = 0.1
    n_max: float = 3.0
    n_components: int = 64

    def __post_init__(self) -> None:
        if not (0 < self.n_min < self.n_max and math.isfinite(self.n_max)):
            raise ConfigurationError("need 0 < n_min < n_max")
        if self.n_components < 2:
            raise ConfigurationError("n_components must be ≥ 2")

    def variance(self) -> float:
        """Closed-form profile variance over the band, m²."""
        g0 = _CLASS_GD0[self.road_class]
        return g0 * REFERENCE_FREQUENCY**2 * (1.0 / self.n_min - 1.0 / self.n_max)

    def draw(self, rng: np.random.Generator) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Frequencies (cycles/m), amplitudes (m) and phases (rad) of one profile.

        The bin edges are log-spaced; each cosine carries its bin's exact variance, so the
        sum's variance equals :meth:`variance`.
        """
        edges = np.geomspace(self.n_min, self.n_max, self.n_components + 1)
        g0 = _CLASS_GD0[self.road_class] * REFERENCE_FREQUENCY**2
        bin_var = g0 * (1.0 / edges[:-1] - 1.0 / edges[1:])  # ∫ G_d dn over the bin
        n = np.sqrt(edges[:-1] * edges[1:])
        amp = np.sqrt(2.0 * bin_var)
        phase = rng.uniform(0.0, 2.0 * math.pi, n.size)
        return n, amp, phase


class BaseShake:
    """Heave, pitch and roll of a four-contact robot on two independent profiles.

    Args:
        profile: the floor's class and band.
        rng: draws the two profiles (at construction only).
        wheelbase: distance between the rear and front contact lines, m.
        track: distance between the left and right wheel tracks, m.
    """

    def __init__(
        self,
        profile: FloorProfile,
        rng: np.random.Generator,
        wheelbase: float = 0.5,
        track: float = 0.5,
    ) -> None:
        if not (wheelbase > 0 and track > 0):
            raise ConfigurationError("wheelbase and track must be positive")
        self.profile = profile
        self.wheelbase = float(wheelbase)
        self.track = float(track)
        self._left = profile.draw(rng)
        self._right = profile.draw(rng)

    @staticmethod
    def _height(spec: tuple[FloatArray, FloatArray, FloatArray], s: FloatArray) -> FloatArray:
        n, amp, phase = spec
        out: FloatArray = np.sum(amp * np.cos(2.0 * math.pi * n * s[..., None] + phase), axis=-1)
        return out

    def height(self, s: ArrayLike, left: bool = True) -> FloatArray:
        """Profile height of the left (or right) track at path distance ``s``, m."""
        return self._height(self._left if left else self._right, np.asarray(s, dtype=float))

    def sample(self, s: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(heave m, pitch rad, roll rad)`` with the rear contact line at distance ``s``."""
        ss = np.asarray(s, dtype=np.float64)
        lr = self._height(self._left, ss)
        lf = self._height(self._left, ss + self.wheelbase)
        rr = self._height(self._right, ss)
        rf = self._height(self._right, ss + self.wheelbase)
        heave = 0.25 * (lr + lf + rr + rf)
        pitch = 0.5 * ((lf + rf) - (lr + rr)) / self.wheelbase
        roll = 0.5 * ((lr + lf) - (rr + rf)) / self.track
        return heave, pitch, roll
