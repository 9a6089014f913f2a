"""Extended Kalman filter steps: pure functions on a Gaussian plus a thin stateful wrapper.

Thesis §3.3 (standard steps): ``e = z − h(x)``, ``K = P Hᵀ (H P Hᵀ + R)⁻¹``,
``x += K e`` and, in the Joseph form (docs/errata.md E8),
``P = (I − K H) P (I − K H)ᵀ + K R Kᵀ``. **Erratum followed** (docs/errata.md E7): the thesis
writes ``P = A P Aᵀ + Q`` with the *continuous* Jacobian A; the covariance step needs the
discrete transition ``Φ = I + A dt`` (first order) or ``Φ = expm(A dt)``;
:func:`discretize` gives the exact pair ``(Φ, Q_d)`` by Van Loan's method.

Every update reports its innovation, innovation covariance and squared Mahalanobis
distance. A :class:`Gate` rejects (or down-weights, by inflating R) a measurement whose
Mahalanobis distance exceeds a chi-square quantile. A rejected or invalid call never
modifies the state; the :class:`ExtendedKalmanFilter` wrapper counts every outcome by
measurement name and reason.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from enum import StrEnum
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import InvalidInputError, NotPositiveDefiniteError, TimestampError

__all__ = [
    "ExtendedKalmanFilter",
    "FilterStats",
    "Gate",
    "GateAction",
    "GaussianState",
    "UpdateCounter",
    "UpdateReason",
    "UpdateReport",
    "check_covariance",
    "chi2_threshold",
    "discretize",
    "joseph_step",
    "predict",
    "quick_check_covariance",
    "small_inverse",
    "update",
]

FloatArray = NDArray[np.float64]

_SYMMETRY_RTOL = 1e-8


def _as_matrix(name: str, value: ArrayLike, shape: tuple[int, int]) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise InvalidInputError(f"{name} must have shape {shape}, got {arr.shape}")
    if not all_finite(arr):
        raise InvalidInputError(f"{name} must be finite")
    return arr


def _as_vector(name: str, value: ArrayLike, size: int | None = None) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "(n,)"
        raise InvalidInputError(f"{name} must have shape {want}, got {arr.shape}")
    if not all_finite(arr):
        raise InvalidInputError(f"{name} must be finite, got {arr}")
    return arr


def check_covariance(name: str, P: FloatArray) -> FloatArray:
    """Return ``P`` re-symmetrised, after checking it is symmetric positive definite.

    Args:
        name: what the matrix is, for the error message.
        P: square covariance matrix.

    Returns:
        ``(P + Pᵀ) / 2``.

    Raises:
        NotPositiveDefiniteError: ``P`` is not finite, visibly asymmetric, or has a
            non-positive eigenvalue (Cholesky fails).
    """
    if not all_finite(P):
        raise NotPositiveDefiniteError(f"{name} has non-finite entries")
    if P.shape == (3, 3):
        # the pose filter's and most sensors' size: plain floats, no LAPACK call
        return _check_covariance_3(name, P.tolist())
    scale = float(np.abs(P).max()) if P.size else 0.0
    asym = float(np.abs(P - P.T).max()) if P.size else 0.0
    _check_symmetric(name, asym, scale)
    Ps = 0.5 * (P + P.T)
    try:
        np.linalg.cholesky(Ps)
    except np.linalg.LinAlgError:
        eig = float(np.min(np.linalg.eigvalsh(Ps)))
        raise NotPositiveDefiniteError(
            f"{name} is not positive definite (smallest eigenvalue {eig:.3g})"
        ) from None
    return Ps


def _check_symmetric(name: str, asym: float, scale: float) -> None:
    if asym > _SYMMETRY_RTOL * max(scale, 1e-300) + 1e-300:
        raise NotPositiveDefiniteError(
            f"{name} is not symmetric (max |P − Pᵀ| = {asym:.3g}, max |P| = {scale:.3g})"
        )


def _check_covariance_3(name: str, rows: list[list[float]]) -> FloatArray:
    """:func:`check_covariance` of a finite 3 × 3 matrix given as rows of floats.

    The same tests in scalars: the symmetry tolerance, then the pivots of the Cholesky
    factorisation ``Ps = L Lᵀ`` (all positive exactly when ``Ps`` is positive definite)."""
    (a, b, c), (d, e, f), (g, h, i) = rows
    scale = max(abs(a), abs(b), abs(c), abs(d), abs(e), abs(f), abs(g), abs(h), abs(i))
    _check_symmetric(name, max(abs(b - d), abs(c - g), abs(f - h)), scale)
    b = d = 0.5 * (b + d)
    c = g = 0.5 * (c + g)
    f = h = 0.5 * (f + h)
    Ps = np.array([[a, b, c], [d, e, f], [g, h, i]], dtype=np.float64)
    # Cholesky pivots: a, e − l₁₀², i − l₂₀² − l₂₁²
    if a > 0.0:
        l10 = b / math.sqrt(a)
        l20 = c / math.sqrt(a)
        p1 = e - l10 * l10
        if p1 > 0.0 and i - l20 * l20 - ((f - l20 * l10) / math.sqrt(p1)) ** 2 > 0.0:
            return Ps
    eig = float(np.linalg.eigvalsh(Ps).min())
    raise NotPositiveDefiniteError(
        f"{name} is not positive definite (smallest eigenvalue {eig:.3g})"
    )


@dataclass(frozen=True, slots=True, eq=False)
class GaussianState:
    """A Gaussian belief: mean ``x`` (n,) and covariance ``P`` (n, n), units of the model.

    The constructor validates shape and finiteness, checks ``P`` symmetric positive
    definite and stores read-only symmetrised copies.
    """

    x: FloatArray
    P: FloatArray

    def __post_init__(self) -> None:
        x = _as_vector("x", self.x).copy()
        P = _as_matrix("P", self.P, (x.size, x.size))
        P = check_covariance("P", P)  # a new array: the symmetrised copy
        x.flags.writeable = False
        P.flags.writeable = False
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "P", P)

    @property
    def dim(self) -> int:
        """State dimension n."""
        return int(self.x.size)


class GateAction(StrEnum):
    """What a :class:`Gate` does with a measurement beyond its threshold."""

    REJECT = "reject"
    """Drop the measurement; the state is unchanged."""
    INFLATE = "inflate"
    """Inflate the innovation covariance by κ = d²/threshold, so the distance equals the
    threshold: ``R → κ R + (κ − 1) H P Hᵀ`` (a robust, Huber-like update)."""


class UpdateReason(StrEnum):
    """Outcome of a measurement update."""

    ACCEPTED = "accepted"
    INFLATED = "inflated"
    """Accepted with R inflated by the gate."""
    GATED = "gated"
    """Rejected: Mahalanobis distance above the chi-square threshold."""
    QUALITY = "quality"
    """Dropped by a quality index (manipulability, DOP, attachment, ...)."""
    OUT_OF_ORDER = "out_of_order"
    """Dropped: the measurement's time is before the filter's time."""
    NOT_INITIALIZED = "not_initialized"
    """Dropped: the filter has no state yet."""
    DYNAMIC = "dynamic"
    """Dropped: accelerometer not usable as a gravity reference (|f| far from g)."""
    SINGULAR = "singular"
    """Dropped: the measurement model is singular here (e.g. pitch at ±90°)."""


# scipy.stats.chi2.ppf(probability, dof) (scipy 1.17.1) for the gates the package ships, dof
# 1–7: importing scipy.stats costs ≈ 0.7 s, more than a short simulation run. Checked
# against scipy in tests/estimation/test_ekf_fastpaths.py.
_CHI2_TABLE: dict[float, tuple[float, ...]] = {
    0.9973: (
        8.999861956749672,
        11.82900701194368,
        14.1562525005409,
        16.251171152210564,
        18.205136741736066,
        20.061901972375512,
        21.84639107125362,
    ),
    0.999: (
        10.827566170662733,
        13.815510557964274,
        16.26623619623813,
        18.46682695290317,
        20.515005652432873,
        22.457744484825323,
        24.321886347856854,
    ),
    0.9999: (
        15.136705226623606,
        18.420680743952584,
        21.107513466160444,
        23.512742444991076,
        25.74483195905612,
        27.85634123601417,
        29.87750390922517,
    ),
    0.99999: (
        19.511420964666268,
        23.02585092994956,
        25.90174974567149,
        28.473255424015775,
        30.85618994044592,
        33.10705681683927,
        35.25853642149138,
    ),
}


@lru_cache(maxsize=256)
def chi2_threshold(probability: float, dof: int) -> float:
    """Chi-square quantile ``χ²_dof⁻¹(probability)`` (cached; scipy.stats.chi2.ppf).

    The shipped gates' values (probabilities 0.9973, 0.999, 0.9999, 0.99999; dof 1–7) come
    from a table of scipy's values, so that no run pays for importing scipy.stats.

    Args:
        probability: in (0, 1), e.g. 0.9973 for a "3-σ" gate.
        dof: degrees of freedom (measurement dimension), ≥ 1.
    """
    if not (0.0 < probability < 1.0) or dof < 1:
        raise InvalidInputError(f"need 0 < probability < 1 and dof ≥ 1, got {probability}, {dof}")
    row = _CHI2_TABLE.get(probability)
    if row is not None and dof <= len(row):
        return row[dof - 1]
    from scipy.stats import chi2

    return float(chi2.ppf(probability, dof))


@dataclass(frozen=True, slots=True)
class Gate:
    """Chi-square innovation gate (Mahalanobis distance test).

    Attributes:
        probability: probability mass inside the gate; the threshold is the chi-square
            quantile for the measurement's dimension.
        action: reject the measurement or inflate its R.
    """

    probability: float = 0.9973
    action: GateAction = GateAction.REJECT

    def __post_init__(self) -> None:
        if not (0.0 < self.probability < 1.0):
            raise InvalidInputError(f"gate probability must be in (0, 1), got {self.probability}")

    def threshold(self, dof: int) -> float:
        """Squared Mahalanobis threshold for a measurement of dimension ``dof``."""
        return chi2_threshold(self.probability, dof)


@dataclass(frozen=True, slots=True, eq=False)
class UpdateReport:
    """What a measurement update did.

    Attributes:
        accepted: True when the state was updated.
        innovation: ``z − h(x)`` (m,), with angle components wrapped where requested.
        innovation_cov: ``S = H P Hᵀ + R`` (m, m) with the R actually used.
        mahalanobis2: ``eᵀ S⁻¹ e`` with the *nominal* R (before gate inflation).
        reason: outcome.
        name: measurement name (for counters).
        r_scale: factor applied to R (1 when not weighted or inflated).
    """

    accepted: bool
    innovation: FloatArray
    innovation_cov: FloatArray
    mahalanobis2: float
    reason: UpdateReason
    name: str = ""
    r_scale: float = 1.0

    @staticmethod
    def dropped(reason: UpdateReason, dim: int, name: str = "") -> UpdateReport:
        """A report for a measurement dropped before its innovation could be formed."""
        return UpdateReport(
            accepted=False,
            innovation=np.full(dim, np.nan),
            innovation_cov=np.full((dim, dim), np.nan),
            mahalanobis2=math.nan,
            reason=reason,
            name=name,
        )


def predict(state: GaussianState, x_new: ArrayLike, Phi: ArrayLike, Q: ArrayLike) -> GaussianState:
    """Time update: mean from the (nonlinear) model, ``P = Φ P Φᵀ + Q_d``.

    Args:
        state: prior belief.
        x_new: propagated mean f(x) (n,), computed by the caller's model.
        Phi: discrete state transition (n, n), ``I + A dt`` or :func:`discretize`.
        Q: discrete process noise (n, n), symmetric positive semi-definite.

    Returns:
        The predicted belief (covariance checked symmetric positive definite).
    """
    n = state.dim
    xn = _as_vector("x_new", x_new, n)
    F = _as_matrix("Phi", Phi, (n, n))
    Qd = _as_matrix("Q", Q, (n, n))
    P = F @ state.P @ F.T + Qd
    return GaussianState(xn, P)


def _wrap_indices(e: FloatArray, wrap: tuple[int, ...]) -> FloatArray:
    if wrap:
        e = e.copy()
        idx = list(wrap)
        e[idx] = np.mod(e[idx] + np.pi, 2.0 * np.pi) - np.pi
    return e


def update(
    state: GaussianState,
    z: ArrayLike,
    h_x: ArrayLike,
    H: ArrayLike,
    R: ArrayLike,
    *,
    gate: Gate | None = None,
    r_scale: float = 1.0,
    wrap: tuple[int, ...] = (),
    name: str = "",
) -> tuple[GaussianState, UpdateReport]:
    """Measurement update in Joseph form (thesis §3.3 standard steps, docs/errata.md E8).

    Args:
        state: prior belief.
        z: measurement (m,).
        h_x: predicted measurement h(x) (m,).
        H: output Jacobian ∂h/∂x (m, n).
        R: measurement noise covariance (m, m), symmetric positive definite.
        gate: optional chi-square gate.
        r_scale: quality weight: R is multiplied by it (≥ 1 trusts the measurement less).
        wrap: indices of angle components (rad) whose innovation is wrapped to (−π, π].
        name: measurement name carried into the report.

    Returns:
        ``(posterior, report)``; on rejection the posterior *is* ``state``.

    Raises:
        InvalidInputError: wrong shapes or non-finite inputs (the state is untouched).
        NotPositiveDefiniteError: R or the result is not symmetric positive definite.
    """
    n = state.dim
    zv = _as_vector("z", z)
    m = zv.size
    hx = _as_vector("h_x", h_x, m)
    Hm = _as_matrix("H", H, (m, n))
    Rm = check_covariance("R", _as_matrix("R", R, (m, m)))
    if not (math.isfinite(r_scale) and r_scale > 0):
        raise InvalidInputError(f"r_scale must be positive and finite, got {r_scale}")
    e = _wrap_indices(zv - hx, wrap)
    PHt = state.P @ Hm.T
    S0 = Hm @ PHt
    S = S0 + r_scale * Rm
    d2 = float(e @ np.linalg.solve(S, e))
    scale = r_scale
    reason = UpdateReason.ACCEPTED
    if gate is not None:
        thr = gate.threshold(m)
        if d2 > thr:
            if gate.action is GateAction.REJECT:
                return state, UpdateReport(False, e, S, d2, UpdateReason.GATED, name, r_scale)
            # Inflate so that the distance equals the threshold (a robust, Huber-like
            # update): S → κ S with κ = d²/threshold, i.e. R → κ R + (κ − 1) H P Hᵀ.
            kappa = d2 / thr
            scale = r_scale * kappa
            S = kappa * S
            reason = UpdateReason.INFLATED
            x, P = joseph_step(state.x, state.P, e, Hm, S - S0, PHt, S)
            return GaussianState(x, P), UpdateReport(True, e, S, d2, reason, name, scale)
    x, P = joseph_step(state.x, state.P, e, Hm, scale * Rm, PHt, S)
    return GaussianState(x, P), UpdateReport(True, e, S, d2, reason, name, scale)


def joseph_step(
    x: FloatArray,
    P: FloatArray,
    e: FloatArray,
    H: FloatArray,
    R: FloatArray,
    PHt: FloatArray | None = None,
    S: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Unchecked Joseph-form update core (the filters' hot path; callers validate inputs).

    ``K = P Hᵀ S⁻¹``, ``x⁺ = x + K e``, ``P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ``,
    re-symmetrised. ``PHt`` and ``S`` may be passed when already computed.

    Raises:
        NotPositiveDefiniteError: the result has a non-positive or non-finite diagonal.
    """
    if PHt is None:
        PHt = P @ H.T
    if S is None:
        S = H @ PHt + R
    K = PHt @ small_inverse(S)
    I_KH = _eye(x.size) - K @ H
    Pn = I_KH @ P @ I_KH.T + K @ R @ K.T
    return x + K @ e, quick_check_covariance(0.5 * (Pn + Pn.T))


@lru_cache(maxsize=32)
def _eye_cached(n: int) -> FloatArray:
    eye = np.eye(n)
    eye.flags.writeable = False
    return eye


def _eye(n: int) -> FloatArray:
    return _eye_cached(n)


def small_inverse(S: FloatArray) -> FloatArray:
    """Inverse of a small symmetric positive-definite matrix (closed form up to 3 × 3).

    Positive definiteness is checked with Sylvester's criterion (leading minors > 0).

    The filters invert innovation covariances of size 1–3 hundreds of times a second;
    cofactors in plain floats avoid LAPACK's call overhead. Larger sizes use
    ``np.linalg.inv``.

    Raises:
        NotPositiveDefiniteError: the determinant is not positive.
    """
    m = S.shape[0]
    if m > 3:
        return np.asarray(np.linalg.inv(S), dtype=np.float64)
    if m == 1:
        s = float(S[0, 0])
        if not s > 0:
            raise NotPositiveDefiniteError(f"innovation variance {s} is not positive")
        return np.array([[1.0 / s]])
    if m == 2:
        (a, b), (c, d) = S.tolist()
        det = a * d - b * c
        if not (a > 0 and det > 0):  # Sylvester's criterion
            raise NotPositiveDefiniteError(f"innovation covariance determinant {det} ≤ 0")
        return np.array([[d / det, -b / det], [-c / det, a / det]])
    (a, b, c), (d, e, f), (g, h, i) = S.tolist()
    A = e * i - f * h
    B = f * g - d * i
    C = d * h - e * g
    det = a * A + b * B + c * C
    if not (a > 0 and a * e - b * d > 0 and det > 0):  # Sylvester's criterion
        raise NotPositiveDefiniteError(f"innovation covariance determinant {det} ≤ 0")
    r = 1.0 / det
    return np.array(
        [
            [A * r, (c * h - b * i) * r, (b * f - c * e) * r],
            [B * r, (a * i - c * g) * r, (c * d - a * f) * r],
            [C * r, (b * g - a * h) * r, (a * e - b * d) * r],
        ]
    )


def quick_check_covariance(P: FloatArray, name: str = "P") -> FloatArray:
    """Cheap per-step sanity check of a symmetrised covariance: finite, positive diagonal.

    A full Cholesky test is :func:`check_covariance`; this O(n) check is what the
    high-rate filters run every step.
    """
    d = P.diagonal()
    # The sum is NaN/inf exactly when an entry is (barring overflow, which is as bad).
    if not (min(d.tolist()) > 0.0 and math.isfinite(P.sum())):
        raise NotPositiveDefiniteError(
            f"{name} lost positive definiteness (diagonal {np.array2string(d, precision=3)})"
        )
    return P


def discretize(A: ArrayLike, Q_c: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact discretisation of ``x' = A x + w``, ``E[w wᵀ] = Q_c δ(t)`` (Van Loan 1978).

    Builds ``M = [[−A, Q_c], [0, Aᵀ]] dt``; with ``E = expm(M)``, ``Φ = E₂₂ᵀ`` and
    ``Q_d = Φ E₁₂``. Used instead of the thesis's ``P = A P Aᵀ + Q`` (docs/errata.md E7).

    Args:
        A: continuous system matrix (n, n), 1/s.
        Q_c: continuous white-noise spectral density (n, n), state units² per s.
        dt: step, s (≥ 0).

    Returns:
        ``(Φ, Q_d)``, both (n, n); Q_d is symmetrised.
    """
    from scipy.linalg import expm

    Am = np.asarray(A, dtype=np.float64)
    if Am.ndim != 2 or Am.shape[0] != Am.shape[1]:
        raise InvalidInputError(f"A must be square, got {Am.shape}")
    n = Am.shape[0]
    Qc = _as_matrix("Q_c", Q_c, (n, n))
    if not np.all(np.isfinite(Am)):
        raise InvalidInputError("A must be finite")
    if not (math.isfinite(dt) and dt >= 0):
        raise InvalidInputError(f"dt must be finite and non-negative, got {dt}")
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -Am
    M[:n, n:] = Qc
    M[n:, n:] = Am.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


@dataclass(frozen=True, slots=True)
class FilterStats:
    """Snapshot of a filter's counters.

    Attributes:
        predictions: number of time updates.
        accepted: measurement name → number of accepted updates (inflated ones included).
        rejected: (measurement name, reason) → number of rejected or dropped updates.
    """

    predictions: int = 0
    accepted: dict[str, int] = field(default_factory=dict)
    rejected: dict[tuple[str, UpdateReason], int] = field(default_factory=dict)

    @property
    def total_rejected(self) -> int:
        """All rejected and dropped measurements."""
        return sum(self.rejected.values())

    @property
    def total_accepted(self) -> int:
        """All accepted measurements."""
        return sum(self.accepted.values())


class UpdateCounter:
    """Mutable counters behind :class:`FilterStats` (shared by the filters of this package)."""

    __slots__ = ("_accepted", "_rejected", "predictions")

    def __init__(self) -> None:
        self.predictions = 0
        self._accepted: Counter[str] = Counter()
        self._rejected: Counter[tuple[str, UpdateReason]] = Counter()

    def record(self, report: UpdateReport) -> None:
        """Count one update outcome."""
        if report.accepted:
            self._accepted[report.name] += 1
        else:
            self._rejected[(report.name, report.reason)] += 1

    def record_accept(self, name: str) -> None:
        """Count an accepted measurement without a report."""
        self._accepted[name] += 1

    def drop(self, name: str, reason: UpdateReason) -> None:
        """Count a measurement dropped without a report."""
        self._rejected[(name, reason)] += 1

    def copy(self) -> UpdateCounter:
        """An independent copy of the counters."""
        other = UpdateCounter()
        other.predictions = self.predictions
        # dict.update: Counter.copy's generic mapping path costs more than the copy (the
        # lead EKF's checkpoints copy its counters many times a second)
        dict.update(other._accepted, self._accepted)
        dict.update(other._rejected, self._rejected)
        return other

    def snapshot(self) -> FilterStats:
        """Frozen copy of the counters."""
        return FilterStats(self.predictions, dict(self._accepted), dict(self._rejected))


class ExtendedKalmanFilter:
    """Stateful wrapper over :func:`predict` and :func:`update` with time and counters.

    Args:
        initial: initial belief.
        t0: time of ``initial``, s (None: the first timestamped call sets it).
    """

    def __init__(self, initial: GaussianState, t0: float | None = None) -> None:
        self._state = initial
        self._t = None if t0 is None else float(t0)
        self._counter = UpdateCounter()

    @property
    def state(self) -> GaussianState:
        """Current belief."""
        return self._state

    @property
    def t(self) -> float | None:
        """Time of the current belief, s (None before the first timestamped call)."""
        return self._t

    @property
    def stats(self) -> FilterStats:
        """Counters of predictions and of accepted/rejected updates."""
        return self._counter.snapshot()

    def _check_time(self, t: float | None) -> None:
        if t is not None and not math.isfinite(t):
            raise InvalidInputError(f"time must be finite, got {t}")

    def predict(
        self, x_new: ArrayLike, Phi: ArrayLike, Q: ArrayLike, t: float | None = None
    ) -> None:
        """Time update (see :func:`predict`) to time ``t``, s.

        Raises:
            TimestampError: ``t`` is before the filter's time (the state is untouched).
        """
        self._check_time(t)
        if t is not None and self._t is not None and t < self._t:
            raise TimestampError(f"predict to t = {t} before the filter's time {self._t}")
        self._state = predict(self._state, x_new, Phi, Q)
        if t is not None:
            self._t = float(t)
        self._counter.predictions += 1

    def update(
        self,
        z: ArrayLike,
        h_x: ArrayLike,
        H: ArrayLike,
        R: ArrayLike,
        *,
        name: str = "",
        gate: Gate | None = None,
        r_scale: float = 1.0,
        wrap: tuple[int, ...] = (),
        t: float | None = None,
    ) -> UpdateReport:
        """Measurement update (see :func:`update`); counted by ``name`` and outcome.

        A measurement timed before the filter's time is dropped and counted
        (``OUT_OF_ORDER``); invalid input raises :class:`InvalidInputError`. Neither
        modifies the state.
        """
        self._check_time(t)
        if t is not None and self._t is not None and t < self._t:
            report = UpdateReport.dropped(UpdateReason.OUT_OF_ORDER, int(np.size(z)), name)
            self._counter.record(report)
            return report
        new, report = update(
            self._state, z, h_x, H, R, gate=gate, r_scale=r_scale, wrap=wrap, name=name
        )
        self._state = new
        self._counter.record(report)
        return report
