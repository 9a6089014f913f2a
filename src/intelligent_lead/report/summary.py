"""From a run's trace and counters to its metrics and target checks (``metrics.json``).

:func:`run_metrics` reduces a :class:`~intelligent_lead.report.trace.RunTrace` plus the
run's :class:`RunContext` (what was asked, the simulator's collision counters, timings) to
a :class:`RunMetrics`; :func:`check_targets` compares it with the project's targets of
:mod:`intelligent_lead.report.reference`; :func:`run_document` is the JSON layout described
in ``docs/metrics-format.md`` (schema version
:data:`~intelligent_lead.report.metrics.SCHEMA_VERSION`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from intelligent_lead.report.metrics import (
    SCHEMA_VERSION,
    GateCheck,
    GestureCheck,
    PathMetrics,
    Stats,
    WaypointResult,
    command_effort,
    gate_check,
    gesture_checks,
    path_metrics,
    route_fraction_covered,
    stop_time_fraction,
    summary_stats,
    time_fraction,
    to_jsonable,
    waypoint_results,
)
from intelligent_lead.report.progress import StallSummary, route_remaining, stalls
from intelligent_lead.report.reference import (
    DESIRED_DISTANCE,
    ROUTE_CORRIDOR,
    ROUTE_MAX_GAP,
    ThesisReference,
)
from intelligent_lead.report.trace import RunTrace

__all__ = [
    "STALL_LIMIT",
    "RunContext",
    "RunMetrics",
    "TargetCheck",
    "check_targets",
    "run_document",
    "run_metrics",
]


@dataclass(frozen=True, slots=True)
class RunContext:
    """What a run was and what the simulator counted.

    Attributes:
        experiment: ``ilead run`` name.
        scenario: scenario name.
        mode: drive mode value.
        seed: master seed.
        waypoints: the waypoint sequence with laps unrolled, world m (empty: none).
        uses_pose: the mode drives to waypoints with the pose.
        reach_radius: a waypoint counts as reached within this (the target judged), m.
        desired_distance: p_d of (4.11) the controller ran with, m.
        robot_collisions, user_collisions: contact episodes counted by the simulator.
        min_robot_clearance, min_user_clearance: over every physics step, m.
        duration: simulated seconds run.
        wall_time: seconds of wall time.
        cpu_time: CPU seconds of this process over the same span (one core: the loop is
            single-threaded; NaN when not measured).
        stop_reason: why the run ended ("goal", "script", "laps", "duration").
        finished: the mode's goal was done (waypoints, laps, script).
        gestures: (label, start, end, expect) windows of a gesture script (§5.1).
        safety_events: stop conditions raised.
        messages: sensor messages produced, by stream.
        dropped: messages removed by the fault-injection filter, by stream.
    """

    experiment: str
    scenario: str
    mode: str
    seed: int
    waypoints: tuple[tuple[float, float], ...]
    uses_pose: bool
    reach_radius: float
    robot_collisions: int
    user_collisions: int
    min_robot_clearance: float
    min_user_clearance: float
    duration: float
    wall_time: float
    stop_reason: str
    finished: bool
    gestures: tuple[tuple[str, float, float, str], ...] = ()
    safety_events: int = 0
    messages: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)
    desired_distance: float = DESIRED_DISTANCE
    cpu_time: float = math.nan


@dataclass(frozen=True, slots=True)
class RunMetrics:
    """Every number of one run (see the module docstring of ``report.metrics``)."""

    context: RunContext
    user_distance: Stats | None
    user_distance_estimated: Stats | None
    user_distance_error: Stats | None
    wrist_error: Stats | None
    waypoints: list[WaypointResult]
    path: PathMetrics
    speed_command_effort: float | None
    turn_command_effort: float | None
    stop_time: float
    gate: GateCheck | None
    gesture: list[GestureCheck]
    localisation_error: Stats | None
    stop_time_fraction: float = math.nan
    route_fraction: float | None = None
    longest_stall: float = 0.0
    """The longest stretch without progress along the route, s (0 without a route)."""
    stall: StallSummary | None = None
    """Stretches without progress along the waypoint route (None without waypoints; see
    :func:`~intelligent_lead.report.progress.stalls`)."""


STALL_LIMIT = 5.0
"""s: the longest stretch without progress an autonomous waypoint run may have (the robot
must not dither in front of an obstacle)."""


def run_metrics(trace: RunTrace, context: RunContext) -> RunMetrics:
    """All metrics of one run."""
    t = trace.t
    has_user = trace.has_user
    has_lead = bool(np.any(~np.isnan(trace.speed_command)))
    wp = (
        waypoint_results(t, trace.robot_x, trace.robot_y, context.waypoints, context.reach_radius)
        if context.waypoints
        else []
    )
    stall = None
    if wp:
        remaining = route_remaining(
            t, trace.robot_x, trace.robot_y, context.waypoints, [w.time for w in wp]
        )
        stall = stalls(t.tolist(), remaining.tolist())
    est_error = np.hypot(trace.est_x - trace.robot_x, trace.est_y - trace.robot_y)
    route_fraction = None
    if context.waypoints and len(t):
        start = (float(trace.robot_x[0]), float(trace.robot_y[0]))
        route_fraction = route_fraction_covered(
            trace.robot_x,
            trace.robot_y,
            [start, *context.waypoints],
            corridor=ROUTE_CORRIDOR,
            max_gap=ROUTE_MAX_GAP,
        )
    wrist_error = np.linalg.norm(trace.wrist_fused - trace.wrist_true, axis=1)
    return RunMetrics(
        context=context,
        user_distance=summary_stats(trace.user_distance) if has_user else None,
        user_distance_estimated=(
            summary_stats(trace.user_distance_estimated) if has_user and has_lead else None
        ),
        user_distance_error=(
            summary_stats(trace.user_distance_estimated - trace.user_distance)
            if has_user and has_lead
            else None
        ),
        wrist_error=summary_stats(wrist_error) if has_user and has_lead else None,
        waypoints=wp,
        path=path_metrics(t, trace.robot_x, trace.robot_y, trace.robot_omega),
        speed_command_effort=command_effort(t, trace.speed_command) if has_lead else None,
        turn_command_effort=command_effort(t, trace.turn_command) if has_lead else None,
        stop_time=time_fraction(t, trace.stopped),
        gate=(
            gate_check(
                trace.gate_open,
                trace.speed_command,
                trace.turn_command,
                trace.user_distance_estimated,
            )
            if has_lead
            else None
        ),
        gesture=(
            gesture_checks(
                t, trace.gate_open, trace.speed_command, trace.turn_command, context.gestures
            )
            if context.gestures and has_lead
            else []
        ),
        localisation_error=summary_stats(est_error) if np.any(np.isfinite(est_error)) else None,
        stop_time_fraction=stop_time_fraction(t, trace.stopped),
        route_fraction=route_fraction,
        longest_stall=stall.longest if stall is not None else 0.0,
        stall=stall,
    )


@dataclass(frozen=True, slots=True)
class TargetCheck:
    """One acceptance criterion and whether this run met it."""

    name: str
    description: str
    value: float | None
    limit: float | None
    passed: bool


def check_targets(metrics: RunMetrics, reference: ThesisReference | None) -> list[TargetCheck]:
    """The project's targets for this run (collisions always; distance/goals per experiment)."""
    ctx = metrics.context
    checks = [
        TargetCheck(
            "no_robot_collision",
            "robot collisions = 0",
            float(ctx.robot_collisions),
            0.0,
            ctx.robot_collisions == 0,
        ),
        TargetCheck(
            "no_user_collision",
            "user collisions = 0",
            float(ctx.user_collisions),
            0.0,
            ctx.user_collisions == 0,
        ),
    ]
    if reference is None:
        return checks
    d = metrics.user_distance
    if reference.distance_target and reference.distance is not None and d is not None:
        off = abs(d.mean - ctx.desired_distance)
        tol = reference.distance_tolerance
        checks.append(
            TargetCheck(
                "distance_mean",
                f"|mean distance − {ctx.desired_distance:g}| ≤ {tol} m",
                off,
                tol,
                bool(off <= tol),
            )
        )
        limit = reference.distance.spread
        if math.isfinite(limit):
            spread = d.max - d.min
            checks.append(
                TargetCheck(
                    "distance_spread",
                    f"max − min ≤ {limit:.4f} m (thesis)",
                    spread,
                    limit,
                    bool(spread <= limit + 1e-12),
                )
            )
    if reference.waypoint_target and metrics.waypoints:
        # each visit on its own (a lap-1 miss is not covered by a lap-2 pass); a visit the
        # run never began counts as missed
        worst = max(
            (w.visit_error if math.isfinite(w.visit_error) else math.inf) for w in metrics.waypoints
        )
        checks.append(
            TargetCheck(
                "waypoints_reached",
                f"every waypoint visit within {ctx.reach_radius:g} m",
                worst,
                ctx.reach_radius,
                bool(worst <= ctx.reach_radius),
            )
        )
    if reference.max_stop_fraction is not None:
        limit = reference.max_stop_fraction
        frac = metrics.stop_time_fraction
        checks.append(
            TargetCheck(
                "stop_time_fraction",
                f"at most {limit:.0%} of the run under a safety stop",
                frac,
                limit,
                bool(math.isfinite(frac) and frac <= limit),
            )
        )
    if reference.must_finish:
        checks.append(
            TargetCheck(
                "finished",
                "the run reached its natural end (route or laps done), not the time cap",
                float(ctx.finished),
                1.0,
                ctx.finished,
            )
        )
    if metrics.stall is not None and metrics.user_distance is None:
        longest = metrics.stall.longest
        checks.append(
            TargetCheck(
                "no_stall",
                f"no stretch over {STALL_LIMIT:g} s without progress along the route",
                longest,
                STALL_LIMIT,
                bool(longest <= STALL_LIMIT),
            )
        )
    if metrics.gate is not None and ctx.gestures:
        g = metrics.gate
        ok = (g.gated_zero_fraction == 1.0 or g.gated_samples == 0) and all(
            c.passed for c in metrics.gesture
        )
        checks.append(
            TargetCheck(
                "gate",
                "O_S = O_T = 0 whenever gated; each gesture gives its sign or a closed gate",
                g.gated_zero_fraction,
                1.0,
                bool(ok),
            )
        )
        checks.append(
            TargetCheck(
                "distance_output",
                "O_D valid throughout",
                g.distance_valid_fraction,
                1.0,
                bool(g.distance_valid_fraction == 1.0),
            )
        )
    return checks


def run_document(
    metrics: RunMetrics,
    targets: Sequence[TargetCheck],
    *,
    title: str = "",
    extra: dict[str, object] | None = None,
) -> dict[str, object]:
    """The ``metrics.json`` object of one run (docs/metrics-format.md)."""
    ctx = metrics.context

    def stats(s: Stats | None) -> object:
        return None if s is None else to_jsonable(s)

    doc: dict[str, object] = {
        "schema_version": SCHEMA_VERSION,
        "experiment": ctx.experiment,
        "title": title,
        "scenario": ctx.scenario,
        "mode": ctx.mode,
        "seed": ctx.seed,
        "duration": ctx.duration,
        "wall_time": ctx.wall_time,
        "real_time_factor": ctx.duration / ctx.wall_time if ctx.wall_time > 0 else None,
        # the same on CPU time: what one core gives, whatever else the machine runs
        "cpu_time": ctx.cpu_time if math.isfinite(ctx.cpu_time) else None,
        "real_time_factor_cpu": (
            ctx.duration / ctx.cpu_time
            if math.isfinite(ctx.cpu_time) and ctx.cpu_time > 0
            else None
        ),
        "stop_reason": ctx.stop_reason,
        "finished": ctx.finished,
        "desired_distance": ctx.desired_distance,
        "reach_tolerance": ctx.reach_radius,
        "user_distance": stats(metrics.user_distance),
        "user_distance_estimated": stats(metrics.user_distance_estimated),
        "user_distance_error": stats(metrics.user_distance_error),
        "wrist_error": stats(metrics.wrist_error),
        "localisation_error": stats(metrics.localisation_error),
        "collisions": {"robot": ctx.robot_collisions, "user": ctx.user_collisions},
        "clearance": {
            "robot_min": to_jsonable(ctx.min_robot_clearance),
            "user_min": to_jsonable(ctx.min_user_clearance),
        },
        "waypoints": [to_jsonable(w) for w in metrics.waypoints],
        "stall": None if metrics.stall is None else to_jsonable(metrics.stall),
        "goal_error": to_jsonable(metrics.waypoints[-1].error) if metrics.waypoints else None,
        "path": to_jsonable(metrics.path),
        "user_effort": {
            "speed_command": to_jsonable(metrics.speed_command_effort),
            "turn_command": to_jsonable(metrics.turn_command_effort),
        },
        "safety": {"stop_time": metrics.stop_time, "events": ctx.safety_events},
        "stop_time_fraction": to_jsonable(metrics.stop_time_fraction),
        "route_fraction_covered": to_jsonable(metrics.route_fraction),
        "longest_stall": metrics.longest_stall,
        "gate": None if metrics.gate is None else to_jsonable(metrics.gate),
        "gestures": [to_jsonable(g) for g in metrics.gesture],
        "messages": dict(ctx.messages),
        "dropped_messages": dict(ctx.dropped),
        "targets": [to_jsonable(c) for c in targets],
        "targets_passed": all(c.passed for c in targets),
    }
    if extra:
        doc.update({k: to_jsonable(v) for k, v in extra.items()})
    return doc
