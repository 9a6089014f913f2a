"""One robot, one configuration path.

For every shipped scenario, the on-board configuration that ``ilead run``, the robustness
study, ``ilead sweep`` and ``ilead monitor`` would run compares equal field by field, apart
from the overrides each one states on purpose (:data:`INTENTIONAL`). The robot-derived parts
are checked against the robot file itself, read here with ``tomllib``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable, Iterator
from enum import Enum
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, IntelligentLeadError
from intelligent_lead.experiments.definitions import DEFINITIONS, definition_for_scenario
from intelligent_lead.experiments.robustness import GuideDogRunConfig, system_config
from intelligent_lead.experiments.runner import run_system_config
from intelligent_lead.monitor.sources import live_system_config
from intelligent_lead.navigation.control import PDGains
from intelligent_lead.runtime.configure import apply_overrides, scenario_system_config
from intelligent_lead.runtime.system import SystemConfig
from intelligent_lead.sim.scenario import list_scenarios, load_scenario
from intelligent_lead.studies.runner import build_config
from intelligent_lead.studies.spec import RunSpec

SCENARIOS = list_scenarios()

INTENTIONAL: dict[str, frozenset[str]] = {
    "run": frozenset(),
    "robustness": frozenset(),
    "sweep": frozenset(),
    "monitor": frozenset(),
}
"""Fields each entry point sets differently on purpose (none today: the studies and the
monitor run the robot the headline experiments report on)."""


def _diff(a: object, b: object, path: str = "") -> Iterator[str]:
    """Paths at which two configurations differ (recursing into dataclasses, mappings,
    sequences and arrays)."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            yield path or "<root>"
            return
        for f in dataclasses.fields(a):
            yield from _diff(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not np.array_equal(np.asarray(a), np.asarray(b)):
            yield path
    elif isinstance(a, dict) and isinstance(b, dict):
        for key in a.keys() | b.keys():
            yield from _diff(a.get(key), b.get(key), f"{path}[{key!r}]")
    elif isinstance(a, tuple | list) and isinstance(b, tuple | list):
        if len(a) != len(b):
            yield path
        else:
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                yield from _diff(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return
    elif isinstance(a, Enum) or isinstance(b, Enum):
        if a is not b:
            yield path
    elif a != b:
        yield path


def _entry_points(name: str) -> dict[str, Callable[[], SystemConfig]]:
    scenario = load_scenario(name)
    spec = RunSpec("guide-dog", name, 5.0, 0, (), ())
    points: dict[str, Callable[[], SystemConfig]] = {
        "robustness": lambda: system_config(GuideDogRunConfig(scenario=name)),
        "sweep": lambda: system_config(build_config(spec)),
        "monitor": lambda: live_system_config(scenario),
    }
    definition = definition_for_scenario(name)
    if definition is not None:
        points["run"] = lambda: run_system_config(definition, scenario)
    return points


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_entry_point_runs_the_same_configuration(name: str) -> None:
    configs = {label: build() for label, build in _entry_points(name).items()}
    reference_label = "run" if "run" in configs else "robustness"
    reference = configs[reference_label]
    for label, config in configs.items():
        allowed = INTENTIONAL[label] | INTENTIONAL[reference_label]
        differing = {p for p in _diff(reference, config) if p.split(".")[1] not in allowed}
        assert not differing, f"{name}: {label} differs from {reference_label} at {differing}"


def _robot_file(name: str) -> dict[str, object]:
    scenario = load_scenario(name)
    assert scenario.path is not None
    raw = tomllib.loads(scenario.path.read_text(encoding="utf-8"))
    robots = Path(scenario.path).parent / "robots"
    return tomllib.loads((robots / f"{raw['robot']}.toml").read_text(encoding="utf-8"))


@pytest.mark.parametrize("name", SCENARIOS)
def test_robot_file_reaches_every_sub_configuration(name: str) -> None:
    robot = _robot_file(name)
    config = system_config(GuideDogRunConfig(scenario=name))
    mounts = robot["mounts"]
    assert isinstance(mounts, dict)
    lead, laser = mounts["lead_base"], mounts["laser"]
    assert config.localisation.wheel_base == robot["wheel_base"]
    assert config.controller.kinematics.wheel_base == robot["wheel_base"]
    assert config.controller.kinematics.max_wheel_speed == robot["max_wheel_speed"]
    assert config.controller.kinematics.max_wheel_accel == robot["max_wheel_accel"]
    assert config.safety.robot_radius == robot["footprint_radius"]
    assert config.vfh.robot_radius == robot["footprint_radius"]
    assert config.safety.lead_base_offset == (lead.get("x", 0.0), lead.get("y", 0.0))
    assert config.laser_pose_in_base == (
        laser.get("x", 0.0),
        laser.get("y", 0.0),
        laser.get("yaw", 0.0),
    )


def test_the_guide_dog_study_plans_on_the_room_map_with_the_experiment_settings() -> None:
    config = system_config(GuideDogRunConfig(scenario="guide_dog"))
    assert config.route_map is not None
    overrides = DEFINITIONS["guide-dog"].overrides
    assert config.reach_radius == overrides["reach_radius"]
    assert config.controller.max_angular == overrides["controller.max_angular"]
    assert config.controller.heading_gains == overrides["controller.heading_gains"]


def test_a_sweep_parameter_is_the_only_difference() -> None:
    base = system_config(build_config(RunSpec("guide-dog", "guide_dog", 5.0, 0, (), ())))
    spec = RunSpec(
        "guide-dog",
        "guide_dog",
        5.0,
        0,
        (("controller.heading_kp", 2.5), ("safety.max_user_speed", 1.3)),
        (),
    )
    swept = system_config(build_config(spec))
    assert set(_diff(base, swept)) == {".controller.heading_gains.kp", ".safety.max_user_speed"}


def test_overrides_are_checked_against_the_dataclass_fields() -> None:
    config = scenario_system_config(load_scenario("guide_dog"))
    changed = apply_overrides(
        config, {"controller": {"max_angular": 1, "heading_gains.kd": 0.1}, "laps": 2.0}
    )
    assert changed.controller.max_angular == 1.0
    assert isinstance(changed.controller.max_angular, float)
    assert changed.controller.heading_gains == PDGains(config.controller.heading_gains.kp, 0.1)
    assert changed.laps == 2
    assert isinstance(changed.laps, int)
    with pytest.raises(
        ConfigurationError, match=r"SystemConfig\.controller has no field 'max_angulr'"
    ):
        apply_overrides(config, {"controller.max_angulr": 1.0})
    with pytest.raises(ConfigurationError, match="has no field 'nope'"):
        apply_overrides(config, {"nope": 1})
    with pytest.raises(ConfigurationError, match="is not a configuration"):
        apply_overrides(config, {"reach_radius.x": 1.0})
    with pytest.raises(ConfigurationError, match="must be a number"):
        apply_overrides(config, {"reach_radius": "far"})
    with pytest.raises(IntelligentLeadError):
        apply_overrides(config, {"controller.max_angular": -1.0})  # the dataclass rejects it


def test_an_unknown_override_in_a_run_is_a_configuration_error() -> None:
    with pytest.raises(ConfigurationError, match="has no field"):
        system_config(GuideDogRunConfig(overrides={"safety.max_user_sped": 1.0}))
