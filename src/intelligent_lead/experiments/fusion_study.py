"""What each of the lead's sensors adds: the estimators of the fusion study on one ride.

:func:`run_estimators` replays a :class:`~intelligent_lead.sim.lead_ride.RideData` through

* ``fk_only`` — forward kinematics (2.7) of the encoder counts on the nominal lead base
  (the robot's flat-floor pose): what the serial link alone gives;
* ``fused`` — :class:`~intelligent_lead.estimation.lead_ekf.LeadEKF` with the library
  defaults: handle IMU time update, FK update, and the base's motion from wheel
  odometry and the base yaw gyro (:class:`~intelligent_lead.estimation.base_motion.
  BaseMotionEstimator`);
* ``fused_unknown_base`` — the same filter fed no base motion (the library default then:
  the lead base is a non-inertial frame with its own process noise);
* ``link_angle`` — the link-angle lead (§2.4): one AHRS per link and on the handle, the
  wrist from (2.16) (:class:`~intelligent_lead.estimation.link_angle_lead.LinkAngleLead`).

Every wrist is taken to the world frame (gravity aligned) with the robot's planar pose,
the same for all estimators, so that the errors are the lead's: the floor's heave and
tilt, the encoders' faults, the IMU's drift. ``wrist_velocity_rms`` compares world
velocities: the EKF's state for the fused filters, a ±8 ms central difference for FK and
a ±20 ms one for the link-angle lead (their sample rates). The first
:data:`WARMUP` seconds (filter initialisation, AHRS alignment) are not scored. An
estimator *diverged* when its error is non-finite or ever exceeds
:data:`DIVERGENCE_DISTANCE` after the warm-up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.estimation import _quat
from intelligent_lead.estimation.base_motion import BaseMotionConfig, BaseMotionEstimator
from intelligent_lead.estimation.lead_ekf import LeadEKF, LeadEKFConfig
from intelligent_lead.estimation.link_angle_lead import LinkAngleLead, LinkAngleLeadConfig
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.encoder import counts_to_angles
from intelligent_lead.messages import ImuSample
from intelligent_lead.sim.lead_ride import RideConfig, RideData

__all__ = [
    "DIVERGENCE_DISTANCE",
    "ESTIMATORS",
    "WARMUP",
    "EstimatorTrack",
    "run_estimators",
]

FloatArray = NDArray[np.float64]

WARMUP = 1.0
"""Seconds not scored at the start of a ride, s."""
DIVERGENCE_DISTANCE = 0.25
"""A wrist error above this (m) after the warm-up counts as divergence."""
ESTIMATORS = ("fk_only", "fused", "fused_unknown_base", "link_angle")
"""Estimator names, in report order."""


@dataclass(frozen=True, slots=True, eq=False)
class EstimatorTrack:
    """One estimator's world-frame wrist on one ride.

    Attributes:
        name: estimator name.
        t: scored sample times (N,), s.
        error: wrist position error (N, 3), m.
        velocity_error: wrist velocity error (N, 3), m/s.
        counters: filter counters worth reporting (resets, isolated joint samples, ...).
    """

    name: str
    t: FloatArray
    error: FloatArray
    velocity_error: FloatArray
    counters: dict[str, int] = field(default_factory=dict)

    @property
    def diverged(self) -> bool:
        """Non-finite, or an error above :data:`DIVERGENCE_DISTANCE`."""
        norms = np.linalg.norm(self.error, axis=1)
        return bool(not np.all(np.isfinite(norms)) or float(norms.max()) > DIVERGENCE_DISTANCE)

    def position_rms(self) -> float:
        """3-D RMS position error, m."""
        return float(np.sqrt(np.mean(np.sum(self.error**2, axis=1))))

    def velocity_rms(self) -> float:
        """3-D RMS velocity error, m/s."""
        return float(np.sqrt(np.mean(np.sum(self.velocity_error**2, axis=1))))


def _central_difference(t: FloatArray, p: FloatArray, k: int) -> FloatArray:
    v = np.full_like(p, np.nan)
    v[k:-k] = (p[2 * k :] - p[: -2 * k]) / (t[2 * k :] - t[: -2 * k])[:, None]
    return v


def _to_world(ride: RideData, p_n: FloatArray) -> FloatArray:
    out: FloatArray = ride.nominal_origin + np.einsum("nij,nj->ni", ride.nominal_rotation, p_n)
    return out


def _scored(ride: RideData) -> NDArray[np.bool_]:
    return np.asarray(ride.t_enc >= WARMUP)


def _fk_only(ride: RideData, cfg: RideConfig) -> EstimatorTrack:
    angles = counts_to_angles(ride.counts, cfg.encoder)
    p_n = forward_kinematics(cfg.chain, angles)[:, :3, 3]  # (2.7)
    world = _to_world(ride, p_n)
    vel = _central_difference(ride.t_enc, world, 2)
    keep = _scored(ride) & np.all(np.isfinite(vel), axis=1)
    return EstimatorTrack(
        "fk_only",
        ride.t_enc[keep],
        (world - ride.wrist_world)[keep],
        (vel - ride.wrist_velocity_world)[keep],
    )


def _fused(
    ride: RideData, cfg: RideConfig, with_base_motion: bool, name: str, ekf_config: LeadEKFConfig
) -> EstimatorTrack:
    ekf = LeadEKF(ekf_config)
    base = BaseMotionEstimator(
        BaseMotionConfig(lead_base_offset=tuple(float(v) for v in ride.lead_base_offset))  # type: ignore[arg-type]
    )
    angles = counts_to_angles(ride.counts, cfg.encoder)
    m = ride.t_enc.size
    p_n = np.empty((m, 3))
    v_n = np.empty((m, 3))
    flagged = 0
    i = j = 0
    for k, tk in enumerate(ride.t_enc.tolist()):
        while j < ride.t_odo.size and ride.t_odo[j] <= tk:
            base.add_odometry(
                float(ride.t_odo[j]), float(ride.odo_speed[j]), float(ride.odo_yaw_rate[j])
            )
            j += 1
        while i < ride.t_imu.size and ride.t_imu[i] <= tk:
            ti = float(ride.t_imu[i])
            base.add_gyro(ti, float(ride.base_gyro[i]))
            if with_base_motion:
                ekf.set_base_motion(base.motion(ti))
            ekf.predict_imu(
                ImuSample(
                    t=ti, angular_velocity=ride.handle_gyro[i], specific_force=ride.handle_accel[i]
                )
            )
            i += 1
        ekf.update_joint_angles(tk, angles[k])
        if ekf.faulty_joint is not None:
            flagged += 1
        p_n[k] = ekf.wrist_position
        v_n[k] = _quat.dcm_nb(ekf.attitude).T @ ekf.velocity
    world = _to_world(ride, p_n)
    rel = world - ride.nominal_origin
    spin = np.stack([np.zeros(m), np.zeros(m), ride.yaw_rate_enc], axis=1)
    vel = (
        ride.nominal_velocity
        + np.cross(spin, rel)
        + np.einsum("nij,nj->ni", ride.nominal_rotation, v_n)
    )
    keep = _scored(ride)
    counters = {"resets": ekf.resets, "faulty_joint_flagged_updates": flagged}
    for (update, reason), count in ekf.stats.rejected.items():
        counters[f"{update}_{reason.value}"] = count
    return EstimatorTrack(
        name,
        ride.t_enc[keep],
        (world - ride.wrist_world)[keep],
        (vel - ride.wrist_velocity_world)[keep],
        counters,
    )


def _link_angle(ride: RideData) -> EstimatorTrack:
    lead = LinkAngleLead(
        LinkAngleLeadConfig(
            lengths=tuple(float(d) for d in ride.link_lengths),
            handle_offset=tuple(float(v) for v in ride.handle_offset),  # type: ignore[arg-type]
        )
    )
    enc_dt = float(ride.t_enc[1] - ride.t_enc[0])
    idx, wrists = [], []
    for i, ti in enumerate(ride.t_imu.tolist()):
        gyro = np.vstack([ride.link_gyro[i], ride.handle_gyro[i]])
        accel = np.vstack([ride.link_accel[i], ride.handle_accel[i]])
        mag = np.vstack([ride.link_mag[i], ride.handle_mag[i]])
        lead.update(ti, gyro, accel, mag)
        k = round(ti / enc_dt)
        if k < ride.t_enc.size and abs(ride.t_enc[k] - ti) < 1e-9 and lead.aligned:
            R = ride.nominal_rotation[k]
            origin = ride.nominal_origin[k] + R @ ride.link_origin_nominal
            idx.append(k)
            wrists.append(lead.wrist(origin))
    ks = np.asarray(idx, dtype=np.int64)
    world = np.asarray(wrists)
    vel = _central_difference(ride.t_enc[ks], world, 1)
    keep = (ride.t_enc[ks] >= WARMUP) & np.all(np.isfinite(vel), axis=1)
    return EstimatorTrack(
        "link_angle",
        ride.t_enc[ks][keep],
        (world - ride.wrist_world[ks])[keep],
        (vel - ride.wrist_velocity_world[ks])[keep],
    )


def run_estimators(
    ride: RideData,
    cfg: RideConfig,
    ekf_config: LeadEKFConfig | None = None,
    names: tuple[str, ...] = ESTIMATORS,
) -> dict[str, EstimatorTrack]:
    """The estimators ``names`` (of :data:`ESTIMATORS`) on ``ride`` (module docstring).

    Args:
        ride: the ride's truth and sensors.
        cfg: the ride's configuration (chain, encoders).
        ekf_config: the fused filters' configuration (default: the library's).
        names: which estimators to run.

    Raises:
        KeyError: an unknown estimator name.
    """
    ec = ekf_config if ekf_config is not None else LeadEKFConfig()
    runners = {
        "fk_only": lambda: _fk_only(ride, cfg),
        "fused": lambda: _fused(ride, cfg, True, "fused", ec),
        "fused_unknown_base": lambda: _fused(ride, cfg, False, "fused_unknown_base", ec),
        "link_angle": lambda: _link_angle(ride),
    }
    return {name: runners[name]() for name in names}


def rms(values: FloatArray) -> float:
    """3-D RMS of (N, 3) values."""
    return float(math.sqrt(float(np.mean(np.sum(values**2, axis=1)))))
