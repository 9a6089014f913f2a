"""The one builder of the on-board software's configuration.

Every entry point (``ilead run``, the ablations, the robustness study, ``ilead sweep``,
``ilead navigate``, ``ilead replay``, ``ilead monitor``, ``ilead live``) gets its
:class:`~intelligent_lead.runtime.system.SystemConfig` from :func:`build_system_config`:
a function of the robot description, the scenario's route (waypoints, laps, map), the
drive mode and *explicit overrides*.

The parts that follow from the robot file are derived here and nowhere else:

* :func:`robot_kinematics` — wheel base and wheel limits of the drive;
* :func:`robot_localisation` — the pose tracker's odometry wheel base;
* :func:`robot_safety` — the stop-zone footprint and the lead base's offset;
* :func:`robot_vfh` — VFH+ with the robot's radius;
* :func:`robot_lead` — the lead the robot carries, and the base's motion from its wheel
  odometry (lead-base mount, wheel base);
* the laser's pose in base_link.

Overrides are a mapping of field names of :class:`SystemConfig` (``"reach_radius"``) or
dotted paths into its sub-configurations (``"controller.max_angular"``,
``"controller.heading_gains.kp"``); a nested mapping (``{"controller": {"max_angular":
0.6}}``) means the same. A name that is not a field of the dataclass it addresses is a
:class:`~intelligent_lead.errors.ConfigurationError` naming the fields that exist; there
are no shadow classes of default values.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.estimation.base_motion import BaseMotionConfig
from intelligent_lead.estimation.pose_ekf import LocalisationConfig
from intelligent_lead.lead.pipeline import LeadPipelineConfig
from intelligent_lead.messages import DriveMode, LeadKind, Source
from intelligent_lead.navigation.control import ControllerConfig, DiffDriveKinematics
from intelligent_lead.navigation.occupancy import OccupancyGrid
from intelligent_lead.navigation.safety import SafetyConfig
from intelligent_lead.navigation.vfh import VFHConfig
from intelligent_lead.runtime.system import (
    MODE_INPUTS,
    SystemConfig,
    default_lead_config,
    guide_controller_config,
    guide_vfh_config,
)
from intelligent_lead.sim.robot import RobotConfig
from intelligent_lead.sim.scenario import Scenario

__all__ = [
    "Overrides",
    "apply_overrides",
    "build_system_config",
    "default_mode",
    "flatten_overrides",
    "merge_overrides",
    "robot_controller",
    "robot_kinematics",
    "robot_lead",
    "robot_localisation",
    "robot_safety",
    "robot_vfh",
    "scenario_system_config",
]

Overrides = Mapping[str, object]
"""Field name or dotted path → value (see the module docstring)."""

_D = TypeVar("_D")


# ---------------------------------------------------------------- overrides
def flatten_overrides(overrides: Overrides | None, prefix: str = "") -> dict[str, object]:
    """``{"a": {"b": 1}, "c.d": 2}`` → ``{"a.b": 1, "c.d": 2}`` (order kept)."""
    out: dict[str, object] = {}
    for key, value in (overrides or {}).items():
        if not isinstance(key, str) or not key:
            raise ConfigurationError(f"override names must be non-empty strings, got {key!r}")
        path = f"{prefix}{key}"
        if isinstance(value, Mapping) and value and all(isinstance(k, str) for k in value):
            out.update(flatten_overrides(value, path + "."))
        else:
            out[path] = value
    return out


def merge_overrides(*layers: Overrides | None) -> dict[str, object]:
    """Later layers win, key by key (after flattening)."""
    out: dict[str, object] = {}
    for layer in layers:
        out.update(flatten_overrides(layer))
    return out


def apply_overrides(config: _D, overrides: Overrides | None, *, label: str = "") -> _D:
    """``config`` with ``overrides`` applied, each checked against the dataclass fields.

    Args:
        config: a (frozen) dataclass instance.
        overrides: field name / dotted path → value.
        label: how the error names ``config`` (default: its class name).

    Raises:
        ConfigurationError: a name that is not a field, a path through a field that is not
            a dataclass, or a value the dataclass rejects.
    """
    flat = flatten_overrides(overrides)
    if not flat:
        return config
    groups: dict[str, dict[str, object]] = {}
    direct: dict[str, object] = {}
    for path, value in flat.items():
        head, _, rest = path.partition(".")
        if rest:
            groups.setdefault(head, {})[rest] = value
        else:
            direct[head] = value
    where = label or type(config).__name__
    names = _field_names(config, where)
    changes: dict[str, Any] = {}
    for name in [*direct, *groups]:
        if name not in names:
            known = ", ".join(sorted(names))
            raise ConfigurationError(f"{where} has no field {name!r} (fields: {known})")
    for name, value in direct.items():
        changes[name] = _coerce(getattr(config, name), value, f"{where}.{name}")
    for name, sub in groups.items():
        current = changes.get(name, getattr(config, name))
        if not dataclasses.is_dataclass(current) or isinstance(current, type):
            raise ConfigurationError(f"{where}.{name} is not a configuration with fields")
        changes[name] = apply_overrides(current, sub, label=f"{where}.{name}")
    try:
        return dataclasses.replace(config, **changes)  # type: ignore[type-var]
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{where}: {exc}") from exc


def _field_names(config: object, where: str) -> set[str]:
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise ConfigurationError(f"{where} is not a configuration with fields")
    return {f.name for f in dataclasses.fields(config) if f.init}


def _coerce(current: object, value: object, where: str) -> object:
    """Numbers given as the other numeric kind take the field's kind; bools stay bools."""
    if isinstance(current, bool) or isinstance(value, bool):
        if isinstance(current, bool) != isinstance(value, bool):
            raise ConfigurationError(f"{where} must be {type(current).__name__}, got {value!r}")
        return value
    if isinstance(current, float) and isinstance(value, int):
        return float(value)
    if isinstance(current, int) and isinstance(value, float):
        if not value.is_integer():
            raise ConfigurationError(f"{where} must be an integer, got {value!r}")
        return int(value)
    if isinstance(current, int | float) and not isinstance(value, int | float):
        raise ConfigurationError(f"{where} must be a number, got {value!r}")
    return value


# ---------------------------------------------------------------- from the robot file
def robot_kinematics(robot: RobotConfig) -> DiffDriveKinematics:
    """The drive: wheel base and wheel speed/acceleration limits of the robot file."""
    return DiffDriveKinematics(
        wheel_base=robot.wheel_base,
        max_wheel_speed=robot.max_wheel_speed,
        max_wheel_accel=robot.max_wheel_accel,
    )


def robot_localisation(robot: RobotConfig) -> LocalisationConfig:
    """The pose tracker, integrating odometry over the robot file's wheel base."""
    return LocalisationConfig(wheel_base=robot.wheel_base)


def robot_safety(robot: RobotConfig) -> SafetyConfig:
    """The safety supervisor with the robot file's footprint and lead-base mount; with the
    link-angle lead its AHRS units, not encoders and handle IMU, must be fresh."""
    lead = robot.mounts["lead_base"]
    base = SafetyConfig(robot_radius=robot.footprint_radius, lead_base_offset=(lead.x, lead.y))
    if robot.lead is not LeadKind.LINK_ANGLE:
        return base
    required: dict[DriveMode, dict[Source, float]] = {}
    for mode, sources in base.required_sources.items():
        limits = dict(sources)
        serial = [limits.pop(s) for s in (Source.ENCODERS, Source.IMU) if s in limits]
        if serial:
            limits[Source.LINK_IMU] = max(serial)
        required[mode] = limits
    return dataclasses.replace(base, required_sources=required)


def robot_lead(robot: RobotConfig) -> LeadPipelineConfig:
    """The lead pipeline for the robot file: its lead, and the lead EKF's base motion from
    the wheel odometry (:class:`~intelligent_lead.estimation.base_motion.
    BaseMotionEstimator`), with the lead base's offset from the axle in ``lead_base`` axes
    (x right = −y of base_link, y forward = x, z up) and the robot's wheel base."""
    mount = robot.mounts["lead_base"]
    motion = BaseMotionConfig(lead_base_offset=(-mount.y, mount.x, mount.z))
    return dataclasses.replace(
        default_lead_config(), kind=robot.lead, base_motion=motion, wheel_base=robot.wheel_base
    )


def robot_vfh(robot: RobotConfig) -> VFHConfig:
    """VFH+ as the guide robot runs it, with the robot file's radius."""
    return guide_vfh_config(robot.footprint_radius)


def robot_controller(robot: RobotConfig) -> ControllerConfig:
    """The guide robot's motion controller on the robot file's drive."""
    return guide_controller_config(robot_kinematics(robot))


# ---------------------------------------------------------------- the builder
def build_system_config(
    robot: RobotConfig,
    mode: DriveMode,
    *,
    waypoints: Iterable[tuple[float, float]] = (),
    laps: int = 1,
    route_map: OccupancyGrid | None = None,
    overrides: Overrides | None = None,
) -> SystemConfig:
    """The on-board software's configuration: robot + route + mode + explicit overrides.

    Args:
        robot: the robot description (``sim/scenarios/robots/*.toml``).
        mode: drive mode.
        waypoints: world (x, y) targets, m (dropped in the modes that use no pose).
        laps: passes through the waypoints.
        route_map: known map the legs between waypoints are planned on (None: straight).
        overrides: field names / dotted paths of :class:`SystemConfig` → values.

    Raises:
        ConfigurationError: an unknown override, or a configuration its dataclass rejects.
    """
    uses_pose = MODE_INPUTS[mode].pose
    laser = robot.mounts["laser"]
    base = SystemConfig(
        mode=mode,
        waypoints=tuple(waypoints) if uses_pose else (),
        laps=laps,
        lead=robot_lead(robot),
        vfh=robot_vfh(robot),
        controller=robot_controller(robot),
        safety=robot_safety(robot),
        localisation=robot_localisation(robot),
        laser_pose_in_base=(laser.x, laser.y, laser.yaw),
        route_map=route_map if uses_pose else None,
    )
    return apply_overrides(base, overrides)


def default_mode(scenario: Scenario) -> DriveMode:
    """The scenario's mode; if it names none, guide dog with waypoints, else mobile
    joystick (the one mode that needs no pose)."""
    if scenario.mode is not None:
        return scenario.mode
    return DriveMode.GUIDE_DOG if scenario.waypoints else DriveMode.MOBILE_JOYSTICK


def scenario_system_config(
    scenario: Scenario,
    mode: DriveMode | None = None,
    *,
    overrides: Overrides | None = None,
    plan_routes: bool = True,
) -> SystemConfig:
    """:func:`build_system_config` for a simulated scenario.

    The scenario gives the robot, the waypoints and laps; when the mode uses the pose and
    ``plan_routes`` is set, the room's map (rasterised from the world) plans the legs
    between the waypoints (see :mod:`intelligent_lead.navigation.route`).

    Args:
        scenario: a loaded scenario.
        mode: drive mode; None: :func:`default_mode`.
        overrides: see :func:`build_system_config`.
        plan_routes: plan legs on the known map.
    """
    from intelligent_lead.navigation.route import rasterize

    chosen = mode or default_mode(scenario)
    grid = (
        rasterize(scenario.world.clearance, scenario.world.bounds)
        if MODE_INPUTS[chosen].pose and plan_routes
        else None
    )
    return build_system_config(
        scenario.robot,
        chosen,
        waypoints=scenario.waypoints,
        laps=scenario.laps,
        route_map=grid,
        overrides=overrides,
    )
