"""Geodesy on a reference ellipsoid: LLH ↔ ECEF ↔ NED/ENU, radii of curvature, gravity.

Thesis §3.2. Every conversion takes an :class:`Ellipsoid` value (WGS-84 by
default), as pymap3d does. Angles are radians, lengths metres. Point arrays have the
coordinates on the last axis (``(..., 3)``) and are batched over the leading axes:

- LLH ``[latitude φ, longitude λ, height h]`` (geodetic, rad, rad, m above the ellipsoid),
- ECEF ``[x, y, z]`` (m; x to (0°, 0°), z to the north pole),
- NED ``[north, east, down]`` and ENU ``[east, north, up]`` (m) in the local tangent frame
  of an origin given in LLH.

``ecef_to_llh`` iterates Bowring's formula to convergence (fixed-point error below 1e-15
rad, at most a handful of iterations), so round trips hold to the nanometre near the
ground and to well below a millimetre at GNSS altitude (20,200 km). It is valid outside
the ellipsoid's evolute (more than ~50 km from the Earth's centre).

Normal gravity comes in two models (:class:`GravityModel`):

- ``SOMIGLIANA`` (default): the closed-form Somigliana formula with γ_e, γ_p derived from
  the ellipsoid's defining constants (a, f, GM, ω), plus the WGS-84 free-air series
  ``γ(φ, h) = γ(φ) [1 − (2/a)(1 + f + m − 2f sin²φ) h + (3/a²) h²]`` (NIMA TR8350.2 (4-3)
  with γ(φ) as the factor of both terms), ``m = ω² a² b / GM``.
- ``THESIS_SERIES``: thesis (3.23), the series in sin²φ with the thesis's γ_a = 9.780327
  and its height correction including the h² term that the source lost (docs/errata.md E5); it
  agrees with ``SOMIGLIANA`` to 3.1e-6 m/s² (2.5e-6 on the ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import InvalidInputError

__all__ = [
    "THESIS_EQUATORIAL_GRAVITY",
    "WGS84",
    "Ellipsoid",
    "GravityModel",
    "ecef_to_enu",
    "ecef_to_llh",
    "ecef_to_ned",
    "ecef_to_ned_matrix",
    "enu_to_ecef",
    "enu_to_llh",
    "llh_to_ecef",
    "llh_to_enu",
    "llh_to_ned",
    "meridian_radius",
    "ned_to_ecef",
    "ned_to_llh",
    "normal_gravity",
    "somigliana_gravity",
    "thesis_series_gravity",
    "transverse_radius",
]

FloatArray = NDArray[np.float64]

THESIS_EQUATORIAL_GRAVITY = 9.780327
"""γ_a of thesis (3.23), m/s² (the GRS-80 value rounded to 7 digits)."""

_MAX_ITERATIONS = 10
_MIN_RADIUS = 50e3  # m; ecef_to_llh refuses points closer to the centre (evolute ≈ 43 km)
_LATITUDE_TOLERANCE = 1e-15  # on |Δ cos β| + |Δ sin β|, i.e. ~ |Δβ|


@dataclass(frozen=True, slots=True)
class Ellipsoid:
    """A reference ellipsoid with its gravity field's defining constants.

    Attributes:
        semimajor_axis: a, m.
        flattening: f = (a − b)/a, dimensionless.
        gravitational_constant: GM including the atmosphere, m³/s².
        angular_rate: ω_ie, rad/s, the Earth's rotation rate.
        name: a label.
    """

    semimajor_axis: float = 6378137.0
    flattening: float = 1.0 / 298.257223563
    gravitational_constant: float = 3.986004418e14
    angular_rate: float = 7.292115e-5
    name: str = "WGS-84"

    def __post_init__(self) -> None:
        values = (
            self.semimajor_axis,
            self.flattening,
            self.gravitational_constant,
            self.angular_rate,
        )
        if not all(math.isfinite(v) for v in values):
            raise InvalidInputError(f"ellipsoid constants must be finite: {self}")
        if self.semimajor_axis <= 0 or not 0 <= self.flattening < 1:
            raise InvalidInputError(f"need a > 0 and 0 <= f < 1: {self}")
        if self.gravitational_constant <= 0 or self.angular_rate < 0:
            raise InvalidInputError(f"need GM > 0 and ω >= 0: {self}")

    @property
    def semiminor_axis(self) -> float:
        """b = a (1 − f), m."""
        return self.semimajor_axis * (1.0 - self.flattening)

    @property
    def eccentricity_squared(self) -> float:
        """First eccentricity squared e² = f (2 − f)."""
        return self.flattening * (2.0 - self.flattening)

    @property
    def second_eccentricity_squared(self) -> float:
        """Second eccentricity squared e'² = e² / (1 − e²)."""
        e2 = self.eccentricity_squared
        return e2 / (1.0 - e2)

    @property
    def gravity_ratio(self) -> float:
        """m = ω² a² b / GM (dimensionless)."""
        a = self.semimajor_axis
        return self.angular_rate**2 * a * a * self.semiminor_axis / self.gravitational_constant

    @property
    def equatorial_gravity(self) -> float:
        """γ_e, m/s²: normal gravity on the equator (closed form, Moritz)."""
        a, b = self.semimajor_axis, self.semiminor_axis
        m = self.gravity_ratio
        q = _q_ratio(self.second_eccentricity_squared)
        return self.gravitational_constant / (a * b) * (1.0 - m - m / 6.0 * q)

    @property
    def polar_gravity(self) -> float:
        """γ_p, m/s²: normal gravity at the poles (closed form, Moritz)."""
        a = self.semimajor_axis
        m = self.gravity_ratio
        q = _q_ratio(self.second_eccentricity_squared)
        return self.gravitational_constant / (a * a) * (1.0 + m / 3.0 * q)


@lru_cache(maxsize=16)
def _q_ratio(x2: float) -> float:
    # e' q0'/q0 of Heiskanen & Moritz (2-58), (2-67), (2-73). The closed forms of q0 and
    # q0' cancel catastrophically for small e' (q0 ≈ 2e'³/15), so sum their series:
    # q0 = Σ (−1)^(n+1) 2n x^(2n+1) / ((2n+1)(2n+3)), q0' = Σ (−1)^(n+1) 6 x^(2n) / (...).
    if x2 == 0.0:
        return 3.0  # the sphere's limit of e' q0'/q0
    if x2 < 0.25:
        terms = range(1, 40)
        q0_over_x = math.fsum(
            (-1) ** (n + 1) * 2 * n * x2**n / ((2 * n + 1) * (2 * n + 3)) for n in terms
        )
        q0p = math.fsum((-1) ** (n + 1) * 6 * x2**n / ((2 * n + 1) * (2 * n + 3)) for n in terms)
        return q0p / q0_over_x
    ep = math.sqrt(x2)
    atan = math.atan(ep)
    q0 = 0.5 * ((1.0 + 3.0 / x2) * atan - 3.0 / ep)
    q0p = 3.0 * (1.0 + 1.0 / x2) * (1.0 - atan / ep) - 1.0
    return ep * q0p / q0


WGS84 = Ellipsoid()
"""WGS-84 (NIMA TR8350.2): a = 6378137 m, 1/f = 298.257223563, GM = 3.986004418e14 m³/s²,
ω = 7.292115e-5 rad/s. (The thesis quotes ω_ie = 7.2921151467e-5 rad/s, the IERS value;
the difference is 2e-8 relative and changes gravity by less than 1e-11 m/s².)"""


class GravityModel(Enum):
    """Which normal-gravity formula :func:`normal_gravity` uses."""

    SOMIGLIANA = "somigliana"
    """Closed-form Somigliana plus the WGS-84 free-air series (module docstring)."""
    THESIS_SERIES = "thesis_series"
    """Thesis (3.23): series in sin²φ with γ_a = 9.780327 m/s² and the h² term."""


def _points(name: str, value: ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise InvalidInputError(f"{name} must have shape (..., 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite")
    return arr


def _finite(name: str, value: ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite")
    return arr


def meridian_radius(lat: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """Meridian radius of curvature R_φ (thesis §3.2's R_φ; Groves (2.105)).

    Args:
        lat: geodetic latitude φ, rad (any shape).
        ellipsoid: the reference ellipsoid.

    Returns:
        R_φ = a (1 − e²) / (1 − e² sin²φ)^{3/2}, m, same shape as ``lat``.
    """
    s = np.sin(_finite("lat", lat))
    e2 = ellipsoid.eccentricity_squared
    return np.asarray(
        ellipsoid.semimajor_axis * (1.0 - e2) / (1.0 - e2 * s * s) ** 1.5, dtype=np.float64
    )


def transverse_radius(lat: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """Transverse (prime-vertical) radius of curvature R_λ (thesis §3.2; Groves (2.106)).

    Args:
        lat: geodetic latitude φ, rad (any shape).
        ellipsoid: the reference ellipsoid.

    Returns:
        R_λ = a / √(1 − e² sin²φ), m, same shape as ``lat``.
    """
    s = np.sin(_finite("lat", lat))
    e2 = ellipsoid.eccentricity_squared
    return np.asarray(ellipsoid.semimajor_axis / np.sqrt(1.0 - e2 * s * s), dtype=np.float64)


def llh_to_ecef(llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """Geodetic LLH to ECEF (Groves (2.112)).

    Args:
        llh: ``(..., 3)`` [latitude rad, longitude rad, height m].
        ellipsoid: the reference ellipsoid.

    Returns:
        ``(..., 3)`` ECEF position, m.
    """
    p = _points("llh", llh)
    lat, lon, h = p[..., 0], p[..., 1], p[..., 2]
    n = transverse_radius(lat, ellipsoid)
    cl = np.cos(lat)
    e2 = ellipsoid.eccentricity_squared
    return np.stack(
        [
            (n + h) * cl * np.cos(lon),
            (n + h) * cl * np.sin(lon),
            (n * (1.0 - e2) + h) * np.sin(lat),
        ],
        axis=-1,
    )


def _unit(c: FloatArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    # (c, s) / |(c, s)|, with (1, 0) for the zero vector (the Earth's centre).
    n = np.hypot(c, s)
    ok = n > 0.0
    n = np.where(ok, n, 1.0)
    return np.where(ok, c / n, 1.0), s / n


def ecef_to_llh(ecef: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """ECEF to geodetic LLH by Bowring's formula iterated to convergence.

    Bowring (1976) on the reduced latitude β, repeated until the latitude moves by less
    than 1e-15 rad (two or three iterations on Earth, a few more in deep space); the
    height uses ``h = p cos φ + z sin φ − a √(1 − e² sin²φ)``, which is well conditioned at
    every latitude, poles included. Valid outside the evolute (≳ 50 km from the centre).

    Args:
        ecef: ``(..., 3)`` ECEF position, m.
        ellipsoid: the reference ellipsoid.

    Returns:
        ``(..., 3)`` [latitude rad in [−π/2, π/2], longitude rad in (−π, π], height m].

    Raises:
        InvalidInputError: a point is within 50 km of the centre (inside the evolute, where
            the geodetic latitude is not unique), or is not finite.
    """
    r = _points("ecef", ecef)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    a, b = ellipsoid.semimajor_axis, ellipsoid.semiminor_axis
    if np.any(x * x + y * y + z * z < _MIN_RADIUS**2):
        raise InvalidInputError("ecef_to_llh: a point is within 50 km of the Earth's centre")
    e2, ep2 = ellipsoid.eccentricity_squared, ellipsoid.second_eccentricity_squared
    p = np.hypot(x, y)
    one_minus_f = 1.0 - ellipsoid.flattening
    # Work with (cos β, sin β) so that the loop needs no trigonometry: β0 from
    # tan β0 = a z / (b p); Bowring's φ from (num, den); then tan β = (1 − f) tan φ.
    cb, sb = _unit(b * p, a * z)
    for _ in range(_MAX_ITERATIONS):
        num = z + ep2 * b * sb**3
        den = p - e2 * a * cb**3
        cb_new, sb_new = _unit(den, one_minus_f * num)
        done = bool(np.all(np.abs(sb_new - sb) + np.abs(cb_new - cb) <= _LATITUDE_TOLERANCE))
        cb, sb = cb_new, sb_new
        if done:
            break
    num = z + ep2 * b * sb**3
    den = p - e2 * a * cb**3
    cl, sl = _unit(den, num)
    lat = np.arctan2(num, den)
    h = p * cl + z * sl - a * np.sqrt(1.0 - e2 * sl * sl)
    return np.stack([lat, np.arctan2(y, x), h], axis=-1)


def ecef_to_ned_matrix(lat: ArrayLike, lon: ArrayLike) -> FloatArray:
    """Rotation C_e^n mapping ECEF vectors to NED at (lat, lon) (Groves (2.150)).

    Args:
        lat: geodetic latitude, rad.
        lon: longitude, rad (broadcast with ``lat``).

    Returns:
        ``(..., 3, 3)`` matrix, ``v_ned = C_e^n @ v_ecef``.
    """
    la, lo = np.broadcast_arrays(_finite("lat", lat), _finite("lon", lon))
    sl, cl, so, co = np.sin(la), np.cos(la), np.sin(lo), np.cos(lo)
    zero = np.zeros_like(la)
    rows = [
        np.stack([-sl * co, -sl * so, cl], axis=-1),
        np.stack([-so, co, zero], axis=-1),
        np.stack([-cl * co, -cl * so, -sl], axis=-1),
    ]
    return np.stack(rows, axis=-2)


def _origin(origin_llh: ArrayLike) -> FloatArray:
    o = _points("origin_llh", origin_llh)
    if o.shape != (3,):
        raise InvalidInputError(f"origin_llh must have shape (3,), got {o.shape}")
    return o


def ecef_to_ned(ecef: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """ECEF points to NED coordinates about ``origin_llh``.

    Args:
        ecef: ``(..., 3)`` ECEF position, m.
        origin_llh: ``(3,)`` origin of the tangent frame [lat rad, lon rad, h m].
        ellipsoid: the reference ellipsoid.

    Returns:
        ``(..., 3)`` [north, east, down], m.
    """
    o = _origin(origin_llh)
    d = _points("ecef", ecef) - llh_to_ecef(o, ellipsoid)
    c = ecef_to_ned_matrix(o[0], o[1])
    return np.asarray(d @ c.T, dtype=np.float64)


def ned_to_ecef(ned: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """NED coordinates about ``origin_llh`` to ECEF points (inverse of :func:`ecef_to_ned`).

    Args:
        ned: ``(..., 3)`` [north, east, down], m.
        origin_llh: ``(3,)`` [lat rad, lon rad, h m].
        ellipsoid: the reference ellipsoid.

    Returns:
        ``(..., 3)`` ECEF position, m.
    """
    o = _origin(origin_llh)
    c = ecef_to_ned_matrix(o[0], o[1])
    return np.asarray(_points("ned", ned) @ c + llh_to_ecef(o, ellipsoid), dtype=np.float64)


def _ned_enu(v: FloatArray) -> FloatArray:
    # NED ↔ ENU swap x/y and negate z; the map is its own inverse.
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def ecef_to_enu(ecef: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """ECEF points to ENU [east, north, up] about ``origin_llh`` (m); see :func:`ecef_to_ned`."""
    return _ned_enu(ecef_to_ned(ecef, origin_llh, ellipsoid))


def enu_to_ecef(enu: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """ENU [east, north, up] about ``origin_llh`` (m) to ECEF points; see :func:`ned_to_ecef`."""
    return ned_to_ecef(_ned_enu(_points("enu", enu)), origin_llh, ellipsoid)


def llh_to_ned(llh: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """Geodetic points ``(..., 3)`` to NED about ``origin_llh`` (both LLH in rad, rad, m)."""
    return ecef_to_ned(llh_to_ecef(llh, ellipsoid), origin_llh, ellipsoid)


def ned_to_llh(ned: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """NED about ``origin_llh`` (m) to geodetic points ``(..., 3)`` (rad, rad, m)."""
    return ecef_to_llh(ned_to_ecef(ned, origin_llh, ellipsoid), ellipsoid)


def llh_to_enu(llh: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """Geodetic points ``(..., 3)`` to ENU about ``origin_llh`` (both LLH in rad, rad, m)."""
    return ecef_to_enu(llh_to_ecef(llh, ellipsoid), origin_llh, ellipsoid)


def enu_to_llh(enu: ArrayLike, origin_llh: ArrayLike, ellipsoid: Ellipsoid = WGS84) -> FloatArray:
    """ENU about ``origin_llh`` (m) to geodetic points ``(..., 3)`` (rad, rad, m)."""
    return ecef_to_llh(enu_to_ecef(enu, origin_llh, ellipsoid), ellipsoid)


def somigliana_gravity(
    lat: ArrayLike, height: ArrayLike = 0.0, ellipsoid: Ellipsoid = WGS84
) -> FloatArray:
    """Normal gravity magnitude by the closed-form Somigliana formula and free-air series.

    ``γ(φ) = γ_e (1 + k sin²φ) / √(1 − e² sin²φ)``, ``k = (b γ_p − a γ_e)/(a γ_e)``, then
    ``γ(φ, h) = γ(φ) [1 − (2/a)(1 + f + m − 2f sin²φ) h + (3/a²) h²]`` (NIMA TR8350.2
    (4-1), (4-3); valid for heights up to ~20 km). γ_e, γ_p are computed from the
    ellipsoid's defining constants (for WGS-84: 9.7803253359 and 9.8321849379 m/s²).

    Args:
        lat: geodetic latitude, rad.
        height: height above the ellipsoid, m (broadcast with ``lat``).
        ellipsoid: the reference ellipsoid and its gravity constants.

    Returns:
        γ, m/s² (positive; it points down along the ellipsoid normal).
    """
    s2 = np.sin(_finite("lat", lat)) ** 2
    h = _finite("height", height)
    a, b, f = ellipsoid.semimajor_axis, ellipsoid.semiminor_axis, ellipsoid.flattening
    ge, gp = ellipsoid.equatorial_gravity, ellipsoid.polar_gravity
    k = (b * gp - a * ge) / (a * ge)
    g0 = ge * (1.0 + k * s2) / np.sqrt(1.0 - ellipsoid.eccentricity_squared * s2)
    m = ellipsoid.gravity_ratio
    factor = 1.0 - 2.0 / a * (1.0 + f + m - 2.0 * f * s2) * h + 3.0 / (a * a) * h * h
    return np.asarray(g0 * factor, dtype=np.float64)


def thesis_series_gravity(
    lat: ArrayLike,
    height: ArrayLike = 0.0,
    ellipsoid: Ellipsoid = WGS84,
    equatorial_gravity: float = THESIS_EQUATORIAL_GRAVITY,
) -> FloatArray:
    """Normal gravity by the series of thesis (3.23), with the height terms (docs/errata.md E5).

    ``γ(φ) = γ_a [1 + (f2 + f4) sin²φ − ¼ f4 sin²2φ]`` with
    ``f2 = −f + 5/2 m + ½ f² − 26/7 f m + 15/4 m²``, ``f4 = −½ f² + 5/2 f m`` and m from
    ``ω² a / γ_a = m + 3/2 m²``; then
    ``γ(φ, h) = γ(φ) − (2γ_a/a)[1 + f + m + (−3f + 5/2 m) sin²φ] h + (3γ_a/a²) h²``.

    Args:
        lat: geodetic latitude, rad.
        height: height above the ellipsoid, m (broadcast with ``lat``).
        ellipsoid: supplies a, f and ω.
        equatorial_gravity: γ_a, m/s² (the thesis's 9.780327 by default).

    Returns:
        γ, m/s².
    """
    s2 = np.sin(_finite("lat", lat)) ** 2
    h = _finite("height", height)
    a, f, ga = ellipsoid.semimajor_axis, ellipsoid.flattening, equatorial_gravity
    c = ellipsoid.angular_rate**2 * a / ga
    m = (math.sqrt(1.0 + 6.0 * c) - 1.0) / 3.0  # root of m + 3/2 m² = ω² a / γ_a
    f2 = -f + 2.5 * m + 0.5 * f * f - 26.0 / 7.0 * f * m + 15.0 / 4.0 * m * m
    f4 = -0.5 * f * f + 2.5 * f * m
    sin2_2lat = 4.0 * s2 * (1.0 - s2)
    g0 = ga * (1.0 + (f2 + f4) * s2 - 0.25 * f4 * sin2_2lat)  # (3.23)
    g = g0 - 2.0 * ga / a * (1.0 + f + m + (-3.0 * f + 2.5 * m) * s2) * h  # (3.23)
    return np.asarray(g + 3.0 * ga / (a * a) * h * h, dtype=np.float64)  # (3.23)


def normal_gravity(
    lat: ArrayLike,
    height: ArrayLike = 0.0,
    ellipsoid: Ellipsoid = WGS84,
    model: GravityModel = GravityModel.SOMIGLIANA,
) -> FloatArray:
    """Normal gravity magnitude γ(φ, h), m/s², by the chosen :class:`GravityModel`.

    Args:
        lat: geodetic latitude, rad.
        height: height above the ellipsoid, m.
        ellipsoid: the reference ellipsoid.
        model: ``SOMIGLIANA`` (closed form, default) or ``THESIS_SERIES`` (thesis (3.23)).

    Returns:
        γ, m/s²; in NED the gravity vector is ``[0, 0, γ]``.
    """
    if model is GravityModel.SOMIGLIANA:
        return somigliana_gravity(lat, height, ellipsoid)
    return thesis_series_gravity(lat, height, ellipsoid)
