"""intelligent_lead: the Intelligent Lead guide-robot system of Cho (SNU, 2013).

Layers, lowest first (a lower layer never imports a higher one; ``tests/test_layering.py``
enforces it): ``errors``/``messages``/``atomic``/``input_files``/``_jit`` (compiled
kernels)/``_checks`` → ``geometry`` → ``kinematics`` → ``estimation`` → ``lead`` →
``navigation`` → ``sim`` → ``io`` → ``runtime`` → ``report`` → ``experiments`` →
``studies`` → ``monitor`` → ``cli``.
"""

from __future__ import annotations

from intelligent_lead.errors import (
    ConfigurationError,
    DeviceError,
    FrameError,
    IntelligentLeadError,
    InvalidInputError,
    LogFormatError,
    NoPathError,
    NotPositiveDefiniteError,
    OutOfReachError,
    OutputError,
    ScenarioError,
    SingularityError,
    TimestampError,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigurationError",
    "DeviceError",
    "FrameError",
    "IntelligentLeadError",
    "InvalidInputError",
    "LogFormatError",
    "NoPathError",
    "NotPositiveDefiniteError",
    "OutOfReachError",
    "OutputError",
    "ScenarioError",
    "SingularityError",
    "TimestampError",
    "__version__",
]
