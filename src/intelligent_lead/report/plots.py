"""Figures of the chapter-5 experiments (the project's only matplotlib importer).

Each function draws from a :class:`~intelligent_lead.report.trace.RunTrace` (or plain
numbers) and writes one PNG; nothing here computes a metric. Backend Agg (no display).

* :func:`plot_joint_snapshots` — thesis Fig. 5.1: the lead's joints and the user's skeleton
  in 3-D at moments of experiment 5.1 (the monitoring program's view, Fig. 4.11);
* :func:`plot_sensor_outputs` — thesis Figs. 5.2–5.3: θ_V, θ_H, θ_E, D_SH and O_S, O_T, O_D
  over time, the gated stretches shaded;
* :func:`plot_tracks` — Figs. 5.4–5.6, 5.8, 5.10, 5.11: robot (and user) tracks over the
  room with obstacles, start, via and target points;
* :func:`plot_distance` — Figs. 5.7, 5.9, 5.12: user distance over time with mean/max/min;
* :func:`plot_comparison` — Fig. 5.13: the inputs each mode uses and the tracks side by side;
* :func:`plot_series_panels` — ablation sweeps (several panels of labelled lines or bars);
* :func:`plot_robustness` — the robustness study: stop latency and O_D recovery per case;
* :func:`plot_sweep` — a sweep report: success by fault, distances, stop latencies and the
  per-parameter effect.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

from intelligent_lead.atomic import save_figure_atomic

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from numpy.typing import NDArray

from intelligent_lead.report.metrics import Stats
from intelligent_lead.report.robustness import RobustnessCase
from intelligent_lead.report.studies import RunRow, SweepSummary
from intelligent_lead.report.trace import JointSnapshot, RunTrace
from intelligent_lead.sim.world import World

__all__ = [
    "Panel",
    "TrackSet",
    "plot_comparison",
    "plot_distance",
    "plot_robustness",
    "plot_sensor_outputs",
    "plot_series_panels",
    "plot_sweep",
    "plot_tracks",
]

FloatArray = NDArray[np.float64]
_DPI = 110


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=_DPI)
    plt.close(fig)
    return path


def _spans(t: FloatArray, mask: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """Time intervals where ``mask`` holds (sample-and-hold to the next sample)."""
    spans: list[tuple[float, float]] = []
    start: float | None = None
    for i, m in enumerate(mask):
        if m and start is None:
            start = float(t[i])
        elif not m and start is not None:
            spans.append((start, float(t[i])))
            start = None
    if start is not None:
        spans.append((start, float(t[-1])))
    return spans


def _shade(ax: Axes, spans: Sequence[tuple[float, float]], label: str) -> None:
    for k, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color="0.85", zorder=0, label=label if k == 0 else None)


def plot_sensor_outputs(trace: RunTrace, path: Path, title: str = "") -> Path:
    """Thesis Figs. 5.2–5.3: the lead's internal angles and outputs, gated stretches shaded.

    Args:
        trace: a run with lead outputs.
        path: PNG to write.
        title: figure title.
    """
    t = trace.t
    have = ~np.isnan(trace.speed_command)
    gated = have & (trace.gate_open == 0)
    spans = _spans(t, gated)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=True)
    ax = axes[0]
    _shade(ax, spans, "gated")
    for name, values in (
        ("θ_V", trace.theta_v),
        ("θ_H", trace.theta_h),
        ("θ_E", trace.theta_e),
    ):
        ax.plot(t, np.degrees(values), label=name)
    ax.axhline(45.0, color="k", ls=":", lw=0.8, label="θ_V gate 45°")
    ax.set_ylabel("angle (deg)")
    ax.legend(loc="upper right", fontsize=8, ncol=5)
    ax = axes[1]
    _shade(ax, spans, "gated")
    ax.plot(t, trace.shoulder_wrist, label="D_SH (m)")
    ax.plot(t, trace.user_distance_estimated, label="O_D (m)")
    ax.plot(t, trace.user_distance, "k--", lw=0.8, label="true distance (m)")
    ax.set_ylabel("m")
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    ax = axes[2]
    _shade(ax, spans, "gated")
    ax.plot(t, trace.speed_command, label="O_S (m)")
    ax.plot(t, trace.turn_command, label="O_T (rad)")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_ylabel("command")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    fig.suptitle(title or "Lead values and outputs (gated stretches shaded)")
    return _save(fig, path)


@dataclass(frozen=True, slots=True)
class TrackSet:
    """One track to draw: world x, y (m), a label and a matplotlib style."""

    x: FloatArray
    y: FloatArray
    label: str
    style: str = "-"


def _draw_world(ax: Axes, world: World) -> None:
    for w in world.walls:
        ax.plot([w.x0, w.x1], [w.y0, w.y1], color="0.2", lw=2)
    for c in world.cylinders:
        ax.add_patch(Circle((c.x, c.y), c.radius, color="0.45"))
    for b in world.boxes:
        hx, hy = b.size_x / 2, b.size_y / 2
        cs, sn = math.cos(b.yaw), math.sin(b.yaw)
        corners = [
            (b.x + cs * px - sn * py, b.y + sn * px + cs * py)
            for px, py in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        ]
        ax.add_patch(Polygon(corners, closed=True, color="0.7"))
    x0, y0, x1, y1 = world.bounds
    ax.set_xlim(x0 - 0.2, x1 + 0.2)
    ax.set_ylim(y0 - 0.2, y1 + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _draw_tracks(
    ax: Axes,
    world: World,
    tracks: Sequence[TrackSet],
    waypoints: Sequence[tuple[float, float]],
    start: tuple[float, float] | None,
    labels: Mapping[str, tuple[float, float]] | None = None,
    legend: bool = True,
) -> None:
    _draw_world(ax, world)
    for name, (lx, ly) in (labels or {}).items():
        if len(name) <= 4:  # obstacle tags (C1, O2); long furniture names would overflow
            ax.annotate(name, (lx, ly), fontsize=7, ha="center", va="center", color="w")
    for tr in tracks:
        ax.plot(tr.x, tr.y, tr.style, lw=1.3, label=tr.label)
    if start is not None:
        ax.plot(*start, "gs", ms=8, label="start")
    seen: set[tuple[float, float]] = set()
    for k, (wx, wy) in enumerate(waypoints):
        last = k == len(waypoints) - 1
        ax.plot(wx, wy, "r*" if last else "bo", ms=10 if last else 6)
        if (wx, wy) not in seen:
            ax.annotate(
                f"P{k + 1}", (wx, wy), textcoords="offset points", xytext=(5, 5), fontsize=8
            )
            seen.add((wx, wy))
    if legend:
        ax.legend(loc="best", fontsize=7)


def plot_tracks(
    world: World,
    tracks: Sequence[TrackSet],
    waypoints: Sequence[tuple[float, float]],
    path: Path,
    *,
    start: tuple[float, float] | None = None,
    labels: Mapping[str, tuple[float, float]] | None = None,
    title: str = "",
) -> Path:
    """Tracks over the room: walls, cylinders, boxes, waypoints (P1…, target starred)."""
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    _draw_tracks(ax, world, tracks, waypoints, start, labels)
    ax.set_title(title)
    return _save(fig, path)


def plot_distance(
    trace: RunTrace,
    stats: Stats | None,
    path: Path,
    *,
    desired: float,
    thesis_mean: float | None = None,
    title: str = "",
) -> Path:
    """User distance over time (true and O_D) with its mean, max and min (Figs. 5.7/5.9/5.12)."""
    fig, ax = plt.subplots(figsize=(9, 4))
    t = trace.t
    ax.plot(t, trace.user_distance, label="true distance")
    ax.plot(t, trace.user_distance_estimated, lw=0.8, alpha=0.8, label="O_D (estimated)")
    ax.axhline(desired, color="k", ls=":", lw=0.8, label=f"p_d = {desired} m")
    if stats is not None and stats.n:
        for value, name, style in (
            (stats.mean, "mean", "-"),
            (stats.max, "max", "--"),
            (stats.min, "min", "--"),
        ):
            ax.axhline(value, color="C3", ls=style, lw=0.8)
            ax.annotate(f"{name} {value:.4f}", (t[-1], value), fontsize=7, ha="right", va="bottom")
    if thesis_mean is not None:
        ax.axhline(thesis_mean, color="C2", ls="-.", lw=0.8, label=f"thesis mean {thesis_mean}")
    stopped = _spans(t, trace.stopped.astype(bool))
    _shade(ax, stopped, "safety stop")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("user distance (m)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    return _save(fig, path)


def plot_comparison(
    inputs: Mapping[str, Mapping[str, bool]],
    panels: Sequence[tuple[str, World, Sequence[TrackSet], Sequence[tuple[float, float]]]],
    path: Path,
) -> Path:
    """Thesis Fig. 5.13: a table of the inputs each experiment uses and its track.

    Args:
        inputs: experiment → {input name: used}.
        panels: (title, world, tracks, waypoints) per experiment, drawn side by side.
        path: PNG to write.
    """
    n = max(len(panels), 1)
    fig = plt.figure(figsize=(4.0 * n, 7.5))
    grid = fig.add_gridspec(2, n, height_ratios=[1, 3])
    ax_table = fig.add_subplot(grid[0, :])
    ax_table.axis("off")
    names = list(inputs)
    columns = list(next(iter(inputs.values()))) if inputs else []
    cells = [["✓" if inputs[name][c] else "–" for c in columns] for name in names]
    if cells:
        table = ax_table.table(
            cellText=cells, rowLabels=names, colLabels=columns, loc="center", cellLoc="center"
        )
        table.scale(1.0, 1.4)
    for k, (title, world, tracks, waypoints) in enumerate(panels):
        ax = fig.add_subplot(grid[1, k])
        _draw_tracks(ax, world, tracks, waypoints, None, legend=k == 0)
        ax.set_title(title, fontsize=9)
    fig.suptitle("Inputs used and tracks of the four drive modes (thesis Fig. 5.13)")
    return _save(fig, path)


@dataclass(frozen=True, slots=True)
class Panel:
    """One panel of an ablation figure: lines (or bars) over a shared x axis.

    Attributes:
        title: panel title.
        ylabel: y axis label with unit.
        series: label → y values (one per x).
        bars: draw grouped bars instead of lines.
        log_y: logarithmic y axis.
    """

    title: str
    ylabel: str
    series: Mapping[str, Sequence[float]]
    bars: bool = False
    log_y: bool = False


def plot_series_panels(
    x: Sequence[float] | Sequence[str],
    xlabel: str,
    panels: Sequence[Panel],
    path: Path,
    title: str = "",
) -> Path:
    """Several panels sharing an x axis (ablation sweeps and variant comparisons)."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 4.0), squeeze=False)
    positions = np.arange(len(x))
    categorical = any(isinstance(v, str) for v in x)
    for ax, panel in zip(axes[0], panels, strict=True):
        k = len(panel.series)
        for j, (label, values) in enumerate(panel.series.items()):
            y = np.asarray(values, dtype=np.float64)
            if panel.bars or categorical:
                width = 0.8 / max(k, 1)
                ax.bar(positions + (j - (k - 1) / 2) * width, y, width, label=label)
            else:
                ax.plot(np.asarray(x, dtype=np.float64), y, "o-", label=label)
        if panel.bars or categorical:
            ax.set_xticks(positions, [str(v) for v in x], fontsize=8)
        if panel.log_y:
            ax.set_yscale("log")
        ax.set_title(panel.title, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(panel.ylabel)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_error_traces(
    panels: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]],
    path: Path,
    ylabel: str = "wrist error (m)",
    title: str = "",
) -> Path:
    """One panel per condition, one line per estimator: ``(t, error)`` over time (log y)."""
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(9.0, 2.6 * len(panels)), squeeze=False, sharex=True
    )
    for ax, (name, lines) in zip(axes[:, 0], panels.items(), strict=True):
        for label, (t, y) in lines.items():
            ax.plot(np.asarray(t), np.maximum(np.asarray(y), 1e-6), lw=0.8, label=label)
        ax.set_yscale("log")
        ax.set_title(name, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


_BONES = (
    ("head", "left_shoulder"),
    ("head", "right_shoulder"),
    ("left_shoulder", "right_shoulder"),
    ("left_shoulder", "torso"),
    ("right_shoulder", "torso"),
    ("left_shoulder", "left_elbow"),
    ("left_elbow", "left_wrist"),
    ("right_shoulder", "right_elbow"),
    ("right_elbow", "right_wrist"),
)
"""Skeleton segments drawn between OpenNI joints (names of ``messages.Joint`` values)."""


def plot_joint_snapshots(snapshots: Sequence[JointSnapshot], path: Path, title: str = "") -> Path:
    """Thesis Fig. 5.1: 3-D views of the lead (its link frames and the handle) and the
    user's skeleton in ``lead_base`` at chosen moments of experiment 5.1, one panel each."""
    n = max(1, len(snapshots))
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig = plt.figure(figsize=(3.6 * cols, 3.6 * rows))
    for k, snap in enumerate(snapshots):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        lead = np.asarray(snap.lead, dtype=np.float64)
        ax.plot(lead[:, 0], lead[:, 1], lead[:, 2], "-o", color="tab:blue", ms=3, label="lead")
        for a, b in _BONES:
            if a in snap.body and b in snap.body:
                pa, pb = snap.body[a], snap.body[b]
                ax.plot(*zip(pa, pb, strict=True), color="tab:orange")
        if snap.body:
            pts = np.array(list(snap.body.values()))
            ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], color="tab:red", s=8, label="user")
        everything = np.vstack([lead, *([np.array(list(snap.body.values()))] if snap.body else [])])
        centre = 0.5 * (everything.max(axis=0) + everything.min(axis=0))
        half = 0.5 * float(np.max(everything.max(axis=0) - everything.min(axis=0))) + 0.05
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_xlabel("x m")
        ax.set_ylabel("y m")
        ax.set_zlabel("z m")
        ax.set_title(f"{snap.label} (t = {snap.t:.1f} s)", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title or "Lead joints and user skeleton in lead_base (thesis Fig. 5.1)")
    return _save(fig, path)


def plot_robustness(cases: Sequence[RobustnessCase], path: Path, latency_target: float) -> Path:
    """The robustness study's figure: per finished faulted case, the stop latency (red
    where a stopping fault missed ``latency_target`` or never stopped) and the O_D
    recovery after the fault's end."""
    ok = [(c, c.result) for c in cases if c.result is not None and c.result.faults]
    labels = [f"{c.case}#{c.seed}" for c, _ in ok]
    lat = [r.faults[0].stop_latency for _, r in ok]
    rec = [r.faults[0].recovery_time for _, r in ok]
    stop = [r.faults[0].must_stop for _, r in ok]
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
    return _save(fig, path)


def _finite_floats(values: Sequence[Any]) -> FloatArray:
    out = []
    for v in values:
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(f):
            out.append(f)
    return np.array(out, dtype=np.float64)


def plot_sweep(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> list[str]:
    """A sweep report's figures (success by fault, distance, stop latency, per-parameter
    effect; each only when it has data) into ``out_dir``; the file names written."""
    names = []
    for fn in (_sweep_faults, _sweep_distance, _sweep_latency, _sweep_parameters):
        name = fn(summary, rows, out_dir)
        if name is not None:
            names.append(name)
    return names


def _sweep_faults(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
    if not summary.faults:
        return None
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
    _save(fig, out_dir / "success_by_fault.png")
    return "success_by_fault.png"


def _sweep_distance(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
    ok = [r for r in rows if r.ok]
    means = _finite_floats([r.metrics.get("distance_mean") for r in ok])
    if means.size == 0:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    axes[0].hist(means, bins=20, color="tab:blue", alpha=0.8, label="mean")
    axes[0].hist(
        _finite_floats([r.metrics.get("distance_min") for r in ok]),
        bins=20,
        alpha=0.5,
        color="tab:orange",
        label="min",
    )
    axes[0].hist(
        _finite_floats([r.metrics.get("distance_max") for r in ok]),
        bins=20,
        alpha=0.5,
        color="tab:green",
        label="max",
    )
    axes[0].set_xlabel("true user distance per run, m")
    axes[0].legend()
    axes[1].hist(
        _finite_floats([r.metrics.get("od_error_mean") for r in ok]), bins=20, color="tab:purple"
    )
    axes[1].set_xlabel("mean |O_D − truth| per run, m")
    _save(fig, out_dir / "distance.png")
    return "distance.png"


def _sweep_latency(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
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
    _save(fig, out_dir / "stop_latency.png")
    return "stop_latency.png"


def _sweep_parameters(summary: SweepSummary, rows: Sequence[RunRow], out_dir: Path) -> str | None:
    numeric = [
        p
        for p in summary.varied
        if rows and all(isinstance(r.params.get(p), int | float) for r in rows)
    ]
    if not numeric:
        return None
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
    _save(fig, out_dir / "parameters.png")
    return "parameters.png"
