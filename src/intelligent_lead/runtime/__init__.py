"""runtime: composes the on-board software and runs it.

Modules: :mod:`~intelligent_lead.runtime.configure` (the one builder of the system
configuration), :mod:`~intelligent_lead.runtime.system` (``GuideRobotSystem``, the one
pipeline), :mod:`~intelligent_lead.runtime.loop` (closed loop, control clock),
:mod:`~intelligent_lead.runtime.replay` (log replay and run metadata),
:mod:`~intelligent_lead.runtime.replay_files` (what a replay compares and writes),
:mod:`~intelligent_lead.runtime.live` (live devices). The algorithms it composes live with
their kind (the pose EKF in :mod:`~intelligent_lead.estimation.pose_ekf`, route planning in
:mod:`~intelligent_lead.navigation.route`).
"""

__all__ = [
    "configure",
    "live",
    "live_session",
    "loop",
    "replay",
    "replay_files",
    "system",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
