"""Control ticks fall on the integer-nanosecond grid ``⌊k · 10⁹ / rate⌋`` ns."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.runtime.loop import ControlClock


@given(
    st.floats(min_value=1e-3, max_value=1e4, allow_nan=False, allow_infinity=False),
    st.integers(min_value=-10, max_value=10**9),
)
def test_tick_is_the_floor_of_the_exact_period_multiple(rate: float, k: int) -> None:
    exact = Fraction(k) * Fraction(1_000_000_000) / Fraction(str(rate))  # decimal rate
    assert ControlClock(rate).tick(k) == math.floor(exact) / 1e9


def test_twenty_hertz_ticks_and_the_duration_bound() -> None:
    clock = ControlClock(20.0)
    assert [clock.tick(k) for k in range(4)] == [0.0, 0.05, 0.1, 0.15]
    assert list(clock.ticks(0.2)) == [0.05, 0.1, 0.15, 0.2]
    assert ControlClock(3.0).tick(1) == 0.333333333  # rounded down to the nanosecond


@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan, math.inf])
def test_a_rate_that_is_not_positive_and_finite_is_refused(rate: float) -> None:
    with pytest.raises(ConfigurationError):
        ControlClock(rate)
