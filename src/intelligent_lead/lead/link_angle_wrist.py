"""The link-angle lead as the lead pipeline's wrist estimator (thesis §2.4, (2.16)).

:class:`LinkAngleWrist` runs :class:`~intelligent_lead.estimation.link_angle_lead.
LinkAngleLead` (an AHRS per link and on the handle) plus a reference AHRS on the lead
base, all fed :class:`~intelligent_lead.messages.LinkImuSample`. Every unit estimates its
attitude in the gravity-aligned ENU frame; the hand in ``lead_base`` is (2.16) taken
relative to the base unit:

    ``p_H = o₀ + C_n^B (Σ_k C_b^n(Q_k) [d_k, 0, 0]ᵀ + C_b^n(Q_h) b_h)``   (2.16)

with ``C_n^B`` the base unit's navigation→body matrix and ``o₀`` the first joint point in
``lead_base``. Referring the chain to the base unit keeps the hand in the frame the
outputs (4.7)–(4.9) use on a turning, shaking robot, and a heading error common to all
units (a magnetic field disturbed near the robot) cancels.

The estimator has no encoders and fuses nothing else: the forward-kinematics and
shoulder-range updates of :class:`~intelligent_lead.lead.pipeline.WristEstimator` are
declined (reported, not applied), and the handle's own strapdown IMU is not needed (the
handle unit is one of the link samples). Its covariance is a configured 1-σ per axis.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.estimation.ahrs import QuaternionAHRS
from intelligent_lead.estimation.ekf import UpdateReason, UpdateReport
from intelligent_lead.estimation.link_angle_lead import LinkAngleLead, LinkAngleLeadConfig
from intelligent_lead.geometry.quaternion import quat_conjugate, quat_rotate
from intelligent_lead.kinematics.dh import DHChain, joint_transforms
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.messages import Frame, ImuSample, LinkImuSample

__all__ = ["LinkAngleWrist", "LinkAngleWristConfig", "link_angle_config_for"]

FloatArray = NDArray[np.float64]

_POINTS = (2, 3, 5, 7)  # D-H frames at the link-angle lead's joint points (sensors_link_imu)


def link_angle_config_for(chain: DHChain) -> tuple[LinkAngleLeadConfig, tuple[float, ...]]:
    """Link lengths, handle offset and first joint point of the link-angle lead that
    follows ``chain``'s joint points ``o₂ → o₃ → o₅ → o₇`` (constant for every pose).

    Returns:
        the lead's configuration and ``o₀`` in ``lead_base`` (m).
    """
    frames = joint_transforms(chain, np.zeros(chain.n_joints))
    pts = [frames[i][:3, 3] for i in _POINTS]
    lengths = tuple(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(pts))
    tool = frames[-1] @ chain.tool
    offset = tool[:3, :3].T @ (tool[:3, 3] - pts[-1])
    cfg = LinkAngleLeadConfig(
        lengths=lengths, handle_offset=(float(offset[0]), float(offset[1]), float(offset[2]))
    )
    return cfg, (float(pts[0][0]), float(pts[0][1]), float(pts[0][2]))


def _thesis_lead() -> LinkAngleLeadConfig:
    return link_angle_config_for(THESIS_LEAD)[0]


def _thesis_origin() -> tuple[float, float, float]:
    o = link_angle_config_for(THESIS_LEAD)[1]
    return (o[0], o[1], o[2])


@dataclass(frozen=True, slots=True)
class LinkAngleWristConfig:
    """Parameters of :class:`LinkAngleWrist`.

    Attributes:
        lead: link lengths, handle offset and AHRS of the units (default: the link-angle
            lead along the thesis lead's joint points).
        origin: first joint point ``o₀`` in ``lead_base``, m.
        position_std: 1-σ per axis reported for the hand, m (the AHRS's tilt error of
            ≈ 1° over the 0.6 m chain is ≈ 1 cm; measured ≈ 2 cm in ``ilead run fusion``).
    """

    lead: LinkAngleLeadConfig = field(default_factory=_thesis_lead)
    origin: tuple[float, float, float] = field(default_factory=_thesis_origin)
    position_std: float = 0.02

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in self.origin):
            raise ConfigurationError("origin must be finite")
        if not (math.isfinite(self.position_std) and self.position_std > 0):
            raise ConfigurationError("position_std must be positive")


class LinkAngleWrist:
    """The link-angle lead behind the pipeline's wrist-estimator interface."""

    def __init__(self, config: LinkAngleWristConfig | None = None) -> None:
        self._cfg = config if config is not None else LinkAngleWristConfig()
        self._lead = LinkAngleLead(self._cfg.lead)
        self._base = QuaternionAHRS(self._cfg.lead.ahrs)
        self._origin = np.asarray(self._cfg.origin, dtype=np.float64)
        self._cov = np.eye(3) * self._cfg.position_std**2
        self.samples = 0

    @property
    def n_units(self) -> int:
        """Units fed by :meth:`update_link_imu`: base, K links, handle."""
        return self._lead.n_links + 2

    @property
    def lead(self) -> LinkAngleLead:
        """The link units and the handle unit."""
        return self._lead

    @property
    def initialized(self) -> bool:
        """True once every unit finished its alignment."""
        return self._base.aligned and self._lead.aligned

    @property
    def wrist_position(self) -> FloatArray:
        """Hand p_H in ``lead_base`` by (2.16), m (NaN before alignment)."""
        if not self.initialized:
            return np.full(3, np.nan)
        chain = self._lead.wrist(np.zeros(3))  # (2.16), navigation frame, from o₀
        q_base = self._base.estimate().q
        out: FloatArray = self._origin + quat_rotate(quat_conjugate(q_base), chain)
        return out

    @property
    def wrist_covariance(self) -> FloatArray:
        """``position_std² · I``, m²."""
        return self._cov.copy()

    @property
    def manipulability(self) -> float:
        """The 9-axis MOM (3.46) of the link chain."""
        return self._lead.manipulability()

    def update_link_imu(self, sample: LinkImuSample) -> bool:
        """Feed one unit's sample; True once the hand is available.

        Raises:
            InvalidInputError: wrong frame or unit (or what the AHRS rejects).
        """
        if sample.frame is not Frame.LEAD_LINK:
            raise InvalidInputError(f"link IMU sample in {sample.frame}, expected lead_link")
        if sample.link >= self.n_units:
            raise InvalidInputError(f"no unit {sample.link} on a {self._lead.n_links}-link lead")
        args = (sample.angular_velocity, sample.specific_force, sample.magnetic_field)
        if sample.link == 0:
            self._base.update(sample.t, *args)
        else:
            self._lead.update_unit(sample.link - 1, sample.t, *args)
        self.samples += 1
        return self.initialized

    def predict_imu(self, sample: ImuSample) -> None:
        """The handle's strapdown IMU: not used (the handle unit is a link sample)."""

    def update_joint_angles(self, t: float, joint_angles: FloatArray) -> UpdateReport:
        """Declined: the link-angle lead has no encoders."""
        return UpdateReport.dropped(UpdateReason.QUALITY, 3, "fk")

    def update_shoulder_range(
        self,
        t: float,
        shoulder: FloatArray,
        shoulder_cov: FloatArray,
        shoulder_wrist_distance: float,
        distance_std: float,
    ) -> UpdateReport:
        """Declined: the hand is (2.16) alone."""
        return UpdateReport.dropped(UpdateReason.QUALITY, 1, "shoulder_range")
