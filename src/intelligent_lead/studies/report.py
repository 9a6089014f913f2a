"""Summaries of a sweep's results: numbers here; the typed rows and ``report.md`` in
:mod:`intelligent_lead.report.studies`, the figures in :mod:`intelligent_lead.report.plots`.

:func:`summarise` reads a :class:`~intelligent_lead.studies.store.ResultStore` into a
:class:`SweepSummary` (overall table, per fault kind, per varied parameter in quantile
bins); :func:`write_report` writes ``report.md``, ``summary.json`` and the PNGs.

A run **succeeds** when it finished without an error and with no robot and no user
collision. Stop latency and recovery follow
:mod:`intelligent_lead.experiments.robustness`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.report.studies import (
    LATENCY_TARGET,
    BinStats,
    FaultStats,
    RunRow,
    SweepSummary,
    sweep_markdown,
)
from intelligent_lead.studies.runner import RunStatus
from intelligent_lead.studies.store import ResultStore, StoredRun

__all__ = [
    "BinStats",
    "FaultStats",
    "RunRow",
    "SweepSummary",
    "rows_of",
    "summarise",
    "write_report",
]


def _f(value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return math.nan
    return out


def rows_of(runs: Sequence[StoredRun]) -> list[RunRow]:
    """Flatten stored runs."""
    out = []
    for r in runs:
        ok = r.status is RunStatus.OK
        m = r.metrics
        success = ok and m.get("robot_collisions", 1) == 0 and m.get("user_collisions", 1) == 0
        faults = tuple(str(f["kind"]) for f in r.spec.get("faults", []))
        err = r.error.strip().splitlines()[-1] if r.error.strip() else ""
        out.append(
            RunRow(
                r.run_id,
                r.index,
                ok,
                bool(success),
                dict(r.spec.get("params", {})),
                faults,
                m,
                err,
                r.wall_time,
            )
        )
    return out


def _nanstat(fn: Any, values: Sequence[float]) -> float:
    arr = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64)
    return float(fn(arr)) if arr.size else math.nan


def _fault_stats(rows: Sequence[RunRow]) -> tuple[FaultStats, ...]:
    kinds = sorted({k for r in rows for k in r.faults})
    if any(not r.faults for r in rows):
        kinds = ["none", *kinds]
    out = []
    for kind in kinds:
        sel = [r for r in rows if (kind in r.faults) or (kind == "none" and not r.faults)]
        outcomes = [
            f for r in sel if r.ok for f in r.metrics.get("faults", []) if f["kind"] == kind
        ]
        stop = [f for f in outcomes if f["must_stop"] and f["reached"]]
        lat = [f["stop_latency"] for f in stop if f["stop_latency"] is not None]
        rec_reached = [f for f in outcomes if f["reached"]]
        rec = [f["recovery_time"] for f in rec_reached if f["recovery_time"] is not None]
        out.append(
            FaultStats(
                kind=kind,
                runs=len(sel),
                success_rate=float(np.mean([r.success for r in sel])) if sel else math.nan,
                collisions=sum(
                    int(r.metrics.get("robot_collisions", 0))
                    + int(r.metrics.get("user_collisions", 0))
                    for r in sel
                    if r.ok
                ),
                must_stop=bool(stop),
                stop_latency_median=_nanstat(np.median, lat),
                stop_latency_max=_nanstat(np.max, lat),
                stopped_within_target=(
                    float(
                        np.mean(
                            [v < LATENCY_TARGET for v in lat] + [False] * (len(stop) - len(lat))
                        )
                    )
                    if stop
                    else math.nan
                ),
                never_stopped=len(stop) - len(lat),
                recovery_median=_nanstat(np.median, rec),
                never_recovered=len(rec_reached) - len(rec),
            )
        )
    return tuple(out)


def _bins(rows: Sequence[RunRow], varied: Sequence[str], n_bins: int = 4) -> tuple[BinStats, ...]:
    out: list[BinStats] = []
    for name in varied:
        selected: list[tuple[float | str, float | str, list[RunRow]]]
        values = [r.params.get(name) for r in rows]
        if not values or any(v is None for v in values):
            continue
        if all(isinstance(v, int | float) for v in values):
            arr = np.array(values, dtype=np.float64)
            uniq = np.unique(arr)
            if uniq.size <= n_bins:
                groups = [(float(u), float(u), arr == u) for u in uniq]
            else:
                edges = np.quantile(arr, np.linspace(0, 1, n_bins + 1))
                groups = []
                for i in range(n_bins):
                    lo, hi = edges[i], edges[i + 1]
                    mask = (arr >= lo) & ((arr <= hi) if i == n_bins - 1 else (arr < hi))
                    groups.append((float(lo), float(hi), mask))
            selected = [
                (lo, hi, [r for r, m in zip(rows, mask, strict=True) if m])
                for lo, hi, mask in groups
            ]
        else:
            labels = sorted({str(v) for v in values})
            selected = [
                (lab, lab, [r for r in rows if str(r.params.get(name)) == lab]) for lab in labels
            ]
        for lo, hi, sel in selected:
            if not sel:
                continue
            ok = [r for r in sel if r.ok]
            out.append(
                BinStats(
                    parameter=name,
                    low=lo,
                    high=hi,
                    runs=len(sel),
                    success_rate=float(np.mean([r.success for r in sel])),
                    distance_mean=_nanstat(
                        np.mean, [_f(r.metrics.get("distance_mean")) for r in ok]
                    ),
                    od_error_mean=_nanstat(
                        np.mean, [_f(r.metrics.get("od_error_mean")) for r in ok]
                    ),
                    collisions=sum(
                        int(r.metrics.get("robot_collisions", 0))
                        + int(r.metrics.get("user_collisions", 0))
                        for r in ok
                    ),
                )
            )
    return tuple(out)


def summarise(store: ResultStore) -> tuple[SweepSummary, list[RunRow]]:
    """Read a results file into a summary and its flat rows."""
    meta = store.meta()
    rows = rows_of(list(store.runs()))
    ok = [r for r in rows if r.ok]
    varied = tuple(str(v) for v in meta.get("varied", []))

    def col(name: str) -> list[float]:
        return [_f(r.metrics.get(name)) for r in ok]

    summary = SweepSummary(
        name=str(meta.get("spec_name", "sweep")),
        size=int(meta.get("size", len(rows))),
        stored=len(rows),
        ok=len(ok),
        errors=len(rows) - len(ok),
        success_rate=float(np.mean([r.success for r in rows])) if rows else math.nan,
        robot_collisions=int(sum(col("robot_collisions"))) if ok else 0,
        user_collisions=int(sum(col("user_collisions"))) if ok else 0,
        runs_with_collisions=sum(
            1 for r in ok if r.metrics["robot_collisions"] or r.metrics["user_collisions"]
        ),
        incomplete=sum(1 for r in ok if not r.metrics.get("complete", False)),
        distance_mean=_nanstat(np.mean, col("distance_mean")),
        distance_min=_nanstat(np.min, col("distance_min")),
        distance_max=_nanstat(np.max, col("distance_max")),
        od_error_mean=_nanstat(np.mean, col("od_error_mean")),
        wall_time_mean=_nanstat(np.mean, [r.wall_time for r in rows]),
        sim_time_mean=_nanstat(np.mean, col("sim_time")),
        faults=_fault_stats(rows),
        bins=_bins(rows, varied),
        varied=varied,
        error_lines=tuple(sorted({r.error_line for r in rows if not r.ok})),
    )
    return summary, rows


def write_report(store: ResultStore, out_dir: Path) -> SweepSummary:
    """Write report.md, summary.json and the figures of a sweep into ``out_dir``."""
    from intelligent_lead.report.plots import plot_sweep  # matplotlib: on use

    out_dir.mkdir(parents=True, exist_ok=True)
    summary, rows = summarise(store)
    figures = plot_sweep(summary, rows, out_dir)
    write_text_atomic(
        out_dir / "summary.json",
        json.dumps(asdict(summary), indent=2, default=str),
        encoding="utf-8",
    )
    write_text_atomic(out_dir / "report.md", sweep_markdown(summary, figures), encoding="utf-8")
    return summary
