"""Figures of a sweep report (matplotlib, Agg backend); numbers come from :mod:`.report`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from intelligent_lead.atomic import save_figure_atomic

if TYPE_CHECKING:
    from intelligent_lead.studies.report import RunRow, SweepSummary

__all__ = ["draw_all"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finite(values: Sequence[Any]) -> np.ndarray:
    out = []
    for v in values:
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(f):
            out.append(f)
    return np.array(out, dtype=np.float64)


def draw_all(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> list[str]:
    """Draw every figure into ``out_dir``; the file names written."""
    names = []
    for fn in (_faults, _distance, _latency, _parameters):
        name = fn(summary, rows, out_dir)
        if name is not None:
            names.append(name)
    return names


def _faults(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
    if not summary.faults:
        return None
    plt = _plt()
    kinds = [f.kind for f in summary.faults]
    fig, ax = plt.subplots(figsize=(8, 0.35 * len(kinds) + 1.5))
    y = np.arange(len(kinds))
    ax.barh(y, [f.success_rate for f in summary.faults], color="tab:blue")
    for i, f in enumerate(summary.faults):
        ax.text(1.01, i, f"n={f.runs}", va="center", fontsize=7)
    ax.set_yticks(y, kinds, fontsize=8)
    ax.set_xlim(0, 1.12)
    ax.set_xlabel("success rate (no error, no collision)")
    ax.invert_yaxis()
    fig.tight_layout()
    save_figure_atomic(fig, out_dir / "success_by_fault.png", dpi=110)
    plt.close(fig)
    return "success_by_fault.png"


def _distance(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
    ok = [r for r in rows if r.ok]
    means = _finite([r.metrics.get("distance_mean") for r in ok])
    if means.size == 0:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    axes[0].hist(means, bins=20, color="tab:blue", alpha=0.8, label="mean")
    axes[0].hist(
        _finite([r.metrics.get("distance_min") for r in ok]),
        bins=20,
        alpha=0.5,
        color="tab:orange",
        label="min",
    )
    axes[0].hist(
        _finite([r.metrics.get("distance_max") for r in ok]),
        bins=20,
        alpha=0.5,
        color="tab:green",
        label="max",
    )
    axes[0].set_xlabel("true user distance per run, m")
    axes[0].legend()
    axes[1].hist(_finite([r.metrics.get("od_error_mean") for r in ok]), bins=20, color="tab:purple")
    axes[1].set_xlabel("mean |O_D − truth| per run, m")
    fig.tight_layout()
    save_figure_atomic(fig, out_dir / "distance.png", dpi=110)
    plt.close(fig)
    return "distance.png"


def _latency(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
    data: dict[str, list[float]] = {}
    for r in rows:
        if not r.ok:
            continue
        for f in r.metrics.get("faults", []):
            if f["must_stop"] and f["reached"]:
                v = f["stop_latency"]
                data.setdefault(f["kind"], []).append(math.inf if v is None else float(v))
    if not data:
        return None
    plt = _plt()
    kinds = sorted(data)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    finite = [[v for v in data[k] if math.isfinite(v)] or [math.nan] for k in kinds]
    ax.boxplot(finite, tick_labels=kinds)
    for i, k in enumerate(kinds):
        never = sum(1 for v in data[k] if not math.isfinite(v))
        if never:
            ax.text(i + 1, ax.get_ylim()[1], f"{never} never", ha="center", va="top", fontsize=7)
    ax.axhline(0.5, color="k", ls="--", lw=1, label="target 0.5 s")
    ax.set_ylabel("stop latency, s")
    ax.legend()
    fig.tight_layout()
    save_figure_atomic(fig, out_dir / "stop_latency.png", dpi=110)
    plt.close(fig)
    return "stop_latency.png"


def _parameters(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
    numeric = [
        p
        for p in summary.varied
        if rows and all(isinstance(r.params.get(p), int | float) for r in rows)
    ]
    if not numeric:
        return None
    plt = _plt()
    n = len(numeric)
    cols = min(3, n)
    nrows = math.ceil(n / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3 * nrows), squeeze=False)
    for ax, p in zip(axes.flat, numeric, strict=False):
        ok = [r for r in rows if r.ok]
        x = np.array([float(r.params[p]) for r in ok])
        y = np.array([float(r.metrics.get("distance_mean", math.nan)) for r in ok])
        c = ["tab:blue" if r.success else "tab:red" for r in ok]
        ax.scatter(x, y, c=c, s=10)
        ax.set_xlabel(p)
        ax.set_ylabel("user distance mean, m")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle("per-parameter effect (red: failed run)")
    fig.tight_layout()
    save_figure_atomic(fig, out_dir / "parameters.png", dpi=110)
    plt.close(fig)
    return "parameters.png"
