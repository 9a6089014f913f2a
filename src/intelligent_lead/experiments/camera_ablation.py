"""Ablation ``camera-mount``: keeping the user in view (thesis §6.3) against the fixed camera.

The thesis's Kinect is fixed to the robot and sees about 57°: when the robot turns, the user
walking behind leaves the view, the lead goes DEGRADED then NO_USER and the safety
supervisor stops the robot. Its future work proposes a pan/tilt unit. This study runs the
experiment twice from the same seed, to its natural end (or the caller's cap):

* ``fixed`` — the thesis's fixed camera;
* ``pan`` — the camera on the pan mount of :mod:`intelligent_lead.sim.camera_mount`
  (rate and acceleration limited, with latency), tracking the torso.

Per variant: whether the run finished, its duration, time without the user (NO_USER) and
under a safety stop, route fraction covered, longest stall, the worst waypoint error, the
distance mean and collisions; and, for every loss of the user (NO_USER onset), how long
the robot took to stand still — loss of the user must still stop the robot within the
safety latency whatever the camera does.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.experiments.definitions import ExperimentDefinition
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult, write_json
from intelligent_lead.experiments.runner import (
    RunOptions,
    SimulatedRun,
    load_definition_scenario,
    simulate,
)
from intelligent_lead.experiments.single import prepare_out_dir
from intelligent_lead.report.ablations import (
    CameraVariant,
    ablation_markdown,
    camera_figure,
    camera_table,
)
from intelligent_lead.report.metrics import SCHEMA_VERSION, time_fraction
from intelligent_lead.report.trace import RunTrace
from intelligent_lead.sim.camera_mount import PanMountConfig
from intelligent_lead.sim.sensors_skeleton import SkeletonCameraConfig

__all__ = ["STANDSTILL_SPEED", "run_camera_mount", "stop_latencies"]

STANDSTILL_SPEED = 0.05
"""The robot stands still below this speed, m/s (for the stop latency after a loss)."""

_VARIANTS = (
    ("fixed", SkeletonCameraConfig()),
    ("pan", SkeletonCameraConfig(mount=PanMountConfig())),
)


def stop_latencies(trace: RunTrace, speed: float = STANDSTILL_SPEED) -> list[float]:
    """For each NO_USER onset, seconds until the robot's speed fell below ``speed``
    (NaN when it never did before the run ended)."""
    lost = trace.user_state == "no_user"
    onsets = np.flatnonzero(lost & ~np.concatenate([[False], lost[:-1]]))
    out = []
    for i in onsets:
        still = np.flatnonzero(np.abs(trace.robot_v[i:]) < speed)
        out.append(float(trace.t[i + still[0]] - trace.t[i]) if still.size else math.nan)
    return out


def _variant(label: str, run: SimulatedRun) -> CameraVariant:
    m = run.metrics
    ctx = m.context
    tr = run.trace
    latencies = stop_latencies(tr)
    finite = [x for x in latencies if math.isfinite(x)]
    errors = [w.visit_error for w in m.waypoints if math.isfinite(w.visit_error)]
    return CameraVariant(
        variant=label,
        finished=ctx.finished,
        duration=ctx.duration,
        no_user_time=time_fraction(tr.t, tr.user_state == "no_user"),
        stop_time_fraction=m.stop_time_fraction,
        route_fraction_covered=m.route_fraction,
        longest_stall=m.longest_stall,
        worst_waypoint_error=max(errors) if errors else None,
        distance_mean=None if m.user_distance is None else m.user_distance.mean,
        user_losses=len(latencies),
        max_stop_latency=max(finite) if finite else None,
        robot_collisions=ctx.robot_collisions,
        user_collisions=ctx.user_collisions,
    )


def run_camera_mount(
    definition: ExperimentDefinition, request: ExperimentRequest
) -> ExperimentResult:
    """The fixed and the pan-mounted skeleton camera on one experiment (module docstring)."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    scenario = load_definition_scenario(definition, request.scenario_override)
    runs: list[SimulatedRun] = []
    variants: list[CameraVariant] = []
    for label, skeleton in _VARIANTS:
        run = simulate(
            replace(definition, skeleton=skeleton),
            scenario,
            RunOptions(
                seed=request.seed,
                max_duration=request.max_duration,
                log_dir=out / f"log-{label}" if request.write_log else None,
                progress=request.progress,
                label=f"{definition.name} ({label} camera)",
            ),
        )
        run.trace.save(out / f"trace-{label}.npz")
        runs.append(run)
        variants.append(_variant(label, run))

    figure = camera_figure(variants, out / "fig_ablation_camera_mount.png")
    table = camera_table(variants)
    doc: dict[str, object] = {
        "schema_version": SCHEMA_VERSION,
        "experiment": definition.name,
        "ablation": "camera-mount",
        "variants": [v.as_dict() for v in variants],
        "collisions": {
            "robot": sum(r.metrics.context.robot_collisions for r in runs),
            "user": sum(r.metrics.context.user_collisions for r in runs),
        },
        "duration": sum(r.metrics.context.duration for r in runs),
        "wall_time": time.perf_counter() - wall0,
    }
    write_json(out / "metrics.json", doc)
    explanation = (
        f"Seed {request.seed}, each run to its natural end"
        + (f" or {request.max_duration:g} s" if request.max_duration else "")
        + ". 'max stop latency': after each loss of the user (NO_USER) the time until "
        f"the robot moved slower than {STANDSTILL_SPEED} m/s."
    )
    text = ablation_markdown(
        "camera-mount", definition.name, definition.section, explanation, table, figure.name
    )
    write_text_atomic(out / "report.md", text, encoding="utf-8")
    summary = tuple(
        (v.variant, f"finished {v.finished}, NO_USER {v.no_user_time:.1f} s") for v in variants
    )
    return ExperimentResult(
        name=f"{definition.name}/camera-mount",
        out_dir=out,
        document=doc,
        runs=tuple(runs),
        files=tuple(sorted(out.iterdir())),
        wall_time=time.perf_counter() - wall0,
        summary=summary,
    )
