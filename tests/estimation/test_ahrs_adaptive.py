"""The robust AHRS's rate-adaptive inclination low-pass (direct form I, varying cut-off)."""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import butter, lfilter, lfilter_zi
from scipy.spatial.transform import Rotation

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.estimation.ahrs_robust import RobustAHRSConfig, estimate_attitude
from intelligent_lead.messages import Frame

G = 9.80665
TS = 1.0 / 286.0


def _kernel() -> ModuleType:
    from intelligent_lead.estimation import _ahrs_kernel

    return _ahrs_kernel


@pytest.mark.parametrize("tau", [0.3, 3.0])
def test_kernel_butterworth_matches_scipy(tau: float) -> None:
    b0, a1, a2 = _kernel()._butterworth(tau, TS)
    b, a = butter(2, math.sqrt(2.0) / (2.0 * math.pi * tau), fs=1.0 / TS)
    np.testing.assert_allclose([b0, 2 * b0, b0], b, rtol=1e-9)
    np.testing.assert_allclose([1.0, a1, a2], a, rtol=1e-9)


def test_direct_form_one_matches_lfilter() -> None:
    """Started in the steady state at the first sample, it is scipy's filter exactly."""
    k = _kernel()
    x = np.random.default_rng(3).normal(9.8, 2.0, 2000)
    b0, a1, a2 = k._butterworth(0.2, TS)
    s = np.zeros(4)
    y = np.array(
        [k._lowpass_df1(s, 0, float(v), b0, a1, a2, float(i), 1.0) for i, v in enumerate(x)]
    )
    b, a = np.array([b0, 2 * b0, b0]), np.array([1.0, a1, a2])
    ref, _ = lfilter(b, a, x[1:], zi=lfilter_zi(b, a) * x[0])
    assert y[0] == x[0]
    np.testing.assert_allclose(y[1:], ref, rtol=1e-9, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(
    st.floats(-20.0, 20.0),
    st.lists(st.floats(0.05, 10.0), min_size=5, max_size=60),
)
def test_direct_form_one_holds_a_constant_when_the_cutoff_changes(
    level: float, taus: list[float]
) -> None:
    """Unit DC gain for every cut-off and states in signal units: no jump at a change."""
    k = _kernel()
    s = np.zeros(4)
    k._lowpass_df1(s, 0, level, 0.0, 0.0, 0.0, 0.0, 1.0)
    for i, tau in enumerate(taus):
        b0, a1, a2 = k._butterworth(tau, TS)
        y = k._lowpass_df1(s, 0, level, b0, a1, a2, float(i + 1), 1.0)
        assert y == pytest.approx(level, rel=1e-9, abs=1e-9)


def _tilt_error_in_fast_rotation(cfg: RobustAHRSConfig) -> float:
    """400 °/s about a horizontal axis, gyro reading 0.5 % high, gravity only (no mag).

    The scale error drifts the tilt at 2 °/s about the rotation axis (fixed in I); the
    inclination loop holds a lag proportional to its time constant.
    """
    n, w = 20 * 286, math.radians(400.0)
    t = np.arange(n) * TS
    truth = Rotation.from_rotvec(np.outer(t, [w, 0.0, 0.0]))
    gyr = np.tile([1.005 * w, 0.0, 0.0], (n, 1))
    acc = truth.inv().apply([0.0, 0.0, G])
    track = estimate_attitude(t, gyr, acc, None, cfg)
    est = Rotation.from_quat(np.roll(track.q, -1, axis=-1))
    up_err = np.degrees(
        np.arccos(
            np.clip(
                np.sum(est.inv().apply([0, 0, 1.0]) * truth.inv().apply([0, 0, 1.0]), axis=1), -1, 1
            )
        )
    )
    return float(np.sqrt(np.mean(up_err[10 * 286 :] ** 2)))


def test_fast_rotation_shortens_the_inclination_time_constant() -> None:
    fixed = _tilt_error_in_fast_rotation(
        RobustAHRSConfig(frame=Frame.ENU, estimate_bias=False, tau_acc_rate_ref=0.0)
    )
    adaptive = _tilt_error_in_fast_rotation(RobustAHRSConfig(frame=Frame.ENU, estimate_bias=False))
    # the fixed loop lags drift × τ = 2 °/s × 3 s ≈ 6°; with τ = 3 s / (1 + 400/100)
    # = 0.6 s the lag is about a fifth
    assert 4.0 < fixed < 12.0
    assert adaptive < 0.3 * fixed


def test_rate_reference_must_be_non_negative() -> None:
    with pytest.raises(ConfigurationError):
        RobustAHRSConfig(tau_acc_rate_ref=-1.0)
    with pytest.raises(ConfigurationError):
        RobustAHRSConfig(tau_acc_accel_ref=0.0)
    with pytest.raises(ConfigurationError):
        RobustAHRSConfig(tau_acc_adapt_time=math.nan)
