"""geometry: pure functions on rotations, quaternions, transforms and geodesy.

Modules: :mod:`~intelligent_lead.geometry.quaternion` (scalar-first Hamilton quaternions),
:mod:`~intelligent_lead.geometry.rotations` (NASA-airplane roll/pitch/yaw, ``C_n^b``,
Euler rates), :mod:`~intelligent_lead.geometry.conventions` (every convention of thesis
Tables 2.1–2.2), :mod:`~intelligent_lead.geometry.transforms` (homogeneous transforms),
:mod:`~intelligent_lead.geometry.geodesy` (WGS-84). Imports nothing of ours above
``errors``/``messages``.
"""

__all__ = [
    "conventions",
    "geodesy",
    "quaternion",
    "rotations",
    "transforms",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
