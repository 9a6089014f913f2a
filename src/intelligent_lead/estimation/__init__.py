"""estimation: filters and their checks.

Modules: :mod:`~intelligent_lead.estimation.ekf` (generic EKF steps),
:mod:`~intelligent_lead.estimation.ahrs` (quaternion AHRS),
:mod:`~intelligent_lead.estimation.ahrs_robust` (the robust AHRS),
:mod:`~intelligent_lead.estimation.gps_ins` and
:mod:`~intelligent_lead.estimation.gps_ins_run` (GPS/INS),
:mod:`~intelligent_lead.estimation.lead_ekf` (the lead's serial-link/INS EKF),
:mod:`~intelligent_lead.estimation.quality` (quality indices),
:mod:`~intelligent_lead.estimation.pose_ekf` (the robot's odometry + landmark pose EKF),
:mod:`~intelligent_lead.estimation.consistency` (NEES/NIS), and the open-loop data
generators of the AHRS demo and the estimation benchmarks (``ahrs_sim``, ``lead_sim``).
"""

__all__ = [
    "ahrs",
    "ahrs_robust",
    "ahrs_sim",
    "base_motion",
    "consistency",
    "ekf",
    "ekf_kernels",
    "gps_ins",
    "gps_ins_run",
    "lead_config",
    "lead_ekf",
    "lead_model",
    "lead_sim",
    "link_angle_lead",
    "pose_ekf",
    "quality",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
