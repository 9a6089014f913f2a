"""experiments: the thesis's chapter-5 experiments, their ablations and the fault study.

Modules: :mod:`~intelligent_lead.experiments.definitions` (the experiments as data),
:mod:`~intelligent_lead.experiments.runner` (one simulated run),
:mod:`~intelligent_lead.experiments.single`, :mod:`~intelligent_lead.experiments.comparison`,
:mod:`~intelligent_lead.experiments.ablations` (the ablation registry; one module per study:
``roughness_ablation``, ``dropout_ablation``, ``manipulability_ablation``,
``camera_ablation``, sharing ``ablation_probe``),
:mod:`~intelligent_lead.experiments.robustness`
(the fault study; its runs in :mod:`~intelligent_lead.experiments.faulted_run`),
:mod:`~intelligent_lead.experiments.navigate` (``ilead navigate``),
:mod:`~intelligent_lead.experiments.registry` (``ilead run`` names) and
:mod:`~intelligent_lead.experiments.result`. See ``docs/experiments.md``.
"""

__all__ = [
    "ablation_probe",
    "ablations",
    "camera_ablation",
    "comparison",
    "definitions",
    "dropout_ablation",
    "faulted_run",
    "fusion",
    "fusion_study",
    "manipulability_ablation",
    "navigate",
    "navigate_bench",
    "navigate_plant",
    "registry",
    "result",
    "robustness",
    "roughness_ablation",
    "runner",
    "single",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
