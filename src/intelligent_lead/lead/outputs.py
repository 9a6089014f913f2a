"""The Intelligent Lead's output algorithm: O_D, O_S and O_T from wrist and body (thesis §4.1).

Inputs are points in ``lead_base`` (x right, y forward, z up, metres): the fused wrist
``p_H``, the skeleton's left and right shoulders ``p_SL``, ``p_SR`` and torso ``p_T``. The
user stands behind the robot and faces forward (+y). Equations (thesis §4.1):

- (4.1) ``D_SH = ‖p_H − p_S‖`` with ``p_S`` the shoulder of the arm that holds the lead;
- (4.2) elbow flexion ``θ_E = π − acos((L_UA² + L_LA² − D_SH²) / (2 L_UA L_LA))`` (the
  thesis writes ``π ± acos``; we take the branch that is 0 for a straight arm);
- (4.3) ``θ_V`` = angle between the chest normal n and ``p_H − p_S``;
- (4.4) ``θ_H`` = angle at ``p_S`` between the other shoulder and the wrist;
- (4.5) **erratum:** ``n = (p_SL − p_T) × (p_SR − p_T)`` (the printed determinant uses
  ``p_H`` as a point and drops a minus sign). For a user upright behind the robot this
  cross product points along +y, from the chest toward the robot;
- gate: O_S and O_T pass only when ``θ_V < 45°`` and ``p_H.z > p_T.z``;
- (4.6) default trims ``TRIM_SPEED = √(L_UA² + L_LA²)``, ``TRIM_TURN = π/2``;
- (4.7) ``O_S = D_SH − TRIM_SPEED`` (positive: pushed forward = faster);
- (4.8) **sign differs from the print:** ``O_T = TRIM_TURN − θ_H`` for a right-handed user.
  Moving the right wrist to the user's left (−x) closes the angle toward the left shoulder,
  so θ_H falls below π/2; the README's convention (positive O_T = turn left) needs the
  minus. A left-handed user's θ_H is measured at the left shoulder from the right one and
  grows when the wrist moves left, so there ``O_T = θ_H − TRIM_TURN`` (the printed sign);
- (4.9) ``O_D = ‖p_SL + p_SR + p_T‖ / 3``: the distance of the body centroid from the
  lead base origin, output whether the gate is open or not.

Degenerate geometry (coincident points, collinear shoulders and torso, wrist at the
shoulder) gives a result with ``valid=False`` and :attr:`GateReason.INVALID_GEOMETRY`:
commands are exactly 0, angles NaN, O_D still given. Non-finite or wrongly shaped inputs
raise :class:`~intelligent_lead.errors.InvalidInputError`.

Uncertainty: first-order propagation ``σ² = J Σ Jᵀ`` with the analytic Jacobians of
:func:`output_jacobian` (inputs independent, one 3×3 covariance per point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._checks import all_finite, diagonal_non_negative
from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.messages import GateReason, Handedness, check_vector

__all__ = [
    "DEFAULT_FOREARM",
    "DEFAULT_UPPER_ARM",
    "ArmLengths",
    "BodyCovariances",
    "Handedness",
    "NormalOrientation",
    "OutputConfig",
    "OutputValues",
    "Trims",
    "capture_trims",
    "compute_outputs",
    "elbow_angle",
    "output_jacobian",
    "shoulder_wrist_from_elbow",
]

FloatArray = NDArray[np.float64]

DEFAULT_UPPER_ARM = 0.30
"""L_UA of an adult, m: the lead's assumed upper arm and the simulated user's."""
DEFAULT_FOREARM = 0.27
"""L_LA of an adult, m: the lead's assumed forearm and the simulated user's."""


class NormalOrientation(Enum):
    """How the body-plane normal n of (4.5) is oriented."""

    CHEST = "chest"
    """``(p_SL − p_T) × (p_SR − p_T)`` as is: the anatomical chest direction. A tracker that
    swaps left and right makes n point backwards, θ_V > 90° and the gate closes (safe)."""
    TOWARD_LEAD_BASE = "toward_lead_base"
    """Flip n when it points away from the lead base origin."""


@dataclass(frozen=True, slots=True)
class ArmLengths:
    """The user's arm segment lengths.

    Attributes:
        upper_arm: L_UA, shoulder to elbow, m (> 0).
        forearm: L_LA, elbow to wrist, m (> 0).
    """

    upper_arm: float = DEFAULT_UPPER_ARM
    forearm: float = DEFAULT_FOREARM

    def __post_init__(self) -> None:
        for name in ("upper_arm", "forearm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be positive and finite, got {value!r}")


@dataclass(frozen=True, slots=True)
class Trims:
    """Trim values subtracted from D_SH and θ_H (thesis (4.6)–(4.8)).

    Attributes:
        speed: TRIM_SPEED, m.
        turn: TRIM_TURN, rad.
    """

    speed: float
    turn: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and math.isfinite(self.turn)):
            raise InvalidInputError(f"trims must be finite, got {self.speed!r}, {self.turn!r}")

    @classmethod
    def default(cls, arms: ArmLengths) -> Trims:
        """Thesis (4.6): ``TRIM_SPEED = √(L_UA² + L_LA²)``, ``TRIM_TURN = π/2``."""
        return cls(speed=math.hypot(arms.upper_arm, arms.forearm), turn=math.pi / 2)  # (4.6)


@dataclass(frozen=True, slots=True)
class OutputConfig:
    """Parameters of the output algorithm.

    Attributes:
        handedness: the hand on the lead; LEFT mirrors every side-dependent term.
        bend_threshold: θ_V at or above which the user counts as bent over, rad (thesis 45°).
        wrist_height_margin: the wrist must be this far above the torso, m (thesis 0).
        min_segment: shortest shoulder width, torso–shoulder and shoulder–wrist segment, m.
        min_sine: smallest sine of the shoulder–torso angle (collinearity test).
        normal_orientation: orientation rule of n (4.5).
    """

    handedness: Handedness = Handedness.RIGHT
    bend_threshold: float = math.pi / 4
    wrist_height_margin: float = 0.0
    min_segment: float = 1e-3
    min_sine: float = 1e-3
    normal_orientation: NormalOrientation = NormalOrientation.CHEST

    def __post_init__(self) -> None:
        if not (0.0 < self.bend_threshold <= math.pi):
            raise ConfigurationError(f"bend_threshold must be in (0, π], got {self.bend_threshold}")
        if not math.isfinite(self.wrist_height_margin):
            raise ConfigurationError("wrist_height_margin must be finite")
        if not (self.min_segment > 0 and 0 < self.min_sine < 1):
            raise ConfigurationError("min_segment must be > 0 and min_sine in (0, 1)")


def _checked_covariance(name: str, value: object) -> FloatArray:
    """A copy of ``value`` if it is a finite, symmetric PSD 3 × 3 matrix, else raise."""
    cov = np.asarray(value, dtype=np.float64)
    if cov.shape != (3, 3) or not all_finite(cov):
        raise InvalidInputError(f"{name} covariance must be a finite 3×3 matrix")
    if not diagonal_non_negative(cov):  # else symmetric PSD as it stands
        scale = max(float(np.abs(cov).max()), 1e-300)
        asym = float(np.abs(cov - cov.T).max())
        if asym > 1e-9 * scale or float(np.linalg.eigvalsh(cov)[0]) < -1e-12 * scale:
            raise InvalidInputError(f"{name} covariance must be symmetric positive semidefinite")
    out: FloatArray = cov.copy()
    return out


@dataclass(frozen=True, slots=True, eq=False)
class BodyCovariances:
    """Position covariances of the four input points, m², lead_base; assumed independent."""

    wrist: FloatArray
    left_shoulder: FloatArray
    right_shoulder: FloatArray
    torso: FloatArray

    def __post_init__(self) -> None:
        for name in ("wrist", "left_shoulder", "right_shoulder", "torso"):
            object.__setattr__(self, name, _checked_covariance(name, getattr(self, name)))

    @classmethod
    def _with_body(cls, wrist: object, body: BodyCovariances) -> BodyCovariances:
        """Private: ``wrist`` checked as the constructor checks it, the body's three
        covariances taken from ``body`` (checked when it was made; arrays are shared)."""
        out = object.__new__(cls)
        object.__setattr__(out, "wrist", _checked_covariance("wrist", wrist))
        object.__setattr__(out, "left_shoulder", body.left_shoulder)
        object.__setattr__(out, "right_shoulder", body.right_shoulder)
        object.__setattr__(out, "torso", body.torso)
        return out

    @classmethod
    def isotropic(cls, wrist_std: float, body_std: float) -> BodyCovariances:
        """Diagonal covariances: ``wrist_std`` for the wrist, ``body_std`` for the rest, m."""
        w = np.eye(3) * wrist_std**2
        b = np.eye(3) * body_std**2
        return cls(wrist=w, left_shoulder=b, right_shoulder=b.copy(), torso=b.copy())

    def stacked(self) -> FloatArray:
        """The 12×12 block-diagonal covariance in the order wrist, SL, SR, torso."""
        out = np.zeros((12, 12))
        for k, cov in enumerate((self.wrist, self.left_shoulder, self.right_shoulder, self.torso)):
            out[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = cov
        return out


@dataclass(frozen=True, slots=True)
class OutputValues:
    """Result of :func:`compute_outputs`.

    Attributes:
        valid: False when the geometry is degenerate (then the angles are NaN).
        gate_open: O_S/O_T pass the gate.
        reason: OPEN, or why the commands are zero.
        user_distance: O_D (4.9), m.
        speed_command: O_S (4.7), m; 0 when gated. Positive = faster.
        turn_command: O_T (4.8), rad; 0 when gated. Positive = turn left.
        speed_raw, turn_raw: O_S and O_T before the gate (NaN when invalid).
        theta_v, theta_h, theta_e: θ_V (4.3), θ_H (4.4), θ_E (4.2), rad.
        shoulder_wrist: D_SH (4.1), m.
        elbow_clipped: the law-of-cosines argument of (4.2) left [−1, 1] (arm lengths too
            short or too long for D_SH) and was clipped.
        user_distance_std, speed_raw_std, turn_raw_std: 1-σ, first order (NaN without
            covariances).
    """

    valid: bool
    gate_open: bool
    reason: GateReason
    user_distance: float
    speed_command: float
    turn_command: float
    speed_raw: float = math.nan
    turn_raw: float = math.nan
    theta_v: float = math.nan
    theta_h: float = math.nan
    theta_e: float = math.nan
    shoulder_wrist: float = math.nan
    elbow_clipped: bool = False
    user_distance_std: float = math.nan
    speed_raw_std: float = math.nan
    turn_raw_std: float = math.nan

    @property
    def speed_command_std(self) -> float:
        """1-σ of :attr:`speed_command`: 0 when gated (the command is exactly 0)."""
        return self.speed_raw_std if self.gate_open else 0.0

    @property
    def turn_command_std(self) -> float:
        """1-σ of :attr:`turn_command`: 0 when gated."""
        return self.turn_raw_std if self.gate_open else 0.0


def shoulder_wrist_from_elbow(theta_e: float, arms: ArmLengths) -> float:
    """D_SH from the elbow flexion θ_E, inverse of (4.2): √(L_UA² + L_LA² + 2 L_UA L_LA cos θ_E).

    Args:
        theta_e: elbow flexion, rad (0 = straight arm).
        arms: arm lengths, m.

    Returns:
        Shoulder–wrist distance, m.
    """
    a, b = arms.upper_arm, arms.forearm
    return math.sqrt(max(a * a + b * b + 2.0 * a * b * math.cos(theta_e), 0.0))  # (4.2)


def elbow_angle(shoulder_wrist: float, arms: ArmLengths) -> tuple[float, bool]:
    """Elbow flexion θ_E from D_SH by the law of cosines, thesis (4.2).

    ``θ_E = π − acos((L_UA² + L_LA² − D_SH²) / (2 L_UA L_LA))``: 0 for a straight arm. The
    thesis's ``π ± acos`` names both branches; an elbow bends one way, so we keep ``−``.

    Args:
        shoulder_wrist: D_SH, m.
        arms: arm lengths, m.

    Returns:
        (θ_E in [0, π], rad; True when the cosine left [−1, 1] and was clipped).
    """
    l_ua, l_la = arms.upper_arm, arms.forearm
    cos_inner = (l_ua**2 + l_la**2 - shoulder_wrist**2) / (2.0 * l_ua * l_la)
    clipped = not (-1.0 <= cos_inner <= 1.0)
    return math.pi - math.acos(min(max(cos_inner, -1.0), 1.0)), clipped  # (4.2)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """a × b for 3-vectors (numpy's general cross is slow on single vectors)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _norm(v: FloatArray) -> float:
    return math.sqrt(float(v @ v))


def _angle(u: FloatArray, v: FloatArray) -> float:
    """Angle between two non-zero vectors, rad in [0, π] (atan2 form, exact near 0 and π)."""
    return math.atan2(_norm(_cross(u, v)), float(u @ v))


def _sides(
    left_shoulder: FloatArray, right_shoulder: FloatArray, config: OutputConfig
) -> tuple[FloatArray, FloatArray, float]:
    """(arm-side shoulder, other shoulder, sign of (4.8)) for the configured handedness."""
    if config.handedness is Handedness.RIGHT:
        return right_shoulder, left_shoulder, -1.0
    return left_shoulder, right_shoulder, 1.0


def _body_normal(
    left_shoulder: FloatArray, right_shoulder: FloatArray, torso: FloatArray, config: OutputConfig
) -> FloatArray | None:
    """Unit normal n of (4.5) (erratum form), or None when the points are degenerate."""
    a = left_shoulder - torso
    b = right_shoulder - torso
    na, nb = _norm(a), _norm(b)
    if na < config.min_segment or nb < config.min_segment:
        return None
    n = _cross(a, b)  # (4.5)
    nn = _norm(n)
    if nn < config.min_sine * na * nb:
        return None
    n = n / nn
    if config.normal_orientation is NormalOrientation.TOWARD_LEAD_BASE:
        centroid = (left_shoulder + right_shoulder + torso) / 3.0
        if float(np.dot(n, -centroid)) < 0.0:
            n = -n
    return n


def output_jacobian(
    wrist: FloatArray,
    left_shoulder: FloatArray,
    right_shoulder: FloatArray,
    torso: FloatArray,
    config: OutputConfig | None = None,
) -> FloatArray:
    """Analytic Jacobian of ``[O_D, O_S, O_T]`` (ungated) w.r.t. ``[p_H, p_SL, p_SR, p_T]``.

    Rows: O_D (4.9), O_S (4.7), O_T (4.8); columns: the 12 input coordinates, m, lead_base.
    With ``s = p_SL + p_SR + p_T``: ``∂O_D/∂p = sᵀ / (3‖s‖)`` for each body point. With
    ``b = p_H − p_S``: ``∂O_S/∂p_H = b̂ᵀ = −∂O_S/∂p_S``. With ``a = p_O − p_S`` and the
    angle θ_H between a and b: ``∂θ/∂a = −(b̂ − cos θ â)/(‖a‖ sin θ)``, likewise for b,
    and ``∂θ/∂p_S = −∂θ/∂a − ∂θ/∂b``. Rows that are undefined (``s = 0``, ``sin θ_H = 0``)
    are NaN.

    Args:
        wrist, left_shoulder, right_shoulder, torso: (3,) points, m, lead_base.
        config: handedness (which shoulder is the arm's, sign of (4.8)).

    Returns:
        (3, 12) array.
    """
    cfg = config if config is not None else OutputConfig()
    p_h = np.asarray(wrist, dtype=np.float64)
    p_sl = np.asarray(left_shoulder, dtype=np.float64)
    p_sr = np.asarray(right_shoulder, dtype=np.float64)
    p_t = np.asarray(torso, dtype=np.float64)
    jac = np.full((3, 12), np.nan)
    s = p_sl + p_sr + p_t
    ns = _norm(s)
    if ns > 0.0:
        g = s / (3.0 * ns)
        jac[0] = np.concatenate([np.zeros(3), g, g, g])
    arm, other, sign = _sides(p_sl, p_sr, cfg)
    arm_slot = 6 if cfg.handedness is Handedness.RIGHT else 3
    other_slot = 3 if cfg.handedness is Handedness.RIGHT else 6
    b = p_h - arm
    a = other - arm
    nb, na = _norm(b), _norm(a)
    if nb > 0.0:
        row = np.zeros(12)
        row[0:3] = b / nb
        row[arm_slot : arm_slot + 3] = -b / nb
        jac[1] = row
    if nb > 0.0 and na > 0.0:
        ah, bh = a / na, b / nb
        cos_t = float(np.dot(ah, bh))
        sin_t = _norm(_cross(ah, bh))
        if sin_t > 1e-12:
            d_a = -(bh - cos_t * ah) / (na * sin_t)
            d_b = -(ah - cos_t * bh) / (nb * sin_t)
            row = np.zeros(12)
            row[0:3] = sign * d_b
            row[other_slot : other_slot + 3] = sign * d_a
            row[arm_slot : arm_slot + 3] = sign * (-d_a - d_b)
            jac[2] = row
    return jac


def capture_trims(values: OutputValues) -> Trims:
    """Trims that zero O_S and O_T at the current pose (the trim button, thesis §4.1).

    Raises:
        InvalidInputError: the values are invalid (degenerate geometry).
    """
    if not values.valid:
        raise InvalidInputError("cannot capture trims from an invalid pose")
    return Trims(speed=values.shoulder_wrist, turn=values.theta_h)


def compute_outputs(
    wrist: object,
    left_shoulder: object,
    right_shoulder: object,
    torso: object,
    arms: ArmLengths | None = None,
    trims: Trims | None = None,
    config: OutputConfig | None = None,
    covariances: BodyCovariances | None = None,
) -> OutputValues:
    """The lead's outputs O_D, O_S, O_T and the gate, thesis (4.1)–(4.9).

    Args:
        wrist: p_H, (3,), m, lead_base (z up).
        left_shoulder: p_SL, (3,), m, lead_base.
        right_shoulder: p_SR, (3,), m, lead_base.
        torso: p_T, (3,), m, lead_base.
        arms: L_UA, L_LA; default :class:`ArmLengths()`.
        trims: TRIM_SPEED, TRIM_TURN; default (4.6) for ``arms``.
        config: handedness, gate threshold, degeneracy tolerances.
        covariances: input covariances for first-order 1-σ of O_D, O_S, O_T, or None.

    Returns:
        The :class:`OutputValues`; commands are exactly 0 when gated or invalid.

    Raises:
        InvalidInputError: a point is not a finite (3,) vector.
    """
    arms_ = arms if arms is not None else ArmLengths()
    trims_ = trims if trims is not None else Trims.default(arms_)
    cfg = config if config is not None else OutputConfig()
    p_h = check_vector("wrist", wrist, 3)
    p_sl = check_vector("left_shoulder", left_shoulder, 3)
    p_sr = check_vector("right_shoulder", right_shoulder, 3)
    p_t = check_vector("torso", torso, 3)

    user_distance = _norm(p_sl + p_sr + p_t) / 3.0  # (4.9)
    jac = output_jacobian(p_h, p_sl, p_sr, p_t, cfg) if covariances is not None else None
    stds = [math.nan, math.nan, math.nan]
    if jac is not None and covariances is not None:
        var = np.einsum("ij,jk,ik->i", jac, covariances.stacked(), jac)
        stds = [math.sqrt(max(float(v), 0.0)) if math.isfinite(v) else math.nan for v in var]

    arm, other, sign = _sides(p_sl, p_sr, cfg)
    n = _body_normal(p_sl, p_sr, p_t, cfg)
    to_wrist = p_h - arm  # p_H − p_S
    shoulder_line = other - arm
    shoulder_wrist = _norm(to_wrist)  # (4.1)
    if n is None or shoulder_wrist < cfg.min_segment or _norm(shoulder_line) < cfg.min_segment:
        return OutputValues(
            valid=False,
            gate_open=False,
            reason=GateReason.INVALID_GEOMETRY,
            user_distance=user_distance,
            speed_command=0.0,
            turn_command=0.0,
            shoulder_wrist=shoulder_wrist,
            user_distance_std=stds[0],
        )

    theta_e, clipped = elbow_angle(shoulder_wrist, arms_)  # (4.2)
    theta_v = _angle(n, to_wrist)  # (4.3)
    theta_h = _angle(shoulder_line, to_wrist)  # (4.4)
    speed_raw = shoulder_wrist - trims_.speed  # (4.7)
    turn_raw = sign * (theta_h - trims_.turn)  # (4.8), sign: see the module docstring

    if p_h[2] <= p_t[2] + cfg.wrist_height_margin:
        reason = GateReason.ARM_LOW
    elif theta_v >= cfg.bend_threshold:
        reason = GateReason.BENT_OVER
    else:
        reason = GateReason.OPEN
    gate_open = reason is GateReason.OPEN
    return OutputValues(
        valid=True,
        gate_open=gate_open,
        reason=reason,
        user_distance=user_distance,
        speed_command=speed_raw if gate_open else 0.0,  # (4.7)
        turn_command=turn_raw if gate_open else 0.0,  # (4.8)
        speed_raw=speed_raw,
        turn_raw=turn_raw,
        theta_v=theta_v,
        theta_h=theta_h,
        theta_e=theta_e,
        shoulder_wrist=shoulder_wrist,
        elbow_clipped=clipped,
        user_distance_std=stds[0],
        speed_raw_std=stds[1],
        turn_raw_std=stds[2],
    )
