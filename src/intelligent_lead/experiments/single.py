"""One chapter-5 experiment end to end: runs, figures, ``metrics.json`` and ``report.md``.

Files written to the output directory ``DIR``:

* ``log/`` — the MCAP log of the (first) run; ``log-2/`` … for further runs (5.2);
* ``trace.npz`` (``trace-2.npz`` …) — the per-tick arrays the figures are drawn from;
* the figures (PNG) named after the thesis's figure numbers;
* ``metrics.json`` (docs/metrics-format.md) and ``report.md``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.experiments.definitions import ExperimentDefinition, gesture_windows
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult, write_json
from intelligent_lead.experiments.runner import (
    RunOptions,
    SimulatedRun,
    load_definition_scenario,
    simulate,
)
from intelligent_lead.kinematics.dh import joint_transforms
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.report.markdown import (
    experiment_markdown,
    failed_targets,
    fmt,
    markdown_table,
)
from intelligent_lead.report.metrics import TrackDifference, to_jsonable, track_difference
from intelligent_lead.report.plots import (
    TrackSet,
    plot_distance,
    plot_joint_snapshots,
    plot_sensor_outputs,
    plot_tracks,
)
from intelligent_lead.report.reference import THESIS
from intelligent_lead.report.summary import run_document
from intelligent_lead.report.trace import JointSnapshot
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord
from intelligent_lead.sim.scenario import Scenario, scenario_path
from intelligent_lead.sim.simulation import Truth

__all__ = ["prepare_out_dir", "run_single", "summary_rows"]


def prepare_out_dir(path: Path) -> Path:
    """Create ``path`` (parents too); refuse a non-empty existing directory.

    Raises:
        ConfigurationError: ``path`` is a file or a non-empty directory.
    """
    if path.exists() and not path.is_dir():
        raise ConfigurationError(f"output directory {path} exists and is a file, not a folder")
    if path.is_dir() and any(path.iterdir()):
        raise ConfigurationError(f"output directory {path} exists and is not empty")
    path.mkdir(parents=True, exist_ok=True)
    return path


def _suffix(k: int) -> str:
    return "" if k == 0 else f"-{k + 1}"


def summary_rows(run: SimulatedRun) -> tuple[tuple[str, str], ...]:
    """(label, value) rows of the CLI's closing table for one run."""
    m = run.metrics
    ctx = m.context
    rows = [
        ("simulated / wall", f"{ctx.duration:.1f} s / {ctx.wall_time:.1f} s"),
        ("ended by", ctx.stop_reason),
        ("collisions robot / user", f"{ctx.robot_collisions} / {ctx.user_collisions}"),
    ]
    if m.user_distance is not None:
        d = m.user_distance
        rows.append(("distance mean/max/min", f"{d.mean:.4f} / {d.max:.4f} / {d.min:.4f} m"))
    if m.waypoints:
        reached = sum(w.reached for w in m.waypoints)
        visited = sum(w.visit_reached for w in m.waypoints)
        worst = max(
            (w.visit_error if math.isfinite(w.visit_error) else math.inf) for w in m.waypoints
        )
        rows.append(
            (
                "waypoints reached",
                f"{reached}/{len(m.waypoints)}; on their own visit {visited}/{len(m.waypoints)}"
                f" (worst visit {worst:.3f} m)",
            )
        )
    failed = [c.name for c in run.targets if not c.passed]
    rows.append(("targets", "all met" if not failed else "missed: " + ", ".join(failed)))
    return tuple(rows)


TRACK_FIGURES = {
    "obstacle-avoidance": "5_4",
    "joystick": "5_6",
    "collaboration": "5_8",
    "guide-dog": "5_11",
}
"""Thesis figure number of each experiment's track figure (file ``fig_<n>_track.png``)."""
DISTANCE_FIGURES = {"joystick": "5_7", "collaboration": "5_9", "guide-dog": "5_12"}
"""Thesis figure number of each experiment's user-distance figure."""


def _figures(
    definition: ExperimentDefinition, runs: list[SimulatedRun], out: Path
) -> list[tuple[str, Path]]:
    first = runs[0]
    scenario = first.scenario
    start = (scenario.start.x, scenario.start.y)
    waypoints = list(first.metrics.context.waypoints)
    ref = THESIS.get(definition.name)
    figs: list[tuple[str, Path]] = []
    name = definition.name
    if name == "sensor-outputs" or first.definition.hold_still:
        figs.append(
            (
                "Figs. 5.2–5.3: θ_V, θ_H, θ_E, D_SH and O_S, O_T, O_D over time, gated "
                "stretches shaded",
                plot_sensor_outputs(
                    first.trace, out / "fig_5_2_sensor_outputs.png", definition.title
                ),
            )
        )
        return figs
    tracks: list[TrackSet] = []
    for k, run in enumerate(runs):
        label = (
            f"robot (run {k + 1}, seed {run.metrics.context.seed})"
            if len(runs) > 1
            else ("robot (true)")
        )
        tracks.append(TrackSet(run.trace.robot_x, run.trace.robot_y, label))
    if len(runs) == 1:
        tr = first.trace
        if first.trace.has_user:
            tracks.append(TrackSet(tr.user_x, tr.user_y, "user (true)", ":"))
        tracks.append(TrackSet(tr.est_x, tr.est_y, "robot (estimated)", "--"))
    fig_no = TRACK_FIGURES.get(name, "track")
    figs.append(
        (
            f"Fig. {fig_no.replace('_', '.')}: tracks over the room",
            plot_tracks(
                scenario.world,
                tracks,
                waypoints,
                out / f"fig_{fig_no}_track.png",
                start=start,
                labels=scenario.labels,
                title=definition.title,
            ),
        )
    )
    if first.trace.has_user:
        dist_no = DISTANCE_FIGURES.get(name, "distance")
        thesis_mean = ref.distance.mean if ref is not None and ref.distance else None
        figs.append(
            (
                f"Fig. {dist_no.replace('_', '.')}: user distance over time with mean/max/min",
                plot_distance(
                    first.trace,
                    first.metrics.user_distance,
                    out / f"fig_{dist_no}_distance.png",
                    desired=first.metrics.context.desired_distance,
                    thesis_mean=thesis_mean,
                    title=f"{definition.title}: user distance",
                ),
            )
        )
    return figs


class _SnapshotTaker:
    """Takes the 3-D joint snapshots of Fig. 5.1: at 1 s (neutral) and in the middle of
    each scripted gesture."""

    def __init__(self, definition: ExperimentDefinition) -> None:
        moments = [(1.0, "neutral")]
        for label, start, end, _ in gesture_windows(definition.gestures or ()):
            moments.append((0.5 * (start + end), label.replace("_", " ")))
        self._moments = sorted(moments)
        self.taken: list[JointSnapshot] = []

    def take(self, record: StepRecord, truth: Truth, system: GuideRobotSystem) -> None:
        if not self._moments or record.t < self._moments[0][0]:
            return
        _, label = self._moments.pop(0)
        if truth.joint_angles is None:
            return
        frames = joint_transforms(THESIS_LEAD, truth.joint_angles)[:, :3, 3]
        lead = frames if truth.wrist_lead is None else np.vstack([frames, truth.wrist_lead])
        body = {
            j.value: (float(p[0]), float(p[1]), float(p[2])) for j, p in truth.joints_lead.items()
        }
        self.taken.append(JointSnapshot(record.t, label, np.asarray(lead), body))


def _layout_notes(definition: ExperimentDefinition, scenario: Scenario) -> tuple[str, ...]:
    """The definition's notes on its shipped layout, or what replaced that layout."""
    shipped = scenario_path(definition.scenario)
    if scenario.path is not None and scenario.path.resolve() == shipped.resolve():
        return definition.layout_notes
    return (
        f"Scenario {scenario.name!r} ({scenario.path}) replaces the shipped "
        f"{definition.scenario!r}: its room, obstacles and route are that file's.",
    )


def run_single(definition: ExperimentDefinition, request: ExperimentRequest) -> ExperimentResult:
    """Run ``definition`` (``definition.runs`` seeded runs) and write its files."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    scenario = load_definition_scenario(definition, request.scenario_override)
    runs: list[SimulatedRun] = []
    snapshots = _SnapshotTaker(definition) if definition.gestures else None
    for k in range(definition.runs):
        label = definition.name if definition.runs == 1 else f"{definition.name} #{k + 1}"
        run = simulate(
            definition,
            scenario,
            RunOptions(
                seed=request.seed + k,
                max_duration=request.max_duration,
                log_dir=out / f"log{_suffix(k)}" if request.write_log else None,
                progress=request.progress,
                label=label,
                on_message=request.tap,
                on_output=request.tap,
                on_tick=snapshots.take if snapshots is not None and k == 0 else None,
            ),
        )
        run.trace.save(out / f"trace{_suffix(k)}.npz")
        runs.append(run)
    figures = _figures(definition, runs, out)
    if snapshots is not None and snapshots.taken:
        figures.insert(
            0,
            (
                "Fig. 5.1: the lead's joints and the user's skeleton in 3-D at the start and "
                "in the middle of each gesture",
                plot_joint_snapshots(
                    snapshots.taken, out / "fig_5_1_joints_3d.png", definition.title
                ),
            ),
        )
    ref = THESIS.get(definition.name)
    docs = [run_document(r.metrics, r.targets, title=definition.title) for r in runs]
    doc = dict(docs[0])
    extra_sections: list[tuple[str, str]] = []
    if len(runs) > 1:
        doc["runs"] = docs
        repeat: TrackDifference | None
        try:
            repeat = track_difference(
                (runs[0].trace.robot_x, runs[0].trace.robot_y),
                (runs[1].trace.robot_x, runs[1].trace.robot_y),
            )
        except InvalidInputError:
            repeat = None  # a run that never moved has no track to compare
        doc["repeatability"] = None if repeat is None else to_jsonable(repeat)
        doc["collisions"] = {
            "robot": sum(r.metrics.context.robot_collisions for r in runs),
            "user": sum(r.metrics.context.user_collisions for r in runs),
        }
        doc["targets_passed"] = all(c.passed for r in runs for c in r.targets)
        rows = [
            [
                f"run {k + 1}",
                r.metrics.context.seed,
                r.metrics.context.duration,
                r.metrics.path.length,
                max((w.error for w in r.metrics.waypoints), default=None),
                r.metrics.context.robot_collisions,
            ]
            for k, r in enumerate(runs)
        ]
        body = markdown_table(
            [
                "run",
                "seed",
                "duration s",
                "path length m",
                "worst waypoint error m",
                "robot collisions",
            ],
            rows,
        )
        if repeat is not None:
            body += (
                f"\n\nTrack difference at equal arc-length fractions ({repeat.samples} "
                f"samples): mean {fmt(repeat.mean)} m, max {fmt(repeat.max)} m, RMS "
                f"{fmt(repeat.rms)} m."
            )
        extra_sections.append(("Repeatability of the two runs (§5.2)", body))
    doc["lead_stats"] = runs[0].lead_stats
    doc["files"] = sorted({p.name for p in out.iterdir()} | {"metrics.json", "report.md"})
    write_json(out / "metrics.json", doc)
    text = experiment_markdown(
        f"{definition.title} (thesis §{definition.section})",
        doc,
        ref,
        figures,
        definition.notes + _layout_notes(definition, scenario),
        base=out,
        extra_sections=extra_sections,
    )
    write_text_atomic(out / "report.md", text, encoding="utf-8")
    summary = summary_rows(runs[0])
    if len(runs) > 1:
        # the closing table's verdict covers every run, not only the first one's
        failed = failed_targets(doc)
        verdict = f"all met ({len(runs)} runs)" if not failed else "missed: " + ", ".join(failed)
        summary = tuple((k, verdict if k == "targets" else v) for k, v in summary)
    if len(runs) > 1 and isinstance(doc.get("repeatability"), dict):
        rep = doc["repeatability"]
        assert isinstance(rep, dict)
        summary += (("repeatability mean/max", f"{rep['mean']:.3f} / {rep['max']:.3f} m"),)
    return ExperimentResult(
        name=definition.name,
        out_dir=out,
        document=doc,
        runs=tuple(runs),
        files=tuple(sorted(out.iterdir())),
        wall_time=time.perf_counter() - wall0,
        summary=summary,
    )
