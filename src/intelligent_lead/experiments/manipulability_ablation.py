"""Ablation ``manipulability`` — *the performance index* (§3.4, (3.46)).

One closed-loop segment is recorded; its lead messages are replayed through pipelines whose
forward-kinematics update uses the library default (drop below 1e-5 m³, inflate R up to
1e-4), a weighting in the range the lead visits (drop below 0.005, inflate up to 0.03), a
gate (drop below 0.02) or ignores MOM, each with and without the chi-square gate on the FK
innovation. Reported: the wrist and D_SH errors overall and in the near-stretched samples
(MOM < 0.02 m³).

Writes ``metrics.json`` (``variants``: one object per policy), ``report.md`` and
``fig_ablation_manipulability.png``, plus the recorded segment's log.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import replace

import numpy as np

from intelligent_lead.estimation.lead_ekf import LeadEKFConfig
from intelligent_lead.estimation.quality import QualityIndex, QualityPolicy, Sense
from intelligent_lead.experiments.ablation_probe import (
    SEGMENT,
    THESIS_LEAD,
    finish,
    probe_run,
    replay_lead,
    rms,
    segment_length,
)
from intelligent_lead.experiments.definitions import ExperimentDefinition
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult
from intelligent_lead.experiments.single import prepare_out_dir
from intelligent_lead.report.ablations import (
    ManipulabilityVariant,
    manipulability_figure,
    manipulability_table,
)
from intelligent_lead.report.metrics import summary_stats

__all__ = ["LOW_MANIPULABILITY", "POLICIES", "run_manipulability"]

LOW_MANIPULABILITY = 0.02
"""MOM (m³) below which a pose counts as near-stretched in the manipulability study (the
simulated guide-dog lead spends about a tenth of its time below it; the library
default thresholds, 1e-5 and 1e-4 m³, are reached only by an almost straight lead)."""


POLICIES: tuple[tuple[str, QualityPolicy], ...] = (
    ("default", LeadEKFConfig().manipulability_policy),
    (
        "weighted",
        QualityPolicy(QualityIndex.MANIPULABILITY, Sense.HIGHER_IS_BETTER, 0.005, 0.03),
    ),
    (
        "gated",
        QualityPolicy(
            QualityIndex.MANIPULABILITY,
            Sense.HIGHER_IS_BETTER,
            LOW_MANIPULABILITY,
            LOW_MANIPULABILITY,
        ),
    ),
    ("none", QualityPolicy(QualityIndex.MANIPULABILITY, Sense.HIGHER_IS_BETTER, 0.0, 0.0)),
)
"""FK-update policies compared: the library default (drop below 1e-5 m³, weight up to
1e-4: it acts only at a nearly straight lead), a weighting that acts in the range the
simulated guide-dog lead visits (drop below 0.005, R inflated as (0.03 / MOM)² below
0.03 m³), a pure gate at LOW_MANIPULABILITY, and no use of MOM."""


def run_manipulability(
    definition: ExperimentDefinition, request: ExperimentRequest
) -> ExperimentResult:
    """Weighted vs gated vs unweighted forward-kinematics updates (module docstring)."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    duration = segment_length(request, SEGMENT)
    run, probe = probe_run(definition, request, out, "recorded", duration, keep_messages=True)
    ticks = probe.array("t")
    mom = probe.array("mom")
    wrist_true = run.trace.wrist_true
    dsh_true = probe.array("dsh_true")
    low = np.isfinite(mom) & (mom < LOW_MANIPULABILITY)
    low_share = float(np.mean(low))
    variants: list[ManipulabilityVariant] = []
    base = THESIS_LEAD
    for (label, policy), gated in itertools.product(POLICIES, (True, False)):
        ekf = replace(base.ekf, manipulability_policy=policy)
        if not gated:
            ekf = replace(ekf, fk_gate=None)
            label = f"{label}, no FK gate"
        cfg = replace(base, ekf=ekf)
        wrist, dsh = replay_lead(probe.messages, ticks, cfg)
        err = np.linalg.norm(wrist - wrist_true, axis=1)
        dsh_err = np.abs(dsh - dsh_true)
        variants.append(
            ManipulabilityVariant(
                policy=label,
                fk_gate=gated,
                low_mom_share=low_share,
                drop_below=policy.drop_below,
                full_trust_at=policy.full_trust_at,
                wrist_error_rms=rms(err),
                wrist_error_rms_low_mom=rms(err[low]),
                wrist_error_max=summary_stats(err).max,
                shoulder_wrist_error_rms=rms(dsh_err),
                shoulder_wrist_error_rms_low_mom=rms(dsh_err[low]),
            )
        )
    figure = manipulability_figure(
        variants, LOW_MANIPULABILITY, out / "fig_ablation_manipulability.png"
    )
    table = manipulability_table(variants)
    share = float(np.mean(low[np.isfinite(mom)])) if np.any(np.isfinite(mom)) else math.nan
    mom_stats = summary_stats(mom)
    explanation = (
        f"One closed-loop segment of {duration:g} s (seed {request.seed}); its lead messages "
        "replayed through pipelines with each FK-update policy, with and without the "
        f"chi-square gate on the FK innovation. MOM over the segment: min {mom_stats.min:.4g}, "
        f"median {float(np.nanmedian(mom)) if mom_stats.n else math.nan:.4g} m³; "
        f"{100 * share:.1f} % of the control ticks had MOM < {LOW_MANIPULABILITY:g} m³ "
        "(the near-stretched poses). Errors against the simulator's true wrist and true D_SH."
    )
    summary = tuple((v.policy, f"wrist RMS {v.wrist_error_rms}") for v in variants)
    return finish(
        "manipulability",
        definition,
        out,
        variants,
        figure,
        table,
        explanation,
        [run],
        wall0,
        summary,
    )
