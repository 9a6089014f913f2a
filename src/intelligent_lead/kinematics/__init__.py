"""kinematics: serial chains (D-H), the thesis lead as data, encoders, IK, rigid bodies.

Modules: :mod:`~intelligent_lead.kinematics.dh`, :mod:`~intelligent_lead.kinematics.lead_arm`
(Table 2.4), :mod:`~intelligent_lead.kinematics.encoder` (MAE2-A2),
:mod:`~intelligent_lead.kinematics.ik` (damped least squares),
:mod:`~intelligent_lead.kinematics.link_angle` ((2.16)), and
:mod:`~intelligent_lead.kinematics.rigid_body` (§3.1). Lengths are metres.
"""

__all__ = [
    "dh",
    "encoder",
    "ik",
    "lead_arm",
    "link_angle",
    "rigid_body",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
