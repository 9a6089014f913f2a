"""The Intelligent Lead's serial-link/INS EKF (thesis §3.3, (3.34)–(3.45)).

State ``x = [p_n, v_b, q]`` (3.40), 10 values: the handle (wrist) position in ``lead_base``
(m), its velocity in the handle-IMU frame ``lead_sensor`` (m/s) and the attitude ``q`` of
``lead_sensor`` in ``lead_base`` (``C_n^b(q)`` of (3.45) maps ``lead_base`` vectors into
``lead_sensor``). The thesis treats ``lead_base`` as locally inertial (§3.3: local frame,
no Coriolis, constant gravity ``g_n = [0, 0, −9.80665]`` m/s², z up). On a robot that
drives, turns and shakes it is not: :meth:`LeadEKF.set_base_motion` gives the frame's
motion (from wheel odometry and a base gyro; :mod:`~intelligent_lead.estimation.
lead_model` derives the compensated IMU inputs), :meth:`~LeadEKF.set_base_motion` with
``BaseMotion.still()`` is the thesis's model, and by default (motion unknown) the frame is
non-inertial with its own process noise.

Time update at the IMU's rate: (3.34) ``p' = C_b^n v``, (3.38) ``v' = f + C_n^b g_n − ω × v``,
(3.39) ``q' = ½ q ⊗ [0, ω]``; Jacobian A of (3.42/3.44). **Erratum followed** (docs/errata.md E7):
the covariance uses the discrete ``Φ = I + A dt`` (its quaternion block exactly
``∂(q ⊗ δq)/∂q``), not the continuous A.

Measurement updates:

(a) joint angles → forward kinematics (2.7) of the chain (``THESIS_LEAD`` by default): the
    handle position, ``R = J_v Σ_θ J_vᵀ + σ_floor² I`` (docs/errata.md E9), and (optionally, the
    Euler row of (3.43)) the handle attitude. The attitude is measured as a quaternion,
    not as Euler angles, so the update has no gimbal lock; its R is the FK's angular
    error ``J_ω Σ_θ J_ωᵀ + σ_floor² I`` mapped by ``½ Ξ(q)``. The manipulability
    ``MOM = √det(J_v J_vᵀ)`` (3.46) feeds a :class:`~intelligent_lead.estimation.quality.
    QualityPolicy`: below ``drop_below`` the update is dropped, between the thresholds R is
    inflated (the "weight" variant of §3.4); both are configurable.
(b) shoulder range: ``‖p − p_shoulder‖ = D_SH`` with the skeleton's shoulder covariance
    propagated into the range variance.

Missing sensors: without fresh IMU samples the filter predicts with a constant-velocity,
constant-attitude model with large process noise; ``last_update_time`` tells the caller
which source is stale. The state is initialised by the first accepted FK update.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead._checks import diagonal_non_negative
from intelligent_lead.errors import (
    ConfigurationError,
    FrameError,
    InvalidInputError,
    NotPositiveDefiniteError,
)
from intelligent_lead.estimation import _quat
from intelligent_lead.estimation._lead_encoders import _COLS_P, EncoderModel, _selection
from intelligent_lead.estimation._lead_kernels import (
    DEFERRED,
    NOT_POSITIVE_DEFINITE,
    POSTERIOR_NOT_POSITIVE,
    REJECTED,
    propagate,
    update,
)
from intelligent_lead.estimation.ekf import (
    FilterStats,
    Gate,
    GateAction,
    GaussianState,
    UpdateCounter,
    UpdateReason,
    UpdateReport,
    quick_check_covariance,
)
from intelligent_lead.estimation.lead_config import LeadEKFConfig
from intelligent_lead.estimation.lead_model import (
    BaseMotion,
    WristKinematics,
    compensate,
    half_xi_dcm,
    lead_dynamics,
    lead_jacobian,
    wrist_kinematics,
)
from intelligent_lead.estimation.quality import Sense
from intelligent_lead.kinematics.dh import JointType
from intelligent_lead.kinematics.encoder import quantisation_std
from intelligent_lead.messages import Frame, ImuSample, Source

__all__ = [
    "BaseMotion",
    "LeadEKF",
    "LeadEKFConfig",
    "WristKinematics",
    "lead_dynamics",
    "lead_jacobian",
    "wrist_kinematics",
]

FloatArray = NDArray[np.float64]

_NAME_FK = "encoders"
_NAME_RANGE = "shoulder_range"
_NAME_IMU = "imu"
_NAME_WRIST = "wrist_position"


_EYE3 = np.eye(3)
_BIAS_MAX_GAP = 0.5
"""Longest interval (s) between FK updates whose correction the gyro bias learns from."""
_ZERO3 = np.zeros(3)
_NO_BASE = np.zeros((3, 6))


def _is_psd3(S: FloatArray) -> bool:
    """A finite 3 × 3 ``S`` is symmetric (to ``allclose``) and positive semi-definite."""
    if diagonal_non_negative(S):  # the skeleton's isotropic noise, every frame
        return True
    return bool(np.allclose(S, S.T)) and float(np.min(np.linalg.eigvalsh(S))) >= 0.0


class LeadEKF(EncoderModel):
    """The lead's EKF; feed IMU samples and measurements in (roughly) time order.

    Args:
        config: parameters (defaults: :class:`LeadEKFConfig`).
    """

    def __init__(self, config: LeadEKFConfig | None = None) -> None:
        self._cfg = config if config is not None else LeadEKFConfig()
        cfg = self._cfg
        if cfg.chain.n_joints < 1:
            raise ConfigurationError("the chain needs at least one joint")
        self._x = np.zeros(10)
        self._x[6] = 1.0
        self._P = np.eye(10)
        self._t: float | None = None
        self._initialized = False
        self._last_imu: ImuSample | None = None
        self._last: dict[Source, float] = {}
        self._counter = UpdateCounter()
        self._g_n = np.array([0.0, 0.0, -cfg.gravity])
        sigma = math.hypot(quantisation_std(cfg.encoder), cfg.joint_angle_std)
        self._var_theta = sigma * sigma
        self._n_joints = cfg.chain.n_joints
        policy = cfg.manipulability_policy
        self._mom_full_trust = (
            policy.full_trust_at if policy.sense is Sense.HIGHER_IS_BETTER else math.inf
        )
        self._floor_p2 = cfg.fk_position_floor**2
        self._floor_q2 = cfg.fk_orientation_floor**2
        self._var_acc = cfg.accel_noise_density**2 + cfg.accel_model_density**2
        self._var_gyro = cfg.gyro_noise_density**2
        self._base: BaseMotion | None = None
        self._base_known = False
        self._var_base = cfg.base_accel_density**2
        self._var_unknown_acc = cfg.unknown_base_accel_density**2
        self._var_unknown_rate = cfg.unknown_base_rate_density**2
        self._faulty: int | None = None
        self._last_theta: FloatArray | None = None
        self._still_since = np.zeros(0)
        self._turned = np.zeros(0)
        self._evidence = np.zeros((2, 0))  # Σ u_jᵀS⁻¹e and Σ u_jᵀS⁻¹u_j since j froze
        self._marginalised = np.zeros(0, dtype=bool)
        self._n_still = 0  # joints whose reading did not change at the last reading
        self._disagree_since: float | None = None
        self._resets = 0
        self._gyro_bias = np.zeros(3)  # handle gyro, lead_sensor, rad/s
        self._initialised_at = -math.inf
        self._bias_fk_t: float | None = None  # the last FK update the bias learnt from
        self._detached = False
        self._revolute = np.array(
            [link.joint_type is JointType.REVOLUTE for link in cfg.chain.links]
        )

    def __deepcopy__(self, memo: dict[int, object]) -> LeadEKF:
        """A copy sharing the immutable parts (config, constants, the last IMU sample).

        The lead pipeline checkpoints the filter a hundred times a second; a generic
        ``deepcopy`` would walk the configuration each time.
        """
        other = LeadEKF.__new__(LeadEKF)
        other.__dict__.update(self.__dict__)
        other._x = self._x.copy()
        other._P = self._P.copy()
        other._last = dict(self._last)
        other._counter = self._counter.copy()
        other._still_since = self._still_since.copy()
        other._turned = self._turned.copy()
        other._evidence = self._evidence.copy()
        other._marginalised = self._marginalised.copy()
        other._gyro_bias = self._gyro_bias.copy()
        memo[id(self)] = other
        return other

    # --- properties -----------------------------------------------------------------
    @property
    def config(self) -> LeadEKFConfig:
        """The filter's parameters."""
        return self._cfg

    @property
    def t(self) -> float | None:
        """Time of the current estimate, s (None before any input)."""
        return self._t

    @property
    def initialized(self) -> bool:
        """True once a forward-kinematics update has initialised the state."""
        return self._initialized

    @property
    def state(self) -> GaussianState:
        """``[p_n, v_b, q]`` (10,) and its covariance (validated copy)."""
        return GaussianState(self._x, self._P)

    @property
    def wrist_position(self) -> FloatArray:
        """Fused handle (wrist) position in ``lead_base``, m (3,)."""
        return self._x[:3].copy()

    @property
    def wrist_covariance(self) -> FloatArray:
        """Covariance of :attr:`wrist_position`, m² (3, 3)."""
        return self._P[:3, :3].copy()

    @property
    def velocity(self) -> FloatArray:
        """Handle velocity in ``lead_sensor``, m/s (3,)."""
        return self._x[3:6].copy()

    @property
    def attitude(self) -> FloatArray:
        """Attitude quaternion of ``lead_sensor`` in ``lead_base`` (4,), ``C_n^b`` of (3.45)."""
        return self._x[6:].copy()

    @property
    def last_update_time(self) -> dict[Source, float]:
        """Time (s) of the last sample used from each source (IMU, ENCODERS, SKELETON)."""
        return dict(self._last)

    @property
    def stats(self) -> FilterStats:
        """Counters: predictions, accepted and rejected/dropped updates by name and reason."""
        return self._counter.snapshot()

    @property
    def base_motion(self) -> BaseMotion | None:
        """The frame's motion last set (None: unknown, or known to be still)."""
        return self._base

    @property
    def base_motion_known(self) -> bool:
        """False until :meth:`set_base_motion` gives one (the frame is then modelled as
        moving unpredictably, with ``unknown_base_*`` process noise)."""
        return self._base_known

    @property
    def faulty_joint(self) -> int | None:
        """Index of the joint whose encoder is marginalised as faulty, or None."""
        return self._faulty

    @property
    def gyro_bias(self) -> FloatArray:
        """The handle gyro's bias estimate, rad/s, ``lead_sensor`` (zero unless
        :attr:`LeadEKFConfig.gyro_bias_time` is set)."""
        return self._gyro_bias.copy()

    @property
    def resets(self) -> int:
        """How often the state was re-initialised from FK after a long disagreement."""
        return self._resets

    def fk_disagreement(self, t: float) -> float:
        """Seconds the FK updates have disagreed with (or been rejected by) the filter."""
        since = self._disagree_since
        return 0.0 if since is None else max(0.0, float(t) - since)

    @property
    def detached(self) -> bool:
        """True while the force index says the lead's base is detached (FK dropped)."""
        return self._detached

    def set_base_motion(self, motion: BaseMotion | None) -> None:
        """Set the motion of the filter's frame (held until the next call).

        From wheel odometry and a base gyro (``Ω``, ``Ω̇``, ``a_0`` in the filter's frame);
        :meth:`BaseMotion.still` is the thesis's inertial frame (§3.3). None makes the
        motion unknown again: the frame is then non-inertial with its own process noise
        (``unknown_base_accel_density``, ``unknown_base_rate_density``), the default.
        """
        self._base_known = motion is not None
        self._base = None if motion is None or motion.is_still else motion

    def update_attachment(self, t: float, force: float) -> bool:
        """Read the force sensor at the lead's base (§3.4); returns whether it is attached.

        Below the :attr:`LeadEKFConfig.attachment_policy` threshold the base counts as
        detached and FK updates are dropped until a reading above it.

        Raises:
            InvalidInputError: non-finite time or force.
        """
        self._check_t(t)
        self._detached = not self._cfg.attachment_policy.evaluate(force).use
        return not self._detached

    def age(self, source: Source, t: float) -> float:
        """Seconds since ``source`` was last used, at time ``t`` (inf if never)."""
        last = self._last.get(source)
        return math.inf if last is None else float(t) - last

    # --- time update ----------------------------------------------------------------
    def predict_imu(self, sample: ImuSample) -> None:
        """Time update with one IMU sample to ``sample.t`` ((3.34), (3.38), (3.39)).

        The first call (or any call before initialisation) only sets the clock. A sample
        older than the filter's time is dropped and counted (``imu``, ``OUT_OF_ORDER``).

        Raises:
            FrameError: the sample is not in ``lead_sensor``.
        """
        if sample.frame is not Frame.LEAD_SENSOR:
            raise FrameError(f"IMU sample must be in {Frame.LEAD_SENSOR}, got {sample.frame}")
        t = sample.t
        if self._t is not None and t < self._t:
            self._counter.drop(_NAME_IMU, UpdateReason.OUT_OF_ORDER)
            return
        gyro = sample.angular_velocity
        if self._cfg.gyro_bias_time > 0.0:
            gyro = gyro - self._gyro_bias
            gyro.setflags(write=False)  # a message's layout: the kernels compiled for it
        if self._initialized and self._t is not None:
            dt = t - self._t
            if dt > 0:
                if dt <= self._cfg.imu_timeout:
                    self._propagate(gyro, sample.specific_force, dt, True)
                else:
                    self._propagate_blind(dt)
                    self._propagate(gyro, sample.specific_force, 0.0, True)
        if self._last_imu is not None and self._turned.size and t > self._last_imu.t:
            w = gyro
            if self._base is not None and self._initialized:
                # the handle turning with the robot needs no joint to move
                w = w - _quat.dcm_nb(self._x[6:]) @ self._base.angular_velocity
            w0, w1, w2 = w.tolist()
            self._turned += math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) * (t - self._last_imu.t)
        self._t = t
        self._last_imu = sample
        self._last[Source.IMU] = t

    def _advance(self, t: float) -> bool:
        """Bring the state to time ``t`` before a measurement; False when it is too old."""
        assert self._t is not None
        dt = t - self._t
        if dt < -self._cfg.max_measurement_lag:
            return False
        if dt > 0:
            imu = self._last_imu
            if imu is not None and t - imu.t <= self._cfg.imu_timeout:
                self._propagate(imu.angular_velocity, imu.specific_force, dt, True)
            else:
                self._propagate_blind(dt)
            self._t = t
        return True

    def _propagate_blind(self, dt: float) -> None:
        """No IMU: constant velocity and attitude, large process noise."""
        steps = max(1, math.ceil(dt / self._cfg.max_predict_step))
        h = dt / steps
        for _ in range(steps):
            self._propagate(None, None, h, False)

    def _propagate(
        self, omega: FloatArray | None, f: FloatArray | None, dt: float, with_imu: bool
    ) -> None:
        """One Euler step of (3.34), (3.38), (3.39) and ``P = Φ P Φᵀ + Q_d``."""
        if dt <= 0:
            return
        cfg = self._cfg
        if with_imu and dt > cfg.max_predict_step:
            steps = math.ceil(dt / cfg.max_predict_step)
            for _ in range(steps):
                self._propagate(omega, f, dt / steps, True)
            return
        base = self._base if with_imu else None
        B = _NO_BASE
        if with_imu:
            assert omega is not None
            assert f is not None
            if base is not None:
                w_c, f_c, B = np.empty(3), np.empty(3), np.empty((3, 6))
                compensate(
                    self._x, omega, f, base.angular_velocity, base.angular_acceleration,
                    base.linear_acceleration, dt, w_c, f_c, B,
                )  # fmt: skip
                omega, f = w_c, f_c
            g = self._g_n
            var_a, var_g = self._var_acc, self._var_gyro
            if not self._base_known:
                var_a += self._var_unknown_acc
                var_g += self._var_unknown_rate
        else:
            omega = f = g = _ZERO3
            var_a, var_g = cfg.no_imu_accel_density**2, cfg.no_imu_gyro_density**2
        var_v = var_a if base is None else var_a + self._var_base
        x_new, P = np.empty(10), np.empty((10, 10))
        ok = propagate(self._x, self._P, omega, f, g, dt, var_v, var_g, B, x_new, P)
        self._x = x_new
        self._P = P if ok else quick_check_covariance(P)
        self._counter.predictions += 1

    # --- measurement updates --------------------------------------------------------
    def _check_t(self, t: float) -> float:
        tf = float(t)
        if not math.isfinite(tf):
            raise InvalidInputError(f"measurement time must be finite, got {t!r}")
        return tf

    def update_joint_angles(self, t: float, joint_angles: ArrayLike) -> UpdateReport:
        """Update with the serial link's joint angles (measurement (a), thesis §3.3).

        Faulty encoders: a joint whose reading has not changed for ``stuck_after`` s while
        the handle turned by ``stuck_rotation`` rad, or whose reading alone explains an
        innovation that fails ``fk_gate``, is flagged (:attr:`faulty_joint`) and, once the
        base's motion is known (:meth:`set_base_motion`), marginalised: its angle is
        re-estimated from the predicted pose (Gauss–Newton on the innovation) and given
        ``faulty_joint_std``, so the other joints still update the filter.

        Args:
            t: time of the reading, s.
            joint_angles: joint angles (n,), rad (n = the chain's joints, 8 for the thesis).

        Returns:
            The update's report; the first accepted reading initialises the state
            (reason ``ACCEPTED``, zero innovation).

        Raises:
            InvalidInputError: non-finite time or angles, wrong shape (state untouched).
        """
        tf = self._check_t(t)
        cfg = self._cfg
        n = self._n_joints
        theta = np.asarray(joint_angles, dtype=np.float64)
        # the FK (a pure function of θ) first: it is finite exactly when θ is
        kin = self._kinematics(theta) if theta.shape == (n,) else None
        if kin is None:
            raise InvalidInputError(f"joint_angles must be a finite ({n},) vector, got {theta!r}")
        m = 7 if cfg.use_fk_orientation else 3
        if self._initialized and self._t is not None and tf < self._t - cfg.max_measurement_lag:
            return self._dropped(_NAME_FK, UpdateReason.OUT_OF_ORDER, m)
        self._track_still(tf, theta)
        if self._detached:
            return self._dropped(_NAME_FK, UpdateReason.QUALITY, m)
        mom = kin.manipulability
        if mom >= self._mom_full_trust:  # the policy's full-trust side, without a decision
            r_scale = 1.0
        else:
            decision = cfg.manipulability_policy.evaluate(mom)
            if not decision.use:
                return self._dropped(_NAME_FK, UpdateReason.QUALITY, m)
            r_scale = decision.r_scale
        if not self._initialized:
            T, J = kin.transform, kin.jacobian
            R_p = self._var_theta * (J[:3] @ J[:3].T) + cfg.fk_position_floor**2 * _EYE3
            q_fk = _quat.dcm_to_quat(T[:3, :3].T)  # C_n^b = (T's rotation, S → B)ᵀ
            return self._initialise(tf, T[:3, 3], q_fk, R_p, J, m)
        if not self._advance(tf):
            return self._dropped(_NAME_FK, UpdateReason.OUT_OF_ORDER, m)
        # the bias learns from the attitude correction: only a 7-dimensional update makes one
        learn_bias = cfg.gyro_bias_time > 0.0 and m == 7
        q_predicted = self._x[6:].copy() if learn_bias else None
        e, R, cols = self._fk_innovation(kin, r_scale)
        gate = cfg.fk_gate
        report: UpdateReport | None = None
        stuck: list[int] = []
        if not cfg.isolate_faulty_joint:
            report = self._apply(e, cols, None, R, _NAME_FK, gate, r_scale)
        else:
            stuck = self._stuck_joints(tf, e, R, cols, kin.jacobian)
            if not (stuck and self._base_known):
                # Nothing to marginalise unless the innovation fails the gate: apply it
                # then and there, or (DEFERRED, nothing applied) look for a faulty joint.
                self._faulty = min(stuck) if stuck else None
                self._marginalised[:] = False
                report = self._try_apply(
                    e, cols, None, R, _NAME_FK, gate, r_scale, gate is not None
                )
        if report is None:
            faulty = set(stuck)
            if gate is not None:
                j = self._isolate(theta, e, cols, R, kin.jacobian, gate, r_scale)
                if j is not None:
                    faulty.add(j)
            self._faulty = min(faulty) if faulty else None
            # Marginalising needs a motion model that can carry the joint's direction: with
            # the base's motion unknown the IMU cannot, and the reading is kept (flagged).
            self._marginalised[:] = False
            if faulty and self._base_known:
                self._marginalised[sorted(faulty)] = True
                kin, e, R = self._marginalise(theta, sorted(faulty), r_scale, cols)
            report = self._apply(e, cols, None, R, _NAME_FK, gate, r_scale)
        if q_predicted is not None and report.accepted:
            self._learn_gyro_bias(tf, q_predicted)
        self._watch_disagreement(tf, report, e, kin.transform, kin.jacobian, m)
        self._last[Source.ENCODERS] = tf
        return report

    def _learn_gyro_bias(self, t: float, q_predicted: FloatArray) -> None:
        """Move the gyro-bias estimate against the attitude correction this FK update made.

        A gyro bias ``b`` turns the prediction by ``b·Δt`` between two FK updates; once the
        attitude has settled, the updates must on average turn it back by as much, whatever
        their gain. So ``b̂ ← b̂ − δφ / τ`` (``δφ``: the update's attitude correction in
        ``lead_sensor``, ``τ``: ``gyro_bias_time``) drives the mean correction, and with it
        the attitude's lasting offset from the FK, to zero.
        """
        cfg = self._cfg
        last, self._bias_fk_t = self._bias_fk_t, t
        if last is None or t - self._initialised_at < cfg.gyro_bias_settle:
            return
        if not 0.0 < t - last <= _BIAS_MAX_GAP:
            return  # after a gap the correction no longer measures one interval's drift
        dq = self._x[6:] - q_predicted
        G = half_xi_dcm(q_predicted)  # ½ Ξ C: a lead_base rotation → δq; Gᵀ G = ¼ I
        delta_phi = _quat.dcm_nb(q_predicted) @ (4.0 * (G.T @ dq))  # in lead_sensor
        tau, limit = cfg.gyro_bias_time, cfg.gyro_bias_limit
        self._gyro_bias = np.clip(self._gyro_bias - delta_phi / tau, -limit, limit)

    def _watch_disagreement(
        self, t: float, report: UpdateReport, e: FloatArray, T: FloatArray, J: FloatArray, m: int
    ) -> None:
        """Report, then end, a long disagreement with the absolute encoders (module doc)."""
        cfg = self._cfg
        e0, e1, e2 = e[:3].tolist()
        bad = (not report.accepted) or e0 * e0 + e1 * e1 + e2 * e2 > cfg.fk_reset_distance**2
        if not bad:
            self._disagree_since = None
            return
        if self._disagree_since is None:
            self._disagree_since = t
            return
        if t - self._disagree_since >= cfg.fk_reset_after:
            floor_p = cfg.fk_position_floor**2
            R_p = self._var_theta * (J[:3] @ J[:3].T) + floor_p * _EYE3
            q_fk = _quat.dcm_to_quat(T[:3, :3].T)
            self._initialized = False
            self._initialise(t, T[:3, 3], q_fk, R_p, J, m)
            self._resets += 1
            self._disagree_since = None

    def update_wrist_position(
        self, t: float, position: ArrayLike, covariance: ArrayLike
    ) -> UpdateReport:
        """Update with an external wrist position fix (e.g. another FK or a tracker).

        ``h(x) = p``, ``H = [I, 0, 0]``; gated like the FK update. Does not initialise the
        state (the attitude would be unknown): before the first FK update it is dropped.

        Args:
            t: time of the fix, s.
            position: wrist position (3,) in ``lead_base``, m.
            covariance: its covariance (3, 3), m², symmetric positive definite.

        Raises:
            InvalidInputError: bad shapes or values (state untouched).
        """
        tf = self._check_t(t)
        z = np.asarray(position, dtype=np.float64)
        R = np.asarray(covariance, dtype=np.float64)
        if z.shape != (3,) or not all(map(math.isfinite, z.tolist())):
            raise InvalidInputError(f"position must be a finite (3,) vector, got {position!r}")
        if R.shape != (3, 3):
            raise InvalidInputError("covariance must be a finite (3, 3) matrix")
        (a, b, c), (d, e, f), (g, h, i) = R.tolist()
        if not all(map(math.isfinite, (a, b, c, d, e, f, g, h, i))):
            raise InvalidInputError("covariance must be a finite (3, 3) matrix")
        tol = 1e-12 * max(abs(a), abs(b), abs(c), abs(d), abs(e), abs(f), abs(g), abs(h), abs(i))
        if not (abs(b - d) <= tol and abs(c - g) <= tol and abs(f - h) <= tol and a > 0):
            raise InvalidInputError("covariance must be symmetric positive definite")
        if not self._initialized:
            return self._dropped(_NAME_WRIST, UpdateReason.NOT_INITIALIZED, 3)
        if not self._advance(tf):
            return self._dropped(_NAME_WRIST, UpdateReason.OUT_OF_ORDER, 3)
        return self._apply(z - self._x[:3], _COLS_P, None, R, _NAME_WRIST, self._cfg.fk_gate)

    def _quat_cov(self, q: FloatArray, J: FloatArray) -> FloatArray:
        """Covariance of the FK attitude quaternion: ``¼ Ξ C Σ_ω Cᵀ Ξᵀ`` (+ norm floor)."""
        Jw = J[3:]
        S_w = self._var_theta * (Jw @ Jw.T) + self._cfg.fk_orientation_floor**2 * _EYE3
        G = half_xi_dcm(q)
        Rq = G @ S_w @ G.T
        # The unit norm makes Rq singular along q; a tiny variance there keeps S invertible.
        Rq += 1e-10 * (q[:, None] * q[None, :])
        return Rq

    def _initialise(
        self, t: float, p: FloatArray, q: FloatArray, R_p: FloatArray, J: FloatArray, m: int
    ) -> UpdateReport:
        cfg = self._cfg
        x = np.zeros(10)
        x[:3] = p
        x[6:] = q
        P = np.zeros((10, 10))
        P[:3, :3] = R_p
        P[3:6, 3:6] = cfg.initial_velocity_std**2 * _EYE3
        P[6:, 6:] = self._quat_cov(q, J) + 1e-8 * np.eye(4)
        self._x = x
        self._P = 0.5 * (P + P.T)
        self._t = t if self._t is None else max(self._t, t)
        self._initialized = True
        self._initialised_at = t
        self._bias_fk_t = None
        self._last[Source.ENCODERS] = t
        report = UpdateReport(
            True, np.zeros(m), np.zeros((m, m)), 0.0, UpdateReason.ACCEPTED, _NAME_FK
        )
        self._counter.record(report)
        return report

    def update_shoulder_range(
        self,
        t: float,
        shoulder: ArrayLike,
        shoulder_cov: ArrayLike,
        shoulder_wrist_distance: float,
        distance_std: float,
    ) -> UpdateReport:
        """Range constraint ``‖p − p_shoulder‖ = D_SH`` (measurement (b), thesis §3.3).

        ``h(x) = ‖p − s‖``, ``H = [uᵀ, 0, 0]`` with ``u = (p − s)/‖p − s‖``;
        ``R = σ_D² + uᵀ Σ_s u`` (the shoulder's covariance propagated to the range).

        Args:
            t: time of the skeleton frame, s.
            shoulder: shoulder position (3,) in ``lead_base``, m.
            shoulder_cov: its covariance (3, 3), m².
            shoulder_wrist_distance: D_SH (4.1), m (≥ 0).
            distance_std: 1-σ of D_SH, m (> 0).

        Raises:
            InvalidInputError: bad shapes or values (state untouched).
        """
        tf = self._check_t(t)
        s = np.asarray(shoulder, dtype=np.float64)
        S_cov = np.asarray(shoulder_cov, dtype=np.float64)
        d = float(shoulder_wrist_distance)
        sd = float(distance_std)
        if s.shape != (3,) or not math.isfinite(float(s.sum())):
            raise InvalidInputError(f"shoulder must be a finite (3,) vector, got {shoulder!r}")
        if S_cov.shape != (3, 3) or not math.isfinite(float(S_cov.sum())):
            raise InvalidInputError("shoulder_cov must be a finite (3, 3) matrix")
        if not _is_psd3(S_cov):
            raise InvalidInputError("shoulder_cov must be symmetric positive semi-definite")
        if not (math.isfinite(d) and d >= 0 and math.isfinite(sd) and sd > 0):
            raise InvalidInputError(f"need D_SH ≥ 0 and distance_std > 0, got {d}, {sd}")
        if not self._initialized:
            return self._dropped(_NAME_RANGE, UpdateReason.NOT_INITIALIZED, 1)
        if not self._advance(tf):
            return self._dropped(_NAME_RANGE, UpdateReason.OUT_OF_ORDER, 1)
        diff = self._x[:3] - s
        r = math.sqrt(float(diff @ diff))
        if r < 1e-6:
            return self._dropped(_NAME_RANGE, UpdateReason.SINGULAR, 1)
        u = diff / r
        R = np.array([[sd * sd + float(u @ S_cov @ u)]])
        e = np.array([d - r])
        report = self._apply(e, _COLS_P, u[None, :], R, _NAME_RANGE, self._cfg.range_gate)
        self._last[Source.SKELETON] = tf
        return report

    def _dropped(self, name: str, reason: UpdateReason, m: int) -> UpdateReport:
        report = UpdateReport.dropped(reason, m, name)
        self._counter.record(report)
        return report

    def _apply(
        self,
        e: FloatArray,
        cols: slice | FloatArray,
        H_small: FloatArray | None,
        R: FloatArray,
        name: str,
        gate: Gate | None,
        r_scale: float = 1.0,
    ) -> UpdateReport:
        """:meth:`_try_apply` without deferral."""
        report = self._try_apply(e, cols, H_small, R, name, gate, r_scale, False)
        assert report is not None
        return report

    def _try_apply(
        self,
        e: FloatArray,
        cols: slice | FloatArray,
        H_small: FloatArray | None,
        R: FloatArray,
        name: str,
        gate: Gate | None,
        r_scale: float,
        defer: bool,
    ) -> UpdateReport | None:
        """Gate, Joseph update, re-normalise q and project P onto its tangent space.

        The output matrix is ``H[:, cols] = H_small`` (identity when None), zero elsewhere.
        The posterior covariance is ``L P Lᵀ + (J K) R (J K)ᵀ`` with ``L = J (I − K H)`` —
        the Joseph form composed with the Jacobian ``J = I − q qᵀ`` (q block) of the
        renormalisation. With ``defer`` an innovation that fails the gate changes nothing
        and returns None (the caller looks for a faulty joint, then applies it again).
        """
        m = e.size
        if H_small is None:
            H = _selection(m, cols)
        else:
            H = np.zeros((m, 10))
            H[:, cols] = H_small
        thr = math.inf if gate is None else gate.threshold(m)
        reject = gate is not None and gate.action is GateAction.REJECT
        x, P, S = np.empty(10), np.empty((10, 10)), np.empty((m, m))
        d2, scale, status = update(self._x, self._P, H, R, e, thr, reject, defer, x, P, S)
        if status == DEFERRED:
            return None
        if status == NOT_POSITIVE_DEFINITE:
            raise NotPositiveDefiniteError(
                f"{name}: innovation covariance is not positive definite"
            )
        if status == REJECTED:
            report = UpdateReport(False, e, S, d2, UpdateReason.GATED, name)
            self._counter.record(report)
            return report
        self._x = x
        self._P = quick_check_covariance(P) if status == POSTERIOR_NOT_POSITIVE else P
        reason = UpdateReason.INFLATED if scale != 1.0 else UpdateReason.ACCEPTED
        report = UpdateReport(True, e, S, d2, reason, name, scale * r_scale)
        self._counter.record(report)
        return report
