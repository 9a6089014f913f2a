"""The thesis's claims tested by ablation: ``ilead run guide-dog --ablation NAME``.

``roughness`` — *fusion under a shaking base* (§1, §3.3). The floor roughness of the
    scenario is swept smooth → rough (``TerrainConfig.roughness`` 0, 1, 2, 4, 8; 1 = 3 mm
    heave, 0.5° roll and pitch RMS). In each closed-loop segment, at every control tick,
    three wrist estimates are compared with the true wrist (``lead_base``): the fused lead
    (the pipeline's EKF), forward kinematics alone (2.7) of the latest encoder counts, and
    the skeleton alone (the latest frame's wrist joint); the same messages are also replayed
    through the pipeline without the chi-square gate on its FK update ("fused_no_fk_gate").
    The shoulder–wrist distance D_SH
    (4.1), which drives O_S (4.7), is compared too, each wrist with the skeleton's shoulder;
    and O_D (4.9) of the pipeline against (4.9) on the latest raw frame.
``dropout`` — *close range and lost user* (§1.2, §6.3). The skeleton stream is cut by the
    simulator's message filter: none (the user still leaves the view in sharp turns by
    itself), 0.5 s gaps every 4 s, one 3 s gap (longer than the pipeline's 2 s
    ``skeleton_lost``: the robot must stop) and 50 % random frame loss. Reported: the O_D
    error inside and outside the gaps, the time under a safety stop, the robot's mean speed
    while the skeleton is missing, collisions and whether the goal was reached.
``manipulability`` — *the performance index* (§3.4, (3.46)). One closed-loop segment is
    recorded; its lead messages are replayed through pipelines whose forward-kinematics
    update uses the library default (drop below 1e-5 m³, inflate R up to 1e-4), a weighting
    in the range the lead visits (drop below 0.005, inflate up to 0.03), a gate (drop below
    0.02) or ignores MOM, each with and without the chi-square gate on the FK innovation.
    Reported: the wrist and D_SH errors overall and in the near-stretched samples
    (MOM < 0.02 m³).

Each writes ``metrics.json`` (``variants``: one object per setting), ``report.md`` and a
figure ``fig_ablation_<name>.png`` to the output directory, plus each segment's log.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.estimation.lead_ekf import LeadEKFConfig, wrist_kinematics
from intelligent_lead.estimation.quality import QualityIndex, QualityPolicy, Sense
from intelligent_lead.experiments.camera_ablation import run_camera_mount
from intelligent_lead.experiments.definitions import ExperimentDefinition
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult, write_json
from intelligent_lead.experiments.runner import (
    RunOptions,
    SimulatedRun,
    load_definition_scenario,
    simulate,
)
from intelligent_lead.experiments.single import prepare_out_dir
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
    dropout_figure,
    dropout_table,
    manipulability_figure,
    manipulability_table,
    roughness_figure,
    roughness_table,
)
from intelligent_lead.report.metrics import SCHEMA_VERSION, summary_stats, time_fraction
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord
from intelligent_lead.sim.simulation import Truth

__all__ = ["ABLATIONS", "LOW_MANIPULABILITY", "AblationEntry"]

FloatArray = NDArray[np.float64]

LOW_MANIPULABILITY = 0.02
"""MOM (m³) below which a pose counts as near-stretched in the manipulability study (the
simulated guide-dog lead spends about a tenth of its time below it; the library
default thresholds, 1e-5 and 1e-4 m³, are reached only by an almost straight lead)."""
_ROUGHNESS_LEVELS = (0.0, 1.0, 2.0, 4.0, 8.0)
_SEGMENT = 20.0
"""Default length of a roughness/manipulability segment, s."""
_DROPOUT_CAP = 60.0
"""Default cap on a dropout run, s (covers the sharp turns of the guide-dog route)."""
_BODY = (Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.TORSO)
_SKELETON_FRESH = 0.2
THESIS_LEAD = LeadPipelineConfig()
"""The lead pipeline the ablations run on purpose: the thesis's rules (the chi-square FK
gate, the drop-below-threshold manipulability rule, its skeleton_lost), each ablation
varying one of them. The robot itself runs ``runtime.system.default_lead_config``."""
_NO_FK_GATE = replace(THESIS_LEAD, ekf=replace(THESIS_LEAD.ekf, fk_gate=None))
"""The default pipeline without the chi-square gate on the forward-kinematics update."""


@dataclass(frozen=True, slots=True)
class AblationEntry:
    """One ablation study: a description and its runner."""

    name: str
    description: str
    run: Callable[[ExperimentDefinition, ExperimentRequest], ExperimentResult]


def _segment_length(request: ExperimentRequest, default: float) -> float:
    return default if request.max_duration is None else min(default, request.max_duration)


def _log(request: ExperimentRequest, out: Path, label: str) -> Path | None:
    return out / f"log-{label}" if request.write_log else None


def _rms(values: Sequence[float] | FloatArray) -> float | None:
    s = summary_stats(values)
    return s.rms if s.n else None


class _LeadProbe:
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


def _probe_run(
    definition: ExperimentDefinition,
    request: ExperimentRequest,
    out: Path,
    label: str,
    duration: float,
    *,
    keep_messages: bool = False,
    **changes: object,
) -> tuple[SimulatedRun, _LeadProbe]:
    scenario = load_definition_scenario(definition, request.scenario_override)
    lead = THESIS_LEAD
    probe = _LeadProbe(definition, lead)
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


def _finish(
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


def run_roughness(definition: ExperimentDefinition, request: ExperimentRequest) -> ExperimentResult:
    """Sweep the floor roughness; fused vs FK alone vs skeleton alone (module docstring)."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    duration = _segment_length(request, _SEGMENT)
    scenario = load_definition_scenario(definition, request.scenario_override)
    variants: list[RoughnessVariant] = []
    runs: list[SimulatedRun] = []
    for level in _ROUGHNESS_LEVELS:
        terrain = replace(scenario.terrain, roughness=level)
        run, probe = _probe_run(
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
        wrist_ng, dsh_ng = _replay(probe.messages, probe.array("t"), _NO_FK_GATE)
        wrist = {
            "fused": _rms(probe.array("wrist_fused")),
            "fused_no_fk_gate": _rms(np.linalg.norm(wrist_ng - run.trace.wrist_true, axis=1)),
            "forward_kinematics": _rms(probe.array("wrist_fk")),
            "skeleton": _rms(probe.array("wrist_skeleton")),
        }
        dsh = {
            "fused": _rms(probe.array("dsh_fused")),
            "fused_no_fk_gate": _rms(np.abs(dsh_ng - probe.array("dsh_true"))),
            "forward_kinematics": _rms(probe.array("dsh_fk")),
            "skeleton": _rms(probe.array("dsh_skeleton")),
        }
        od = {"fused": _rms(probe.array("od_fused")), "skeleton": _rms(probe.array("od_skeleton"))}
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
        ("levels", ", ".join(f"{x:g}" for x in _ROUGHNESS_LEVELS)),
        (
            "wrist RMS at roughest (fused/no gate/FK/skel)",
            " / ".join("–" if x is None else f"{x:.4f}" for x in last.values()),
        ),
    )
    return _finish(
        "roughness", definition, out, variants, figure, table, explanation, runs, wall0, summary
    )


def _window_filter(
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
    duration = _segment_length(request, _DROPOUT_CAP)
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
        filt = _window_filter(windows, probability, request.seed + 7)
        run, probe = _probe_run(definition, request, out, label, duration, message_filter=filt)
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
                od_error_rms_missing=_rms(od_err[in_gap]),
                od_error_rms_tracked=_rms(od_err[~missing]),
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
    return _finish(
        "dropout", definition, out, variants, figure, table, explanation, runs, wall0, summary
    )


_POLICIES: tuple[tuple[str, QualityPolicy], ...] = (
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


def _replay(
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


def run_manipulability(
    definition: ExperimentDefinition, request: ExperimentRequest
) -> ExperimentResult:
    """Weighted vs gated vs unweighted forward-kinematics updates (module docstring)."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    duration = _segment_length(request, _SEGMENT)
    run, probe = _probe_run(definition, request, out, "recorded", duration, keep_messages=True)
    ticks = probe.array("t")
    mom = probe.array("mom")
    wrist_true = run.trace.wrist_true
    dsh_true = probe.array("dsh_true")
    low = np.isfinite(mom) & (mom < LOW_MANIPULABILITY)
    low_share = float(np.mean(low))
    variants: list[ManipulabilityVariant] = []
    base = THESIS_LEAD
    for (label, policy), gated in itertools.product(_POLICIES, (True, False)):
        ekf = replace(base.ekf, manipulability_policy=policy)
        if not gated:
            ekf = replace(ekf, fk_gate=None)
            label = f"{label}, no FK gate"
        cfg = replace(base, ekf=ekf)
        wrist, dsh = _replay(probe.messages, ticks, cfg)
        err = np.linalg.norm(wrist - wrist_true, axis=1)
        dsh_err = np.abs(dsh - dsh_true)
        variants.append(
            ManipulabilityVariant(
                policy=label,
                fk_gate=gated,
                low_mom_share=low_share,
                drop_below=policy.drop_below,
                full_trust_at=policy.full_trust_at,
                wrist_error_rms=_rms(err),
                wrist_error_rms_low_mom=_rms(err[low]),
                wrist_error_max=summary_stats(err).max,
                shoulder_wrist_error_rms=_rms(dsh_err),
                shoulder_wrist_error_rms_low_mom=_rms(dsh_err[low]),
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
    return _finish(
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


ABLATIONS: dict[str, AblationEntry] = {
    "roughness": AblationEntry(
        "roughness",
        "fused lead vs forward kinematics vs skeleton, floor roughness swept",
        run_roughness,
    ),
    "dropout": AblationEntry(
        "dropout", "skeleton dropouts and the user leaving the view", run_dropout
    ),
    "manipulability": AblationEntry(
        "manipulability",
        "FK updates weighted / gated / not by manipulability",
        run_manipulability,
    ),
    "camera-mount": AblationEntry(
        "camera-mount",
        "the skeleton camera fixed vs on a pan mount that keeps the user in view",
        run_camera_mount,
    ),
}
"""Ablation studies by name."""
