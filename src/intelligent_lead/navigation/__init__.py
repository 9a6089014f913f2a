"""Navigation: occupancy maps, VFH+ obstacle avoidance, motion control, safety, planning.

Modules: :mod:`~intelligent_lead.navigation.occupancy` (grids, ROS map_server loader),
:mod:`~intelligent_lead.navigation.maps` (test maps and the writer),
:mod:`~intelligent_lead.navigation.vfh` (VFH+), :mod:`~intelligent_lead.navigation.control`
(thesis (4.10)–(4.11), four drive modes), :mod:`~intelligent_lead.navigation.safety`
(stop conditions), :mod:`~intelligent_lead.navigation.look_back` (turning toward a lost
user), :mod:`~intelligent_lead.navigation.user_speed`,
:mod:`~intelligent_lead.navigation.planner` (A*), :mod:`~intelligent_lead.navigation.route`
(routes through the via points on a known map), :mod:`~intelligent_lead.navigation.waypoints`.
See ``docs/navigation.md``.
"""

from intelligent_lead.navigation.control import (
    ControlInputs,
    ControllerConfig,
    ControlOutput,
    DiffDriveKinematics,
    MotionController,
    PDGains,
)
from intelligent_lead.navigation.occupancy import OccupancyGrid, inflate, load_map_server
from intelligent_lead.navigation.planner import plan_path
from intelligent_lead.navigation.safety import (
    SafetyConfig,
    SafetyInputs,
    SafetyStatus,
    SafetySupervisor,
)
from intelligent_lead.navigation.vfh import VFHConfig, VFHPlus, VFHResult
from intelligent_lead.navigation.waypoints import WaypointTracker

__all__ = [
    "ControlInputs",
    "ControlOutput",
    "ControllerConfig",
    "DiffDriveKinematics",
    "MotionController",
    "OccupancyGrid",
    "PDGains",
    "SafetyConfig",
    "SafetyInputs",
    "SafetyStatus",
    "SafetySupervisor",
    "VFHConfig",
    "VFHPlus",
    "VFHResult",
    "WaypointTracker",
    "inflate",
    "load_map_server",
    "plan_path",
]
