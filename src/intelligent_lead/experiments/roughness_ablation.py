"""Ablation ``roughness`` — *fusion under a shaking base* (§1, §3.3).

The floor roughness of the scenario is swept smooth → rough (``TerrainConfig.roughness`` 0,
1, 2, 4, 8; 1 = 3 mm heave, 0.5° roll and pitch RMS). In each closed-loop segment, at every
control tick, three wrist estimates are compared with the true wrist (``lead_base``): the
fused lead (the pipeline's EKF), forward kinematics alone (2.7) of the latest encoder
counts, and the skeleton alone (the latest frame's wrist joint); the same messages are also
replayed through the pipeline without the chi-square gate on its FK update
("fused_no_fk_gate"). The shoulder–wrist distance D_SH (4.1), which drives O_S (4.7), is
compared too, each wrist with the skeleton's shoulder; and O_D (4.9) of the pipeline against
(4.9) on the latest raw frame.

Writes ``metrics.json`` (``variants``: one object per level), ``report.md`` and
``fig_ablation_roughness.png``, plus each segment's log.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from intelligent_lead.experiments.ablation_probe import (
    NO_FK_GATE,
    SEGMENT,
    finish,
    probe_run,
    replay_lead,
    rms,
    segment_length,
)
from intelligent_lead.experiments.definitions import ExperimentDefinition
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult
from intelligent_lead.experiments.runner import SimulatedRun, load_definition_scenario
from intelligent_lead.experiments.single import prepare_out_dir
from intelligent_lead.report.ablations import RoughnessVariant, roughness_figure, roughness_table

__all__ = ["ROUGHNESS_LEVELS", "run_roughness"]

ROUGHNESS_LEVELS = (0.0, 1.0, 2.0, 4.0, 8.0)
"""``TerrainConfig.roughness`` levels swept, smooth → rough."""


def run_roughness(definition: ExperimentDefinition, request: ExperimentRequest) -> ExperimentResult:
    """Sweep the floor roughness; fused vs FK alone vs skeleton alone (module docstring)."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    duration = segment_length(request, SEGMENT)
    scenario = load_definition_scenario(definition, request.scenario_override)
    variants: list[RoughnessVariant] = []
    runs: list[SimulatedRun] = []
    for level in ROUGHNESS_LEVELS:
        terrain = replace(scenario.terrain, roughness=level)
        run, probe = probe_run(
            definition,
            request,
            out,
            f"roughness-{level:g}",
            duration,
            keep_messages=True,
            terrain=terrain,
        )
        runs.append(run)
        # the same messages through the pipeline without the FK chi-square gate
        wrist_ng, dsh_ng = replay_lead(probe.messages, probe.array("t"), NO_FK_GATE)
        wrist = {
            "fused": rms(probe.array("wrist_fused")),
            "fused_no_fk_gate": rms(np.linalg.norm(wrist_ng - run.trace.wrist_true, axis=1)),
            "forward_kinematics": rms(probe.array("wrist_fk")),
            "skeleton": rms(probe.array("wrist_skeleton")),
        }
        dsh = {
            "fused": rms(probe.array("dsh_fused")),
            "fused_no_fk_gate": rms(np.abs(dsh_ng - probe.array("dsh_true"))),
            "forward_kinematics": rms(probe.array("dsh_fk")),
            "skeleton": rms(probe.array("dsh_skeleton")),
        }
        od = {"fused": rms(probe.array("od_fused")), "skeleton": rms(probe.array("od_skeleton"))}
        variants.append(
            RoughnessVariant(
                roughness=level,
                wrist_error_rms=wrist,
                shoulder_wrist_error_rms=dsh,
                user_distance_error_rms=od,
                robot_collisions=run.metrics.context.robot_collisions,
                user_collisions=run.metrics.context.user_collisions,
                duration=run.metrics.context.duration,
            )
        )

    figure = roughness_figure(variants, out / "fig_ablation_roughness.png")
    table = roughness_table(variants)
    explanation = (
        f"Closed-loop segments of {duration:g} s per roughness level, seed {request.seed}. "
        "RMS errors in metres against the simulator's truth (lead_base frame). 'FK' is the "
        "forward kinematics (2.7) of the latest encoder counts alone, 'skeleton' the latest "
        "skeleton frame alone, 'fused' the pipeline's EKF (IMU + FK + shoulder range)."
    )
    last = variants[-1].wrist_error_rms
    summary = (
        ("levels", ", ".join(f"{x:g}" for x in ROUGHNESS_LEVELS)),
        (
            "wrist RMS at roughest (fused/no gate/FK/skel)",
            " / ".join("–" if x is None else f"{x:.4f}" for x in last.values()),
        ),
    )
    return finish(
        "roughness", definition, out, variants, figure, table, explanation, runs, wall0, summary
    )
