"""sim: the closed-loop simulator of the thesis's experiments (robot, user, sensors, world).

Modules: :mod:`~intelligent_lead.sim.simulation` (the plant), :mod:`~intelligent_lead.sim.scenario`
(shipped scenarios), :mod:`~intelligent_lead.sim.robot`, :mod:`~intelligent_lead.sim.user`,
:mod:`~intelligent_lead.sim.world`, :mod:`~intelligent_lead.sim.terrain`,
:mod:`~intelligent_lead.sim.handle`, the ``sensors_*`` models, :mod:`~intelligent_lead.sim.faults`,
:mod:`~intelligent_lead.sim.truth` (the ``/truth`` schema), :mod:`~intelligent_lead.sim.clock`
and :mod:`~intelligent_lead.sim.urdf`. See ``docs/simulator.md``.
"""

__all__ = [
    "camera_mount",
    "clock",
    "faults",
    "handle",
    "iso8608",
    "lead_ride",
    "robot",
    "scenario",
    "sensors_encoders",
    "sensors_force",
    "sensors_gps",
    "sensors_imu",
    "sensors_landmark",
    "sensors_laser",
    "sensors_link_imu",
    "sensors_odometry",
    "sensors_skeleton",
    "simulation",
    "terrain",
    "truth",
    "urdf",
    "user",
    "user_body",
    "user_config",
    "user_gestures",
    "user_leader",
    "user_track",
    "world",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
