"""Thin typed command layer over the library (``ilead``): one ``*_cmd`` module per command,
registered by :mod:`~intelligent_lead.cli.main`."""

__all__ = [
    "ahrs_cmd",
    "gps_ins_cmd",
    "guard",
    "kinematics_cmd",
    "lead_cmd",
    "live_cmd",
    "log_cmd",
    "main",
    "monitor_cmd",
    "navigate_cmd",
    "replay_cmd",
    "run_cmd",
    "sweep_cmd",
    "typed",
    "validate",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
