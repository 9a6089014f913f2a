"""runtime: composes the on-board software and runs it.

Modules: :mod:`~intelligent_lead.runtime.configure` (the one builder of the system
configuration), :mod:`~intelligent_lead.runtime.system` (``GuideRobotSystem``, the one
pipeline), :mod:`~intelligent_lead.runtime.loop` (closed loop, control clock),
:mod:`~intelligent_lead.runtime.replay` (log replay and run metadata),
:mod:`~intelligent_lead.runtime.live` (live devices), and the localisation and route
parts the system composes (:mod:`~intelligent_lead.runtime.localisation`,
:mod:`~intelligent_lead.runtime.route`).
"""

__all__ = [
    "configure",
    "live",
    "localisation",
    "loop",
    "replay",
    "route",
    "system",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
