"""One sweep run as a pure function: :func:`run_one` ``(RunSpec) -> RunResult``.

The run's parameters are applied to the configurations of
:func:`intelligent_lead.experiments.robustness.run_guide_dog` (user, sensors, terrain,
controller, safety, random obstacles, faults) and the run is scored there. Every exception
— a bad parameter combination as much as a bug — is caught into the result with its
traceback and counted as an error: a sweep never loses a run.

Random obstacle layouts are drawn from the run's seed, so they are part of the run's
identity: ``obstacles.count`` cylinders of ``obstacles.radius`` (0.25 m) placed uniformly in
the room, at least ``_WALL_MARGIN`` from the walls, :data:`START_KEEPOUT` from the robot's
start (the user stands behind it), :data:`WAYPOINT_KEEPOUT` from every waypoint and
apart from each other; a layout is accepted only when the scenario validator agrees (start
clear, every waypoint reachable by the robot's footprint).
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, fields, replace
from enum import StrEnum
from typing import Any

import numpy as np

from intelligent_lead.errors import ConfigurationError, ScenarioError
from intelligent_lead.experiments.robustness import (
    Cylinder,
    GuideDogRunConfig,
    run_guide_dog,
    scenario_with_cylinders,
)
from intelligent_lead.sim.scenario import load_scenario
from intelligent_lead.sim.simulation import SensorSuite
from intelligent_lead.sim.user import UserConfig
from intelligent_lead.studies.spec import RunSpec

__all__ = [
    "START_KEEPOUT",
    "WAYPOINT_KEEPOUT",
    "RunResult",
    "RunStatus",
    "build_config",
    "random_cylinders",
    "run_one",
]

START_KEEPOUT = 1.6
"""No random obstacle centre within this of the start (robot, lead and user), m."""
WAYPOINT_KEEPOUT = 0.7
"""No random obstacle centre within this of a waypoint, m."""
_WALL_MARGIN = 0.2
_MAX_TRIES = 200
_MAX_DRAWS_PER_OBSTACLE = 1_000

_NOISE_FIELDS = {
    "laser": ("sigma_near", "sigma_far"),
    "landmark": ("position_std", "heading_std"),
    "skeleton": ("noise_floor", "noise_quadratic"),
    "imu": ("gyro_noise_density", "accel_noise_density"),
    "encoders": ("noise_counts_std",),
    "odometry": ("speed_std",),
    "force": ("noise_std",),
}


class RunStatus(StrEnum):
    """Outcome of a run (stored as its text value)."""

    OK = "ok"
    ERROR = "error"


@dataclass(frozen=True, slots=True)
class RunResult:
    """What one run produced.

    Attributes:
        run_id: the spec's stable id.
        index: the run's position in the sweep.
        status: OK or ERROR.
        metrics: scores (``GuideDogRunResult.as_dict``) or {} on error.
        error: the traceback on error, else "".
        wall_time: wall-clock seconds the run took (including a failed one).
        spec: the run's identity (parameters, faults, seed).
    """

    run_id: str
    index: int
    status: RunStatus
    metrics: dict[str, Any]
    error: str
    wall_time: float
    spec: dict[str, Any]


def random_cylinders(
    scenario: str, count: int, radius: float, rng: np.random.Generator
) -> tuple[Cylinder, ...]:
    """A valid random obstacle layout (see the module docstring).

    Raises:
        ConfigurationError: no valid layout found in ``_MAX_TRIES`` attempts, or the
            room has no place for all of them (``_MAX_DRAWS_PER_OBSTACLE`` random
            positions per obstacle tried).
    """
    if count <= 0:
        return ()
    if not (math.isfinite(radius) and radius > 0):
        raise ConfigurationError(f"obstacles.radius must be positive, got {radius}")
    base = load_scenario(scenario)
    x0, y0, x1, y1 = base.world.bounds
    lo_x, hi_x = x0 + radius + _WALL_MARGIN, x1 - radius - _WALL_MARGIN
    lo_y, hi_y = y0 + radius + _WALL_MARGIN, y1 - radius - _WALL_MARGIN
    start = (base.start.x, base.start.y)
    for _ in range(_MAX_TRIES):
        placed: list[Cylinder] = []
        draws = 0
        while len(placed) < count:
            draws += 1
            if draws > _MAX_DRAWS_PER_OBSTACLE * count:
                # Rejection sampling never ends in a room too small for the obstacles.
                raise ConfigurationError(
                    f"cannot place {count} obstacles of radius {radius:g} m in {scenario}: "
                    f"{draws - 1} random positions tried, {len(placed)} fit"
                )
            x, y = float(rng.uniform(lo_x, hi_x)), float(rng.uniform(lo_y, hi_y))
            if math.dist((x, y), start) < START_KEEPOUT:
                continue
            if any(math.dist((x, y), w) < WAYPOINT_KEEPOUT + radius for w in base.waypoints):
                continue
            if any(math.dist((x, y), (c[0], c[1])) < 2 * radius + 0.1 for c in placed):
                continue
            if float(base.world.clearance(np.array([[x, y]]))[0]) < radius + _WALL_MARGIN:
                continue
            placed.append((x, y, radius))
        try:
            scenario_with_cylinders(scenario, placed)
        except ScenarioError:
            continue
        return tuple(placed)
    raise ConfigurationError(f"no valid layout of {count} obstacles in {_MAX_TRIES} tries")


def _numeric(spec: RunSpec, name: str, default: float) -> float:
    value = spec.param(name, default)
    if isinstance(value, str):
        raise ConfigurationError(f"parameter {name} must be a number, got {value!r}")
    return float(value)


def _apply_fields(obj: Any, section: str, spec: RunSpec) -> Any:
    prefix = section + "."
    changes: dict[str, Any] = {}
    names = {f.name: f.type for f in fields(obj)}
    for key, value in spec.params:
        if key.startswith(prefix) and key[len(prefix) :] in names:
            fname = key[len(prefix) :]
            if isinstance(value, str):
                raise ConfigurationError(f"parameter {key} must be a number")
            changes[fname] = round(value) if names[fname] == "int" else float(value)
    return replace(obj, **changes) if changes else obj


_GAIN_PARAMETERS = {
    "controller.heading_kp": "controller.heading_gains.kp",
    "controller.heading_kd": "controller.heading_gains.kd",
    "controller.distance_kp": "controller.distance_gains.kp",
    "controller.distance_kd": "controller.distance_gains.kd",
}
"""Sweep names of the PD gains → their dotted paths in the system configuration."""


def _system_overrides(spec: RunSpec) -> dict[str, object]:
    """The spec's ``controller.*`` and ``safety.*`` parameters as system overrides (checked
    against the dataclass fields by the one builder)."""
    out: dict[str, object] = {}
    for key, value in spec.params:
        if not key.startswith(("controller.", "safety.")):
            continue
        if isinstance(value, str):
            raise ConfigurationError(f"parameter {key} must be a number")
        out[_GAIN_PARAMETERS.get(key, key)] = value
    return out


def build_config(spec: RunSpec) -> GuideDogRunConfig:
    """The run configuration a :class:`RunSpec` describes."""
    if spec.experiment != "guide-dog":
        raise ConfigurationError(f"unknown experiment {spec.experiment!r}")
    scenario = load_scenario(spec.scenario)
    max_speed = scenario.user.max_speed if scenario.user is not None else 1.0
    user = _apply_fields(UserConfig(max_speed=max_speed), "user", spec)
    scale = _numeric(spec, "sensors.noise_scale", 1.0)
    if not (math.isfinite(scale) and scale >= 0):
        raise ConfigurationError("sensors.noise_scale must be ≥ 0")
    sensors = SensorSuite()
    parts: dict[str, Any] = {}
    for section in _NOISE_FIELDS:
        cfg = getattr(sensors, section)
        if scale != 1.0:
            cfg = replace(cfg, **{f: getattr(cfg, f) * scale for f in _NOISE_FIELDS[section]})
        parts[section] = _apply_fields(cfg, section, spec)
    sensors = replace(sensors, **parts)
    overrides = _system_overrides(spec)
    roughness = spec.param("terrain.roughness", -1.0)
    count = round(_numeric(spec, "obstacles.count", 0.0))
    radius = _numeric(spec, "obstacles.radius", 0.25)
    cylinders = random_cylinders(
        spec.scenario, count, radius, np.random.default_rng([spec.seed, 0x0B57])
    )
    return GuideDogRunConfig(
        scenario=spec.scenario,
        duration=spec.duration,
        seed=spec.seed,
        faults=spec.faults,
        fault_seed=spec.seed,
        user=user,
        sensors=sensors,
        roughness=None if isinstance(roughness, str) or roughness < 0 else float(roughness),
        cylinders=cylinders,
        overrides=overrides,
    )


def run_one(spec: RunSpec) -> RunResult:
    """Run one sweep run; never raises (errors are results)."""
    t0 = time.perf_counter()
    try:
        metrics = run_guide_dog(build_config(spec)).as_dict()
        return RunResult(
            run_id=spec.run_id,
            index=spec.index,
            status=RunStatus.OK,
            metrics=metrics,
            error="",
            wall_time=time.perf_counter() - t0,
            spec=spec.identity(),
        )
    except Exception:
        return RunResult(
            run_id=spec.run_id,
            index=spec.index,
            status=RunStatus.ERROR,
            metrics={},
            error=traceback.format_exc(),
            wall_time=time.perf_counter() - t0,
            spec=spec.identity(),
        )
