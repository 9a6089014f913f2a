"""Robust AHRS for real MEMS IMUs: the default attitude filter of the project.

The thesis's quaternion EKF (:mod:`.ahrs`, (2.10)–(2.15)) takes every accelerometer
sample as a measurement of gravity and every magnetometer sample as north. On real
recordings both are wrong for long stretches: a moving handle accelerates, and the field
near motors and steel is bent. This filter keeps three estimates apart, in the manner of
Laidig & Seel, "VQF: Highly accurate IMU orientation estimation with bias estimation and
magnetic disturbance rejection", *Information Fusion* 91, 2023 (the design and its
published default parameters; the code here is our own):

1. **Strapdown integration** of the bias-corrected gyro into an almost-inertial frame I
   (exact rotation over each step).
2. **Inclination** from the specific force rotated into I and low-passed there
   (2nd-order Butterworth, time constant ``tau_acc``). A handle's velocity stays bounded,
   so its acceleration averages out in I over a few seconds while gravity does not; the
   correction then levels the filtered vector fully each sample. No accelerometer
   threshold is needed for "dynamic" phases: they are filtered, not gated. The time
   constant shortens in fast rotation without acceleration (the gyro's scale-factor and
   misalignment errors grow with the rate) and stays long while the sensor accelerates.
3. **Heading** as a one-dimensional offset about the vertical, corrected by the
   magnetometer with a first-order gain (time constant ``tau_mag``), so a disturbed field
   can only ever move the heading, never the inclination.
4. **Gyro bias** in a 3-state Kalman filter: at rest (detected from the low-passed gyro
   and accelerometer) the gyro itself measures it; in motion the inclination correction
   does (the correction the accelerometer keeps applying is the drift the bias error
   causes, horizontal components).
5. **Magnetometer latency**: the field sample is carried forward over the magnetometer's
   delay behind the gyro (``mag_latency``) with the measured rate, so fast rotations do
   not turn into heading noise and false disturbance alarms.
6. **Magnetic disturbance rejection**: the field's norm and dip angle are compared with a
   reference learned while undisturbed; a disturbed field is ignored (heading from the
   gyro) for up to ``mag_max_rejection_time``, then followed slowly; a new reference is
   accepted when a steady field is seen while the sensor moves (``mag_new_time``);
   after a disturbance the heading correction is faster for a while (recovery).

The sampling interval comes from the timestamps (median step for the filters'
coefficients, the actual step for integration). The magnetometer is used for its
direction and relative norm only, so any unit works. Without a magnetometer the filter
runs in 6-D mode: heading is relative to the initial one and drifts with the residual
vertical gyro bias (bias estimation at rest bounds it; see ``docs/ahrs.md``).

:attr:`AttitudeTrack.attitude_variance` reports the attitude error variances (tilt about
the navigation x and y axes, heading about z), propagated with the gyro noise and the
bias uncertainty and relaxed by each correction to a stated floor; over a gyro-only
stretch the heading variance grows with the bias uncertainty (quadratically in time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import Frame

__all__ = [
    "AttitudeTrack",
    "RobustAHRS",
    "RobustAHRSConfig",
    "estimate_attitude",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

FLAG_REST = 1
FLAG_MAG_USED = 2
FLAG_MAG_DISTURBED = 4
FLAG_ACC_USED = 8


@dataclass(frozen=True, slots=True)
class RobustAHRSConfig:
    """Parameters of :class:`RobustAHRS` (defaults: the published VQF values, MEMS IMUs).

    Attributes:
        frame: navigation frame of the output, ``Frame.NED`` or ``Frame.ENU``.
        tau_acc: time constant of the inclination correction without rotation, s (3 s,
            VQF's value: long enough to average a person's or a handle's accelerations
            out, short enough to follow the bias drift of a MEMS gyro).
        tau_acc_rate_ref: rotation rate that halves ``tau_acc`` when the sensor does not
            accelerate, rad/s (100 °/s): ``τ = tau_acc / (1 + (ω / ω_ref) / (1 + a /
            a_ref))``. A MEMS gyro's scale-factor and axis-misalignment errors (0.2–0.5 %,
            measured on BROAD's IMU against its optical truth) drift the tilt by 1–2 °/s
            at 400 °/s, a hundred times its bias, so fast rotation needs a faster
            correction. 0 keeps ``tau_acc`` fixed.
        tau_acc_accel_ref: non-gravitational acceleration that halves the rate's effect,
            m/s² (1 m/s²): when the sensor shakes or translates while it turns, the
            accelerations the low-pass must average out keep the time constant long.
            ``a`` is what the low-pass removes from the specific force in I (smoothed).
        tau_acc_adapt_time: smoothing time of ``ω`` and ``a`` above, s.
        tau_mag: time constant of the heading correction, s.
        estimate_bias: estimate the gyro bias (in motion and at rest).
        rest_bias: use rest phases for the bias (only with ``estimate_bias``).
        bias_sigma_init: 1-σ of the initial gyro bias, rad/s (0.5 °/s, a MEMS turn-on bias).
        bias_forgetting_time: time over which the bias uncertainty regrows by a tenth of
            ``bias_sigma_init``, s (a bias random walk of 0.005 °/s/√s at 100 s).
        bias_clip: limit of the bias estimate, rad/s (2 °/s).
        bias_sigma_motion: 1-σ of one independent bias measurement in motion, rad/s.
        bias_vertical_factor: the vertical (unobservable) component's measurement is this
            much weaker (its variance divided by it).
        bias_sigma_rest: 1-σ of one independent bias measurement at rest, rad/s.
        rest_min_time: the rest conditions must hold this long, s.
        rest_filter_tau: time constant of the rest detector's low-pass filters, s.
        rest_threshold_gyro: rest: gyro deviation and rate below this, rad/s (2 °/s).
        rest_threshold_acc: rest: accelerometer deviation below this, m/s².
        mag_rejection: reject disturbed magnetometer samples.
        mag_current_tau: smoothing of the field norm and dip before the checks, s.
        mag_ref_tau: time constant with which the reference norm and dip are learned, s.
        mag_norm_threshold: disturbed when the norm differs by more than this fraction.
        mag_dip_threshold: disturbed when the dip differs by more than this, rad (10°).
        mag_new_time: a steady new field, seen while moving, becomes the reference after, s.
        mag_new_first_time: the same for the first reference, s.
        mag_new_min_gyro: "moving" for the above: rate at least this, rad/s (20 °/s).
        mag_min_undisturbed_time: undisturbed only after this long within the thresholds, s.
        mag_max_rejection_time: longest time a disturbed field is ignored, s.
        mag_rejection_factor: slow-down of the heading gain during a lasting disturbance
            and speed-up during the recovery after it.
        declination: magnetic declination, rad, east of true north positive.
        mag_latency: delay of the magnetometer behind the gyro, s; the field is carried
            forward by the gyro over it. 10 ms: a MEMS magnetometer at ~100 Hz output rate
            with its internal filter (BROAD's IMU, measured against its gyro and the optical
            truth at > 200 °/s: 9–10 ms). 0 turns the compensation off.
        gyro_noise: gyro white noise, 1-σ per sample, rad/s (for the reported variance).
        tilt_floor: tilt error 1-σ the accelerometer correction holds, rad (reported).
        heading_floor: heading error 1-σ the magnetometer correction holds, rad (reported).
        sample_rate: Hz; None: from the timestamps (batch: median step; streaming: the
            first step).
    """

    frame: Frame = Frame.NED
    tau_acc: float = 3.0
    tau_acc_rate_ref: float = math.radians(100.0)
    tau_acc_accel_ref: float = 1.0
    tau_acc_adapt_time: float = 3.0
    tau_mag: float = 9.0
    estimate_bias: bool = True
    rest_bias: bool = True
    bias_sigma_init: float = math.radians(0.5)
    bias_forgetting_time: float = 100.0
    bias_clip: float = math.radians(2.0)
    bias_sigma_motion: float = math.radians(0.1)
    bias_vertical_factor: float = 1e-4
    bias_sigma_rest: float = math.radians(0.03)
    rest_min_time: float = 1.5
    rest_filter_tau: float = 0.5
    rest_threshold_gyro: float = math.radians(2.0)
    rest_threshold_acc: float = 0.5
    mag_rejection: bool = True
    mag_current_tau: float = 0.05
    mag_ref_tau: float = 20.0
    mag_norm_threshold: float = 0.1
    mag_dip_threshold: float = math.radians(10.0)
    mag_new_time: float = 20.0
    mag_new_first_time: float = 5.0
    mag_new_min_gyro: float = math.radians(20.0)
    mag_min_undisturbed_time: float = 0.5
    mag_max_rejection_time: float = 60.0
    mag_rejection_factor: float = 2.0
    declination: float = 0.0
    mag_latency: float = 0.01
    gyro_noise: float = 0.005
    tilt_floor: float = math.radians(1.0)
    heading_floor: float = math.radians(3.0)
    sample_rate: float | None = None

    def __post_init__(self) -> None:
        if self.frame not in (Frame.NED, Frame.ENU):
            raise ConfigurationError(f"AHRS frame must be ned or enu, got {self.frame}")
        for name in (
            "tau_acc",
            "tau_acc_accel_ref",
            "tau_acc_adapt_time",
            "tau_mag",
            "bias_sigma_init",
            "bias_forgetting_time",
            "bias_clip",
            "bias_sigma_motion",
            "bias_vertical_factor",
            "bias_sigma_rest",
            "rest_min_time",
            "rest_filter_tau",
            "rest_threshold_gyro",
            "rest_threshold_acc",
            "mag_current_tau",
            "mag_ref_tau",
            "mag_norm_threshold",
            "mag_dip_threshold",
            "mag_new_time",
            "mag_new_first_time",
            "mag_new_min_gyro",
            "mag_min_undisturbed_time",
            "mag_max_rejection_time",
            "mag_rejection_factor",
            "gyro_noise",
            "tilt_floor",
            "heading_floor",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be positive and finite, got {value}")
        if not (math.isfinite(self.tau_acc_rate_ref) and self.tau_acc_rate_ref >= 0):
            raise ConfigurationError(
                f"tau_acc_rate_ref must be ≥ 0 (0: fixed), got {self.tau_acc_rate_ref}"
            )
        if not math.isfinite(self.declination):
            raise ConfigurationError("declination must be finite")
        if not (math.isfinite(self.mag_latency) and self.mag_latency >= 0):
            raise ConfigurationError(f"mag_latency must be ≥ 0, got {self.mag_latency}")
        if self.sample_rate is not None and not (
            math.isfinite(self.sample_rate) and self.sample_rate > 0
        ):
            raise ConfigurationError(f"sample_rate must be positive, got {self.sample_rate}")


@dataclass(frozen=True, slots=True, eq=False)
class AttitudeTrack:
    """The filter's output for every sample.

    Attributes:
        t: time (N,), s.
        q: quaternions (N, 4), scalar first, body → navigation frame (``C_n^b`` of thesis
            (2.17) is the transpose of its rotation matrix).
        gyro_bias: bias estimate (N, 3), rad/s, body.
        attitude_variance: error variances (N, 3), rad²: tilt about the navigation x and
            y axes, heading about z.
        rest: (N,) bool, rest detected.
        mag_used: (N,) bool, the magnetometer corrected the heading.
        mag_disturbed: (N,) bool, the field failed the norm/dip checks.
        frame: the navigation frame.
    """

    t: FloatArray
    q: FloatArray
    gyro_bias: FloatArray
    attitude_variance: FloatArray
    rest: NDArray[np.bool_]
    mag_used: NDArray[np.bool_]
    mag_disturbed: NDArray[np.bool_]
    frame: Frame


def _butterworth(tau: float, ts: float) -> tuple[float, float, float]:
    """Coefficients ``(b0, a1, a2)`` of a 2nd-order Butterworth low-pass (bilinear).

    Cut-off ``f_c = √2 / (2π τ)``: the filter's step response settles like a first-order
    lag of time constant ``τ``. ``b1 = 2 b0``, ``b2 = b0``.
    """
    fc = math.sqrt(2.0) / (2.0 * math.pi * tau)
    k = math.tan(math.pi * min(fc * ts, 0.49))
    norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
    return k * k * norm, 2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm


def _gain(tau: float, ts: float) -> float:
    """Per-sample gain of a first-order filter with time constant ``tau``."""
    return 1.0 - math.exp(-ts / tau)


def _params(cfg: RobustAHRSConfig, ts: float) -> FloatArray:
    from intelligent_lead.estimation import _ahrs_kernel as k

    p = np.zeros(k.N_PARAMS)
    p[k.P_TS] = ts
    p[k.P_ACC_B0], p[k.P_ACC_A1], p[k.P_ACC_A2] = _butterworth(cfg.tau_acc, ts)
    p[k.P_ACC_NINIT] = max(1.0, math.ceil(cfg.tau_acc / ts))
    p[k.P_REST_B0], p[k.P_REST_A1], p[k.P_REST_A2] = _butterworth(cfg.rest_filter_tau, ts)
    p[k.P_REST_NINIT] = max(1.0, math.ceil(cfg.rest_filter_tau / ts))
    p[k.P_REST_TH_GYR] = cfg.rest_threshold_gyro
    p[k.P_REST_TH_ACC] = cfg.rest_threshold_acc
    p[k.P_REST_MIN_T] = cfg.rest_min_time
    p[k.P_BIAS_P0] = cfg.bias_sigma_init**2
    # regrow by (σ_init / 10)² over the forgetting time
    p[k.P_BIAS_V] = (0.1 * cfg.bias_sigma_init) ** 2 * ts / cfg.bias_forgetting_time
    # the low-passed signals are correlated over τ: one sample holds Ts/τ of one
    # independent measurement's information
    p[k.P_BIAS_W_MOTION] = cfg.bias_sigma_motion**2 * cfg.tau_acc / ts
    p[k.P_BIAS_W_VERTICAL] = p[k.P_BIAS_W_MOTION] / cfg.bias_vertical_factor
    p[k.P_BIAS_W_REST] = cfg.bias_sigma_rest**2 * cfg.rest_filter_tau / ts
    p[k.P_BIAS_CLIP] = cfg.bias_clip
    p[k.P_MOTION_BIAS] = 1.0 if cfg.estimate_bias else 0.0
    p[k.P_REST_BIAS] = 1.0 if (cfg.estimate_bias and cfg.rest_bias) else 0.0
    p[k.P_K_MAG] = _gain(cfg.tau_mag, ts)
    p[k.P_K_MAG_CURRENT] = _gain(cfg.mag_current_tau, ts)
    p[k.P_K_MAG_REF] = _gain(cfg.mag_ref_tau, ts)
    p[k.P_MAG_NORM_TH] = cfg.mag_norm_threshold
    p[k.P_MAG_DIP_TH] = cfg.mag_dip_threshold
    p[k.P_MAG_NEW_T] = cfg.mag_new_time
    p[k.P_MAG_NEW_FIRST_T] = cfg.mag_new_first_time
    p[k.P_MAG_NEW_MIN_GYR] = cfg.mag_new_min_gyro
    p[k.P_MAG_MIN_UNDIST_T] = cfg.mag_min_undisturbed_time
    p[k.P_MAG_MAX_REJECT_T] = cfg.mag_max_rejection_time
    p[k.P_MAG_REJECT_FACTOR] = cfg.mag_rejection_factor
    p[k.P_MAG_REJECTION] = 1.0 if cfg.mag_rejection else 0.0
    p[k.P_DECLINATION] = cfg.declination
    p[k.P_NED] = 1.0 if cfg.frame is Frame.NED else 0.0
    p[k.P_GYRO_VAR] = cfg.gyro_noise**2
    p[k.P_ACC_ATT_VAR] = cfg.tilt_floor**2
    p[k.P_MAG_ATT_VAR] = cfg.heading_floor**2
    p[k.P_MAG_LATENCY] = cfg.mag_latency
    p[k.P_ACC_TAU] = cfg.tau_acc
    p[k.P_ACC_RATE_REF] = cfg.tau_acc_rate_ref
    p[k.P_K_ADAPT] = _gain(cfg.tau_acc_adapt_time, ts)
    p[k.P_ACC_ACCEL_REF] = cfg.tau_acc_accel_ref
    return p


def _initial_state(cfg: RobustAHRSConfig) -> FloatArray:
    from intelligent_lead.estimation import _ahrs_kernel as k

    s = np.zeros(k.N_STATE)
    s[k.S_QGYR] = 1.0
    s[k.S_QACC] = 1.0
    p0 = cfg.bias_sigma_init**2 if cfg.estimate_bias else 0.0
    s[k.S_P] = s[k.S_P + 4] = s[k.S_P + 8] = p0
    s[k.S_ATT_VAR] = s[k.S_ATT_VAR + 1] = cfg.tilt_floor**2
    return s


def _check_inputs(
    t: ArrayLike, gyro: ArrayLike, accel: ArrayLike, mag: ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
    tt = np.ascontiguousarray(t, dtype=np.float64)
    g = np.ascontiguousarray(gyro, dtype=np.float64)
    a = np.ascontiguousarray(accel, dtype=np.float64)
    n = tt.shape[0] if tt.ndim == 1 else -1
    if n < 1 or g.shape != (n, 3) or a.shape != (n, 3):
        raise InvalidInputError(
            f"need t (N,), gyro and accel (N, 3); got {tt.shape}, {g.shape}, {a.shape}"
        )
    m = None
    if mag is not None:
        m = np.ascontiguousarray(mag, dtype=np.float64)
        if m.shape != (n, 3):
            raise InvalidInputError(f"mag must be (N, 3) like gyro, got {m.shape}")
        if not np.all(np.isfinite(m)):
            raise InvalidInputError("mag must be finite")
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(g)) and np.all(np.isfinite(a))):
        raise InvalidInputError("t, gyro and accel must be finite")
    if n > 1 and np.any(np.diff(tt) <= 0):
        bad = int(np.argmax(np.diff(tt) <= 0)) + 1
        raise TimestampError(f"time is not strictly increasing at sample {bad}")
    return tt, g, a, m


class RobustAHRS:
    """Streaming form of the robust filter: feed samples in time order.

    The batch function :func:`estimate_attitude` and this class run the same compiled
    loop; a test checks that they agree sample for sample.

    Args:
        config: filter parameters.
    """

    def __init__(self, config: RobustAHRSConfig | None = None) -> None:
        self._cfg = config if config is not None else RobustAHRSConfig()
        self._state = _initial_state(self._cfg)
        self._params: FloatArray | None = None
        self._t: float | None = None
        self._q = np.array([1.0, 0.0, 0.0, 0.0])
        self._bias = np.zeros(3)
        self._var = np.zeros(3)
        self._flags = 0
        self._buf_q = np.empty((1, 4))
        self._buf_b = np.empty((1, 3))
        self._buf_v = np.empty((1, 3))
        self._buf_f = np.empty(1, dtype=np.int64)
        self._zeros = np.zeros((1, 3))
        if self._cfg.sample_rate is not None:
            self._params = _params(self._cfg, 1.0 / self._cfg.sample_rate)

    @property
    def config(self) -> RobustAHRSConfig:
        """The filter's parameters."""
        return self._cfg

    @property
    def t(self) -> float | None:
        """Time of the last sample, s (None before the first)."""
        return self._t

    @property
    def q(self) -> FloatArray:
        """Attitude (4,), scalar first, body → navigation frame."""
        return self._q.copy()

    @property
    def gyro_bias(self) -> FloatArray:
        """Bias estimate (3,), rad/s, body."""
        return self._bias.copy()

    @property
    def attitude_variance(self) -> FloatArray:
        """Tilt (x, y) and heading (z) error variances, rad²."""
        return self._var.copy()

    @property
    def rest(self) -> bool:
        """True while rest is detected."""
        return bool(self._flags & FLAG_REST)

    @property
    def mag_disturbed(self) -> bool:
        """True while the magnetic field fails the norm/dip checks."""
        return bool(self._flags & FLAG_MAG_DISTURBED)

    def update(
        self, t: float, gyro: ArrayLike, accel: ArrayLike, mag: ArrayLike | None = None
    ) -> FloatArray:
        """Process one sample and return the attitude quaternion after it.

        Args:
            t: time, s (strictly increasing).
            gyro: angular velocity (3,), body, rad/s.
            accel: specific force (3,), body, m/s².
            mag: magnetic field (3,), body, any unit, or None.

        Raises:
            InvalidInputError, TimestampError: bad sample (state untouched).
        """
        from intelligent_lead.estimation import _ahrs_kernel as k

        tt, g, a, m = _check_inputs(
            [t],
            np.reshape(np.asarray(gyro, dtype=np.float64), (1, -1)),
            np.reshape(np.asarray(accel, dtype=np.float64), (1, -1)),
            None if mag is None else np.reshape(np.asarray(mag, dtype=np.float64), (1, -1)),
        )
        if self._t is not None and tt[0] <= self._t:
            raise TimestampError(f"sample time {tt[0]} s is not after the previous, {self._t} s")
        dt = 0.0 if self._t is None else float(tt[0]) - self._t
        if self._params is None:
            if self._t is None:
                # the rate is not known before the second sample: hold the first one
                self._t = float(tt[0])
                self._pending = (g, a, m)
                return self._q.copy()
            self._params = _params(self._cfg, dt)
            pg, pa, pm = self._pending
            self._run(np.zeros(1), pg, pa, pm)
        self._t = float(tt[0])
        self._run(np.array([dt]), g, a, m)
        del k
        return self._q.copy()

    def _run(self, dts: FloatArray, g: FloatArray, a: FloatArray, m: FloatArray | None) -> None:
        from intelligent_lead.estimation import _ahrs_kernel as k

        assert self._params is not None
        k.run(
            self._params,
            self._state,
            dts,
            g,
            a,
            self._zeros if m is None else m,
            m is not None,
            self._buf_q,
            self._buf_b,
            self._buf_v,
            self._buf_f,
        )
        self._q = self._buf_q[0].copy()
        self._bias = self._buf_b[0].copy()
        self._var = self._buf_v[0].copy()
        self._flags = int(self._buf_f[0])


def estimate_attitude(
    t: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    mag: ArrayLike | None = None,
    config: RobustAHRSConfig | None = None,
) -> AttitudeTrack:
    """Run the robust AHRS over a whole recording (the fast batch path).

    Args:
        t: sample times (N,), s, strictly increasing.
        gyro: angular velocity (N, 3), body, rad/s.
        accel: specific force (N, 3), body, m/s².
        mag: magnetic field (N, 3), body, any unit, or None (6-D mode).
        config: filter parameters.

    Raises:
        InvalidInputError: mis-shaped or non-finite input.
        TimestampError: time not strictly increasing.
    """
    from intelligent_lead.estimation import _ahrs_kernel as k

    cfg = config if config is not None else RobustAHRSConfig()
    tt, g, a, m = _check_inputs(t, gyro, accel, mag)
    n = tt.shape[0]
    if cfg.sample_rate is not None:
        ts = 1.0 / cfg.sample_rate
    elif n > 1:
        ts = float(np.median(np.diff(tt)))
    else:
        ts = 0.01
    dts = np.empty(n)
    dts[0] = 0.0
    dts[1:] = np.diff(tt)
    out_q = np.empty((n, 4))
    out_b = np.empty((n, 3))
    out_v = np.empty((n, 3))
    out_f = np.empty(n, dtype=np.int64)
    k.run(
        _params(cfg, ts),
        _initial_state(cfg),
        dts,
        g,
        a,
        np.zeros((n, 3)) if m is None else m,
        m is not None,
        out_q,
        out_b,
        out_v,
        out_f,
    )
    return AttitudeTrack(
        t=tt,
        q=out_q,
        gyro_bias=out_b,
        attitude_variance=out_v,
        rest=(out_f & FLAG_REST) != 0,
        mag_used=(out_f & FLAG_MAG_USED) != 0,
        mag_disturbed=(out_f & FLAG_MAG_DISTURBED) != 0,
        frame=cfg.frame,
    )
