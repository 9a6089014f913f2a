"""Typed results of a parameter sweep (``ilead sweep``) and its ``report.md``.

:class:`RunRow` (one stored run), :class:`FaultStats`, :class:`BinStats` and
:class:`SweepSummary` are what :mod:`intelligent_lead.studies.report` computes;
:func:`sweep_markdown` draws the report from them (the figures are
:func:`intelligent_lead.report.plots.plot_sweep`). Nothing here reads a store.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "LATENCY_TARGET",
    "BinStats",
    "FaultStats",
    "RunRow",
    "SweepSummary",
    "sweep_markdown",
]

LATENCY_TARGET = 0.5
"""Stop-latency target, s."""


@dataclass(frozen=True, slots=True)
class RunRow:
    """One run flattened for tables and plots."""

    run_id: str
    index: int
    ok: bool
    success: bool
    params: dict[str, Any]
    faults: tuple[str, ...]
    metrics: dict[str, Any]
    error_line: str
    wall_time: float


@dataclass(frozen=True, slots=True)
class FaultStats:
    """Outcome over the runs with one fault kind (latencies s, distances m)."""

    kind: str
    runs: int
    success_rate: float
    collisions: int
    must_stop: bool
    stop_latency_median: float
    stop_latency_max: float
    stopped_within_target: float
    never_stopped: int
    recovery_median: float
    never_recovered: int


@dataclass(frozen=True, slots=True)
class BinStats:
    """One bin of a varied parameter."""

    parameter: str
    low: float | str
    high: float | str
    runs: int
    success_rate: float
    distance_mean: float
    od_error_mean: float
    collisions: int


@dataclass(frozen=True, slots=True)
class SweepSummary:
    """Everything :func:`write_report` prints."""

    name: str
    size: int
    stored: int
    ok: int
    errors: int
    success_rate: float
    robot_collisions: int
    user_collisions: int
    runs_with_collisions: int
    incomplete: int
    distance_mean: float
    distance_min: float
    distance_max: float
    od_error_mean: float
    wall_time_mean: float
    sim_time_mean: float
    faults: tuple[FaultStats, ...]
    bins: tuple[BinStats, ...]
    varied: tuple[str, ...]
    error_lines: tuple[str, ...]


def _fmt(v: Any, digits: int = 3) -> str:
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)


def sweep_markdown(s: SweepSummary, figures: Sequence[str]) -> str:
    """A sweep's ``report.md``: the overall table, per fault kind, per-parameter bins,
    the errors and the figures ``figures`` (file names beside it)."""
    lines = [
        f"# Sweep report: {s.name}",
        "",
        f"{s.stored} of {s.size} runs stored; {s.ok} ok, {s.errors} errors. "
        "Success = no error and no robot or user collision.",
        "",
        "| measure | value |",
        "|---|---|",
        f"| success rate | {_fmt(s.success_rate)} |",
        f"| robot collisions (total) | {s.robot_collisions} |",
        f"| user collisions (total) | {s.user_collisions} |",
        f"| runs with a collision | {s.runs_with_collisions} |",
        f"| runs with missing ticks | {s.incomplete} |",
        f"| user distance mean / min / max, m | {_fmt(s.distance_mean)} / {_fmt(s.distance_min)} "
        f"/ {_fmt(s.distance_max)} |",
        f"| mean abs O_D error, m | {_fmt(s.od_error_mean)} |",
        f"| mean simulated / wall time per run, s | {_fmt(s.sim_time_mean)} / "
        f"{_fmt(s.wall_time_mean)} |",
        "",
        "## Per fault kind",
        "",
        "| fault | runs | success | collisions | stop latency median / max s | stopped < 0.5 s "
        "| not stopped by run end | recovery median s | not recovered by run end |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for f in s.faults:
        lat = f"{_fmt(f.stop_latency_median)} / {_fmt(f.stop_latency_max)}" if f.must_stop else "—"
        within = _fmt(f.stopped_within_target) if f.must_stop else "—"
        lines.append(
            f"| {f.kind} | {f.runs} | {_fmt(f.success_rate)} | {f.collisions} | {lat} | {within} "
            f"| {f.never_stopped if f.must_stop else '—'} | {_fmt(f.recovery_median)} "
            f"| {f.never_recovered} |"
        )
    lines += [
        "",
        "## Per-parameter effects (quantile bins)",
        "",
        "| parameter | bin | runs | success | distance mean m | O_D error m | collisions |",
        "|---|---|---|---|---|---|---|",
    ]
    for b in s.bins:
        rng = _fmt(b.low) if b.low == b.high else f"{_fmt(b.low)}–{_fmt(b.high)}"
        lines.append(
            f"| {b.parameter} | {rng} | {b.runs} | {_fmt(b.success_rate)} | "
            f"{_fmt(b.distance_mean)} | {_fmt(b.od_error_mean)} | {b.collisions} |"
        )
    if s.error_lines:
        lines += ["", "## Errors", ""] + [f"- `{e}`" for e in s.error_lines]
    lines += [""] + [f"![]({name})" for name in figures] + [""]
    return "\n".join(lines)
