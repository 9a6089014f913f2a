"""The compiled GPS/INS time update against its numpy twin (the module's public
functions: mechanise, the error-state matrix, Φ and Q_d), on random states."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.estimation.gps_ins import (
    GpsInsConfig,
    GpsInsFilter,
    ImuNoise,
    InsState,
    _predict_step,
    _somigliana,
    mechanise,
)
from intelligent_lead.geometry.geodesy import WGS84, GravityModel, normal_gravity


def _case(seed: int, model: GravityModel) -> tuple[object, ...]:
    rng = np.random.default_rng(seed)
    llh = np.array([rng.uniform(-1.4, 1.4), rng.uniform(-math.pi, math.pi), rng.uniform(-50, 3000)])
    q = rng.normal(size=4)
    A = rng.normal(size=(15, 15)) * 1e-2
    P = A @ A.T + 1e-6 * np.eye(15)
    qc = ImuNoise().spectral_density().diagonal().copy()
    gamma, dg_dlat, dg_dh = _somigliana(llh[0], llh[2], WGS84)
    if model is not GravityModel.SOMIGLIANA:
        gamma = float(normal_gravity(llh[0], llh[2], WGS84, model))
    return (
        llh, rng.uniform(-30, 30, 3), q / np.linalg.norm(q),
        rng.normal(scale=0.05, size=3), rng.normal(scale=1e-3, size=3), P, qc,
        rng.normal(scale=0.5, size=3), rng.normal(size=3) + np.array([0.0, 0.0, -9.8]),
        float(rng.uniform(1e-3, 0.05)),
        WGS84.semimajor_axis, WGS84.flattening, WGS84.gravitational_constant, WGS84.angular_rate,
        list(GravityModel).index(model), gamma, dg_dlat, dg_dh,
    )  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(list(GravityModel)))
def test_compiled_step_equals_the_numpy_twin(seed: int, model: GravityModel) -> None:
    args = _case(seed, model)
    outs = [(np.empty(3), np.empty(3), np.empty(4), np.empty((15, 15))) for _ in range(2)]
    assert _predict_step(*args, *outs[0])
    assert _predict_step.numpy(*args, *outs[1])
    for ours, ref in zip(outs[0], outs[1], strict=True):
        np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-15)
    # the twin's state is mechanise's (the caller wraps the longitude)
    state = InsState(*args[:5])
    new = mechanise(state, args[7], args[8], args[9], WGS84, model)
    assert math.remainder(outs[0][0][1] - new.llh[1], 2 * math.pi) == pytest.approx(0, abs=1e-12)


def test_covariance_that_blows_up_is_reported_and_the_state_kept() -> None:
    cfg = GpsInsConfig()
    state = InsState(np.array([0.6, 2.2, 40.0]), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    flt = GpsInsFilter(cfg, state, 0.0)
    from intelligent_lead.errors import NotPositiveDefiniteError

    with pytest.raises(NotPositiveDefiniteError):
        flt.predict_imu(1e200, [0.0, 0.0, 0.0], [0.0, 0.0, -9.8])  # dt = 1e200 s
    assert flt.t == 0.0
    assert flt.state is state
