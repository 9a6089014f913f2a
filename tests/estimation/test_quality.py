"""Quality-index policies: drop, weight, full trust, both senses."""

from __future__ import annotations

import math

import pytest

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.estimation.quality import (
    DEFAULT_POLICIES,
    QualityIndex,
    QualityPolicy,
    Sense,
)


def test_higher_is_better() -> None:
    p = QualityPolicy(QualityIndex.VO_FEATURES_MATCHED, Sense.HIGHER_IS_BETTER, 20.0, 100.0, 1.0)
    assert not p.evaluate(10.0).use
    assert p.evaluate(100.0).r_scale == 1.0
    assert p.evaluate(500.0).r_scale == 1.0
    assert p.evaluate(50.0).r_scale == pytest.approx(2.0)


def test_lower_is_better_dop() -> None:
    p = DEFAULT_POLICIES[QualityIndex.GPS_DOP]
    assert p.evaluate(1.5).r_scale == 1.0
    assert p.evaluate(4.0).r_scale == pytest.approx(4.0)  # (4/2)²
    assert p.evaluate(7.0).r_scale == pytest.approx(12.25)  # weighted, not dropped
    assert not p.evaluate(21.0).use  # the gate is only at the extreme


def test_attachment_is_a_pure_gate() -> None:
    p = DEFAULT_POLICIES[QualityIndex.ATTACHMENT]
    assert not p.evaluate(0.1).use
    assert p.evaluate(3.0).use
    assert p.evaluate(3.0).r_scale == 1.0


def test_every_index_has_a_default() -> None:
    assert set(DEFAULT_POLICIES) == set(QualityIndex)


def test_bad_config_and_value() -> None:
    with pytest.raises(ConfigurationError):
        QualityPolicy(QualityIndex.GPS_DOP, Sense.LOWER_IS_BETTER, 2.0, 6.0)
    with pytest.raises(InvalidInputError):
        DEFAULT_POLICIES[QualityIndex.GPS_DOP].evaluate(math.nan)
