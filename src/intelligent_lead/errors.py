"""One exception family for the whole package.

Every error a caller can act on is an :class:`IntelligentLeadError`; the subclasses say
which contract was broken so that a program can tell bad input from a numerical failure
or a device fault without parsing messages.
"""

from __future__ import annotations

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
]


class IntelligentLeadError(Exception):
    """Base class of every error raised by intelligent_lead."""


class InvalidInputError(IntelligentLeadError, ValueError):
    """An input has the wrong shape, a NaN/inf, or a value outside its domain."""


class TimestampError(InvalidInputError):
    """A message's timestamp goes backwards (or is not finite)."""


class SingularityError(IntelligentLeadError, ArithmeticError):
    """A representation is singular here (gimbal lock, Euler-rate matrix at θ = ±90°)."""


class NotPositiveDefiniteError(IntelligentLeadError, ArithmeticError):
    """A covariance matrix lost symmetry or positive definiteness."""


class OutOfReachError(IntelligentLeadError):
    """Inverse kinematics found no configuration: the target is outside the workspace."""


class ConfigurationError(IntelligentLeadError, ValueError):
    """A parameter set is inconsistent (for example VFH+ weights with μ1 ≤ μ2 + μ3)."""


class NoPathError(IntelligentLeadError):
    """A planner found no collision-free path (or start/goal lie inside an obstacle)."""


class ScenarioError(ConfigurationError):
    """A scenario or map file is invalid (unknown keys, overlapping start, bad image)."""


class FrameError(InvalidInputError):
    """A message is expressed in a frame the consumer cannot use."""


class LogFormatError(IntelligentLeadError):
    """A log file is unreadable, truncated or has unexpected topics."""


class DeviceError(IntelligentLeadError):
    """A device did not answer, answered garbage, or was unplugged."""


class OutputError(IntelligentLeadError):
    """An output cannot be written: its folder is missing or read-only, it names a
    directory, or it resolves to one of the run's inputs (which is never overwritten)."""
