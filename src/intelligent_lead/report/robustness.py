"""Typed results of the robustness study and its ``report.md``.

:class:`FaultOutcome` (one fault's scores), :class:`GuideDogRunResult` (one faulted run's
scores) and :class:`RobustnessCase` (one case and seed: the scores or the error) are what
:mod:`intelligent_lead.experiments.robustness` produces; :func:`robustness_markdown` draws
the report from them (the figure is :func:`intelligent_lead.report.plots.plot_robustness`).
Nothing here runs or scores a run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from intelligent_lead.messages import Source
from intelligent_lead.runtime.system import SystemConfig

__all__ = [
    "Cylinder",
    "FaultOutcome",
    "GuideDogRunResult",
    "RobustnessCase",
    "robustness_markdown",
]

Cylinder = tuple[float, float, float]
"""An extra obstacle: (x, y, radius), world frame, m."""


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


@dataclass(frozen=True, slots=True)
class RobustnessCase:
    """One case of the study at one seed: its scores, or the error that ended it.

    Attributes:
        case: the case label (``baseline``, a fault kind, ``stream_stall[<source>]``, …).
        seed: the simulator seed.
        result: the run's scores; None when the run raised.
        error: the traceback of the error (None when the run finished).
    """

    case: str
    seed: int
    result: GuideDogRunResult | None = None
    error: str | None = None

    @property
    def status(self) -> str:
        """``ok`` when the run finished, ``error`` when it raised."""
        return "ok" if self.result is not None else "error"

    def as_dict(self) -> dict[str, Any]:
        """The row of ``metrics.json``'s ``runs``: case, seed, status, then the scores
        (or ``error``)."""
        head: dict[str, Any] = {"case": self.case, "seed": self.seed, "status": self.status}
        if self.result is None:
            return {**head, "error": self.error}
        return {**head, **self.result.as_dict()}


def _fmt(value: object, digits: int = 2) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.{digits}f}"
    return str(value)


def _latency_cell(f: FaultOutcome | None) -> str:
    if f is None:
        return "—"
    if f.must_stop:
        cell = _fmt(f.stop_latency)
        onset = f.stop_latency_from_onset
        if f.reference_time not in (None, f.start) and onset is not None:
            cell += f" [{_fmt(onset)}]"
        return cell
    if f.response == "slow":
        cell = f"({_fmt(f.slow_latency)})"
        if f.timeout is not None:
            cell += f"; stop {_fmt(f.timeout_stop_latency)} after {f.timeout:.1f} s"
        return cell
    return "—"


def _case_line(c: RobustnessCase) -> str:
    r = c.result
    if r is None:
        return f"| {c.case} | {c.seed} | error | | | | | | | | | |"
    f = r.faults[0] if r.faults else None
    return (
        f"| {c.case} | {c.seed} | ok | {f.response if f else '—'} "
        f"| {r.robot_collisions}/{r.user_collisions} "
        f"| {_fmt(f.speed_at_onset) if f else '—'} "
        f"| {_latency_cell(f)} "
        f"| {_fmt(f.detection_latency) if f and f.must_stop else '—'} "
        f"| {_fmt(f.recovery_time) if f else '—'} "
        f"| {_fmt(r.distance_mean)} ({_fmt(r.distance_min)}–{_fmt(r.distance_max)}) "
        f"| {_fmt(r.od_error_mean, 3)} | {_fmt(r.path_length)} |"
    )


def robustness_markdown(
    cases: Sequence[RobustnessCase],
    targets: Mapping[str, bool],
    failures: Sequence[str],
    latency_target: float,
    on_board: SystemConfig,
) -> str:
    """The study's ``report.md``; the timeouts and speeds it quotes are those of
    ``on_board``, the configuration the runs used."""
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
    lines += [f"| {k} | {'yes' if v else '**no**'} |" for k, v in targets.items()]
    lines += [
        "",
        "## Runs",
        "",
        "| case | seed | status | response | robot/user collisions | speed at onset m/s "
        "| stop (slow) latency s | stop decided after s | recovery s "
        "| distance mean (min–max) m | O_D error mean m | path m |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_case_line(c) for c in cases]
    lines += ["", "## Missed targets", ""]
    lines += [f"- {line}" for line in failures] or ["- none"]
    lines += ["", f"Stop-latency target: {latency_target} s.", "", "![](robustness.png)", ""]
    return "\n".join(lines)
