"""One short faulted guide-dog run, scored from ground truth.

:func:`run_guide_dog` is one closed-loop guide-dog run (thesis §5.5 scenario, the simulator
of ``sim.simulation`` driven by ``runtime.system.GuideRobotSystem`` through
``runtime.loop.run_closed_loop``) with any faults of :mod:`intelligent_lead.sim.faults`,
scored from ground truth: collisions, the user distance kept, the O_D error, stop latency
after a fault that must stop the robot, and the estimator's recovery after a fault ends.
It is the run function of the robustness study
(:mod:`intelligent_lead.experiments.robustness`, where the definitions of the scores are)
and of the parameter sweeps (``studies``). The on-board configuration is the one
``ilead run`` uses for the scenario (:func:`system_config`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from intelligent_lead.errors import ConfigurationError, ScenarioError
from intelligent_lead.experiments.definitions import system_config_for_scenario
from intelligent_lead.input_files import read_toml
from intelligent_lead.messages import Source
from intelligent_lead.report.robustness import Cylinder, FaultOutcome, GuideDogRunResult
from intelligent_lead.runtime.loop import ControlClock, LoopHooks, run_closed_loop
from intelligent_lead.runtime.system import (
    GuideRobotSystem,
    StepRecord,
    SystemConfig,
)
from intelligent_lead.sim.faults import (
    FaultInjector,
    FaultKind,
    FaultResponse,
    FaultSpec,
    FaultyPlant,
    expected_response,
)
from intelligent_lead.sim.scenario import Scenario, load_scenario, parse_scenario
from intelligent_lead.sim.simulation import SensorSuite, Simulation, SimulationConfig, Truth
from intelligent_lead.sim.user import UserConfig

__all__ = [
    "Cylinder",
    "FaultOutcome",
    "GuideDogRunConfig",
    "GuideDogRunResult",
    "run_guide_dog",
    "scenario_with_cylinders",
    "system_config",
]


@dataclass(frozen=True, slots=True)
class GuideDogRunConfig:
    """One short guide-dog run.

    Attributes:
        scenario: shipped scenario name or TOML path.
        duration: simulated time, s (the run also ends when the route is finished).
        seed: the simulator's master seed.
        faults: faults injected (``sim.faults``).
        fault_seed: seed of the faults' random draws.
        user: the user's anthropometry and gait; None = defaults at the scenario's speed.
        sensors: sensor models.
        roughness: ground roughness (``TerrainConfig.roughness``); None keeps the scenario's.
        cylinders: extra obstacles (x, y, radius), m, added to the scenario and validated.
        overrides: system overrides on top of the scenario's experiment configuration
            (:func:`~intelligent_lead.experiments.definitions.system_config_for_scenario`:
            the robot ``ilead run`` reports on), e.g. ``{"safety.max_user_speed": 1.2}``.
        stop_speed: speed below which the robot counts as stopped, m/s.
        slow_speed: speed at or below which the robot counts as slowed, m/s.
        recovery_tolerance: |O_D − truth| that counts as recovered, m.
    """

    scenario: str = "guide_dog"
    duration: float = 10.0
    seed: int = 0
    faults: tuple[FaultSpec, ...] = ()
    fault_seed: int = 0
    user: UserConfig | None = None
    sensors: SensorSuite = field(default_factory=SensorSuite)
    roughness: float | None = None
    cylinders: tuple[Cylinder, ...] = ()
    overrides: Mapping[str, object] = field(default_factory=dict)
    stop_speed: float = 0.05
    slow_speed: float = 0.31
    recovery_tolerance: float = 0.05

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ConfigurationError(f"duration must be positive, got {self.duration}")
        if not (self.stop_speed > 0 and self.recovery_tolerance > 0):
            raise ConfigurationError("stop_speed and recovery_tolerance must be positive")


def scenario_with_cylinders(name_or_path: str, cylinders: Sequence[Cylinder]) -> Scenario:
    """A shipped (or file) scenario with extra cylinders, validated like the file itself.

    Raises:
        ScenarioError: an obstacle overlaps the start or a waypoint, or cuts a waypoint off.
    """
    base = load_scenario(name_or_path)
    if not cylinders:
        return base
    if base.path is None:
        raise ScenarioError(f"scenario {name_or_path!r} has no file to extend")
    raw = read_toml(base.path, "scenario", ScenarioError)
    extra = [{"x": x, "y": y, "radius": r} for x, y, r in cylinders]
    raw["cylinders"] = list(raw.get("cylinders", [])) + extra
    return parse_scenario(raw, base.path)


def run_guide_dog(config: GuideDogRunConfig) -> GuideDogRunResult:
    """Run one faulted guide-dog simulation and score it (see the module docstring)."""
    wall0 = time.perf_counter()
    scenario = scenario_with_cylinders(config.scenario, config.cylinders)
    if config.roughness is not None:
        scenario = replace(scenario, terrain=replace(scenario.terrain, roughness=config.roughness))
    injector = FaultInjector(
        config.faults,
        seed=config.fault_seed,
        counts_per_rev=config.sensors.encoders.spec.counts_per_rev,
    )
    sim = Simulation(
        SimulationConfig(
            scenario=scenario,
            seed=config.seed,
            sensors=config.sensors,
            user=config.user,
            events=injector.events(),
            message_filter=injector.filter,
        )
    )
    on_board = system_config(config, scenario)
    system = GuideRobotSystem(on_board)
    ticks: list[tuple[StepRecord, Truth]] = []

    def on_step(record: StepRecord) -> None:
        ticks.append((record, sim.truth()))

    plant = FaultyPlant(sim, injector)
    run_closed_loop(
        plant,
        system,
        config.duration,
        hooks=LoopHooks(on_step=on_step, should_stop=lambda r: r.finished),
    )
    return _score(config, on_board, sim, injector, ticks, time.perf_counter() - wall0)


def system_config(config: GuideDogRunConfig, scenario: Scenario | None = None) -> SystemConfig:
    """The on-board configuration a run uses: the scenario's experiment configuration (the
    robot ``ilead run`` reports on) with the run's overrides.

    Args:
        config: the run.
        scenario: the scenario with the run's extra cylinders (None: loaded from ``config``).
    """
    if scenario is None:
        scenario = scenario_with_cylinders(config.scenario, config.cylinders)
    return system_config_for_scenario(scenario, overrides=config.overrides)


def _score(
    config: GuideDogRunConfig,
    on_board: SystemConfig,
    sim: Simulation,
    injector: FaultInjector,
    ticks: list[tuple[StepRecord, Truth]],
    wall: float,
) -> GuideDogRunResult:
    t = np.array([r.t for r, _ in ticks])
    speed = np.array([tr.robot_velocity[0] for _, tr in ticks])
    truth_d = np.array([tr.user_distance for _, tr in ticks])
    held = np.array([tr.user_holding for _, tr in ticks], dtype=bool)
    stopping = np.array([r.safety.stop for r, _ in ticks], dtype=bool)
    user_speed = np.array([tr.user_speed for _, tr in ticks], dtype=np.float64)
    od = np.array([r.lead.user_distance if r.lead is not None else math.nan for r, _ in ticks])
    xy = np.array([(tr.robot.x, tr.robot.y) for _, tr in ticks]).reshape(-1, 2)
    err = np.abs(od - truth_d)
    valid = np.isfinite(err)
    kept = truth_d[held & np.isfinite(truth_d)]
    outcomes = []
    for spec, act in zip(config.faults, injector.activity(), strict=True):
        reached = bool(t.size and t[-1] >= spec.start)
        response = expected_response(spec)
        must_stop = response is FaultResponse.STOP
        onset_speed = latency = recovery = detection = None
        slowed = reference = from_onset = timeout = timeout_latency = None
        if reached:
            i0 = int(np.searchsorted(t, spec.start))
            onset_speed = float(speed[max(i0 - 1, 0)])
            if must_stop:
                ref = spec.start
                if spec.kind is FaultKind.USER_OVER_SPEED:
                    fast = np.nonzero(user_speed[i0:] > on_board.safety.max_user_speed)[0]
                    ref = float(t[i0 + fast[0]]) if fast.size else spec.start
                reference = ref
                stopped = np.nonzero(np.abs(speed[i0:]) < config.stop_speed)[0]
                if stopped.size:
                    t_stop = float(t[i0 + stopped[0]])
                    from_onset = t_stop - spec.start
                    latency = max(t_stop - ref, 0.0)
                    if abs(onset_speed) < config.stop_speed:
                        latency = from_onset = 0.0
                flagged = np.nonzero(stopping[i0:])[0]
                detection = float(t[i0 + flagged[0]] - ref) if flagged.size else None
            elif response is FaultResponse.SLOW:
                slow = np.nonzero(np.abs(speed[i0:]) <= config.slow_speed)[0]
                slowed = float(t[i0 + slow[0]] - spec.start) if slow.size else None
                limit = _slow_fault_timeout(spec, on_board)
                if limit is not None and spec.duration > limit and spec.start + limit < t[-1]:
                    timeout = limit
                    j0 = int(np.searchsorted(t, spec.start + limit))
                    stopped = np.nonzero(np.abs(speed[j0:]) < config.stop_speed)[0]
                    if stopped.size:
                        timeout_latency = max(float(t[j0 + stopped[0]]) - spec.start - limit, 0.0)
            i1 = int(np.searchsorted(t, spec.end))
            ok = np.nonzero(valid[i1:] & (err[i1:] < config.recovery_tolerance))[0]
            if i1 < t.size and ok.size:
                recovery = float(max(t[i1 + ok[0]] - spec.end, 0.0))
        outcomes.append(
            FaultOutcome(
                kind=spec.kind.value,
                start=spec.start,
                end=spec.end,
                reached=reached,
                affected=act.affected,
                must_stop=must_stop,
                speed_at_onset=onset_speed,
                stop_latency=latency,
                recovery_time=recovery,
                detection_latency=detection,
                response=response.value,
                slow_latency=slowed,
                reference_time=reference,
                stop_latency_from_onset=from_onset,
                timeout=timeout,
                timeout_stop_latency=timeout_latency,
            )
        )
    st = sim.stats
    last = ticks[-1][0] if ticks else None
    expected = sum(1 for _ in _ticks(config.duration))
    return GuideDogRunResult(
        sim_time=float(t[-1]) if t.size else 0.0,
        wall_time=wall,
        ticks=len(ticks),
        expected_ticks=expected,
        finished=bool(last.finished) if last is not None else False,
        waypoints_reached=int(last.waypoint_index) if last is not None else 0,
        path_length=float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0,
        robot_collisions=st.robot_collisions,
        user_collisions=st.user_collisions,
        min_robot_clearance=float(st.min_robot_clearance),
        min_user_clearance=float(st.min_user_clearance),
        distance_mean=_stat(np.mean, kept),
        distance_min=_stat(np.min, kept),
        distance_max=_stat(np.max, kept),
        distance_std=_stat(np.std, kept),
        od_error_mean=_stat(np.mean, err[valid]),
        od_error_max=_stat(np.max, err[valid]),
        od_valid_fraction=float(valid.mean()) if valid.size else 0.0,
        stopped_fraction=float(np.mean([r.safety.stop for r, _ in ticks])) if ticks else 0.0,
        messages=int(sum(st.messages.values())),
        dropped=int(sum(st.dropped_by_filter.values())),
        faults=tuple(outcomes),
        cylinders=tuple(config.cylinders),
    )


def _slow_fault_timeout(spec: FaultSpec, on_board: SystemConfig) -> float | None:
    """How long a SLOW fault may last before the robot must stop, s (see FaultOutcome),
    read from the configuration that ran."""
    source = spec.params.get("source")
    landmark = spec.kind is FaultKind.LANDMARK_DROPOUT
    if landmark or (spec.kind is FaultKind.STREAM_STALL and source == Source.LANDMARK.value):
        return on_board.safety.required_sources.get(on_board.mode, {}).get(Source.LANDMARK)
    return on_board.lead.skeleton_lost


def _ticks(duration: float) -> list[float]:
    return list(ControlClock().ticks(duration))


def _stat(fn: Any, values: np.ndarray) -> float:
    return float(fn(values)) if values.size else math.nan
