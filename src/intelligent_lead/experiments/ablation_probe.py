"""What the lead-pipeline ablations share: the thesis pipeline they run, a per-tick probe
of the wrist, D_SH and O_D estimates, the closed-loop segment runner, the replay of a
segment's lead messages through another pipeline, and the common ``metrics.json`` and
``report.md`` writer. The studies: :mod:`~intelligent_lead.experiments.roughness_ablation`,
:mod:`~intelligent_lead.experiments.dropout_ablation`,
:mod:`~intelligent_lead.experiments.manipulability_ablation` (registered in
:mod:`~intelligent_lead.experiments.ablations`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.estimation.lead_ekf import wrist_kinematics
from intelligent_lead.experiments.definitions import ExperimentDefinition
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult, write_json
from intelligent_lead.experiments.runner import (
    RunOptions,
    SimulatedRun,
    load_definition_scenario,
    simulate,
)
from intelligent_lead.kinematics.encoder import counts_to_angles
from intelligent_lead.lead.pipeline import LeadPipeline, LeadPipelineConfig
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    ImuSample,
    InputMessage,
    Joint,
    SkeletonFrame,
    TrimPressed,
)
from intelligent_lead.report.ablations import (
    DropoutVariant,
    ManipulabilityVariant,
    RoughnessVariant,
    ablation_markdown,
)
from intelligent_lead.report.metrics import SCHEMA_VERSION, summary_stats
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord
from intelligent_lead.sim.simulation import Truth

__all__ = [
    "NO_FK_GATE",
    "SEGMENT",
    "THESIS_LEAD",
    "LeadProbe",
    "finish",
    "probe_run",
    "replay_lead",
    "rms",
    "segment_length",
]

FloatArray = NDArray[np.float64]

SEGMENT = 20.0
"""Default length of a roughness/manipulability segment, s."""
_BODY = (Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.TORSO)
_SKELETON_FRESH = 0.2
THESIS_LEAD = LeadPipelineConfig()
"""The lead pipeline the ablations run on purpose: the thesis's rules (the chi-square FK
gate, the drop-below-threshold manipulability rule, its skeleton_lost), each ablation
varying one of them. The robot itself runs ``runtime.system.default_lead_config``."""
NO_FK_GATE = replace(THESIS_LEAD, ekf=replace(THESIS_LEAD.ekf, fk_gate=None))
"""The default pipeline without the chi-square gate on the forward-kinematics update."""


def segment_length(request: ExperimentRequest, default: float) -> float:
    return default if request.max_duration is None else min(default, request.max_duration)


def _log(request: ExperimentRequest, out: Path, label: str) -> Path | None:
    return out / f"log-{label}" if request.write_log else None


def rms(values: Sequence[float] | FloatArray) -> float | None:
    s = summary_stats(values)
    return s.rms if s.n else None


class LeadProbe:
    """Latest encoder and skeleton messages, and per-tick estimates from them."""

    def __init__(self, definition: ExperimentDefinition, lead: LeadPipelineConfig) -> None:
        self._chain = lead.ekf.chain
        self._spec = lead.ekf.encoder
        self.encoder: EncoderReading | None = None
        self.skeleton: SkeletonFrame | None = None
        self.skeleton_body_t = -math.inf
        self.messages: list[InputMessage] = []
        self.keep_messages = False
        self.rows: dict[str, list[float]] = {
            k: []
            for k in [
                "t",
                "wrist_fused",
                "wrist_fk",
                "wrist_skeleton",
                "dsh_fused",
                "dsh_fk",
                "dsh_skeleton",
                "od_fused",
                "od_skeleton",
                "mom",
                "skeleton_missing",
                "od_true",
                "dsh_true",
            ]
        }

    def on_message(self, msg: InputMessage) -> None:
        if isinstance(msg, EncoderReading):
            self.encoder = msg
        elif isinstance(msg, SkeletonFrame):
            self.skeleton = msg
            if all(j in msg.joints for j in _BODY):
                self.skeleton_body_t = msg.t
        if self.keep_messages and isinstance(
            msg, EncoderReading | ImuSample | SkeletonFrame | ForceReading | TrimPressed
        ):
            self.messages.append(msg)

    def on_tick(self, record: StepRecord, truth: Truth, system: GuideRobotSystem) -> None:
        nan = math.nan
        r = self.rows
        r["t"].append(record.t)
        w_true = truth.wrist_lead
        s_true = truth.joints_lead.get(Joint.RIGHT_SHOULDER)
        r["od_true"].append(truth.user_distance)
        if w_true is None or s_true is None:
            for k in r:
                if k not in ("t", "od_true"):
                    r[k].append(nan)
            return
        dsh_true = float(np.linalg.norm(w_true - s_true))
        r["dsh_true"].append(dsh_true)
        fresh = self.skeleton is not None and record.t - self.skeleton.t <= _SKELETON_FRESH
        frame = self.skeleton if fresh else None
        r["skeleton_missing"].append(float(record.t - self.skeleton_body_t > _SKELETON_FRESH))
        shoulder = frame.get(Joint.RIGHT_SHOULDER) if frame is not None else None
        # fused
        est = system.lead.estimator
        lead = record.lead
        if est.initialized:
            wf = est.wrist_position
            r["wrist_fused"].append(float(np.linalg.norm(wf - w_true)))
        else:
            r["wrist_fused"].append(nan)
        r["dsh_fused"].append(abs(lead.shoulder_wrist - dsh_true) if lead is not None else nan)
        r["od_fused"].append(lead.user_distance - truth.user_distance if lead is not None else nan)
        # forward kinematics alone
        if self.encoder is not None:
            kin = wrist_kinematics(self._chain, counts_to_angles(self.encoder.counts, self._spec))
            wk = kin.transform[:3, 3]
            r["wrist_fk"].append(float(np.linalg.norm(wk - w_true)))
            r["dsh_fk"].append(
                abs(float(np.linalg.norm(wk - shoulder)) - dsh_true)
                if shoulder is not None
                else nan
            )
            r["mom"].append(kin.manipulability)
        else:
            r["wrist_fk"].append(nan)
            r["dsh_fk"].append(nan)
            r["mom"].append(nan)
        # skeleton alone
        ws = frame.get(Joint.RIGHT_WRIST) if frame is not None else None
        r["wrist_skeleton"].append(float(np.linalg.norm(ws - w_true)) if ws is not None else nan)
        r["dsh_skeleton"].append(
            abs(float(np.linalg.norm(ws - shoulder)) - dsh_true)
            if ws is not None and shoulder is not None
            else nan
        )
        body = [frame.get(j) for j in _BODY] if frame is not None else [None]
        if all(b is not None for b in body):
            total = np.sum(np.asarray(body, dtype=np.float64), axis=0)
            r["od_skeleton"].append(float(np.linalg.norm(total)) / 3.0 - truth.user_distance)
        else:
            r["od_skeleton"].append(nan)

    def array(self, key: str) -> FloatArray:
        return np.asarray(self.rows[key], dtype=np.float64)


def probe_run(
    definition: ExperimentDefinition,
    request: ExperimentRequest,
    out: Path,
    label: str,
    duration: float,
    *,
    keep_messages: bool = False,
    **changes: object,
) -> tuple[SimulatedRun, LeadProbe]:
    scenario = load_definition_scenario(definition, request.scenario_override)
    lead = THESIS_LEAD
    probe = LeadProbe(definition, lead)
    probe.keep_messages = keep_messages
    options = RunOptions(
        seed=request.seed,
        max_duration=duration,
        log_dir=_log(request, out, label),
        progress=request.progress,
        label=f"{definition.name} ({label})",
        lead=lead,
        on_message=probe.on_message,
        on_tick=probe.on_tick,
    )
    options = replace(options, **changes)  # type: ignore[arg-type]
    run = simulate(definition, scenario, options)
    return run, probe


def finish(
    name: str,
    definition: ExperimentDefinition,
    out: Path,
    variants: Sequence[RoughnessVariant | DropoutVariant | ManipulabilityVariant],
    figure: Path,
    table: str,
    explanation: str,
    runs: Sequence[SimulatedRun],
    wall0: float,
    summary: tuple[tuple[str, str], ...],
) -> ExperimentResult:
    doc: dict[str, object] = {
        "schema_version": SCHEMA_VERSION,
        "experiment": definition.name,
        "ablation": name,
        "variants": [v.as_dict() for v in variants],
        "collisions": {
            "robot": sum(r.metrics.context.robot_collisions for r in runs),
            "user": sum(r.metrics.context.user_collisions for r in runs),
        },
        "duration": sum(r.metrics.context.duration for r in runs),
        "wall_time": time.perf_counter() - wall0,
    }
    write_json(out / "metrics.json", doc)
    text = ablation_markdown(
        name, definition.name, definition.section, explanation, table, figure.name
    )
    write_text_atomic(out / "report.md", text, encoding="utf-8")
    return ExperimentResult(
        name=f"{definition.name}/{name}",
        out_dir=out,
        document=doc,
        runs=tuple(runs),
        files=tuple(sorted(out.iterdir())),
        wall_time=time.perf_counter() - wall0,
        summary=summary,
    )


def replay_lead(
    messages: Sequence[InputMessage], ticks: FloatArray, config: LeadPipelineConfig
) -> tuple[FloatArray, FloatArray]:
    """Fused wrist (N, 3) and D_SH (N,) of a pipeline fed ``messages`` up to each tick."""
    pipe = LeadPipeline(config)
    wrist = np.full((ticks.size, 3), math.nan)
    dsh = np.full(ticks.size, math.nan)
    k = 0
    for i, t in enumerate(ticks):
        while k < len(messages) and messages[k].t <= t:
            pipe.handle(messages[k])
            k += 1
        out = pipe.output(float(t))
        if pipe.estimator.initialized:
            wrist[i] = pipe.estimator.wrist_position
        dsh[i] = out.shoulder_wrist
    return wrist, dsh
