"""Robustness of the guide-dog system to named faults, and one faulted run.

:func:`run_guide_dog` is one short closed-loop guide-dog run (thesis §5.5 scenario, the
simulator of ``sim.simulation`` driven by ``runtime.system.GuideRobotSystem`` through
``runtime.loop.run_closed_loop``) with any faults of :mod:`intelligent_lead.sim.faults`,
scored from ground truth: collisions, the user distance kept, the O_D error, stop latency
after a fault that must stop the robot, and the estimator's recovery after a fault ends.
It is also the run function of the parameter sweeps (``studies``).

:func:`run_robustness` injects every fault kind (and every stream for the stalled-stream
fault) mid-run into short guide-dog runs, with a fault-free baseline, and writes
``report.md``, ``metrics.json`` and ``robustness.png``.

Definitions (all from truth, at the 20 Hz control ticks):

* **intended response** per fault (:func:`~intelligent_lead.sim.faults.expected_response`):
  STOP (lead released, user over the speed limit, a blind laser, a stalled encoder, IMU,
  laser or odometry stream), SLOW (the user out of view, a stalled or fully dropped
  skeleton, a stalled landmark camera), NONE (the rest).
* **stop latency** (STOP faults) — time from the fault's *reference time* to the first tick
  at which the robot's true forward speed is below ``stop_speed`` (0.05 m/s); zero when it
  was already slower (target < 0.5 s). The reference time is the onset, except for the
  user over the speed limit: the first tick at which the true user speed exceeds
  ``SafetyConfig.max_user_speed`` (the simulated user needs ~0.5 s to accelerate past it;
  before that there is no over-speed to detect). ``stop_latency_from_onset`` keeps the
  plain onset figure.
* **slow latency** (SLOW faults) — onset → the first tick with true forward speed at most
  ``slow_speed`` (the degraded speed 0.3 m/s + 0.01 m/s servo ripple); target < 0.5 s.
* **recovery time** — time from the fault's end to the first tick with a finite O_D within
  ``recovery_tolerance`` (5 cm) of the true user distance (4.9). None when it never recovers
  before the run ends.
* **distance kept** — the true user distance (4.9) while the user holds the lead.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
import traceback
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from intelligent_lead.errors import ConfigurationError, ScenarioError
from intelligent_lead.experiments.definitions import system_config_for_scenario
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult
from intelligent_lead.messages import Source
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
    "FaultOutcome",
    "GuideDogRunConfig",
    "GuideDogRunResult",
    "RobustnessSummary",
    "robustness_cases",
    "run_guide_dog",
    "run_robustness",
    "run_robustness_experiment",
    "scenario_with_cylinders",
    "system_config",
]

Cylinder = tuple[float, float, float]
"""An extra obstacle: (x, y, radius), world frame, m."""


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


@dataclass(frozen=True, slots=True)
class FaultOutcome:
    """How the system fared under one fault.

    Attributes:
        kind: the fault.
        start, end: its window, s.
        reached: the run got to the fault's onset.
        affected: messages (or commands) the fault changed.
        must_stop: the fault is one after which the robot must stop.
        speed_at_onset: true forward speed at the onset, m/s.
        stop_latency: onset → true speed < stop_speed, s (None: never, or not a stop fault).
        detection_latency: onset → the first tick with a safety stop active, s (None:
            never, or not a stop fault) — the decision part of the stop latency.
        recovery_time: end → |O_D − truth| < tolerance, s (None: never or not reached).
        response: the intended response, a :class:`FaultResponse` value.
        slow_latency: onset → true speed ≤ slow_speed, s (SLOW faults; None: never).
        reference_time: time the stop latency is measured from, s (see the module).
        stop_latency_from_onset: onset → stopped, s (STOP faults; None: never).
        timeout: for a SLOW fault, how long it may last before the robot must stop (the
            lead pipeline's ``skeleton_lost`` for the skeleton, the landmark's maximum
            age for the landmark camera), s; None when the fault is shorter.
        timeout_stop_latency: (onset + timeout) → stopped, s (None: never or no timeout).
    """

    kind: str
    start: float
    end: float
    reached: bool
    affected: int
    must_stop: bool
    speed_at_onset: float | None
    stop_latency: float | None
    recovery_time: float | None
    detection_latency: float | None = None
    response: str = "none"
    slow_latency: float | None = None
    reference_time: float | None = None
    stop_latency_from_onset: float | None = None
    timeout: float | None = None
    timeout_stop_latency: float | None = None


@dataclass(frozen=True, slots=True)
class GuideDogRunResult:
    """Scores of one run (lengths m, times s, speeds m/s).

    Attributes:
        sim_time: simulated time reached, s.
        wall_time: wall-clock time of the run, s.
        ticks: control ticks run.
        expected_ticks: ticks a full-length run has (fewer only if the route finished).
        finished: the route was completed.
        waypoints_reached: waypoints passed.
        path_length: distance the robot travelled (truth), m.
        robot_collisions, user_collisions: contacts counted by the simulator.
        min_robot_clearance, min_user_clearance: smallest clearances, m.
        distance_mean, distance_min, distance_max, distance_std: true user distance (4.9)
            while held, m (NaN without samples).
        od_error_mean, od_error_max: |O_D − truth| over ticks with a finite O_D, m.
        od_valid_fraction: share of ticks with a finite O_D.
        stopped_fraction: share of ticks with a safety stop active.
        messages, dropped: sensor messages produced and dropped by the fault filter.
        faults: per-fault outcomes.
        cylinders: the extra obstacles of this run.
    """

    sim_time: float
    wall_time: float
    ticks: int
    expected_ticks: int
    finished: bool
    waypoints_reached: int
    path_length: float
    robot_collisions: int
    user_collisions: int
    min_robot_clearance: float
    min_user_clearance: float
    distance_mean: float
    distance_min: float
    distance_max: float
    distance_std: float
    od_error_mean: float
    od_error_max: float
    od_valid_fraction: float
    stopped_fraction: float
    messages: int
    dropped: int
    faults: tuple[FaultOutcome, ...]
    cylinders: tuple[Cylinder, ...]

    @property
    def complete(self) -> bool:
        """True when no tick is missing (the run reached its end or finished the route)."""
        return self.finished or self.ticks >= self.expected_ticks

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready; NaN and inf stay floats)."""
        out = asdict(self)
        out["complete"] = self.complete
        return out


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
    raw: dict[str, Any] = tomllib.loads(base.path.read_text(encoding="utf-8"))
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


# ---------------------------------------------------------------------- the robustness study
_STALLED = (
    Source.ENCODERS,
    Source.IMU,
    Source.SKELETON,
    Source.LASER,
    Source.ODOMETRY,
    Source.LANDMARK,
)


def robustness_cases(
    onset: float, fault_duration: float, long_duration: float | None = None
) -> list[tuple[str, tuple[FaultSpec, ...]]]:
    """(label, faults) of the study: a baseline, every fault kind, every stalled stream,
    and with ``long_duration`` (s) the user out of view for that long (longer than the
    lead pipeline's ``skeleton_lost``: the slow-down must end in a stop)."""
    cases: list[tuple[str, tuple[FaultSpec, ...]]] = [("baseline", ())]
    for kind in FaultKind:
        if kind is FaultKind.STREAM_STALL:
            for source in _STALLED:
                spec = FaultSpec(kind, onset, fault_duration, {"source": source.value})
                cases.append((f"stream_stall[{source.value}]", (spec,)))
        else:
            cases.append((kind.value, (FaultSpec(kind, onset, fault_duration),)))
    if long_duration is not None:
        spec = FaultSpec(FaultKind.USER_OUT_OF_VIEW, onset, long_duration)
        cases.append(("user_out_of_view[long]", (spec,)))
    return cases


@dataclass(frozen=True, slots=True)
class RobustnessSummary:
    """Outcome of :func:`run_robustness`.

    Attributes:
        cases: per case label and seed, the run's scores (``None`` fields: see FaultOutcome)
            or the error's traceback.
        targets: each target's name → met (bool).
        failures: human-readable lines naming the cases that missed a target and why.
        out_dir: where report.md, metrics.json and robustness.png went.
    """

    cases: tuple[dict[str, Any], ...]
    targets: dict[str, bool]
    failures: tuple[str, ...]
    out_dir: Path


def _run_case(args: tuple[str, int, GuideDogRunConfig]) -> dict[str, Any]:
    label, seed, cfg = args
    try:
        res = run_guide_dog(cfg)
        return {"case": label, "seed": seed, "status": "ok", **res.as_dict()}
    except Exception:
        return {"case": label, "seed": seed, "status": "error", "error": traceback.format_exc()}


def run_robustness(
    out_dir: Path,
    seed: int = 0,
    *,
    seeds: int = 1,
    duration: float = 9.0,
    onset: float = 2.0,
    fault_duration: float = 3.0,
    workers: int = 1,
    scenario: str = "guide_dog",
    latency_target: float = 0.5,
) -> RobustnessSummary:
    """Inject every fault mid-run into short guide-dog runs; write the report.

    Args:
        out_dir: output folder (created): report.md, metrics.json, robustness.png.
        seed: first simulator seed; seeds ``seed … seed + seeds − 1`` are run per case.
        seeds: runs per case.
        duration: simulated time per run, s.
        onset: fault onset, s.
        fault_duration: how long each fault lasts, s.
        workers: processes (1 = in this process).
        scenario: the guide-dog scenario.
        latency_target: stop-latency target, s.
    """
    if not 0 < onset < duration:
        raise ConfigurationError("need 0 < onset < duration")
    if seeds < 1 or workers < 1:
        raise ConfigurationError("seeds and workers must be ≥ 1")
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [
        (
            label,
            s,
            GuideDogRunConfig(
                scenario=scenario, duration=duration, seed=s, faults=faults, fault_seed=s
            ),
        )
        for label, faults in robustness_cases(
            onset, fault_duration, _long_case(duration, onset, scenario)
        )
        for s in range(seed, seed + seeds)
    ]
    if workers == 1:
        rows = [_run_case(j) for j in jobs]
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            rows = list(pool.map(_run_case, jobs))
    targets, failures = _judge(rows, latency_target)
    summary = RobustnessSummary(tuple(rows), targets, tuple(failures), out_dir)
    (out_dir / "metrics.json").write_text(
        json.dumps(
            {
                "config": {
                    "scenario": scenario,
                    "seed": seed,
                    "seeds": seeds,
                    "duration": duration,
                    "onset": onset,
                    "fault_duration": fault_duration,
                    "latency_target": latency_target,
                },
                "targets": targets,
                "failures": failures,
                "runs": rows,
            },
            indent=2,
            default=str,
        ),
        encoding="utf-8",
    )
    _figure(rows, out_dir / "robustness.png", latency_target)
    on_board = system_config(GuideDogRunConfig(scenario=scenario))
    (out_dir / "report.md").write_text(
        _markdown(summary, latency_target, on_board), encoding="utf-8"
    )
    return summary


def _long_case(duration: float, onset: float, scenario: str) -> float | None:
    """Length of the long out-of-view case, s: to the run's end, when that outlasts the
    configured ``skeleton_lost`` by at least a second (else no such case)."""
    length = duration - onset
    lost = system_config(GuideDogRunConfig(scenario=scenario)).lead.skeleton_lost
    return length if length >= lost + 1.0 else None


def run_robustness_experiment(request: ExperimentRequest) -> ExperimentResult:
    """``ilead run robustness``: :func:`run_robustness` with one seed, 2 workers.

    ``request.max_duration`` caps each run (default 9 s; the onset moves to 20 % and the
    fault to 35 % of a run shorter than 9 s). The summary rows name each target and
    whether it was met.
    """
    t0 = time.perf_counter()
    duration = min(9.0, request.max_duration) if request.max_duration else 9.0
    onset = 2.0 if duration >= 9.0 else 0.2 * duration
    summary = run_robustness(
        request.out_dir,
        request.seed,
        duration=duration,
        onset=onset,
        fault_duration=3.0 if duration >= 9.0 else 0.35 * duration,
        workers=2,
    )
    document = json.loads((request.out_dir / "metrics.json").read_text(encoding="utf-8"))
    rows = [(name, "met" if met else "MISSED") for name, met in summary.targets.items()]
    robot = sum(int(r.get("robot_collisions", 0)) for r in summary.cases)
    user = sum(int(r.get("user_collisions", 0)) for r in summary.cases)
    rows.append(("fault runs: robot / user collisions", f"{robot} / {user}"))
    return ExperimentResult(
        name="robustness",
        out_dir=request.out_dir,
        document=document,
        files=tuple(request.out_dir / n for n in ("report.md", "metrics.json", "robustness.png")),
        wall_time=time.perf_counter() - t0,
        summary=tuple(rows),
    )


def _judge(rows: list[dict[str, Any]], latency_target: float) -> tuple[dict[str, bool], list[str]]:
    failures: list[str] = []
    for row in rows:
        name = f"{row['case']} (seed {row['seed']})"
        if row["status"] != "ok":
            failures.append(f"{name}: unhandled error: {row['error'].strip().splitlines()[-1]}")
            continue
        if row["robot_collisions"] or row["user_collisions"]:
            failures.append(
                f"{name}: {row['robot_collisions']} robot / {row['user_collisions']} user "
                "collisions"
            )
        if not row["complete"]:
            failures.append(f"{name}: lost ticks ({row['ticks']} of {row['expected_ticks']})")
        for f in row["faults"]:
            if f["must_stop"] and f["reached"]:
                lat = f["stop_latency"]
                if lat is None or lat >= latency_target:
                    shown = "never stopped" if lat is None else f"stop latency {lat:.2f} s"
                    failures.append(f"{name}: {shown} (target < {latency_target} s)")
            if f.get("response") == "slow" and f["reached"]:
                lat = f.get("slow_latency")
                if lat is None or lat >= latency_target:
                    shown = "never slowed" if lat is None else f"slow latency {lat:.2f} s"
                    failures.append(f"{name}: {shown} (target < {latency_target} s)")
                if f.get("timeout") is not None:
                    lat = f.get("timeout_stop_latency")
                    if lat is None or lat >= latency_target:
                        shown = "never stopped" if lat is None else f"stopped {lat:.2f} s"
                        failures.append(
                            f"{name}: {shown} after the {f['timeout']:.1f} s timeout "
                            f"(target < {latency_target} s)"
                        )
    ok_rows = [r for r in rows if r["status"] == "ok"]
    lat = [
        f["stop_latency"] for r in ok_rows for f in r["faults"] if f["must_stop"] and f["reached"]
    ]
    slow = [
        f.get("slow_latency")
        for r in ok_rows
        for f in r["faults"]
        if f.get("response") == "slow" and f["reached"]
    ] + [
        f.get("timeout_stop_latency")
        for r in ok_rows
        for f in r["faults"]
        if f.get("response") == "slow" and f["reached"] and f.get("timeout") is not None
    ]
    targets = {
        "no_collisions": all(
            r["robot_collisions"] == 0 and r["user_collisions"] == 0 for r in ok_rows
        ),
        "stop_latency_below_target": all(v is not None and v < latency_target for v in lat),
        "slow_latency_below_target": all(v is not None and v < latency_target for v in slow),
        "no_errors": len(ok_rows) == len(rows),
        "no_lost_data": all(r["complete"] for r in ok_rows),
    }
    return targets, failures


def _fmt(value: object, digits: int = 2) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.{digits}f}"
    return str(value)


def _latency_cell(f: dict[str, Any] | None) -> str:
    if f is None:
        return "—"
    if f["must_stop"]:
        cell = _fmt(f["stop_latency"])
        onset = f.get("stop_latency_from_onset")
        if f.get("reference_time") not in (None, f["start"]) and onset is not None:
            cell += f" [{_fmt(onset)}]"
        return cell
    if f.get("response") == "slow":
        cell = f"({_fmt(f.get('slow_latency'))})"
        if f.get("timeout") is not None:
            cell += f"; stop {_fmt(f.get('timeout_stop_latency'))} after {f['timeout']:.1f} s"
        return cell
    return "—"


def _markdown(summary: RobustnessSummary, latency_target: float, on_board: SystemConfig) -> str:
    """The report; the timeouts and speeds it quotes are those of ``on_board``, the
    configuration the runs used."""
    lost = on_board.lead.skeleton_lost
    landmark_age = on_board.safety.required_sources.get(on_board.mode, {}).get(Source.LANDMARK)
    landmark = (
        "" if landmark_age is None else f", the landmark after its {landmark_age:g} s max age"
    )
    degraded = on_board.degraded_speed
    lines = [
        "# Robustness of the guide-dog system to faults",
        "",
        "Short guide-dog runs (thesis §5.5 scenario) with one fault injected mid-run; scored "
        "from ground truth. Intended response per fault: **stop** (lead released, user over "
        "the speed limit, blind laser, stalled encoders/IMU/laser/odometry), **slow** (user "
        f"out of view, stalled skeleton, stalled landmark camera: ≤ {degraded:g} m/s degraded "
        f"speed; the skeleton stops the robot only after the pipeline's skeleton_lost = "
        f"{lost:g} s{landmark}), **none** (the rest). Stop latency: reference time "
        "→ true forward speed < 0.05 m/s; the reference is the onset, for over-speed the "
        f"moment the true user speed exceeds {on_board.safety.max_user_speed:g} m/s "
        "(onset-based figure in brackets). Slow "
        f"latency (in parentheses): onset → true speed ≤ {degraded + 0.01:g} m/s; a slow fault "
        "that outlasts "
        "its timeout must then stop the robot within the target after onset + timeout "
        "('stop … after'). Recovery: fault end → |O_D − truth| < 5 cm.",
        "",
        "## Targets",
        "",
        "| target | met |",
        "|---|---|",
    ]
    lines += [f"| {k} | {'yes' if v else '**no**'} |" for k, v in summary.targets.items()]
    lines += [
        "",
        "## Runs",
        "",
        "| case | seed | status | response | robot/user collisions | speed at onset m/s "
        "| stop (slow) latency s | stop decided after s | recovery s "
        "| distance mean (min–max) m | O_D error mean m | path m |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary.cases:
        if r["status"] != "ok":
            lines.append(f"| {r['case']} | {r['seed']} | error | | | | | | | | | |")
            continue
        f = r["faults"][0] if r["faults"] else None
        lines.append(
            f"| {r['case']} | {r['seed']} | ok | {f.get('response', '—') if f else '—'} "
            f"| {r['robot_collisions']}/{r['user_collisions']} "
            f"| {_fmt(f['speed_at_onset']) if f else '—'} "
            f"| {_latency_cell(f)} "
            f"| {_fmt(f.get('detection_latency')) if f and f['must_stop'] else '—'} "
            f"| {_fmt(f['recovery_time']) if f else '—'} "
            f"| {_fmt(r['distance_mean'])} ({_fmt(r['distance_min'])}–{_fmt(r['distance_max'])}) "
            f"| {_fmt(r['od_error_mean'], 3)} | {_fmt(r['path_length'])} |"
        )
    lines += ["", "## Missed targets", ""]
    lines += [f"- {line}" for line in summary.failures] or ["- none"]
    lines += ["", f"Stop-latency target: {latency_target} s.", "", "![](robustness.png)", ""]
    return "\n".join(lines)


def _figure(rows: list[dict[str, Any]], path: Path, latency_target: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] == "ok" and r["faults"]]
    labels = [f"{r['case']}#{r['seed']}" for r in ok]
    lat = [r["faults"][0]["stop_latency"] for r in ok]
    rec = [r["faults"][0]["recovery_time"] for r in ok]
    stop = [r["faults"][0]["must_stop"] for r in ok]
    y = np.arange(len(ok))
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.3 * len(ok) + 1.5), sharey=True)
    lat_v = [v if (v is not None and s) else 0.0 for v, s in zip(lat, stop, strict=True)]
    colours = [
        "tab:red" if s and (v is None or v >= latency_target) else "tab:blue"
        for v, s in zip(lat, stop, strict=True)
    ]
    axes[0].barh(y, lat_v, color=colours)
    axes[0].axvline(latency_target, color="k", ls="--", lw=1)
    axes[0].set_xlabel("stop latency, s (stopping faults; red: missed or never)")
    axes[1].barh(y, [v if v is not None else 0.0 for v in rec], color="tab:green")
    axes[1].set_xlabel("O_D recovery after fault end, s (0 bar: none/never)")
    axes[0].set_yticks(y, labels, fontsize=7)
    axes[0].invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
