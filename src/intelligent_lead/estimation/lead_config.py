"""Configuration of the lead EKF (:class:`~intelligent_lead.estimation.lead_ekf.LeadEKF`).

Thesis §3.3, §3.4 and §4.3 (hardware); every default is documented on its field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.estimation.ekf import Gate, GateAction
from intelligent_lead.estimation.quality import DEFAULT_POLICIES, QualityIndex, QualityPolicy
from intelligent_lead.kinematics.dh import DHChain
from intelligent_lead.kinematics.encoder import MAE2_A2, EncoderSpec
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD

__all__ = ["STANDARD_GRAVITY", "LeadEKFConfig"]

STANDARD_GRAVITY = 9.80665
"""m/s²."""


def _default_manipulability_policy() -> QualityPolicy:
    return DEFAULT_POLICIES[QualityIndex.MANIPULABILITY]


@dataclass(frozen=True, slots=True)
class LeadEKFConfig:
    """Parameters of :class:`LeadEKF` (defaults: thesis hardware, §4.3).

    Noise densities follow the Xsens MTi (legacy MTi/MTx product specification,
    rev. 2008: rate-of-turn noise density 0.05 °/s/√Hz, acceleration noise density
    0.002 m/s²/√Hz); an extra acceleration density covers what the 10-state model leaves
    out (accelerometer bias instability, vibration, scale errors).

    Attributes:
        chain: the serial link (lengths in m), base frame ``lead_base``, tool ``lead_sensor``.
        encoder: joint encoders (MAE2-A2: 4096 counts/rev); their quantisation σ enters Σ_θ.
        joint_angle_std: extra joint-angle 1-σ (rad) on top of quantisation (backlash,
            assembly).
        gyro_noise_density: rad/s/√Hz.
        accel_noise_density: m/s²/√Hz.
        accel_model_density: unmodelled acceleration, m/s²/√Hz.
        fk_position_floor: 1-σ (m) added to the FK position (link flex, tolerances).
        fk_orientation_floor: 1-σ (rad) added to the FK attitude.
        use_fk_orientation: also update the attitude from the FK (Euler row of (3.43)).
        manipulability_policy: MOM gate/weight of the FK update (§3.4, (3.46)), m³.
        fk_gate: chi-square gate of the FK update (None: no gate).
        range_gate: chi-square gate of the shoulder range update.
        initial_velocity_std: 1-σ of the initial velocity, m/s.
        imu_timeout: an IMU sample older than this (s) is not held for prediction; the
            filter then predicts without IMU.
        no_imu_accel_density: process noise (m/s²/√Hz) of the no-IMU model.
        no_imu_gyro_density: process noise (rad/s/√Hz) of the no-IMU model.
        max_measurement_lag: measurements up to this many seconds older than the filter's
            time are applied at the filter's time; older ones are dropped and counted.
        max_predict_step: longest single prediction step, s (longer gaps are split).
        gravity: m/s².
        base_accel_density: process noise (m/s²/√Hz) for the base motion that
            :meth:`LeadEKF.set_base_motion` does not explain (floor shake, odometry error);
            added only while a moving base motion is set.
        unknown_base_accel_density: process noise (m/s²/√Hz) of the frame's own
            acceleration while its motion is unknown (no :meth:`LeadEKF.set_base_motion`
            yet): a robot's braking, turning and centripetal terms are about 1 m/s².
        unknown_base_rate_density: likewise for the frame's rotation rate (rad/s/√Hz): the
            gyro feels the robot's yaw rate (up to ~1 rad/s) too.
        isolate_faulty_joint: when an FK innovation fails ``fk_gate``'s threshold, test
            whether one joint's encoder explains it (stuck, failed); if so that joint is
            marginalised (its angle taken as unknown) until its reading agrees again.
        faulty_joint_std: 1-σ (rad) given to a marginalised joint's angle.
        stuck_after: a joint reading unchanged this long (s) ...
        stuck_rotation: ... while the handle turned this much (rad, ∫|ω| dt) is taken as
            a stuck encoder (a passive lead moved by a walking user hardly leaves one
            joint still while the handle turns; a false alarm costs only that joint's
            information, and it ends at the reading's next change).
        stuck_evidence: ... and while the FK innovations since the reading froze point
            along that joint's column: ``|Σ u_jᵀ S⁻¹ e| / √(Σ u_jᵀ S⁻¹ u_j)`` (a
            sequential score, ≈ N(0, 1) for a joint that is merely still and white
            innovations; a filter's model errors are not white, hence the margin) at
            least this.
        fk_reset_distance: an FK position innovation larger than this (m) counts as a
            disagreement with the absolute encoders.
        fk_reset_after: after this long (s) of continuous disagreement (or of every FK
            update rejected) the state is re-initialised from the FK and the reset counted
            (:attr:`LeadEKF.resets`); the encoders are absolute, the IMU only integrates.
        gyro_bias_time: time constant (s) of the handle gyro's bias estimate, learnt from
            the attitude corrections the FK updates make (0: none, the thesis's 10-state
            model). Without it the prediction carries the gyro's bias between FK updates
            and the attitude settles off the FK's by that bias times the filter's own
            correction time.
        gyro_bias_limit: largest bias estimate (rad/s, per axis): the gyro's turn-on bias
            specification, with margin.
        gyro_bias_settle: the bias is learnt only this long (s) after the state was
            (re-)initialised, once the initial attitude error has been corrected.
        attachment_policy: the force sensor's index (§3.4, ``QualityIndex.ATTACHMENT``):
            while the last force reading is below its threshold the lead's base is taken as
            detached and the FK update is dropped (``QUALITY``).
    """

    chain: DHChain = THESIS_LEAD
    encoder: EncoderSpec = MAE2_A2
    joint_angle_std: float = 0.0
    gyro_noise_density: float = math.radians(0.05)
    accel_noise_density: float = 0.002
    accel_model_density: float = 0.05
    fk_position_floor: float = 0.002
    fk_orientation_floor: float = 0.01
    use_fk_orientation: bool = True
    manipulability_policy: QualityPolicy = field(default_factory=_default_manipulability_policy)
    fk_gate: Gate | None = field(default_factory=lambda: Gate(0.99999, GateAction.INFLATE))
    range_gate: Gate | None = field(default_factory=lambda: Gate(0.999, GateAction.REJECT))
    initial_velocity_std: float = 0.5
    imu_timeout: float = 0.05
    no_imu_accel_density: float = 3.0
    no_imu_gyro_density: float = 1.0
    max_measurement_lag: float = 0.02
    max_predict_step: float = 0.02
    gravity: float = STANDARD_GRAVITY
    base_accel_density: float = 0.1
    unknown_base_accel_density: float = 1.0
    unknown_base_rate_density: float = 0.3
    isolate_faulty_joint: bool = True
    faulty_joint_std: float = 1.0
    stuck_after: float = 0.5
    stuck_rotation: float = 0.1
    stuck_evidence: float = 6.0
    fk_reset_distance: float = 0.02
    fk_reset_after: float = 0.25
    gyro_bias_time: float = 0.0
    gyro_bias_limit: float = math.radians(2.0)
    gyro_bias_settle: float = 2.0
    attachment_policy: QualityPolicy = field(
        default_factory=lambda: DEFAULT_POLICIES[QualityIndex.ATTACHMENT]
    )

    def __post_init__(self) -> None:
        if self.manipulability_policy.index is not QualityIndex.MANIPULABILITY:
            raise ConfigurationError("manipulability_policy must read QualityIndex.MANIPULABILITY")
        if self.attachment_policy.index is not QualityIndex.ATTACHMENT:
            raise ConfigurationError("attachment_policy must read QualityIndex.ATTACHMENT")
        positive = {
            "gyro_noise_density": self.gyro_noise_density,
            "accel_noise_density": self.accel_noise_density,
            "fk_position_floor": self.fk_position_floor,
            "fk_orientation_floor": self.fk_orientation_floor,
            "initial_velocity_std": self.initial_velocity_std,
            "imu_timeout": self.imu_timeout,
            "no_imu_accel_density": self.no_imu_accel_density,
            "no_imu_gyro_density": self.no_imu_gyro_density,
            "max_predict_step": self.max_predict_step,
            "faulty_joint_std": self.faulty_joint_std,
            "fk_reset_distance": self.fk_reset_distance,
            "stuck_after": self.stuck_after,
            "stuck_rotation": self.stuck_rotation,
            "stuck_evidence": self.stuck_evidence,
            "fk_reset_after": self.fk_reset_after,
            "gravity": self.gravity,
            "gyro_bias_limit": self.gyro_bias_limit,
        }
        for key, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{key} must be positive and finite, got {value}")
        for key, value in {
            "joint_angle_std": self.joint_angle_std,
            "accel_model_density": self.accel_model_density,
            "max_measurement_lag": self.max_measurement_lag,
            "base_accel_density": self.base_accel_density,
            "unknown_base_accel_density": self.unknown_base_accel_density,
            "unknown_base_rate_density": self.unknown_base_rate_density,
            "gyro_bias_time": self.gyro_bias_time,
            "gyro_bias_settle": self.gyro_bias_settle,
        }.items():
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"{key} must be non-negative and finite, got {value}")
