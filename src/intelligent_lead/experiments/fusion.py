"""``ilead run fusion``: does fusing the lead's sensors beat the serial link alone?

The thesis's central claim (§1, §3.3): fusing the serial link's forward kinematics with
the handle IMU gives a better wrist than the link alone on a robot whose base shakes and
turns. Three rides of the lead on a weaving robot
(:mod:`intelligent_lead.sim.lead_ride`), the same motion and seed:

* ``smooth`` — a perfectly flat floor;
* ``rough`` — an ISO 8608 class C floor (:mod:`intelligent_lead.sim.iso8608`): the base
  heaves, pitches and rolls under the lead, which FK cannot see;
* ``encoder_dropout`` — the flat floor, with joint 4's encoder stuck for 20 % of the ride
  and then joint 2's reading 0 for 15 % (a lost magnet).

Every estimator of :mod:`intelligent_lead.experiments.fusion_study` runs on each ride;
the errors are taken in the world frame (gravity aligned). Written: ``fusion.json``
(``{"conditions": {NAME: {ESTIMATOR: {"wrist_world_rms", "wrist_velocity_rms",
"diverged"}}}, "rule": …}``), ``report.md`` and the figures ``fig_fusion_rms.png`` and
``fig_fusion_errors.png``.

The rule checked (and reported, never tuned for): ``fused`` is never more than 5 % worse
than ``fk_only``, and at least 20 % better in ``rough`` or ``encoder_dropout``.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.experiments.fusion_study import (
    DIVERGENCE_DISTANCE,
    ESTIMATORS,
    WARMUP,
    EstimatorTrack,
    run_estimators,
)
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult, write_json
from intelligent_lead.experiments.single import prepare_out_dir
from intelligent_lead.report.markdown import markdown_table
from intelligent_lead.report.plots import Panel, plot_error_traces, plot_series_panels
from intelligent_lead.sim.iso8608 import FloorProfile, RoadClass
from intelligent_lead.sim.lead_ride import (
    EncoderFault,
    EncoderFaultKind,
    RideConfig,
    simulate_ride,
)

__all__ = ["CONDITIONS", "RIDE_DURATION", "condition_config", "run_fusion_experiment"]

RIDE_DURATION = 20.0
"""Length of each ride, s (``--max-duration`` shortens it)."""
CONDITIONS = ("smooth", "rough", "encoder_dropout")
"""Condition names, in report order."""
WORSE_LIMIT = 1.05
"""``fused`` may be at most this many times ``fk_only``'s error in any condition."""
WIN_LIMIT = 0.8
"""…and at most this many times it in ``rough`` or ``encoder_dropout``."""


def condition_config(name: str, duration: float) -> RideConfig:
    """The ride of condition ``name`` (module docstring).

    Raises:
        KeyError: an unknown condition.
    """
    base = RideConfig(duration=duration)
    if name == "smooth":
        return base
    if name == "rough":
        return replace(base, floor=FloorProfile(RoadClass.C))
    if name == "encoder_dropout":
        faults = (
            EncoderFault(3, 0.25 * duration, 0.45 * duration, EncoderFaultKind.STUCK),
            EncoderFault(1, 0.60 * duration, 0.75 * duration, EncoderFaultKind.ZERO),
        )
        return replace(base, encoder_faults=faults)
    raise KeyError(name)


def _entry(track: EstimatorTrack) -> dict[str, object]:
    pos, vel = track.position_rms(), track.velocity_rms()
    return {
        "wrist_world_rms": pos if np.isfinite(pos) else None,
        "wrist_velocity_rms": vel if np.isfinite(vel) else None,
        "diverged": track.diverged,
        "counters": dict(track.counters),
    }


def _num(value: object) -> float:
    return value if isinstance(value, float) else float("nan")


def _ratio(doc: dict[str, dict[str, dict[str, object]]], cond: str) -> float:
    fused = doc[cond]["fused"]["wrist_world_rms"]
    fk = doc[cond]["fk_only"]["wrist_world_rms"]
    if not isinstance(fused, float) or not isinstance(fk, float) or fk <= 0:
        return float("nan")
    return fused / fk


def _explain(doc: dict[str, dict[str, dict[str, object]]], ratios: dict[str, float]) -> str:
    def mm(cond: str, est: str) -> str:
        value = doc[cond][est]["wrist_world_rms"]
        return f"{1000 * value:.2f} mm" if isinstance(value, float) else "–"

    lines = [
        f"- **smooth**: FK is exact up to the 4096-count quantisation ({mm('smooth', 'fk_only')});"
        f" the fused filter smooths the quantisation with the IMU ({mm('smooth', 'fused')},"
        f" ratio {ratios['smooth']:.2f}).",
        f"- **rough** (ISO 8608 class C): the base heaves and tilts under the lead, so FK in"
        f" the world is off by the shake ({mm('rough', 'fk_only')}). The fused filter gives"
        f" {mm('rough', 'fused')} (ratio {ratios['rough']:.2f}).",
        f"- **encoder_dropout**: FK follows the stuck and zeroed encoders"
        f" ({mm('encoder_dropout', 'fk_only')}); the fused filter marginalises the faulty"
        f" joint and re-estimates its angle from the IMU-propagated pose"
        f" ({mm('encoder_dropout', 'fused')}, ratio {ratios['encoder_dropout']:.2f}).",
        f"- **fused_unknown_base** is the default filter fed no base motion: the lead base is"
        f" then a non-inertial frame with its own process noise, so the IMU adds little and"
        f" a faulty joint is only flagged, not bridged"
        f" ({mm('encoder_dropout', 'fused_unknown_base')}"
        f" with the faults, {mm('smooth', 'fused_unknown_base')} on the smooth floor). The"
        f" base motion from odometry and the base gyro is what makes the IMU useful.",
        f"- **link_angle** (§2.4, AHRS per link, (2.16)): no encoders, so it is immune to"
        f" encoder faults ({mm('encoder_dropout', 'link_angle')}), but each AHRS's tilt error"
        f" while its link accelerates, times the link length, limits it"
        f" ({mm('smooth', 'link_angle')} on the smooth floor).",
    ]
    if ratios["rough"] > WIN_LIMIT:
        lines.append(
            "- **Why fusion does not win on the rough floor:** the shake is in the FK"
            " measurement itself (the lead base moves with the floor, FK measures the hand"
            " relative to it), and the default filter weights FK by its encoder and"
            " tolerance error (`fk_position_floor` 2 mm), not by the unknown shake. Between"
            " FK updates (4 ms) the IMU cannot pull the estimate away from a measurement it"
            " is told is millimetre-accurate, so the fused wrist carries the shake too. A"
            " base IMU measuring the base's tilt (or base tilt/heave states) would be"
            " needed; the robot's yaw gyro alone does not observe them."
        )
    return "\n".join(lines)


def run_fusion_experiment(request: ExperimentRequest) -> ExperimentResult:
    """Run the three conditions and write ``fusion.json``, the report and the figures."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    duration = RIDE_DURATION
    if request.max_duration is not None:
        duration = max(2.5 * WARMUP, min(duration, request.max_duration))
    conditions: dict[str, dict[str, dict[str, object]]] = {}
    tracks: dict[str, dict[str, EstimatorTrack]] = {}
    for k, name in enumerate(CONDITIONS):
        cfg = condition_config(name, duration)
        ride = simulate_ride(cfg, np.random.default_rng(request.seed))
        result = run_estimators(ride, cfg)
        tracks[name] = result
        conditions[name] = {est: _entry(result[est]) for est in ESTIMATORS}
        if request.progress is not None:
            request.progress((k + 1) * duration, len(CONDITIONS) * duration, "fusion")
    ratios = {c: _ratio(conditions, c) for c in CONDITIONS}
    never_worse = all(r <= WORSE_LIMIT for r in ratios.values())
    wins = [c for c in ("rough", "encoder_dropout") if ratios[c] <= WIN_LIMIT]
    rule = {
        "fused_over_fk_only": ratios,
        "never_more_than_5_percent_worse": never_worse,
        "at_least_20_percent_better_in": wins,
        "met": never_worse and bool(wins),
    }
    doc: dict[str, object] = {
        "conditions": conditions,
        "rule": rule,
        "seed": request.seed,
        "ride_duration": duration,
        "warmup": WARMUP,
        "divergence_distance": DIVERGENCE_DISTANCE,
        "frame": "world (ENU, gravity aligned); planar robot pose shared by all estimators",
    }
    write_json(out / "fusion.json", doc)

    rows = []
    for cond in CONDITIONS:
        for est in ESTIMATORS:
            e = conditions[cond][est]
            pos, vel = e["wrist_world_rms"], e["wrist_velocity_rms"]
            rows.append(
                [
                    cond,
                    est,
                    1000 * pos if isinstance(pos, float) else None,
                    vel,
                    e["diverged"],
                ]
            )
    table = markdown_table(
        ["condition", "estimator", "wrist_world_rms (mm)", "wrist_velocity_rms (m/s)", "diverged"],
        rows,
    )
    bars = plot_series_panels(
        list(CONDITIONS),
        "condition",
        [
            Panel(
                "wrist position error (world)",
                "RMS (m)",
                {
                    est: [_num(conditions[c][est]["wrist_world_rms"]) for c in CONDITIONS]
                    for est in ESTIMATORS
                },
                bars=True,
                log_y=True,
            ),
            Panel(
                "wrist velocity error (world)",
                "RMS (m/s)",
                {
                    est: [_num(conditions[c][est]["wrist_velocity_rms"]) for c in CONDITIONS]
                    for est in ESTIMATORS
                },
                bars=True,
                log_y=True,
            ),
        ],
        out / "fig_fusion_rms.png",
        title="What each sensor adds (ilead run fusion)",
    )
    traces = plot_error_traces(
        {
            cond: {
                est: (tr.t.tolist(), np.linalg.norm(tr.error, axis=1).tolist())
                for est, tr in tracks[cond].items()
            }
            for cond in CONDITIONS
        },
        out / "fig_fusion_errors.png",
        title="World-frame wrist error over the rides",
    )
    verdict = "MET" if rule["met"] else "MISSED"
    text = "\n".join(
        [
            "# Fusion study: what each of the lead's sensors adds (thesis §1, §2.4, §3.3, §3.4)",
            "",
            f"Rides of {duration:g} s on a weaving robot (0.8 ± 0.2 m/s, yaw rate ±0.6 rad/s),"
            f" seed {request.seed}; errors of the handle position in the world frame (gravity"
            f" aligned), the first {WARMUP:g} s not scored; diverged = error above"
            f" {DIVERGENCE_DISTANCE:g} m.",
            "",
            table,
            "",
            f"**Rule** (fused ≤ {WORSE_LIMIT:.2f} × fk_only everywhere, ≤ {WIN_LIMIT:.2f} ×"
            f" in rough or encoder_dropout): **{verdict}**. fused / fk_only: "
            + ", ".join(f"{c} {r:.3f}" for c, r in ratios.items())
            + ".",
            "",
            _explain(conditions, ratios),
            "",
            f"![RMS errors]({bars.name})",
            "",
            f"![error traces]({traces.name})",
            "",
        ]
    )
    write_text_atomic(out / "report.md", text, encoding="utf-8")
    rows_summary = [(f"{c}: fused / fk_only", f"{ratios[c]:.3f}") for c in CONDITIONS]
    summary = (*rows_summary, ("rule", verdict))
    return ExperimentResult(
        name="fusion",
        out_dir=out,
        document=doc,
        files=tuple(sorted(out.iterdir())),
        wall_time=time.perf_counter() - wall0,
        summary=summary,
    )
