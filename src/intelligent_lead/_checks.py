"""Cheap checks that every message, state and covariance goes through (private).

**Finiteness.** ``np.all(np.isfinite(a))`` costs two numpy calls and a temporary per
check; the filters and the messages run such checks tens of thousands of times per
simulated second on arrays of 3 to 100 elements. A sum of finite values is finite unless
it overflows, so for a small array one Python sum decides the usual case, and only a
non-finite sum (a NaN or an infinity in ``a``, or an overflow) is looked at element by
element: the answer is the same. Larger arrays take numpy's test, whose call overhead no
longer dominates.

**Diagonal covariances.** The skeleton's and most sensors' noise is isotropic: a 3 × 3
diagonal matrix with a non-negative diagonal is symmetric positive semi-definite as it
stands, so the checks that would otherwise take its eigenvalues decide it from six zeros
and three signs (and take the eigenvalues of any other matrix, as before).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["SMALL_ARRAY", "all_finite", "diagonal_non_negative"]

SMALL_ARRAY = 16
"""Up to this many elements a Python sum (or min) of the list beats numpy's calls."""


def all_finite(a: NDArray[np.floating] | NDArray[np.integer]) -> bool:
    """True when every element of the numeric array ``a`` is finite (True when empty)."""
    # Python floats overflow to inf without a warning, where numpy's reduction warns; a
    # vector (the messages' case) needs no ravel
    if a.size <= SMALL_ARRAY and math.isfinite(sum((a if a.ndim == 1 else a.ravel()).tolist())):
        return True
    return bool(np.isfinite(a).all())


def diagonal_non_negative(cov: NDArray[np.floating]) -> bool:
    """True when the 3 × 3 ``cov`` is diagonal with a non-negative diagonal (then it is
    symmetric positive semi-definite); False says nothing either way."""
    (a, b, c), (d, e, f), (g, h, i) = cov.tolist()
    return bool(b == c == d == f == g == h == 0.0 and a >= 0.0 and e >= 0.0 and i >= 0.0)
