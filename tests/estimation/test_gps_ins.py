"""Tests of the GPS/INS mechanisation, its error model (3.32) and the error-state EKF.

References: the system matrix is checked against central finite differences of the
nonlinear dynamics (3.21)–(3.28); free-inertial errors against the Schuler-loop closed
forms (Titterton & Weston 2004, §12.3: δr = b/ω_s² (1 − cos ω_s t) for an accelerometer
bias b, δr = R ε (t − sin(ω_s t)/ω_s) for a horizontal gyro drift ε) and the thesis's rule
of thumb (digest §6: 0.1 mg or 0.01 °/h ≈ 0.7 nmi after 1 h).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import InvalidInputError, TimestampError
from intelligent_lead.estimation.consistency import check_consistency, nees
from intelligent_lead.estimation.ekf import UpdateReason
from intelligent_lead.estimation.gps_ins import (
    GpsInsConfig,
    GpsInsFilter,
    ImuNoise,
    InsState,
    align_static,
    earth_rate_ned,
    error_state_matrix,
    llh_rate,
    mechanise,
    position_error_scale,
    transport_rate_ned,
)
from intelligent_lead.geometry.geodesy import (
    WGS84,
    GravityModel,
    meridian_radius,
    normal_gravity,
    transverse_radius,
)
from intelligent_lead.geometry.quaternion import (
    quat_conjugate,
    quat_from_rotation_vector,
    quat_multiply,
    quat_to_rotation_vector,
)
from intelligent_lead.geometry.rotations import euler_to_quat, quat_to_dcm, quat_to_euler
from intelligent_lead.messages import GpsFix
from tests.estimation.ins_sim import GpsErrorModel, VehicleMotion, simulate_ins

LLH0 = np.array([math.radians(37.45), math.radians(126.95), 40.0])


def _inject(est: InsState, dx: np.ndarray) -> InsState:
    q = quat_multiply(quat_from_rotation_vector(dx[6:9]), est.attitude)
    return InsState(
        est.llh + dx[0:3],
        est.velocity + dx[3:6],
        q,
        est.accel_bias + dx[9:12],
        est.gyro_bias + dx[12:15],
    )


def _rates(s: InsState, gyro: np.ndarray, accel: np.ndarray) -> tuple[np.ndarray, ...]:
    """Continuous total-state dynamics written out independently of gps_ins.mechanise."""
    lat, _, h = s.llh
    v = s.velocity
    rn = float(meridian_radius(lat)) + h
    re = float(transverse_radius(lat)) + h
    w = WGS84.angular_rate
    w_ie = np.array([w * math.cos(lat), 0.0, -w * math.sin(lat)])
    w_en = np.array([v[1] / re, -v[0] / rn, -v[1] * math.tan(lat) / re])
    cbn = quat_to_dcm(s.attitude).T
    f_n = cbn @ (accel - s.accel_bias)
    g = np.array([0.0, 0.0, float(normal_gravity(lat, h))])
    v_dot = f_n - np.cross(2 * w_ie + w_en, v) + g
    r_dot = np.array([v[0] / rn, v[1] / (re * math.cos(lat)), -v[2]])
    w_ib = gyro - s.gyro_bias

    def sk(a: np.ndarray) -> np.ndarray:
        return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])

    c_dot = cbn @ sk(w_ib) - sk(w_ie + w_en) @ cbn
    return r_dot, v_dot, cbn, c_dot


def _error_rate(est: InsState, dx: np.ndarray, gyro: np.ndarray, accel: np.ndarray) -> np.ndarray:
    tru = _inject(est, dx)
    r_t, v_t, c_t, cd_t = _rates(tru, gyro, accel)
    r_e, v_e, c_e, cd_e = _rates(est, gyro, accel)
    E = c_t @ c_e.T
    E_dot = (cd_t - E @ cd_e) @ c_e.T
    psi_dot = 0.5 * np.array(
        [E_dot[2, 1] - E_dot[1, 2], E_dot[0, 2] - E_dot[2, 0], E_dot[1, 0] - E_dot[0, 1]]
    )
    return np.concatenate([r_t - r_e, v_t - v_e, psi_dot, np.zeros(6)])


@pytest.mark.parametrize("lat_deg", [0.0, 37.45, -62.0])
def test_system_matrix_matches_finite_differences(lat_deg: float) -> None:
    est = InsState(
        np.array([math.radians(lat_deg), 0.4, 350.0]),
        np.array([12.0, -7.0, 0.8]),
        euler_to_quat(0.1, -0.05, 2.0),
        np.array([0.02, -0.01, 0.03]),
        np.array([1e-4, -2e-4, 5e-5]),
    )
    gyro = np.array([0.02, -0.03, 0.2])
    accel = np.array([1.5, 0.7, -9.6])
    F = error_state_matrix(est, gyro, accel)
    # Steps: 1e-7 rad (≈ 0.6 m) in lat/lon, 1e-2 m, 1e-3 m/s, 1e-6 rad, 1e-4, 1e-7.
    steps = [1e-7, 1e-7, 1e-2, 1e-3, 1e-3, 1e-3, 1e-6, 1e-6, 1e-6] + [1e-4] * 3 + [1e-7] * 3
    fd = np.zeros((15, 15))
    for j, eps in enumerate(steps):
        d = np.zeros(15)
        d[j] = eps
        fd[:, j] = (_error_rate(est, d, gyro, accel) - _error_rate(est, -d, gyro, accel)) / (
            2 * eps
        )
    # Central differences are exact to O(eps²); the tolerance allows rounding of rates.
    scale = np.maximum(np.abs(fd), np.abs(F)).max(axis=0) + 1e-30
    np.testing.assert_allclose(F / scale, fd / scale, atol=1e-5)
    # and F has the thesis's −S(f^n) block
    f_n = quat_to_dcm(est.attitude).T @ (accel - est.accel_bias)
    assert F[3, 7] == pytest.approx(f_n[2])
    assert F[4, 6] == pytest.approx(-f_n[2])


def test_rates_match_closed_forms() -> None:
    w = earth_rate_ned(math.radians(90.0))
    np.testing.assert_allclose(w, [0.0, 0.0, -WGS84.angular_rate], atol=1e-20)
    # Going east along the equator at v: the frame turns about north at v/(a + h).
    llh = np.array([0.0, 0.0, 100.0])
    np.testing.assert_allclose(
        transport_rate_ned(llh, [0.0, 10.0, 0.0]), [10.0 / (WGS84.semimajor_axis + 100.0), 0, 0]
    )
    np.testing.assert_allclose(
        llh_rate(llh, [0.0, 10.0, -2.0]), [0.0, 10.0 / (WGS84.semimajor_axis + 100.0), 2.0]
    )


def _static_imu(
    state: InsState, model: GravityModel = GravityModel.SOMIGLIANA
) -> tuple[np.ndarray, np.ndarray]:
    cnb = quat_to_dcm(state.attitude)
    g = float(normal_gravity(state.llh[0], state.llh[2], model=model))
    return cnb @ earth_rate_ned(state.llh[0]), cnb @ np.array([0.0, 0.0, -g])


@pytest.mark.parametrize("model", list(GravityModel))
def test_ideal_static_imu_stays_put(model: GravityModel) -> None:
    s0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.02, -0.01, 1.0))
    gyro, accel = _static_imu(s0, model)
    s = s0
    for _ in range(600):
        s = mechanise(s, gyro, accel, 0.1, gravity_model=model)
    err = (s.llh - LLH0) @ position_error_scale(LLH0)
    assert np.max(np.abs(err)) < 1e-6
    np.testing.assert_allclose(quat_to_euler(s.attitude), [0.02, -0.01, 1.0], atol=1e-9)


def _free_inertial_horizontal_error(
    accel_bias: np.ndarray, gyro_bias: np.ndarray, hours: float = 1.0, rate_hz: float = 1.0
) -> float:
    # 1 Hz resolves the 84-min Schuler loop: 1 Hz and 2 Hz differ by < 0.03 % here.
    s0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    gyro, accel = _static_imu(s0)
    s = s0
    for _ in range(int(hours * 3600 * rate_hz)):
        s = mechanise(s, gyro + gyro_bias, accel + accel_bias, 1.0 / rate_hz)
    err = (s.llh - LLH0) @ position_error_scale(LLH0)
    return float(np.hypot(err[0], err[1]))


def _schuler() -> tuple[float, float]:
    lat, h = LLH0[0], LLH0[2]
    r = math.sqrt(float(meridian_radius(lat)) * float(transverse_radius(lat))) + h
    return math.sqrt(float(normal_gravity(lat, h)) / r), r


def test_free_inertial_accelerometer_bias_one_hour() -> None:
    b = 0.1e-3 * 9.80665  # 0.1 mg on the north accelerometer
    got = _free_inertial_horizontal_error(np.array([b, 0.0, 0.0]), np.zeros(3))
    ws, _ = _schuler()
    t = 3600.0
    expected = b / ws**2 * (1 - math.cos(ws * t))  # ≈ 790 m
    # Earth-rate (Foucault) coupling and the vertical channel change it by a few per cent.
    assert got == pytest.approx(expected, rel=0.15)
    nmi = 1852.0
    assert 0.7 * nmi / 3 < got < 0.7 * nmi * 3


def test_free_inertial_gyro_drift_one_hour() -> None:
    eps = math.radians(0.01) / 3600.0  # 0.01 °/h on the x (north) gyro
    got = _free_inertial_horizontal_error(np.zeros(3), np.array([eps, 0.0, 0.0]))
    ws, r = _schuler()
    t = 3600.0
    expected = r * eps * (t - math.sin(ws * t) / ws)  # ≈ 1.35 km
    assert got == pytest.approx(expected, rel=0.15)
    assert 0.7 * 1852.0 / 3 < got < 0.7 * 1852.0 * 3


def _config() -> GpsInsConfig:
    return GpsInsConfig(imu=ImuNoise())


def test_dop_gating_skips_and_counts() -> None:
    s0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    f = GpsInsFilter(GpsInsConfig(max_dop=4.0), s0, 0.0)
    gyro, accel = _static_imu(s0)
    f.predict_imu(0.1, gyro, accel)
    before = f.state.llh.copy()
    fix = GpsFix(0.1, LLH0[0] + 1e-6, LLH0[1], LLH0[2], dop=8.0)
    report = f.update_gps(fix)
    assert not report.accepted
    assert report.reason is UpdateReason.QUALITY
    np.testing.assert_array_equal(f.state.llh, before)
    ok = f.update_gps(GpsFix(0.1, LLH0[0] + 1e-6, LLH0[1], LLH0[2], dop=2.0))
    assert ok.accepted
    assert f.stats.accepted == {"gps": 1}
    assert f.stats.rejected == {("gps", UpdateReason.QUALITY): 1}
    # the accepted fix moved the estimate north
    assert f.state.llh[0] > before[0]


def test_dop_weights_the_fix_between_full_trust_and_the_extreme() -> None:
    """Same fix, DOP 2 vs 8: both accepted; the DOP-8 fix pulls the state less, by the
    scalar Kalman gain ratio of R × (8/2)² (closed form for the north position)."""
    s0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    moves = {}
    for dop in (2.0, 8.0):
        f = GpsInsFilter(_config(), s0, 0.0)
        gyro, accel = _static_imu(s0)
        f.predict_imu(0.1, gyro, accel)
        before = f.state.llh[0]
        report = f.update_gps(GpsFix(0.1, LLH0[0] + 1e-6, LLH0[1], LLH0[2], dop=dop))
        assert report.accepted
        moves[dop] = f.state.llh[0] - before
    cfg = _config()
    p_n = cfg.initial_position_std[0] ** 2  # north variance (0.1 s of prediction adds ≪ 1 %)
    r_n = cfg.position_std[0] ** 2
    gain = {d: p_n / (p_n + r_n * max(1.0, (d / cfg.dop_full_trust) ** 2)) for d in (2.0, 8.0)}
    assert moves[8.0] / moves[2.0] == pytest.approx(gain[8.0] / gain[2.0], rel=0.02)
    dropped = GpsInsFilter(cfg, s0, 0.0).update_gps(
        GpsFix(0.0, LLH0[0] + 1e-6, LLH0[1], LLH0[2], dop=cfg.max_dop + 1.0)
    )
    assert dropped.reason is UpdateReason.QUALITY


def test_time_errors() -> None:
    s0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    f = GpsInsFilter(_config(), s0, 1.0)
    gyro, accel = _static_imu(s0)
    with pytest.raises(TimestampError):
        f.predict_imu(0.5, gyro, accel)
    f.predict_imu(1.1, gyro, accel)
    report = f.update_gps(GpsFix(0.5, LLH0[0], LLH0[1], LLH0[2]))
    assert report.reason is UpdateReason.OUT_OF_ORDER
    with pytest.raises(InvalidInputError):
        f.predict_imu(1.2, [np.nan, 0, 0], accel)


def test_align_static_levels() -> None:
    true = euler_to_quat(0.05, -0.03, 0.0)
    s = InsState(LLH0, np.zeros(3), true)
    gyro, accel = _static_imu(s)
    rng = np.random.default_rng(0)
    acc = accel + rng.normal(0, 0.01, (200, 3))
    gyr = gyro + rng.normal(0, 1e-4, (200, 3))
    fix = GpsFix(0.0, LLH0[0], LLH0[1], LLH0[2])
    aligned = align_static(gyr, acc, fix, yaw=0.7)
    rpy = quat_to_euler(aligned.attitude)
    # σ of the mean: 0.01/√200 / g ≈ 7e-5 rad
    np.testing.assert_allclose(rpy, [0.05, -0.03, 0.7], atol=5e-4)
    np.testing.assert_array_equal(aligned.llh, LLH0)
    with pytest.raises(InvalidInputError, match="gravity"):
        align_static(gyr, np.zeros((200, 3)), fix)


def _run_filter(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One outage-and-recovery run: times, NEES (position, velocity, attitude) and errors."""
    rng = np.random.default_rng(seed)
    noise = ImuNoise()
    truth0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.4))
    gps = GpsErrorModel(outages=((100.0, 150.0),))
    run = simulate_ins(truth0, VehicleMotion(), 200.0, 5.0, noise, gps, rng)
    cfg = GpsInsConfig(imu=noise)
    P0 = cfg.initial_covariance(LLH0)
    dx0 = rng.multivariate_normal(np.zeros(15), P0)
    # The estimate starts at truth − dx0 with the drawn biases' estimate at zero.
    dx0[9:12] = run.accel_bias[0]
    dx0[12:15] = run.gyro_bias[0]
    est0 = _inject(InsState(truth0.llh, truth0.velocity, truth0.attitude), -dx0)
    est0 = InsState(est0.llh, est0.velocity, est0.attitude)
    f = GpsInsFilter(cfg, est0, 0.0)
    fixes = {fx.t: fx for fx in run.fixes}
    times, values, horiz = [], [], []
    for k in range(1, run.t.size):
        f.predict_imu(float(run.t[k]), run.gyro[k], run.accel[k])
        fix = fixes.get(float(run.t[k]))
        if fix is not None:
            f.update_gps(fix)
        if k % 5 == 0:
            tr = run.truth[k]
            st = f.state
            # ψ of C_true = (I + [ψ×]) C_est: rotation vector of q_true ⊗ q_est*.
            psi = quat_to_rotation_vector(quat_multiply(tr.attitude, quat_conjugate(st.attitude)))
            err = np.concatenate([tr.llh - st.llh, tr.velocity - st.velocity, psi])
            times.append(run.t[k])
            values.append(float(nees(err, np.zeros(9), f.covariance[:9, :9])))
            horiz_m = position_error_scale(st.llh) @ (tr.llh - st.llh)
            horiz.append(float(np.hypot(horiz_m[0], horiz_m[1])))
    return np.array(times), np.array(values), np.array(horiz)


@pytest.mark.slow
def test_outage_and_recovery_is_consistent() -> None:
    runs = [_run_filter(seed) for seed in range(4)]
    t = runs[0][0]
    values = np.stack([r[1] for r in runs])
    horiz = np.stack([r[2] for r in runs]).mean(axis=0)
    check = check_consistency(values, dof=9, probability=0.95)
    # A consistent filter keeps the run-averaged NEES inside its 95 % bounds most of the
    # time (95 % expected; correlated samples widen the spread).
    assert check.fraction_inside > 0.8
    assert 9 * 0.6 < check.mean < 9 * 1.4
    before = horiz[(t > 80) & (t < 100)].mean()
    during = horiz[(t > 140) & (t < 150)].mean()
    after = horiz[(t > 180)].mean()
    assert during > 3 * before  # the error grows in the outage
    assert after < 1.5 * before + 0.5  # and the filter reconverges after it


def test_filter_update_equals_pure_ekf_update() -> None:
    from intelligent_lead.estimation.ekf import GaussianState, update

    s0 = InsState(LLH0, np.array([1.0, 2.0, 0.0]), euler_to_quat(0.0, 0.0, 0.3))
    cfg = GpsInsConfig()
    f = GpsInsFilter(cfg, s0, 0.0)
    P_prior = f.covariance.copy()
    fix = GpsFix(0.0, LLH0[0] + 2e-7, LLH0[1] - 1e-7, LLH0[2] + 1.0, velocity_ned=[1.1, 2.0, 0.1])
    f.update_gps(fix)
    rn = float(meridian_radius(LLH0[0])) + LLH0[2]
    re = (float(transverse_radius(LLH0[0])) + LLH0[2]) * math.cos(LLH0[0])
    H = np.zeros((6, 15))
    H[0:3, 0:3] = -np.diag([rn, re, 1.0])
    H[3:6, 3:6] = -np.eye(3)
    z = np.array([-2e-7 * rn, 1e-7 * re, -1.0, -0.1, 0.0, -0.1])
    R = np.diag([1.5**2, 1.5**2, 3.0**2, 0.01, 0.01, 0.01])
    post, _ = update(GaussianState(np.zeros(15), P_prior), z, np.zeros(6), H, R)
    np.testing.assert_allclose(f.covariance, post.P, rtol=1e-10, atol=1e-30)
    np.testing.assert_allclose(f.state.velocity, s0.velocity + post.x[3:6], atol=1e-12)
    assert f.state.llh[0] == pytest.approx(LLH0[0] + post.x[0], abs=1e-15)


def test_position_only_fix_and_gate() -> None:
    from intelligent_lead.estimation.ekf import Gate

    s0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.0, 0.0, 0.0))
    f = GpsInsFilter(GpsInsConfig(gate=Gate(probability=0.999)), s0, 0.0)
    ok = f.update_gps(GpsFix(0.0, LLH0[0], LLH0[1], LLH0[2] + 1.0))
    assert ok.accepted
    assert ok.innovation.shape == (3,)
    far = f.update_gps(GpsFix(0.0, LLH0[0] + 1e-4, LLH0[1], LLH0[2]))  # 640 m off
    assert not far.accepted
    assert far.reason is UpdateReason.GATED
    assert f.stats.rejected == {("gps", UpdateReason.GATED): 1}


def test_invalid_state_and_config() -> None:
    with pytest.raises(InvalidInputError, match="latitude"):
        InsState(np.array([math.pi / 2, 0.0, 0.0]), np.zeros(3), [1.0, 0, 0, 0])
    with pytest.raises(InvalidInputError, match="quaternion"):
        InsState(LLH0, np.zeros(3), [0.0, 0, 0, 0])
    with pytest.raises(InvalidInputError):
        GpsInsConfig(max_dop=0.0)
    with pytest.raises(InvalidInputError):
        ImuNoise(gyro_noise_density=-1.0)
    with pytest.raises(InvalidInputError, match="dt"):
        mechanise(InsState(LLH0, np.zeros(3), [1.0, 0, 0, 0]), np.zeros(3), np.zeros(3), 0.0)
