"""ISO 8608 floor profiles and the base shake."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.sim.iso8608 import BaseShake, FloorProfile, RoadClass, road_class_psd


def test_class_psd_values() -> None:
    """ISO 8608 geometric means at n₀ = 0.1 cycles/m (A 16 … E 4096 × 10⁻⁶ m³), waviness 2."""
    assert float(road_class_psd(RoadClass.C, 0.1)) == pytest.approx(256e-6)
    assert float(road_class_psd(RoadClass.A, 0.2)) == pytest.approx(16e-6 / 4)
    assert float(road_class_psd(RoadClass.E, 0.1)) == pytest.approx(4096e-6)


def test_profile_variance_is_the_closed_form() -> None:
    """Sample variance of a long profile vs ∫ G_d dn = G_d(n₀) n₀² (1/n_min − 1/n_max)."""
    prof = FloorProfile(RoadClass.C)
    expected = 256e-6 * 0.01 * (1 / 0.1 - 1 / 3.0)
    assert prof.variance() == pytest.approx(expected)
    _n, amp, _ = prof.draw(np.random.default_rng(0))
    assert float(np.sum(amp**2) / 2) == pytest.approx(expected, rel=1e-12)
    shake = BaseShake(prof, np.random.default_rng(1))
    s = np.linspace(0.0, 2000.0, 400_001)
    z = shake.height(s)
    assert float(np.var(z)) == pytest.approx(expected, rel=0.15)  # finite-length sample


def test_shake_geometry() -> None:
    """Heave, pitch and roll from the four contact heights (closed form)."""
    shake = BaseShake(FloorProfile(), np.random.default_rng(2), wheelbase=0.5, track=0.4)
    s = np.array([1.3])
    lr, lf = shake.height(s), shake.height(s + 0.5)
    rr, rf = shake.height(s, left=False), shake.height(s + 0.5, left=False)
    heave, pitch, roll = shake.sample(s)
    assert float(heave[0]) == pytest.approx(float((lr + lf + rr + rf)[0]) / 4)
    assert float(pitch[0]) == pytest.approx(float((lf + rf - lr - rr)[0]) / 1.0)
    assert float(roll[0]) == pytest.approx(float((lr + lf - rr - rf)[0]) / 0.8)
    assert math.isfinite(float(roll[0]))
