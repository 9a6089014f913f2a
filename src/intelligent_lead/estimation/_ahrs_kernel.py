"""Compiled sample loop of the robust AHRS (private; see :mod:`.ahrs_robust`).

One function, :func:`run`, advances the filter over a block of samples. State and
parameters travel as flat ``float64`` arrays (layouts below) so that one compiled
signature serves the batch path (all samples of a file at once) and the streaming
wrapper (one sample per call). numba compiles on first use and caches the machine code
on disk (``cache=True``), so importing this module costs the numba import only.

Internally the navigation frame is ENU (z up, y north); the wrapper maps to NED.
Quaternions are scalar first, Hamilton, and map body vectors into the frame named on
the left of their name (``q_gyr``: body → almost-inertial frame I; ``q_acc``: I → the
levelled frame E'; heading offset δ about z: E' → E).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# ---- parameter layout (filled by ahrs_robust._params) ----
P_TS = 0  # nominal sample interval, s
P_ACC_B0 = 1  # 2nd-order Butterworth of the inertial-frame specific force
P_ACC_A1 = 2
P_ACC_A2 = 3
P_ACC_NINIT = 4  # samples averaged before the low-pass filter starts (one time constant)
P_REST_B0 = 5  # Butterworth of the rest detector (gyro and accelerometer, body frame)
P_REST_A1 = 6
P_REST_A2 = 7
P_REST_NINIT = 8
P_REST_TH_GYR = 9  # rad/s
P_REST_TH_ACC = 10  # m/s²
P_REST_MIN_T = 11  # s
P_BIAS_P0 = 12  # initial bias variance, (rad/s)²
P_BIAS_V = 13  # bias process noise per sample, (rad/s)²
P_BIAS_W_MOTION = 14  # per-sample measurement variance, horizontal, (rad/s)²
P_BIAS_W_VERTICAL = 15  # per-sample pseudo-measurement variance, vertical, (rad/s)²
P_BIAS_W_REST = 16  # per-sample measurement variance at rest, (rad/s)²
P_BIAS_CLIP = 17  # rad/s
P_MOTION_BIAS = 18  # 1.0 = estimate the bias in motion
P_REST_BIAS = 19  # 1.0 = estimate the bias at rest
P_K_MAG = 20  # per-sample heading gain
P_K_MAG_CURRENT = 21  # per-sample gain of the field norm/dip smoother
P_K_MAG_REF = 22  # per-sample gain of the reference norm/dip learner
P_MAG_NORM_TH = 23  # relative
P_MAG_DIP_TH = 24  # rad
P_MAG_NEW_T = 25  # s
P_MAG_NEW_FIRST_T = 26  # s
P_MAG_NEW_MIN_GYR = 27  # rad/s
P_MAG_MIN_UNDIST_T = 28  # s
P_MAG_MAX_REJECT_T = 29  # s
P_MAG_REJECT_FACTOR = 30
P_MAG_REJECTION = 31  # 1.0 = magnetic disturbance rejection on
P_DECLINATION = 32  # rad, east of true north positive
P_NED = 33  # 1.0 = output in NED
P_GYRO_VAR = 34  # gyro white-noise variance per sample, (rad/s)²
P_ACC_ATT_VAR = 35  # tilt variance floor the accelerometer correction holds, rad²
P_MAG_ATT_VAR = 36  # heading variance floor the magnetometer correction holds, rad²
P_MAG_LATENCY = 37  # s
P_ACC_TAU = 38  # time constant of the inclination low-pass without rotation, s
P_ACC_RATE_REF = 39  # rate that halves it without acceleration, rad/s (0: fixed)
P_K_ADAPT = 40  # per-sample gain of the rate and acceleration smoothers that set it
P_ACC_ACCEL_REF = 41  # acceleration that halves the rate's effect, m/s²
N_PARAMS = 42

# ---- state layout ----
S_QGYR = 0  # 4
S_QACC = 4  # 4
S_DELTA = 8  # heading offset, rad
S_BIAS = 9  # 3, rad/s, body
S_P = 12  # 9, bias covariance (row major)
S_ALP = 21  # 3 channels × 4 filter states (direct form I: last two inputs and outputs)
S_RLP = 33  # 9 channels × 4
S_BLP = 69  # 2 channels × 4 (the vertical one needs none: its pseudo-measurement is zero)
S_GLP = 77  # 3 channels × 2, rest detector gyro
S_RESTALP = 83  # 3 channels × 2, rest detector accelerometer
S_REST_T = 89  # time the rest conditions have held, s
S_COUNT = 90  # samples processed
S_MAG_COUNT = 91  # magnetometer updates applied (initial averaging)
S_M_NORM = 92  # smoothed field norm
S_M_DIP = 93  # smoothed dip angle, rad
S_REF_NORM = 94
S_REF_DIP = 95
S_CAND_NORM = 96
S_CAND_DIP = 97
S_CAND_T = 98
S_UNDIST_T = 99
S_REJECT_T = 100
S_DISTURBED = 101
S_REF_CONFIRMED = 102
S_MAG_SEEN = 103
S_ATT_VAR = 104  # 3: variances of the attitude error about E x, y (tilt) and z (heading)
S_ATT_CROSS = 107  # 3: covariance of each attitude error with the bias error about it
S_RATE_LP = 110  # smoothed rotation rate (sets the inclination time constant), rad/s
S_ACC_DEV = 111  # smoothed non-gravitational specific force in I (the same), m/s²
N_STATE = 112

FLAG_REST = 1
FLAG_MAG_USED = 2
FLAG_MAG_DISTURBED = 4
FLAG_ACC_USED = 8

_SQRT_HALF = math.sqrt(0.5)


@numba.njit(cache=True)
def _qmul(
    a0: float, a1: float, a2: float, a3: float, b0: float, b1: float, b2: float, b3: float
) -> tuple[float, float, float, float]:
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


@numba.njit(cache=True)
def _rot(q: FloatArray, i: int, m: FloatArray) -> None:
    """Rotation matrix (row major, 9) of the unit quaternion ``q[i:i+4]`` into ``m``."""
    w, x, y, z = q[i], q[i + 1], q[i + 2], q[i + 3]
    m[0] = 1 - 2 * (y * y + z * z)
    m[1] = 2 * (x * y - w * z)
    m[2] = 2 * (x * z + w * y)
    m[3] = 2 * (x * y + w * z)
    m[4] = 1 - 2 * (x * x + z * z)
    m[5] = 2 * (y * z - w * x)
    m[6] = 2 * (x * z - w * y)
    m[7] = 2 * (y * z + w * x)
    m[8] = 1 - 2 * (x * x + y * y)


@numba.njit(cache=True)
def _apply(m: FloatArray, v0: float, v1: float, v2: float) -> tuple[float, float, float]:
    return (
        m[0] * v0 + m[1] * v1 + m[2] * v2,
        m[3] * v0 + m[4] * v1 + m[5] * v2,
        m[6] * v0 + m[7] * v1 + m[8] * v2,
    )


@numba.njit(cache=True)
def _normalize(q: FloatArray, i: int) -> None:
    n = math.sqrt(q[i] ** 2 + q[i + 1] ** 2 + q[i + 2] ** 2 + q[i + 3] ** 2)
    for k in range(4):
        q[i + k] /= n


@numba.njit(cache=True)
def _lowpass(
    s: FloatArray, i: int, x: float, b0: float, a1: float, a2: float, count: float, n_init: float
) -> float:
    """One sample of a 2nd-order Butterworth low-pass (transposed direct form II).

    For the first ``n_init`` samples the output is the running mean (``s[i]`` holds it),
    then the filter starts in its steady state at that mean, so it has no start-up
    transient from an arbitrary initial value.
    """
    if count < n_init:
        mean: float = s[i] + (x - s[i]) / (count + 1.0)
        s[i] = mean
        if count + 1.0 >= n_init:
            s[i] = mean * (1.0 - b0)  # steady state at ``mean``: y = x = mean
            s[i + 1] = mean * (b0 - a2)
        return mean
    y: float = b0 * x + s[i]
    s[i] = 2.0 * b0 * x - a1 * y + s[i + 1]
    s[i + 1] = b0 * x - a2 * y
    return y


@numba.njit(cache=True)
def _lowpass_df1(
    s: FloatArray, i: int, x: float, b0: float, a1: float, a2: float, count: float, n_init: float
) -> float:
    """:func:`_lowpass` in direct form I (states: the last two inputs and outputs).

    Its states are signal values, not coefficient-weighted sums, so the coefficients may
    change from one sample to the next without a jump in the output (the DC gain
    ``4 b0 / (1 + a1 + a2)`` is one for every cut-off); the inclination filter's time
    constant varies with the rotation rate.
    """
    if count < n_init:
        mean: float = s[i] + (x - s[i]) / (count + 1.0)
        s[i] = mean
        if count + 1.0 >= n_init:
            s[i + 1] = s[i + 2] = s[i + 3] = mean
        return mean
    y: float = b0 * (x + 2.0 * s[i] + s[i + 1]) - a1 * s[i + 2] - a2 * s[i + 3]
    s[i + 1] = s[i]
    s[i] = x
    s[i + 3] = s[i + 2]
    s[i + 2] = y
    return y


@numba.njit(cache=True)
def _butterworth(tau: float, ts: float) -> tuple[float, float, float]:
    """``(b0, a1, a2)`` of the 2nd-order Butterworth low-pass that settles like ``tau``."""
    fc = math.sqrt(2.0) / (2.0 * math.pi * tau)
    k = math.tan(math.pi * min(fc * ts, 0.49))
    norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
    return k * k * norm, 2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm


@numba.njit(cache=True)
def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True)
def _relax(s: FloatArray, i: int, gain: float, floor: float) -> None:
    """A first-order correction with ``gain`` pulls the error variance toward ``floor``.

    ``x ← (1 − k) x + k z`` with a measurement of variance ``floor (2 − k) / k`` keeps
    the variance at ``floor`` in the steady state; the cross term decays as ``(1 − k)``.
    """
    v = s[S_ATT_VAR + i]
    s[S_ATT_VAR + i] = (1.0 - gain) ** 2 * v + gain * (2.0 - gain) * floor
    s[S_ATT_CROSS + i] *= 1.0 - gain


@numba.njit(cache=True)
def _bias_update(
    s: FloatArray,
    h: FloatArray,
    e0: float,
    e1: float,
    e2: float,
    w0: float,
    w1: float,
    w2: float,
    clip: float,
    work: FloatArray,
) -> None:
    """Kalman update of the gyro bias with ``e = y − H b`` (H row major), diag(w) noise.

    ``work`` is scratch space of at least 45 values (no allocation in the loop).
    """
    P = s[S_P : S_P + 9]
    ph = work[0:9]  # P Hᵀ
    for r in range(3):
        for c in range(3):
            ph[3 * r + c] = (
                P[3 * r] * h[3 * c] + P[3 * r + 1] * h[3 * c + 1] + P[3 * r + 2] * h[3 * c + 2]
            )
    sm = work[9:18]  # H P Hᵀ + W
    for r in range(3):
        for c in range(3):
            sm[3 * r + c] = h[3 * r] * ph[c] + h[3 * r + 1] * ph[3 + c] + h[3 * r + 2] * ph[6 + c]
    sm[0] += w0
    sm[4] += w1
    sm[8] += w2
    # inverse of the symmetric 3×3 innovation covariance by cofactors
    c00 = sm[4] * sm[8] - sm[5] * sm[7]
    c01 = sm[5] * sm[6] - sm[3] * sm[8]
    c02 = sm[3] * sm[7] - sm[4] * sm[6]
    det = sm[0] * c00 + sm[1] * c01 + sm[2] * c02
    if not det > 0.0:
        return
    inv = work[18:27]
    inv[0] = c00 / det
    inv[1] = (sm[2] * sm[7] - sm[1] * sm[8]) / det
    inv[2] = (sm[1] * sm[5] - sm[2] * sm[4]) / det
    inv[3] = c01 / det
    inv[4] = (sm[0] * sm[8] - sm[2] * sm[6]) / det
    inv[5] = (sm[2] * sm[3] - sm[0] * sm[5]) / det
    inv[6] = c02 / det
    inv[7] = (sm[1] * sm[6] - sm[0] * sm[7]) / det
    inv[8] = (sm[0] * sm[4] - sm[1] * sm[3]) / det
    k = work[27:36]  # K = P Hᵀ S⁻¹
    for r in range(3):
        for c in range(3):
            k[3 * r + c] = (
                ph[3 * r] * inv[c] + ph[3 * r + 1] * inv[3 + c] + ph[3 * r + 2] * inv[6 + c]
            )
    for r in range(3):
        db = k[3 * r] * e0 + k[3 * r + 1] * e1 + k[3 * r + 2] * e2
        s[S_BIAS + r] = min(clip, max(-clip, s[S_BIAS + r] + db))
    # P ← P − K (P Hᵀ)ᵀ, then symmetrised
    newp = work[36:45]
    for r in range(3):
        for c in range(3):
            newp[3 * r + c] = P[3 * r + c] - (
                k[3 * r] * ph[3 * c] + k[3 * r + 1] * ph[3 * c + 1] + k[3 * r + 2] * ph[3 * c + 2]
            )
    for r in range(3):
        for c in range(3):
            s[S_P + 3 * r + c] = 0.5 * (newp[3 * r + c] + newp[3 * c + r])


@numba.njit(cache=True)
def _magnetometer(
    p: FloatArray,
    s: FloatArray,
    m6: FloatArray,
    mx: float,
    my: float,
    mz: float,
    wx: float,
    wy: float,
    wz: float,
) -> int:
    """Heading correction from one magnetometer sample with disturbance rejection.

    Returns the flags (used / disturbed). ``m6`` is the rotation body → E'; ``w`` the
    bias-corrected body rate, rad/s.
    """
    ts = p[P_TS]
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    norm = math.sqrt(mx * mx + my * my + mz * mz)
    if not norm > 0.0:
        return 0
    # The magnetometer lags the gyro (lower output rate, internal filter): its sample is
    # the field of ``latency`` earlier. The body-frame field turns as dm/dt = −ω × m, so
    # the field now is m − latency · ω × m (first order; a few degrees at 400 °/s).
    lat = p[P_MAG_LATENCY]
    cx = mx - lat * (wy * mz - wz * my)
    cy = my - lat * (wz * mx - wx * mz)
    cz = mz - lat * (wx * my - wy * mx)
    ex, ey, ez = _apply(m6, cx, cy, cz)
    norm = math.sqrt(ex * ex + ey * ey + ez * ez)
    dip = math.asin(max(-1.0, min(1.0, ez / norm)))
    if s[S_MAG_SEEN] == 0.0:
        s[S_MAG_SEEN] = 1.0
        s[S_M_NORM] = norm
        s[S_M_DIP] = dip
        s[S_REF_NORM] = norm
        s[S_REF_DIP] = dip
        s[S_CAND_NORM] = norm
        s[S_CAND_DIP] = dip
    else:
        kc = p[P_K_MAG_CURRENT]
        s[S_M_NORM] += kc * (norm - s[S_M_NORM])
        s[S_M_DIP] += kc * (dip - s[S_M_DIP])
    cur_n = s[S_M_NORM]
    cur_d = s[S_M_DIP]
    flags = 0
    gain = p[P_K_MAG]
    if p[P_MAG_REJECTION] != 0.0:
        kr = p[P_K_MAG_REF]
        th_n = p[P_MAG_NORM_TH]
        th_d = p[P_MAG_DIP_TH]
        fits_ref = (
            abs(cur_n - s[S_REF_NORM]) < th_n * s[S_REF_NORM] and abs(cur_d - s[S_REF_DIP]) < th_d
        )
        if fits_ref:
            s[S_UNDIST_T] += ts
            if s[S_UNDIST_T] >= p[P_MAG_MIN_UNDIST_T]:
                s[S_DISTURBED] = 0.0
                s[S_REF_NORM] += kr * (cur_n - s[S_REF_NORM])
                s[S_REF_DIP] += kr * (cur_d - s[S_REF_DIP])
                if s[S_UNDIST_T] >= p[P_MAG_NEW_T]:
                    s[S_REF_CONFIRMED] = 1.0
        else:
            s[S_UNDIST_T] = 0.0
            s[S_DISTURBED] = 1.0
        # a candidate reference: a steady field seen while the sensor moves (a field that
        # stays the same under rotation and translation is homogeneous, so usable)
        fits_cand = (
            abs(cur_n - s[S_CAND_NORM]) < th_n * s[S_CAND_NORM]
            and abs(cur_d - s[S_CAND_DIP]) < th_d
        )
        if fits_cand:
            s[S_CAND_NORM] += kr * (cur_n - s[S_CAND_NORM])
            s[S_CAND_DIP] += kr * (cur_d - s[S_CAND_DIP])
            if wn >= p[P_MAG_NEW_MIN_GYR]:
                s[S_CAND_T] += ts
        else:
            s[S_CAND_NORM] = cur_n
            s[S_CAND_DIP] = cur_d
            s[S_CAND_T] = 0.0
        if s[S_DISTURBED] != 0.0:
            need = p[P_MAG_NEW_T] if s[S_REF_CONFIRMED] != 0.0 else p[P_MAG_NEW_FIRST_T]
            if s[S_CAND_T] >= need:
                s[S_REF_NORM] = s[S_CAND_NORM]
                s[S_REF_DIP] = s[S_CAND_DIP]
                s[S_DISTURBED] = 0.0
                s[S_UNDIST_T] = p[P_MAG_MIN_UNDIST_T]
                s[S_REJECT_T] = 0.0
        factor = p[P_MAG_REJECT_FACTOR]
        if s[S_DISTURBED] != 0.0:
            flags |= FLAG_MAG_DISTURBED
            s[S_REJECT_T] += ts
            if s[S_REJECT_T] <= p[P_MAG_MAX_REJECT_T]:
                return flags  # heading from the gyro alone while the field is disturbed
            gain /= factor  # a lasting disturbance: follow the field, slowly
        elif s[S_REJECT_T] > 0.0:
            # after a disturbance, recover the heading drift faster for a while
            s[S_REJECT_T] = max(0.0, s[S_REJECT_T] - factor * ts)
            gain *= factor
    s[S_MAG_COUNT] += 1.0
    gain = max(gain, 1.0 / s[S_MAG_COUNT])  # first samples: running mean, fast alignment
    gain = min(gain, 1.0)
    heading = math.atan2(ex, ey)  # angle of the horizontal field from north, clockwise
    err = _wrap(heading - p[P_DECLINATION] - s[S_DELTA])
    s[S_DELTA] = _wrap(s[S_DELTA] + gain * err)
    _relax(s, 2, gain, p[P_MAG_ATT_VAR])
    return flags | FLAG_MAG_USED


@numba.njit(cache=True)
def run(
    p: FloatArray,
    s: FloatArray,
    dts: FloatArray,
    gyr: FloatArray,
    acc: FloatArray,
    mag: FloatArray,
    use_mag: bool,
    out_q: FloatArray,
    out_bias: FloatArray,
    out_var: FloatArray,
    out_flags: IntArray,
) -> None:
    """Advance the filter over ``len(dts)`` samples (arrays (N, 3); ``dts[k]`` s since k−1).

    Writes the attitude (body → navigation frame), the bias, the attitude error variances
    (tilt about E x and y, heading about z, rad²) and the flags of every sample.
    """
    ts = p[P_TS]
    m6 = np.empty(9)
    mg = np.empty(9)
    h = np.empty(9)
    glp = np.empty(3)
    rlp = np.empty(9)
    q6a = np.empty(4)
    work = np.empty(45)
    for k in range(dts.shape[0]):
        dt = dts[k]
        count = s[S_COUNT]
        flags = 0
        # ---- gyro strapdown integration in the almost-inertial frame ----
        wx = gyr[k, 0] - s[S_BIAS]
        wy = gyr[k, 1] - s[S_BIAS + 1]
        wz = gyr[k, 2] - s[S_BIAS + 2]
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        if dt > 0.0:
            half = 0.5 * wn * dt
            if half > 1e-9:
                c = math.cos(half)
                sn = math.sin(half) / wn
            else:
                c = 1.0
                sn = 0.5 * dt
            q = _qmul(
                s[S_QGYR], s[S_QGYR + 1], s[S_QGYR + 2], s[S_QGYR + 3], c, sn * wx, sn * wy, sn * wz
            )
            for i in range(4):
                s[S_QGYR + i] = q[i]
            _normalize(s, S_QGYR)
        # ---- rest detection (body frame) ----
        rb0 = p[P_REST_B0]
        ra1 = p[P_REST_A1]
        ra2 = p[P_REST_A2]
        rn = p[P_REST_NINIT]
        gdev = 0.0
        for i in range(3):
            glp[i] = _lowpass(s, S_GLP + 2 * i, gyr[k, i], rb0, ra1, ra2, count, rn)
            gdev = max(gdev, abs(gyr[k, i] - glp[i]))
        adev = 0.0
        for i in range(3):
            a_lp = _lowpass(s, S_RESTALP + 2 * i, acc[k, i], rb0, ra1, ra2, count, rn)
            adev = max(adev, abs(acc[k, i] - a_lp))
        gmag = math.sqrt(glp[0] ** 2 + glp[1] ** 2 + glp[2] ** 2)
        th_g = p[P_REST_TH_GYR]
        if count >= rn and gdev < th_g and gmag < th_g and adev < p[P_REST_TH_ACC]:
            s[S_REST_T] += ts
        else:
            s[S_REST_T] = 0.0
        rest = s[S_REST_T] >= p[P_REST_MIN_T]
        if rest:
            flags |= FLAG_REST
        # ---- inclination: low-pass of the specific force in the almost-inertial frame ----
        _rot(s, S_QGYR, mg)
        ai = _apply(mg, acc[k, 0], acc[k, 1], acc[k, 2])
        b0 = p[P_ACC_B0]
        a1 = p[P_ACC_A1]
        a2 = p[P_ACC_A2]
        na = p[P_ACC_NINIT]
        # The time constant is a trade: gyro integration errors in fast rotation (scale
        # factor and axis misalignment, a fraction of a percent of the rate) against the
        # non-gravitational acceleration the low-pass must average out. It shortens with
        # the rotation rate, unless the sensor also accelerates (shaking, translation).
        s[S_RATE_LP] += p[P_K_ADAPT] * (wn - s[S_RATE_LP])
        if p[P_ACC_RATE_REF] > 0.0:
            r = s[S_RATE_LP] / p[P_ACC_RATE_REF] / (1.0 + s[S_ACC_DEV] / p[P_ACC_ACCEL_REF])
            b0, a1, a2 = _butterworth(p[P_ACC_TAU] / (1.0 + r), ts)
        alp0 = _lowpass_df1(s, S_ALP, ai[0], b0, a1, a2, count, na)
        alp1 = _lowpass_df1(s, S_ALP + 4, ai[1], b0, a1, a2, count, na)
        alp2 = _lowpass_df1(s, S_ALP + 8, ai[2], b0, a1, a2, count, na)
        # what the low-pass removes: the non-gravitational part of the specific force
        dev = math.sqrt((ai[0] - alp0) ** 2 + (ai[1] - alp1) ** 2 + (ai[2] - alp2) ** 2)
        s[S_ACC_DEV] += p[P_K_ADAPT] * (dev - s[S_ACC_DEV])
        _rot(s, S_QACC, h)
        ae0, ae1, ae2 = _apply(h, alp0, alp1, alp2)
        an = math.sqrt(ae0 * ae0 + ae1 * ae1 + ae2 * ae2)
        if an > 0.0:
            ae0 /= an
            ae1 /= an
            ae2 /= an
            qw = math.sqrt(max(0.0, 0.5 * (ae2 + 1.0)))
            if qw > 1e-6:
                q = _qmul(
                    qw,
                    0.5 * ae1 / qw,
                    -0.5 * ae0 / qw,
                    0.0,
                    s[S_QACC],
                    s[S_QACC + 1],
                    s[S_QACC + 2],
                    s[S_QACC + 3],
                )
                for i in range(4):
                    s[S_QACC + i] = q[i]
                _normalize(s, S_QACC)
                flags |= FLAG_ACC_USED
        # body → E' after the inclination correction
        q6 = _qmul(
            s[S_QACC],
            s[S_QACC + 1],
            s[S_QACC + 2],
            s[S_QACC + 3],
            s[S_QGYR],
            s[S_QGYR + 1],
            s[S_QGYR + 2],
            s[S_QGYR + 3],
        )
        for i in range(4):
            q6a[i] = q6[i]
        _rot(q6a, 0, m6)
        # ---- gyro bias: Kalman filter, at rest from the gyro, in motion from the tilt ----
        for i in range(3):
            s[S_P + 4 * i] += p[P_BIAS_V]
        for i in range(9):
            rlp[i] = _lowpass_df1(s, S_RLP + 4 * i, m6[i], b0, a1, a2, count, na)
        rb = _apply(m6, s[S_BIAS], s[S_BIAS + 1], s[S_BIAS + 2])
        blp0 = _lowpass_df1(s, S_BLP, rb[0], b0, a1, a2, count, na)
        blp1 = _lowpass_df1(s, S_BLP + 4, rb[1], b0, a1, a2, count, na)
        clip = p[P_BIAS_CLIP]
        if rest and p[P_REST_BIAS] != 0.0:
            for i in range(9):
                h[i] = 0.0
            h[0] = 1.0
            h[4] = 1.0
            h[8] = 1.0
            w = p[P_BIAS_W_REST]
            _bias_update(
                s,
                h,
                glp[0] - s[S_BIAS],
                glp[1] - s[S_BIAS + 1],
                glp[2] - s[S_BIAS + 2],
                w,
                w,
                w,
                clip,
                work,
            )
        elif p[P_MOTION_BIAS] != 0.0 and count >= na and an > 0.0:
            # The full correction of one sample is the drift the bias error caused over
            # that sample (horizontal part, low-passed like the specific force itself):
            # δ ≈ (a_y, −a_x) and the E'-frame drift rate is −δ/Ts = LP(R b_true) − LP(R b̂)
            # while LP(R) b_true ≈ LP(R b_true); the vertical row pulls the unobservable
            # vertical component weakly to zero.
            e0 = (
                -ae1 / ts
                + blp0
                - (rlp[0] * s[S_BIAS] + rlp[1] * s[S_BIAS + 1] + rlp[2] * s[S_BIAS + 2])
            )
            e1 = (
                ae0 / ts
                + blp1
                - (rlp[3] * s[S_BIAS] + rlp[4] * s[S_BIAS + 1] + rlp[5] * s[S_BIAS + 2])
            )
            e2 = -(rlp[6] * s[S_BIAS] + rlp[7] * s[S_BIAS + 1] + rlp[8] * s[S_BIAS + 2])
            wm = p[P_BIAS_W_MOTION]
            _bias_update(s, rlp, e0, e1, e2, wm, wm, p[P_BIAS_W_VERTICAL], clip, work)
        # ---- attitude error variances: gyro noise and the bias error integrate ----
        pbb = (s[S_P] + s[S_P + 4] + s[S_P + 8]) / 3.0
        for i in range(3):
            cross = s[S_ATT_CROSS + i]
            s[S_ATT_VAR + i] += 2.0 * dt * cross + dt * dt * (pbb + p[P_GYRO_VAR])
            s[S_ATT_CROSS + i] = min(cross + dt * pbb, math.sqrt(s[S_ATT_VAR + i] * pbb))
        if flags & FLAG_ACC_USED and count >= na:
            ka = ts / (ts * na)  # the low-pass's time constant sets the correction's rate
            _relax(s, 0, ka, p[P_ACC_ATT_VAR])
            _relax(s, 1, ka, p[P_ACC_ATT_VAR])
        # ---- heading: 1-D offset about the vertical from the magnetometer ----
        if use_mag:
            flags |= _magnetometer(p, s, m6, mag[k, 0], mag[k, 1], mag[k, 2], wx, wy, wz)
        # ---- output ----
        hd = 0.5 * s[S_DELTA]
        qo = _qmul(math.cos(hd), 0.0, 0.0, math.sin(hd), q6[0], q6[1], q6[2], q6[3])
        if p[P_NED] != 0.0:
            # ENU → NED: 180° about (x + y)/√2
            qo = _qmul(0.0, _SQRT_HALF, _SQRT_HALF, 0.0, qo[0], qo[1], qo[2], qo[3])
        sign = 1.0 if qo[0] >= 0.0 else -1.0
        for i in range(4):
            out_q[k, i] = sign * qo[i]
        for i in range(3):
            out_bias[k, i] = s[S_BIAS + i]
            out_var[k, i] = s[S_ATT_VAR + i]
        out_flags[k] = flags
        s[S_COUNT] = count + 1.0
