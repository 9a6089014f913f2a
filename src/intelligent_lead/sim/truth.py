"""The ``/truth`` schema: the simulator's ground truth as named values, one set per tick.

One writer for every log (``ilead run``, the monitor's live runs and the recorded runs its
tests replay), so a replay reads the same names whatever recorded it:

* always: ``robot_x``, ``robot_y``, ``robot_yaw`` (true pose, m and rad), ``robot_v``,
  ``robot_omega`` (true forward speed m/s, yaw rate rad/s), ``base_roll``, ``base_pitch``
  (terrain tilt, rad), ``base_heave`` (m), ``robot_clearance`` (m);
* with a user: ``user_x``, ``user_y`` (m), ``user_distance`` (true (4.9), m),
  ``user_clearance`` (m), ``user_speed`` (m/s), ``user_holding`` (1 or 0), the wrist
  ``wrist_x/y/z`` and the ``left_shoulder_*``, ``right_shoulder_*``, ``torso_*`` joints in
  the lead-base frame (m).
"""

from __future__ import annotations

from intelligent_lead.messages import Joint
from intelligent_lead.sim.simulation import Truth

__all__ = ["TRUTH_BODY_JOINTS", "truth_values"]

TRUTH_BODY_JOINTS = (Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.TORSO)
"""Body joints logged in the lead-base frame (what the lead's outputs (4.1)-(4.9) use)."""


def truth_values(truth: Truth) -> dict[str, float]:
    """The named truth values of one control tick (see the module docstring)."""
    r = truth.robot
    values = {
        "robot_x": r.x,
        "robot_y": r.y,
        "robot_yaw": r.yaw,
        "robot_v": truth.robot_velocity[0],
        "robot_omega": truth.robot_velocity[1],
        "base_roll": truth.base_tilt[0],
        "base_pitch": truth.base_tilt[1],
        "base_heave": truth.base_tilt[2],
        "robot_clearance": truth.robot_clearance,
    }
    if truth.user_position is not None:
        values["user_x"], values["user_y"] = truth.user_position
        values["user_distance"] = truth.user_distance
        values["user_clearance"] = truth.user_clearance
        values["user_speed"] = truth.user_speed
        values["user_holding"] = float(truth.user_holding)
        if truth.wrist_lead is not None:
            for axis, v in zip("xyz", truth.wrist_lead, strict=True):
                values[f"wrist_{axis}"] = float(v)
        for joint in TRUTH_BODY_JOINTS:
            p = truth.joints_lead.get(joint)
            if p is not None:
                for axis, v in zip("xyz", p, strict=True):
                    values[f"{joint.value}_{axis}"] = float(v)
    return {k: float(v) for k, v in values.items()}
