"""Typed results of the lead-pipeline ablations and their tables, figures and report.

:class:`RoughnessVariant`, :class:`DropoutVariant`, :class:`ManipulabilityVariant` and
:class:`CameraVariant` are the per-variant results of
:mod:`intelligent_lead.experiments.ablations` and ``camera_ablation`` (their ``as_dict``
is the ``variants`` entry of ``metrics.json``); the ``*_table`` and ``*_figure``
functions draw the markdown table and the PNG from them, and :func:`ablation_markdown`
assembles ``report.md``. Nothing here runs a simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from intelligent_lead.report.markdown import markdown_table
from intelligent_lead.report.plots import Panel, plot_series_panels

__all__ = [
    "CameraVariant",
    "DropoutVariant",
    "ManipulabilityVariant",
    "RoughnessVariant",
    "ablation_markdown",
    "camera_figure",
    "camera_table",
    "dropout_figure",
    "dropout_table",
    "manipulability_figure",
    "manipulability_table",
    "roughness_figure",
    "roughness_table",
]

Errors = Mapping[str, float | None]
"""RMS errors by estimate (``fused``, ``forward_kinematics``, …), m; None: no samples."""


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def ablation_markdown(
    name: str, experiment: str, section: str, explanation: str, table: str, figure: str
) -> str:
    """An ablation's ``report.md``: title, the explanation, the table and the figure."""
    return "\n".join(
        [
            f"# Ablation `{name}` on `{experiment}` (thesis §{section})",
            "",
            explanation,
            "",
            table,
            "",
            f"![ablation {name}]({figure})",
            "",
        ]
    )


# ------------------------------------------------------------------------------ roughness
@dataclass(frozen=True, slots=True)
class RoughnessVariant:
    """One floor-roughness level: RMS errors of the wrist, D_SH and O_D estimates, m."""

    roughness: float
    wrist_error_rms: Errors
    shoulder_wrist_error_rms: Errors
    user_distance_error_rms: Errors
    robot_collisions: int
    user_collisions: int
    duration: float

    def as_dict(self) -> dict[str, object]:
        """The ``metrics.json`` entry."""
        return {
            "roughness": self.roughness,
            "wrist_error_rms": dict(self.wrist_error_rms),
            "shoulder_wrist_error_rms": dict(self.shoulder_wrist_error_rms),
            "user_distance_error_rms": dict(self.user_distance_error_rms),
            "collisions": {"robot": self.robot_collisions, "user": self.user_collisions},
            "duration": self.duration,
        }


def roughness_table(variants: Sequence[RoughnessVariant]) -> str:
    """Per level: the four wrist and D_SH estimates and the two O_D estimates."""
    rows: list[list[object]] = [
        [
            v.roughness,
            *v.wrist_error_rms.values(),
            *v.shoulder_wrist_error_rms.values(),
            v.user_distance_error_rms["fused"],
            v.user_distance_error_rms["skeleton"],
        ]
        for v in variants
    ]
    return markdown_table(
        [
            "roughness",
            "wrist fused",
            "wrist fused, no FK gate",
            "wrist FK",
            "wrist skeleton",
            "D_SH fused",
            "D_SH fused, no FK gate",
            "D_SH FK",
            "D_SH skeleton",
            "O_D fused",
            "O_D skeleton",
        ],
        rows,
    )


def roughness_figure(variants: Sequence[RoughnessVariant], path: Path) -> Path:
    """Wrist, D_SH and O_D errors against the roughness level."""

    def series(errors: Sequence[Errors], names: Sequence[str]) -> dict[str, list[float]]:
        return {n: [_nan(e[n]) for e in errors] for n in names}

    names3 = ("fused", "fused_no_fk_gate", "forward_kinematics", "skeleton")
    wrist = [v.wrist_error_rms for v in variants]
    dsh = [v.shoulder_wrist_error_rms for v in variants]
    od = [v.user_distance_error_rms for v in variants]
    return plot_series_panels(
        [v.roughness for v in variants],
        "floor roughness (1 = 3 mm heave, 0.5° tilt RMS)",
        [
            Panel("wrist error", "RMS m", series(wrist, names3), log_y=True),
            Panel("D_SH (O_S) error", "RMS m", series(dsh, names3), log_y=True),
            Panel("O_D error", "RMS m", series(od, ("fused", "skeleton"))),
        ],
        path,
        "Fusion under a shaking base",
    )


# -------------------------------------------------------------------------------- dropout
@dataclass(frozen=True, slots=True)
class DropoutVariant:
    """One skeleton-dropout setting (times s, errors m, speeds m/s)."""

    variant: str
    skeleton_missing_time: float
    od_error_rms_missing: float | None
    od_error_rms_tracked: float | None
    od_error_max: float
    stop_time: float
    no_user_time: float
    mean_speed_while_missing: float | None
    stopped_fraction_while_missing: float | None
    finished: bool
    duration: float
    robot_collisions: int
    user_collisions: int
    min_user_distance: float | None
    skeleton_frames_dropped: int

    def as_dict(self) -> dict[str, object]:
        """The ``metrics.json`` entry."""
        return {
            "variant": self.variant,
            "skeleton_missing_time": self.skeleton_missing_time,
            "od_error_rms_missing": self.od_error_rms_missing,
            "od_error_rms_tracked": self.od_error_rms_tracked,
            "od_error_max": self.od_error_max,
            "stop_time": self.stop_time,
            "no_user_time": self.no_user_time,
            "mean_speed_while_missing": self.mean_speed_while_missing,
            "stopped_fraction_while_missing": self.stopped_fraction_while_missing,
            "finished": self.finished,
            "duration": self.duration,
            "collisions": {"robot": self.robot_collisions, "user": self.user_collisions},
            "min_user_distance": self.min_user_distance,
            "skeleton_frames_dropped": self.skeleton_frames_dropped,
        }


def dropout_table(variants: Sequence[DropoutVariant]) -> str:
    """Per setting: time without the skeleton, O_D errors, stops, speed, collisions."""
    return markdown_table(
        [
            "variant",
            "skeleton missing s",
            "O_D err RMS missing m",
            "O_D err RMS tracked m",
            "stop s",
            "NO_USER s",
            "mean |v| missing m/s",
            "finished",
            "collisions r/u",
        ],
        [
            [
                v.variant,
                v.skeleton_missing_time,
                v.od_error_rms_missing,
                v.od_error_rms_tracked,
                v.stop_time,
                v.no_user_time,
                v.mean_speed_while_missing,
                v.finished,
                f"{v.robot_collisions}/{v.user_collisions}",
            ]
            for v in variants
        ],
    )


def dropout_figure(variants: Sequence[DropoutVariant], path: Path) -> Path:
    """O_D errors, safety times and the speed while the skeleton is missing, per setting."""
    return plot_series_panels(
        [v.variant for v in variants],
        "skeleton dropout",
        [
            Panel(
                "O_D error",
                "RMS m",
                {
                    "skeleton missing": [_nan(v.od_error_rms_missing) for v in variants],
                    "tracked": [_nan(v.od_error_rms_tracked) for v in variants],
                },
                bars=True,
            ),
            Panel(
                "safety",
                "s",
                {
                    "skeleton missing": [_nan(v.skeleton_missing_time) for v in variants],
                    "safety stop": [_nan(v.stop_time) for v in variants],
                    "NO_USER": [_nan(v.no_user_time) for v in variants],
                },
                bars=True,
            ),
            Panel(
                "robot speed while skeleton missing",
                "m/s",
                {"mean |v|": [_nan(v.mean_speed_while_missing) for v in variants]},
                bars=True,
            ),
        ],
        path,
        "Skeleton dropouts and the user leaving the view",
    )


# ------------------------------------------------------------------------- manipulability
@dataclass(frozen=True, slots=True)
class ManipulabilityVariant:
    """One FK-update policy, with or without the FK gate (errors m, MOM m³)."""

    policy: str
    fk_gate: bool
    low_mom_share: float
    drop_below: float
    full_trust_at: float
    wrist_error_rms: float | None
    wrist_error_rms_low_mom: float | None
    wrist_error_max: float
    shoulder_wrist_error_rms: float | None
    shoulder_wrist_error_rms_low_mom: float | None

    def as_dict(self) -> dict[str, object]:
        """The ``metrics.json`` entry."""
        return {
            "policy": self.policy,
            "fk_gate": self.fk_gate,
            "low_mom_share": self.low_mom_share,
            "drop_below": self.drop_below,
            "full_trust_at": self.full_trust_at,
            "wrist_error_rms": self.wrist_error_rms,
            "wrist_error_rms_low_mom": self.wrist_error_rms_low_mom,
            "wrist_error_max": self.wrist_error_max,
            "shoulder_wrist_error_rms": self.shoulder_wrist_error_rms,
            "shoulder_wrist_error_rms_low_mom": self.shoulder_wrist_error_rms_low_mom,
        }


def manipulability_table(variants: Sequence[ManipulabilityVariant]) -> str:
    """Per policy: its thresholds and the wrist and D_SH errors, overall and at low MOM."""
    return markdown_table(
        [
            "policy",
            "drop below m³",
            "full trust at m³",
            "wrist RMS m",
            "wrist RMS low MOM m",
            "D_SH RMS m",
            "D_SH RMS low MOM m",
        ],
        [
            [
                v.policy,
                v.drop_below,
                v.full_trust_at,
                v.wrist_error_rms,
                v.wrist_error_rms_low_mom,
                v.shoulder_wrist_error_rms,
                v.shoulder_wrist_error_rms_low_mom,
            ]
            for v in variants
        ],
    )


def manipulability_figure(
    variants: Sequence[ManipulabilityVariant], low_mom: float, path: Path
) -> Path:
    """Wrist and D_SH errors per policy, overall and where MOM < ``low_mom`` (m³)."""
    low = f"MOM < {low_mom:g}"
    return plot_series_panels(
        [v.policy for v in variants],
        "FK update policy",
        [
            Panel(
                "wrist error",
                "RMS m",
                {
                    "all": [_nan(v.wrist_error_rms) for v in variants],
                    low: [_nan(v.wrist_error_rms_low_mom) for v in variants],
                },
                bars=True,
            ),
            Panel(
                "D_SH (O_S) error",
                "RMS m",
                {
                    "all": [_nan(v.shoulder_wrist_error_rms) for v in variants],
                    low: [_nan(v.shoulder_wrist_error_rms_low_mom) for v in variants],
                },
                bars=True,
            ),
        ],
        path,
        "Forward-kinematics updates weighted / gated / not by manipulability",
    )


# --------------------------------------------------------------------------- camera mount
@dataclass(frozen=True, slots=True)
class CameraVariant:
    """One skeleton-camera mount over a whole run (times s, distances m)."""

    variant: str
    finished: bool
    duration: float
    no_user_time: float
    stop_time_fraction: float
    route_fraction_covered: float | None
    longest_stall: float
    worst_waypoint_error: float | None
    distance_mean: float | None
    user_losses: int
    max_stop_latency: float | None
    robot_collisions: int
    user_collisions: int

    def as_dict(self) -> dict[str, object]:
        """The ``metrics.json`` entry."""
        return {
            "variant": self.variant,
            "finished": self.finished,
            "duration": self.duration,
            "no_user_time": self.no_user_time,
            "stop_time_fraction": self.stop_time_fraction,
            "route_fraction_covered": self.route_fraction_covered,
            "longest_stall": self.longest_stall,
            "worst_waypoint_error": self.worst_waypoint_error,
            "distance_mean": self.distance_mean,
            "user_losses": self.user_losses,
            "max_stop_latency": self.max_stop_latency,
            "collisions": {"robot": self.robot_collisions, "user": self.user_collisions},
        }


def camera_table(variants: Sequence[CameraVariant]) -> str:
    """Per mount: completion, time without the user, progress, stalls, stop latency."""
    return markdown_table(
        [
            "camera",
            "finished",
            "duration s",
            "NO_USER s",
            "stop fraction",
            "route covered",
            "longest stall s",
            "worst waypoint m",
            "distance mean m",
            "user losses",
            "max stop latency s",
        ],
        [
            [
                v.variant,
                v.finished,
                v.duration,
                v.no_user_time,
                v.stop_time_fraction,
                v.route_fraction_covered,
                v.longest_stall,
                v.worst_waypoint_error,
                v.distance_mean,
                v.user_losses,
                v.max_stop_latency,
            ]
            for v in variants
        ],
    )


def camera_figure(variants: Sequence[CameraVariant], path: Path) -> Path:
    """Run and NO_USER time, route covered and time under a safety stop, per mount."""
    return plot_series_panels(
        [v.variant for v in variants],
        "skeleton camera",
        [
            Panel(
                "time",
                "s",
                {
                    "run": [_nan(v.duration) for v in variants],
                    "NO_USER": [_nan(v.no_user_time) for v in variants],
                },
                bars=True,
            ),
            Panel(
                "progress",
                "fraction",
                {
                    "route covered": [_nan(v.route_fraction_covered) for v in variants],
                    "under a safety stop": [_nan(v.stop_time_fraction) for v in variants],
                },
                bars=True,
            ),
        ],
        path,
        "Keeping the user in view: fixed vs pan-mounted skeleton camera",
    )
