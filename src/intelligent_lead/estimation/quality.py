"""Quality indices: how much to trust one measurement update (thesis §3.4).

One interface for every index the thesis names: the serial link's measure of
manipulability (MOM, (3.46)), the force sensor's attachment, GPS dilution of precision
and the visual-odometry feature counts (features extracted, matched, matching error).
A :class:`QualityPolicy` maps a value to a :class:`QualityDecision`: use the update with R
multiplied by a weight ≥ 1, or drop it.

For an index where *higher is better* (MOM, feature counts) the policy drops below
``drop_below`` and inflates R between ``drop_below`` and ``full_trust_at`` as
``(full_trust_at / value)^exponent``; for *lower is better* (DOP, matching error) the
roles mirror. The thesis's remark "higher MOM, lower accuracy" is not followed (docs/errata.md E9):
the encoder error already maps through J in ``R = J Σ_θ Jᵀ``, so MOM is used only to gate
near singular (stretched) poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from intelligent_lead.errors import ConfigurationError, InvalidInputError

__all__ = [
    "DEFAULT_POLICIES",
    "QualityDecision",
    "QualityIndex",
    "QualityPolicy",
    "Sense",
]


class QualityIndex(StrEnum):
    """The quality indices of thesis §3.4."""

    MANIPULABILITY = "manipulability"
    """MOM = √det(J Jᵀ) (3.46) of the serial link's positional Jacobian, m³."""
    ATTACHMENT = "attachment"
    """Force along the lead, N: below the threshold the user has let go."""
    GPS_DOP = "gps_dop"
    """Dilution of precision of a GNSS fix (dimensionless)."""
    VO_FEATURES_EXTRACTED = "vo_features_extracted"
    """Visual odometry: number of corners found (goodFeaturesToTrack)."""
    VO_FEATURES_MATCHED = "vo_features_matched"
    """Visual odometry: number of KLT matches kept by RANSAC."""
    VO_MATCHING_ERROR = "vo_matching_error"
    """Visual odometry: mean ICP/reprojection residual, pixels."""


class Sense(StrEnum):
    """Whether a larger index value means a better measurement."""

    HIGHER_IS_BETTER = "higher_is_better"
    LOWER_IS_BETTER = "lower_is_better"


@dataclass(frozen=True, slots=True)
class QualityDecision:
    """Result of a policy: ``use`` the update with ``r_scale`` (≥ 1), or drop it."""

    use: bool
    r_scale: float
    index: QualityIndex
    value: float


@dataclass(frozen=True, slots=True)
class QualityPolicy:
    """Threshold/weight policy for one quality index.

    Attributes:
        index: which index this policy reads.
        sense: higher or lower is better.
        drop_below: (HIGHER_IS_BETTER) values below this drop the update;
            (LOWER_IS_BETTER) values *above* this drop it.
        full_trust_at: value from which on (beyond, in the good direction) ``r_scale = 1``.
            Equal to ``drop_below`` for a pure drop/keep gate.
        exponent: steepness of the R inflation between the two thresholds.
    """

    index: QualityIndex
    sense: Sense
    drop_below: float
    full_trust_at: float
    exponent: float = 2.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.drop_below, self.full_trust_at, self.exponent)):
            raise ConfigurationError("quality thresholds must be finite")
        good_side = (
            self.full_trust_at >= self.drop_below
            if self.sense is Sense.HIGHER_IS_BETTER
            else self.full_trust_at <= self.drop_below
        )
        if not good_side or self.exponent < 0:
            raise ConfigurationError(
                f"{self.index}: full_trust_at {self.full_trust_at} must lie on the good side of "
                f"drop_below {self.drop_below} ({self.sense}), exponent ≥ 0"
            )

    def evaluate(self, value: float) -> QualityDecision:
        """Decide whether and how strongly to use an update whose index is ``value``."""
        v = float(value)
        if not math.isfinite(v):
            raise InvalidInputError(f"{self.index} value must be finite, got {value!r}")
        if self.sense is Sense.HIGHER_IS_BETTER:
            if v < self.drop_below:
                return QualityDecision(False, math.inf, self.index, v)
            if v >= self.full_trust_at:
                return QualityDecision(True, 1.0, self.index, v)
            ratio = self.full_trust_at / max(v, 1e-300)
        else:
            if v > self.drop_below:
                return QualityDecision(False, math.inf, self.index, v)
            if v <= self.full_trust_at:
                return QualityDecision(True, 1.0, self.index, v)
            ratio = v / max(self.full_trust_at, 1e-300)
        return QualityDecision(True, ratio**self.exponent, self.index, v)


DEFAULT_POLICIES: dict[QualityIndex, QualityPolicy] = {
    # The thesis lead (3 × 0.2 m links): MOM of the positional Jacobian is ~1e-3..1e-2 m³ in
    # ordinary bent poses and → 0 when stretched; drop below 1e-5 m³, full trust from 1e-4.
    QualityIndex.MANIPULABILITY: QualityPolicy(
        QualityIndex.MANIPULABILITY, Sense.HIGHER_IS_BETTER, 1e-5, 1e-4
    ),
    # Attachment: a pull below 0.5 N means the lead is slack or released (pure gate).
    QualityIndex.ATTACHMENT: QualityPolicy(
        QualityIndex.ATTACHMENT, Sense.HIGHER_IS_BETTER, 0.5, 0.5
    ),
    # GPS: DOP ≤ 2 full trust, (DOP/2)² between (variance scales with DOP²); the gate only at
    # the extreme, above 20 (the estimation.gps_ins default).
    QualityIndex.GPS_DOP: QualityPolicy(QualityIndex.GPS_DOP, Sense.LOWER_IS_BETTER, 20.0, 2.0),
    QualityIndex.VO_FEATURES_EXTRACTED: QualityPolicy(
        QualityIndex.VO_FEATURES_EXTRACTED, Sense.HIGHER_IS_BETTER, 50.0, 200.0, 1.0
    ),
    QualityIndex.VO_FEATURES_MATCHED: QualityPolicy(
        QualityIndex.VO_FEATURES_MATCHED, Sense.HIGHER_IS_BETTER, 20.0, 100.0, 1.0
    ),
    QualityIndex.VO_MATCHING_ERROR: QualityPolicy(
        QualityIndex.VO_MATCHING_ERROR, Sense.LOWER_IS_BETTER, 3.0, 1.0
    ),
}
"""Defaults per index (documented per entry); build your own policy to change them."""
