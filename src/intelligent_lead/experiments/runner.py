"""One simulated closed-loop run of an experiment: plant + on-board software + recording.

:func:`simulate` builds the :class:`~intelligent_lead.sim.simulation.Simulation` (the
plant) and the :class:`~intelligent_lead.runtime.system.GuideRobotSystem` (the one
pipeline) from an :class:`~intelligent_lead.experiments.definitions.ExperimentDefinition`
and a scenario, and runs :func:`~intelligent_lead.runtime.loop.run_closed_loop` with hooks
that

* write every input message, every output of the system (its sink) and the ground truth
  at the control rate to ``log`` (the project's MCAP log, :class:`~intelligent_lead.io.bag.
  LogWriter`), and
* collect one row per control tick into a :class:`~intelligent_lead.report.trace.RunTrace`.

The per-tick work is a truth query, a handful of appends and one log record: the loop's
own cost dominates. The run ends when the definition's :class:`StopRule` fires (plus its
``settle`` time) or at the duration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar

import numpy as np

from intelligent_lead._jit import warm_up
from intelligent_lead.errors import ConfigurationError, ScenarioError
from intelligent_lead.experiments.definitions import (
    ExperimentDefinition,
    StopRule,
    experiment_system_config,
    gesture_windows,
)
from intelligent_lead.io.bag import LogWriter
from intelligent_lead.lead.pipeline import LeadPipelineConfig
from intelligent_lead.messages import (
    CONTROL_RATE_HZ,
    LEAD_OUTPUT_VALUES,
    DriveMode,
    InputMessage,
    Joint,
    SafetyEvent,
    Source,
    WheelCommand,
)
from intelligent_lead.report.reference import REACH_TOLERANCE, THESIS
from intelligent_lead.report.summary import (
    RunContext,
    RunMetrics,
    TargetCheck,
    check_targets,
    run_metrics,
)
from intelligent_lead.report.trace import RunTrace
from intelligent_lead.runtime.configure import merge_overrides
from intelligent_lead.runtime.loop import ControlClock, LoopHooks, run_closed_loop
from intelligent_lead.runtime.replay import RunMetadata, write_run_metadata
from intelligent_lead.runtime.system import (
    MODE_INPUTS,
    GuideRobotSystem,
    StepRecord,
    SystemConfig,
)
from intelligent_lead.sim.scenario import Scenario, load_scenario
from intelligent_lead.sim.simulation import (
    MessageFilter,
    SensorSuite,
    Simulation,
    SimulationConfig,
    Truth,
)
from intelligent_lead.sim.terrain import TerrainConfig
from intelligent_lead.sim.truth import truth_values
from intelligent_lead.sim.user import LeaderRoute, ScheduledEvent

__all__ = [
    "ProgressFn",
    "RunOptions",
    "SimulatedRun",
    "TickHook",
    "load_definition_scenario",
    "run_system_config",
    "simulate",
]

ProgressFn = Callable[[float, float, str], None]
"""Called each control tick with (simulated time s, planned duration s, label)."""
TickHook = Callable[[StepRecord, Truth, GuideRobotSystem], None]
"""Extra per-tick observer (ablations): the tick's record, the truth and the system."""

_CONTROL_RATE_HZ = CONTROL_RATE_HZ
_BODY = (Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.TORSO)


@dataclass(frozen=True, slots=True)
class RunOptions:
    """How to run one definition (everything not part of the experiment itself).

    Attributes:
        seed: master seed of the simulation.
        max_duration: cap on the simulated time, s (None: the experiment's).
        log_dir: where to write the MCAP log (None: no log).
        progress: progress callback.
        label: label shown by the progress callback.
        message_filter: fault injection on the sensor streams (dropouts).
        terrain: overrides the scenario's floor roughness.
        lead: overrides the lead pipeline configuration.
        overrides: further system overrides on top of the experiment's (see
            :func:`~intelligent_lead.runtime.configure.build_system_config`).
        sensors: overrides the sensor models.
        events: user events (let go, stumble, ...).
        on_message: extra observer of every input message.
        on_tick: extra observer of every control tick.
        on_output: extra observer of every output message of the system (its sink).
    """

    seed: int = 0
    max_duration: float | None = None
    log_dir: Path | None = None
    progress: ProgressFn | None = None
    label: str = ""
    message_filter: MessageFilter | None = None
    terrain: TerrainConfig | None = None
    lead: LeadPipelineConfig | None = None
    overrides: Mapping[str, object] = field(default_factory=dict)
    sensors: SensorSuite | None = None
    events: tuple[ScheduledEvent, ...] = ()
    on_message: Callable[[InputMessage], None] | None = None
    on_tick: TickHook | None = None
    on_output: Callable[[object], None] | None = None


@dataclass(frozen=True, slots=True, eq=False)
class SimulatedRun:
    """A finished run: its trace, metrics and target checks.

    Attributes:
        definition: the experiment.
        scenario: the scenario used.
        mode: the drive mode used.
        trace: one row per control tick.
        metrics: numbers of the run.
        targets: acceptance checks.
        log_dir: the MCAP log (None when not written).
        lead_stats: the lead pipeline's counters (text, for the report).
    """

    definition: ExperimentDefinition
    scenario: Scenario
    mode: DriveMode
    trace: RunTrace
    metrics: RunMetrics
    targets: list[TargetCheck]
    log_dir: Path | None
    lead_stats: dict[str, float] = field(default_factory=dict)

    @property
    def collided(self) -> bool:
        """Any robot or user collision."""
        ctx = self.metrics.context
        return ctx.robot_collisions > 0 or ctx.user_collisions > 0


def load_definition_scenario(
    definition: ExperimentDefinition, override: str | Path | None = None
) -> Scenario:
    """The definition's shipped scenario, or ``override`` (a TOML path or shipped name)."""
    return load_scenario(override if override is not None else definition.scenario)


class _HeldPlant:
    """The simulator with the wheels held at zero (experiment 5.1: the robot stands still)."""

    def __init__(self, sim: Simulation) -> None:
        self._sim = sim

    def advance(self, until: float) -> list[InputMessage]:
        return self._sim.advance(until)

    def apply(self, command: WheelCommand) -> None:
        self._sim.apply(WheelCommand(t=command.t, left=0.0, right=0.0))


class _LapCounter:
    """Counts the laps the LEADER steers the robot round, from the robot's true position
    (a route point is passed within the route's reach radius, in order)."""

    def __init__(self, route: LeaderRoute) -> None:
        self._points = route.waypoints
        self._radius = route.reach_radius
        self._laps = len(route.lap_times)
        self._index = 0
        self.completed = 0

    @property
    def done(self) -> bool:
        return self.completed >= self._laps

    def update(self, position: tuple[float, float] | None) -> None:
        if position is None or self.done:
            return
        px, py = self._points[self._index]
        if math.hypot(position[0] - px, position[1] - py) < self._radius:
            self._index += 1
            if self._index >= len(self._points):
                self._index = 0
                self.completed += 1


class _Recorder:
    """Columns of the trace, appended once per control tick."""

    _SCALARS: ClassVar[tuple[str, ...]] = (
        "t",
        "robot_x",
        "robot_y",
        "robot_yaw",
        "robot_v",
        "robot_omega",
        "est_x",
        "est_y",
        "est_yaw",
        "user_x",
        "user_y",
        "user_distance",
        "user_distance_estimated",
        *LEAD_OUTPUT_VALUES[1:],
        "command_v",
        "command_omega",
        "robot_clearance",
        "user_clearance",
    )

    def __init__(self) -> None:
        self.cols: dict[str, list[float]] = {name: [] for name in self._SCALARS}
        self.gate_open: list[int] = []
        self.gate_reason: list[str] = []
        self.user_state: list[str] = []
        self.stopped: list[int] = []
        self.waypoint_index: list[int] = []
        self.wrist_true: list[tuple[float, float, float]] = []
        self.wrist_fused: list[tuple[float, float, float]] = []

    def add(self, record: StepRecord, truth: Truth, system: GuideRobotSystem) -> None:
        nan = math.nan
        c = self.cols
        robot = truth.robot
        c["t"].append(record.t)
        c["robot_x"].append(robot.x)
        c["robot_y"].append(robot.y)
        c["robot_yaw"].append(robot.yaw)
        c["robot_v"].append(truth.robot_velocity[0])
        c["robot_omega"].append(truth.robot_velocity[1])
        pose = record.pose
        c["est_x"].append(pose.x if pose is not None else nan)
        c["est_y"].append(pose.y if pose is not None else nan)
        c["est_yaw"].append(pose.yaw if pose is not None else nan)
        up = truth.user_position
        c["user_x"].append(up[0] if up is not None else nan)
        c["user_y"].append(up[1] if up is not None else nan)
        c["user_distance"].append(truth.user_distance)
        lead = record.lead
        if lead is None and truth.user_position is not None:
            lead = system.lead.output(record.t)
        if lead is not None:
            c["user_distance_estimated"].append(lead.user_distance)
            c["speed_command"].append(lead.speed_command)
            c["turn_command"].append(lead.turn_command)
            c["theta_v"].append(lead.theta_v)
            c["theta_h"].append(lead.theta_h)
            c["theta_e"].append(lead.theta_e)
            c["shoulder_wrist"].append(lead.shoulder_wrist)
            self.gate_open.append(int(lead.gate_open))
            self.gate_reason.append(lead.reason.value)
            self.user_state.append(lead.state.value)
        else:
            for name in (
                "user_distance_estimated",
                "speed_command",
                "turn_command",
                "theta_v",
                "theta_h",
                "theta_e",
                "shoulder_wrist",
            ):
                c[name].append(nan)
            self.gate_open.append(0)
            self.gate_reason.append("")
            self.user_state.append("")
        vel = record.control.velocity
        c["command_v"].append(vel.linear)
        c["command_omega"].append(vel.angular)
        c["robot_clearance"].append(truth.robot_clearance)
        c["user_clearance"].append(truth.user_clearance)
        self.stopped.append(int(record.safety.stop))
        self.waypoint_index.append(record.waypoint_index)
        w = truth.wrist_lead
        self.wrist_true.append((nan, nan, nan) if w is None else (w[0], w[1], w[2]))
        est = system.lead.estimator
        if lead is not None and est.initialized:
            p = est.wrist_position
            self.wrist_fused.append((p[0], p[1], p[2]))
        else:
            self.wrist_fused.append((nan, nan, nan))

    def trace(self) -> RunTrace:
        f = {k: np.asarray(v, dtype=np.float64) for k, v in self.cols.items()}
        n = f["t"].shape[0]
        return RunTrace(
            **f,
            gate_open=np.asarray(self.gate_open, dtype=np.int8),
            gate_reason=np.asarray(self.gate_reason, dtype=np.str_),
            user_state=np.asarray(self.user_state, dtype=np.str_),
            stopped=np.asarray(self.stopped, dtype=np.int8),
            waypoint_index=np.asarray(self.waypoint_index, dtype=np.int64),
            wrist_true=np.asarray(self.wrist_true, dtype=np.float64).reshape(n, 3),
            wrist_fused=np.asarray(self.wrist_fused, dtype=np.float64).reshape(n, 3),
        )


def run_system_config(
    definition: ExperimentDefinition, scenario: Scenario, options: RunOptions | None = None
) -> SystemConfig:
    """The on-board configuration ``ilead run`` uses: the one builder with the robot file,
    the experiment's overrides, then the options' (an ablation's lead, ``overrides``)."""
    options = options or RunOptions()
    extra: dict[str, object] = dict(options.overrides)
    if options.lead is not None:
        extra["lead"] = options.lead
    return experiment_system_config(definition, scenario, overrides=merge_overrides(extra))


def _reach_tolerance(name: str) -> float:
    """The radius within which this experiment's waypoints count as reached, m."""
    ref = THESIS.get(name)
    return REACH_TOLERANCE if ref is None else ref.reach_tolerance


def simulate(
    definition: ExperimentDefinition, scenario: Scenario, options: RunOptions
) -> SimulatedRun:
    """Run one seeded closed-loop simulation of ``definition`` on ``scenario``.

    Args:
        definition: the experiment.
        scenario: the world, robot, start and routes.
        options: seed, duration cap, log directory, fault injection, observers.

    Raises:
        ConfigurationError: the mode needs waypoints the scenario lacks, or a LEADER has
            no route.
    """
    mode = definition.mode or scenario.mode
    if mode is None:
        raise ConfigurationError(f"scenario {scenario.name!r} names no drive mode")
    duration = scenario.duration
    for cap in (definition.max_duration, options.max_duration):
        if cap is not None:
            duration = min(duration, cap)
    if not (math.isfinite(duration) and duration > 0):
        raise ConfigurationError(f"duration must be positive, got {duration}")
    if options.terrain is not None:
        scenario = replace(scenario, terrain=options.terrain)
    sim = Simulation(
        SimulationConfig(
            scenario=scenario,
            seed=options.seed,
            sensors=options.sensors or definition.sensor_suite(),
            user=definition.user,
            behaviour=definition.behaviour,
            with_user=definition.with_user,
            gestures=definition.gestures,
            events=options.events,
            message_filter=options.message_filter,
        )
    )
    uses_pose = MODE_INPUTS[mode].pose
    system_config = run_system_config(definition, scenario, options)
    if Source.LANDMARK in system_config.safety.required_sources.get(mode, {}) and not (
        scenario.landmarks
    ):
        # the pose comes from the ceiling landmarks alone: without one in view the
        # supervisor holds the robot (SENSOR_STALE) for the whole run
        raise ScenarioError(
            f"scenario {scenario.name!r}: mode {mode.value} localises on ceiling landmarks, "
            "but the scenario has no [landmarks] grid"
        )
    writer = LogWriter(options.log_dir) if options.log_dir is not None else None
    clock = ControlClock(_CONTROL_RATE_HZ)
    if writer is not None:
        # what `ilead replay` and `ilead monitor --replay` need to rebuild this run
        write_run_metadata(
            writer,
            RunMetadata(
                config=system_config,
                control_rate_hz=_CONTROL_RATE_HZ,
                scenario=scenario.name,
                seed=options.seed,
            ),
        )
    tick = [1]
    events = 0

    def sink(msg: object) -> None:
        nonlocal events
        if isinstance(msg, SafetyEvent) and msg.active:
            events += 1
        if writer is not None:
            writer.write(msg)
        if options.on_output is not None:
            options.on_output(msg)

    system = GuideRobotSystem(system_config, sink)
    recorder = _Recorder()
    laps: _LapCounter | None = None
    if definition.stop is StopRule.LAPS:
        route = scenario.user
        if route is None or not route.route:
            raise ConfigurationError(f"{definition.name}: the LAPS rule needs a user route")
        laps = _LapCounter(LeaderRoute(route.route, route.lap_times or (120.0,)))
    script_end = definition.script_end()
    fired_at: list[float] = []
    progress = options.progress
    extra_msg = options.on_message
    extra_tick = options.on_tick

    def on_message(msg: InputMessage) -> None:
        if writer is not None:
            # bag time = the control tick that delivered the message (ROS receive time);
            # the header keeps the sensor's time: a replay hands over the same batches
            writer.write(msg, log_time=clock.tick(tick[0]))
        if extra_msg is not None:
            extra_msg(msg)

    def on_step(record: StepRecord) -> None:
        tick[0] += 1
        truth = sim.truth()
        recorder.add(record, truth, system)
        if writer is not None:
            writer.write_truth(record.t, truth_values(truth))
        if laps is not None:
            # the laps the user steers are the robot's: counted where the robot went
            laps.update((truth.robot.x, truth.robot.y))
        if extra_tick is not None:
            extra_tick(record, truth, system)
        if progress is not None:
            progress(record.t, duration, options.label)

    def should_stop(record: StepRecord) -> bool:
        if not fired_at:
            rule = definition.stop
            fired = (
                (rule is StopRule.GOAL and record.finished)
                or (rule is StopRule.LAPS and laps is not None and laps.done)
                or (rule is StopRule.SCRIPT and record.t >= script_end)
            )
            if fired:
                fired_at.append(record.t)
        return bool(fired_at) and record.t >= fired_at[0] + definition.settle - 1e-9

    plant = _HeldPlant(sim) if definition.hold_still else sim
    if progress is not None:
        progress(0.0, duration, options.label)  # shown while a cold cache compiles
    warm_up()  # load the compiled kernels outside the measured loop
    if writer is not None:
        writer.prepare()  # and generate the log's serialisers
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    try:
        run_closed_loop(
            plant,
            system,
            duration,
            clock,
            LoopHooks(on_message=on_message, on_step=on_step, should_stop=should_stop),
        )
    finally:
        if writer is not None:
            writer.close()
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    trace = recorder.trace()
    st = sim.stats
    unrolled = tuple(scenario.waypoints) * scenario.laps
    user_active = sim.user is not None
    context = RunContext(
        experiment=definition.name,
        scenario=scenario.name,
        mode=mode.value,
        seed=options.seed,
        waypoints=unrolled,
        uses_pose=uses_pose,
        reach_radius=_reach_tolerance(definition.name),
        desired_distance=system_config.controller.desired_distance,
        robot_collisions=st.robot_collisions,
        user_collisions=st.user_collisions,
        min_robot_clearance=st.min_robot_clearance,
        min_user_clearance=st.min_user_clearance if user_active else math.nan,
        duration=float(trace.t[-1]) if len(trace) else 0.0,
        wall_time=wall,
        cpu_time=cpu,
        stop_reason=definition.stop.value if fired_at else StopRule.DURATION.value,
        finished=bool(fired_at),
        gestures=gesture_windows(definition.gestures) if definition.gestures else (),
        safety_events=events,
        messages=dict(st.messages),
        dropped={k: v for k, v in st.dropped_by_filter.items() if v},
    )
    metrics = run_metrics(trace, context)
    lead_stats = system.lead.stats
    return SimulatedRun(
        definition=definition,
        scenario=scenario,
        mode=mode,
        trace=trace,
        metrics=metrics,
        targets=check_targets(metrics, THESIS.get(definition.name)),
        log_dir=options.log_dir,
        lead_stats={
            "fk_rejected": float(lead_stats.fk_rejected),
            "range_accepted": float(lead_stats.range_accepted),
            "range_rejected": float(lead_stats.range_rejected),
            "late_dropped": float(lead_stats.total_late_dropped),
            "lead_out_of_reach_steps": float(st.lead_out_of_reach),
        },
    )
