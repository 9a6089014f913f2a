"""Ablation ``dropout`` — *close range and lost user* (§1.2, §6.3).

The skeleton stream is cut by the simulator's message filter: none (the user still leaves
the view in sharp turns by itself), 0.5 s gaps every 4 s, one 3 s gap (longer than the
pipeline's 2 s ``skeleton_lost``: the robot must stop) and 50 % random frame loss. Reported:
the O_D error inside and outside the gaps, the time under a safety stop, the robot's mean
speed while the skeleton is missing, collisions and whether the goal was reached.

Writes ``metrics.json`` (``variants``: one object per setting), ``report.md`` and
``fig_ablation_dropout.png``, plus each run's log.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from intelligent_lead.experiments.ablation_probe import (
    THESIS_LEAD,
    finish,
    probe_run,
    rms,
    segment_length,
)
from intelligent_lead.experiments.definitions import ExperimentDefinition
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult
from intelligent_lead.experiments.runner import SimulatedRun
from intelligent_lead.experiments.single import prepare_out_dir
from intelligent_lead.messages import InputMessage, SkeletonFrame
from intelligent_lead.report.ablations import DropoutVariant, dropout_figure, dropout_table
from intelligent_lead.report.metrics import summary_stats, time_fraction

__all__ = ["DROPOUT_CAP", "run_dropout", "skeleton_filter"]

DROPOUT_CAP = 60.0
"""Default cap on a dropout run, s (covers the sharp turns of the guide-dog route)."""


def skeleton_filter(
    windows: Sequence[tuple[float, float]] | None, probability: float, seed: int
) -> Callable[[InputMessage], InputMessage | None]:
    rng = np.random.default_rng(seed)

    def keep(msg: InputMessage) -> InputMessage | None:
        if not isinstance(msg, SkeletonFrame):
            return msg
        if windows is not None and any(a <= msg.t < b for a, b in windows):
            return None
        if probability > 0 and rng.random() < probability:
            return None
        return msg

    return keep


def run_dropout(definition: ExperimentDefinition, request: ExperimentRequest) -> ExperimentResult:
    """Skeleton dropouts and the user leaving the view (module docstring)."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    duration = segment_length(request, DROPOUT_CAP)
    gaps = [(t0, t0 + 0.5) for t0 in np.arange(4.0, duration, 4.0)]
    settings: list[tuple[str, list[tuple[float, float]] | None, float]] = [
        ("none", None, 0.0),
        ("gaps-0.5s-every-4s", gaps, 0.0),
        ("gap-3s-at-8s", [(8.0, 11.0)], 0.0),
        ("random-50pct", None, 0.5),
    ]
    variants: list[DropoutVariant] = []
    runs: list[SimulatedRun] = []
    for label, windows, probability in settings:
        filt = skeleton_filter(windows, probability, request.seed + 7)
        run, probe = probe_run(definition, request, out, label, duration, message_filter=filt)
        runs.append(run)
        t = probe.array("t")
        missing = probe.array("skeleton_missing") > 0.5
        od_err = np.abs(probe.array("od_fused"))
        tr = run.trace
        in_gap = missing & np.isfinite(od_err)
        speed = np.abs(tr.robot_v)
        stopped = tr.stopped.astype(bool)
        no_user = tr.user_state == "no_user"
        variants.append(
            DropoutVariant(
                variant=label,
                skeleton_missing_time=time_fraction(t, missing),
                od_error_rms_missing=rms(od_err[in_gap]),
                od_error_rms_tracked=rms(od_err[~missing]),
                od_error_max=summary_stats(od_err).max,
                stop_time=time_fraction(tr.t, stopped),
                no_user_time=time_fraction(tr.t, no_user),
                mean_speed_while_missing=(
                    float(np.mean(speed[missing])) if np.any(missing) else None
                ),
                stopped_fraction_while_missing=(
                    float(np.mean(stopped[missing])) if np.any(missing) else None
                ),
                finished=run.metrics.context.finished,
                duration=run.metrics.context.duration,
                robot_collisions=run.metrics.context.robot_collisions,
                user_collisions=run.metrics.context.user_collisions,
                min_user_distance=(
                    run.metrics.user_distance.min if run.metrics.user_distance else None
                ),
                skeleton_frames_dropped=run.metrics.context.dropped.get("skeleton", 0),
            )
        )
    figure = dropout_figure(variants, out / "fig_ablation_dropout.png")
    table = dropout_table(variants)
    explanation = (
        f"Closed-loop runs of up to {duration:g} s, seed {request.seed}, the skeleton stream "
        "cut by the simulator's message filter. 'skeleton missing' counts every tick without a "
        "complete body in the last 0.2 s, including the user leaving the camera's view in "
        "turns (variant 'none'). A gap longer than the pipeline's skeleton_lost "
        f"({THESIS_LEAD.skeleton_lost:g} s, the thesis pipeline these ablations study) must "
        "turn the lead to NO_USER and stop the robot."
    )
    summary = tuple(
        (v.variant, f"stop {v.stop_time:.1f} s, finished {v.finished}") for v in variants
    )
    return finish(
        "dropout", definition, out, variants, figure, table, explanation, runs, wall0, summary
    )
