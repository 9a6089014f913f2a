"""A finiteness test for the simulator's per-tick input checks.

``np.all(np.isfinite(a))`` costs a few microseconds on a 4 × 4 pose, and the physics
checks a dozen poses and vectors per 4 ms tick. The sum of finite values is finite (a
NaN or an infinity propagates, ``inf − inf`` is NaN), so one reduction settles the common
case; only a non-finite sum (a NaN, an infinity, or finite values that overflow) needs the
element-wise test.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["all_finite"]


def all_finite(a: NDArray[np.float64]) -> bool:
    """True when every element of ``a`` is finite (same answer as ``np.isfinite(a).all()``)."""
    return math.isfinite(a.sum()) or bool(np.isfinite(a).all())
