"""Tests of intelligent_lead.geometry.geodesy against published values and pymap3d.

Sources of the reference values:
- WGS-84 normal gravity: NIMA TR8350.2 (3rd ed., 2000) Table 3.4: γ_e = 9.7803253359,
  γ_p = 9.8321849378 m/s² (published to 10 decimals, so ±5e-11 plus the table's own
  rounding of k; we allow 1e-10). The 50° values 9.810702135603085 (h = 0) and
  9.810393625316983 (h = 100 m) are the closed-form Somigliana with γ_e, γ_p from the
  defining constants and the TR8350.2 (4-3) series with γ(φ) as the common factor, given
  as published with the task.
- Thesis (3.23) series check values from the digest §6: 9.780327, 9.806200, 9.832187.
- ECEF / NED / ENU values: pymap3d 3.2.0 (geodetic2ecef, geodetic2ned, geodetic2enu) at the
  SNU campus (37.4563° N, 126.9520° E, 40 m), printed with repr.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.geometry.geodesy import (
    WGS84,
    Ellipsoid,
    GravityModel,
    ecef_to_enu,
    ecef_to_llh,
    ecef_to_ned,
    ecef_to_ned_matrix,
    enu_to_ecef,
    enu_to_llh,
    llh_to_ecef,
    llh_to_enu,
    llh_to_ned,
    meridian_radius,
    ned_to_ecef,
    ned_to_llh,
    normal_gravity,
    somigliana_gravity,
    thesis_series_gravity,
    transverse_radius,
)
from tests.strategies import geodetic_latitudes, geodetic_longitudes, ground_heights

SNU = np.array([math.radians(37.4563), math.radians(126.9520), 40.0])
NEAR = np.array([math.radians(37.4573), math.radians(126.9535), 55.0])

latitudes = geodetic_latitudes
longitudes = geodetic_longitudes


@pytest.mark.parametrize(
    ("lat_deg", "height", "expected", "tol"),
    [
        (0.0, 0.0, 9.7803253359, 1e-10),
        (90.0, 0.0, 9.8321849378, 1e-10),
        (-90.0, 0.0, 9.8321849378, 1e-10),
        (50.0, 0.0, 9.810702135603085, 1e-12),
        (50.0, 100.0, 9.810393625316983, 1e-12),
    ],
)
def test_somigliana_reference_values(
    lat_deg: float, height: float, expected: float, tol: float
) -> None:
    got = float(somigliana_gravity(math.radians(lat_deg), height))
    assert got == pytest.approx(expected, abs=tol)
    assert float(normal_gravity(math.radians(lat_deg), height)) == got


def test_ellipsoid_gravity_constants() -> None:
    assert WGS84.equatorial_gravity == pytest.approx(9.7803253359, abs=1e-10)
    assert WGS84.polar_gravity == pytest.approx(9.8321849378, abs=1e-10)
    # TR8350.2 Table 3.4: m = 0.00344978650684.
    assert WGS84.gravity_ratio == pytest.approx(0.00344978650684, abs=1e-13)


@pytest.mark.parametrize(
    ("lat_deg", "expected"), [(0.0, 9.780327), (45.0, 9.806200), (90.0, 9.832187)]
)
def test_thesis_series_check_values(lat_deg: float, expected: float) -> None:
    # Digest values are rounded to 6 decimals.
    got = float(normal_gravity(math.radians(lat_deg), 0.0, model=GravityModel.THESIS_SERIES))
    assert got == pytest.approx(expected, abs=6e-7)


@given(lat=latitudes, height=ground_heights)
def test_series_agrees_with_somigliana(lat: float, height: float) -> None:
    # γ_a = 9.780327 vs γ_e = 9.7803253 (1.7e-6), the series' truncation (< 1e-6) and, at
    # 10 km, the height term's γ_a for γ(φ) (< 0.6e-6): 3.06e-6 at most on a dense grid.
    diff = thesis_series_gravity(lat, height) - somigliana_gravity(lat, height)
    assert abs(float(diff)) < 3.5e-6


def test_free_air_gradient_is_about_3_086e_minus_6() -> None:
    # The textbook free-air gradient is 0.3086 mGal/m = 3.086e-6 s⁻².
    lat = math.radians(45.0)
    grad = (somigliana_gravity(lat, 1000.0) - somigliana_gravity(lat, 0.0)) / 1000.0
    assert float(grad) == pytest.approx(-3.086e-6, rel=2e-3)


def test_radii_at_equator_and_pole() -> None:
    a, b, e2 = WGS84.semimajor_axis, WGS84.semiminor_axis, WGS84.eccentricity_squared
    assert float(meridian_radius(0.0)) == pytest.approx(a * (1 - e2), rel=1e-15)
    assert float(transverse_radius(0.0)) == pytest.approx(a, rel=1e-15)
    assert float(meridian_radius(math.pi / 2)) == pytest.approx(a * a / b, rel=1e-14)
    assert float(transverse_radius(math.pi / 2)) == pytest.approx(a * a / b, rel=1e-14)


def test_meridian_radius_is_arc_length_derivative() -> None:
    # R_φ = ds/dφ along the meridian; check with a central difference of ECEF positions.
    lat, d = math.radians(37.0), 1e-6
    p0 = llh_to_ecef([lat - d, 0.0, 0.0])
    p1 = llh_to_ecef([lat + d, 0.0, 0.0])
    assert float(np.linalg.norm(p1 - p0) / (2 * d)) == pytest.approx(
        float(meridian_radius(lat)), rel=1e-8
    )


def test_llh_to_ecef_matches_pymap3d() -> None:
    expected = [-3047440.803929293, 4051147.3903440326, 3857739.444105744]
    np.testing.assert_allclose(llh_to_ecef(SNU), expected, rtol=0, atol=1e-8)


def test_llh_to_ned_and_enu_match_pymap3d() -> None:
    ned = [110.98823966445318, 132.71480161572052, -14.997652409243031]
    enu = [132.71480161572052, 110.98823966445318, 14.997652409243031]
    np.testing.assert_allclose(llh_to_ned(NEAR, SNU), ned, rtol=0, atol=1e-8)
    np.testing.assert_allclose(llh_to_enu(NEAR, SNU), enu, rtol=0, atol=1e-8)


def test_special_points() -> None:
    np.testing.assert_allclose(llh_to_ecef([0.0, 0.0, 0.0]), [WGS84.semimajor_axis, 0, 0])
    np.testing.assert_allclose(
        llh_to_ecef([math.pi / 2, 0.0, 0.0]), [0, 0, WGS84.semiminor_axis], atol=1e-9
    )
    pole = ecef_to_llh([0.0, 0.0, WGS84.semiminor_axis + 100.0])
    assert pole[0] == pytest.approx(math.pi / 2, abs=1e-15)
    assert pole[2] == pytest.approx(100.0, abs=1e-8)
    south = ecef_to_llh([0.0, 0.0, -WGS84.semiminor_axis])
    assert south[0] == pytest.approx(-math.pi / 2, abs=1e-15)
    assert south[2] == pytest.approx(0.0, abs=1e-8)


@settings(max_examples=300)
@given(lat=latitudes, lon=longitudes, height=ground_heights)
def test_round_trip_near_ground(lat: float, lon: float, height: float) -> None:
    # ECEF coordinates near the ground have an ulp of 9.3e-10 m, so a few ulp is the floor.
    llh = np.array([lat, lon, height])
    ecef = llh_to_ecef(llh)
    back = ecef_to_llh(ecef)
    np.testing.assert_allclose(llh_to_ecef(back), ecef, rtol=0, atol=5e-9)
    assert back[0] == pytest.approx(lat, abs=1e-15)
    assert back[2] == pytest.approx(height, abs=5e-9)


@settings(max_examples=200)
@given(lat=latitudes, lon=longitudes, height=st.floats(1.0e6, 3.0e7))
def test_round_trip_at_gnss_altitude(lat: float, lon: float, height: float) -> None:
    # At 20,200 km the ECEF ulp is 3.7e-9 m; a one-shot approximation errs by metres here.
    ecef = llh_to_ecef([lat, lon, height])
    back = ecef_to_llh(ecef)
    np.testing.assert_allclose(llh_to_ecef(back), ecef, rtol=0, atol=5e-8)
    assert back[2] == pytest.approx(height, abs=5e-8)


def test_gnss_altitude_point_exact() -> None:
    # A GPS satellite's orbit: 20,200 km above (10° N, 20° E).
    llh = np.array([math.radians(10.0), math.radians(20.0), 20_200_000.0])
    np.testing.assert_allclose(ecef_to_llh(llh_to_ecef(llh)), llh, rtol=0, atol=1e-8)


def test_batched_shapes() -> None:
    rng = np.random.default_rng(3)
    llh = np.stack(
        [rng.uniform(-1.5, 1.5, (4, 5)), rng.uniform(-3, 3, (4, 5)), rng.uniform(0, 1e3, (4, 5))],
        axis=-1,
    )
    ecef = llh_to_ecef(llh)
    assert ecef.shape == (4, 5, 3)
    np.testing.assert_allclose(ecef_to_llh(ecef), llh, atol=1e-8)
    ned = llh_to_ned(llh, SNU)
    assert ned.shape == (4, 5, 3)
    np.testing.assert_allclose(ned_to_llh(ned, SNU), llh, atol=1e-8)
    np.testing.assert_allclose(enu_to_llh(llh_to_enu(llh, SNU), SNU), llh, atol=1e-8)


@given(n=st.floats(-5e4, 5e4), e=st.floats(-5e4, 5e4), d=st.floats(-5e3, 5e3))
def test_ned_enu_round_trips(n: float, e: float, d: float) -> None:
    ned = np.array([n, e, d])
    ecef = ned_to_ecef(ned, SNU)
    np.testing.assert_allclose(ecef_to_ned(ecef, SNU), ned, rtol=0, atol=1e-8)
    enu = ecef_to_enu(ecef, SNU)
    np.testing.assert_allclose(enu, [e, n, -d], rtol=0, atol=1e-8)
    np.testing.assert_allclose(enu_to_ecef(enu, SNU), ecef, rtol=0, atol=1e-8)


@given(lat=latitudes, lon=longitudes)
def test_ned_matrix_is_a_rotation(lat: float, lon: float) -> None:
    c = ecef_to_ned_matrix(lat, lon)
    np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(c) == pytest.approx(1.0, abs=1e-14)
    # Down is minus the ellipsoid normal [cos φ cos λ, cos φ sin λ, sin φ].
    normal = [math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)]
    np.testing.assert_allclose(c[2], -np.asarray(normal), atol=1e-15)


def test_sphere_ellipsoid() -> None:
    sphere = Ellipsoid(semimajor_axis=6.371e6, flattening=0.0, name="sphere")
    assert float(meridian_radius(0.7, sphere)) == pytest.approx(6.371e6)
    llh = np.array([0.3, -1.2, 500.0])
    np.testing.assert_allclose(ecef_to_llh(llh_to_ecef(llh, sphere), sphere), llh, atol=1e-9)


@pytest.mark.parametrize(
    "bad",
    [
        {"semimajor_axis": -1.0},
        {"flattening": 1.0},
        {"gravitational_constant": 0.0},
        {"angular_rate": math.nan},
    ],
)
def test_bad_ellipsoid(bad: dict[str, float]) -> None:
    with pytest.raises(InvalidInputError):
        Ellipsoid(**bad)  # type: ignore[arg-type]


def test_bad_inputs() -> None:
    with pytest.raises(InvalidInputError, match="shape"):
        llh_to_ecef([1.0, 2.0])
    with pytest.raises(InvalidInputError, match="finite"):
        ecef_to_llh([np.nan, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match="origin_llh"):
        llh_to_ned(SNU, np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match="finite"):
        normal_gravity(np.inf)
    with pytest.raises(InvalidInputError, match="centre"):
        ecef_to_llh([[7e6, 0.0, 0.0], [1.0, 2.0, 3.0]])
