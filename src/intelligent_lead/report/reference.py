"""The thesis's measured numbers and the project's targets.

Values printed in Cho (2013), chapter 5: user distance mean/max/min of the guide-dog
emulation (§5.5, Fig. 5.12), of the collaboration run (§5.4) and the mean of the joystick
run (§5.3, Fig. 5.9). The targets are the project's acceptance criteria: no collision in
any experiment; in the guide-dog and collaboration runs a mean distance within 0.02 m of
the desired 0.8 m and a spread (max − min) no wider than the thesis's; every waypoint
reached within 0.15 m in the modes that use the pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from intelligent_lead.navigation.control import DEFAULT_DESIRED_DISTANCE

__all__ = [
    "DESIRED_DISTANCE",
    "DISTANCE_MEAN_TOLERANCE",
    "REACH_TOLERANCE",
    "ROUTE_CORRIDOR",
    "ROUTE_MAX_GAP",
    "THESIS",
    "ThesisDistance",
    "ThesisReference",
]

DESIRED_DISTANCE = DEFAULT_DESIRED_DISTANCE
"""p_d of (4.11), m: the controller's default (reports read the value that ran)."""
DISTANCE_MEAN_TOLERANCE = 0.02
"""Allowed |mean O_D − p_d|, m."""
REACH_TOLERANCE = 0.15
"""A waypoint counts as reached within this distance, m."""
ROUTE_CORRIDOR = 0.5
"""A route sample counts as covered when the robot passes within this, m."""
ROUTE_MAX_GAP = 2.0
"""The longest stretch of route a covered track may leave between two covered samples, m:
a detour round an obstacle on the straight line between two waypoints (the guide-dog
room's O1) leaves about 1.5 m of that line more than the corridor away."""
USER_STEERED_DISTANCE_TOLERANCE = 0.03
"""Allowed |mean distance − p_d| where the user steers (joystick, collaboration), m."""
MAX_STOP_FRACTION = 0.10
"""Largest fraction of a user-steered run spent under a safety stop."""
JOYSTICK_REACH = 0.5
"""The joystick's user passes each route point within this, m (no pose in that mode)."""


@dataclass(frozen=True, slots=True)
class ThesisDistance:
    """User distance statistics printed in the thesis, m (NaN: not printed)."""

    mean: float
    max: float = math.nan
    min: float = math.nan

    @property
    def spread(self) -> float:
        """max − min, m."""
        return self.max - self.min


@dataclass(frozen=True, slots=True)
class ThesisReference:
    """What the thesis reports for one experiment and which targets apply to ours.

    Attributes:
        section: thesis section.
        figures: the thesis's figure numbers reproduced.
        distance: printed user-distance statistics (None: not printed).
        claim: the qualitative result the thesis states.
        distance_target: check mean within tolerance of p_d and spread ≤ the thesis's.
        waypoint_target: check every waypoint reached within ``reach_tolerance``.
        reach_tolerance: that radius, m.
        distance_tolerance: allowed |mean distance − p_d|, m.
        max_stop_fraction: largest fraction of the run under a safety stop (None: no check).
        must_finish: the run must end by its own rule (route, laps), not the time cap.
    """

    section: str
    figures: tuple[str, ...]
    distance: ThesisDistance | None
    claim: str
    distance_target: bool = False
    waypoint_target: bool = False
    reach_tolerance: float = REACH_TOLERANCE
    distance_tolerance: float = DISTANCE_MEAN_TOLERANCE
    max_stop_fraction: float | None = None
    must_finish: bool = False


THESIS: dict[str, ThesisReference] = {
    "sensor-outputs": ThesisReference(
        "5.1",
        ("5.2", "5.3"),
        None,
        "O_S and O_T are forced to 0 while the user is bent over (θ_V ≥ 45°) or the wrist "
        "is below the torso; O_D is output throughout.",
    ),
    "obstacle-avoidance": ThesisReference(
        "5.2",
        ("5.4", "5.5", "5.6"),
        None,
        "Without a user the robot drives the round trip around the four cylinders; two "
        "runs bend at the same places.",
        waypoint_target=True,
    ),
    "joystick": ThesisReference(
        "5.3",
        ("5.6", "5.7"),
        ThesisDistance(0.8101),
        "The user steers with the lead (no pose); the robot keeps 0.8 m; goal errors are "
        "large (the user steers by floor marks from behind).",
        distance_target=True,
        waypoint_target=True,
        reach_tolerance=JOYSTICK_REACH,
        distance_tolerance=USER_STEERED_DISTANCE_TOLERANCE,
        max_stop_fraction=MAX_STOP_FRACTION,
        must_finish=True,
    ),
    "collaboration": ThesisReference(
        "5.4",
        ("5.8", "5.9"),
        ThesisDistance(0.806677, 0.907718, 0.727042),
        "All inputs: goals reached more precisely than by joystick, the user's commands "
        "flatter (less effort); distance error grows in turns and shrinks on straights.",
        distance_target=True,
        waypoint_target=True,
        distance_tolerance=USER_STEERED_DISTANCE_TOLERANCE,
        max_stop_fraction=MAX_STOP_FRACTION,
        must_finish=True,
    ),
    "guide-dog": ThesisReference(
        "5.5",
        ("5.11", "5.12"),
        ThesisDistance(0.796902, 0.890403, 0.74513),
        "The robot leads the user (max 1 m/s) via two points around O1 to the target, "
        "keeping 0.8 m.",
        distance_target=True,
        waypoint_target=True,
    ),
}
"""Thesis numbers per experiment name (``ilead run`` names)."""
