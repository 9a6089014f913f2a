"""The thesis's claims tested by ablation: ``ilead run guide-dog --ablation NAME``.

One module per study, registered here in :data:`ABLATIONS`:

- ``roughness`` — *fusion under a shaking base* (§1, §3.3):
  :mod:`~intelligent_lead.experiments.roughness_ablation`;
- ``dropout`` — *close range and lost user* (§1.2, §6.3):
  :mod:`~intelligent_lead.experiments.dropout_ablation`;
- ``manipulability`` — *the performance index* (§3.4, (3.46)):
  :mod:`~intelligent_lead.experiments.manipulability_ablation`;
- ``camera-mount`` — *keeping the user in view* (§6.3):
  :mod:`~intelligent_lead.experiments.camera_ablation`.

Each writes ``metrics.json`` (``variants``: one object per setting), ``report.md`` and a
figure ``fig_ablation_<name>.png`` to the output directory, plus each segment's log.
The shared probe, segment runner and report writer are in
:mod:`~intelligent_lead.experiments.ablation_probe`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from intelligent_lead.experiments.ablation_probe import THESIS_LEAD
from intelligent_lead.experiments.camera_ablation import run_camera_mount
from intelligent_lead.experiments.definitions import ExperimentDefinition
from intelligent_lead.experiments.dropout_ablation import run_dropout
from intelligent_lead.experiments.manipulability_ablation import (
    LOW_MANIPULABILITY,
    run_manipulability,
)
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult
from intelligent_lead.experiments.roughness_ablation import run_roughness

__all__ = [
    "ABLATIONS",
    "LOW_MANIPULABILITY",
    "THESIS_LEAD",
    "AblationEntry",
    "run_camera_mount",
    "run_dropout",
    "run_manipulability",
    "run_roughness",
]


@dataclass(frozen=True, slots=True)
class AblationEntry:
    """One ablation study: a description and its runner."""

    name: str
    description: str
    run: Callable[[ExperimentDefinition, ExperimentRequest], ExperimentResult]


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
