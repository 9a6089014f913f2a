"""The experiments ``ilead run`` knows, by name, and :func:`run_experiment`.

:data:`EXPERIMENTS` maps a name to an :class:`ExperimentEntry` (a description and a function
``ExperimentRequest -> ExperimentResult``). The chapter-5 experiments and ``all`` are
registered here; another study adds itself with :func:`register` (add its import to the
block marked below so ``ilead run`` lists it). Ablations (:data:`ABLATIONS`) run in place
of the plain experiment: ``ilead run guide-dog --ablation roughness``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.experiments.ablations import ABLATIONS
from intelligent_lead.experiments.comparison import run_all
from intelligent_lead.experiments.definitions import DEFINITIONS, ExperimentDefinition
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult
from intelligent_lead.experiments.runner import ProgressFn
from intelligent_lead.experiments.single import run_single

__all__ = ["EXPERIMENTS", "ExperimentEntry", "register", "run_experiment"]


@dataclass(frozen=True, slots=True)
class ExperimentEntry:
    """One runnable experiment.

    Attributes:
        name: the ``ilead run`` name.
        description: one line for ``--help`` and the summary.
        run: does the work and writes the files.
        definition: the chapter-5 definition behind it (None for composite studies).
    """

    name: str
    description: str
    run: Callable[[ExperimentRequest], ExperimentResult]
    definition: ExperimentDefinition | None = None


EXPERIMENTS: dict[str, ExperimentEntry] = {}
"""Name → entry; see the module docstring."""


def register(entry: ExperimentEntry) -> None:
    """Add ``entry`` (a name may be registered once).

    Raises:
        ConfigurationError: the name is taken.
    """
    if entry.name in EXPERIMENTS:
        raise ConfigurationError(f"experiment {entry.name!r} is registered already")
    EXPERIMENTS[entry.name] = entry


def _single(definition: ExperimentDefinition) -> Callable[[ExperimentRequest], ExperimentResult]:
    def run(request: ExperimentRequest) -> ExperimentResult:
        return run_single(definition, request)

    return run


for _name, _definition in DEFINITIONS.items():
    register(
        ExperimentEntry(
            _name,
            f"thesis §{_definition.section}: {_definition.title}",
            _single(_definition),
            _definition,
        )
    )
register(ExperimentEntry("all", "every experiment and the comparison of thesis §5.6", run_all))

# --- further experiments (one import + register each) ---
from intelligent_lead.experiments.robustness import run_robustness_experiment  # noqa: E402

register(
    ExperimentEntry(
        "robustness",
        "every named fault injected mid-run into short guide-dog runs",
        run_robustness_experiment,
    )
)
from intelligent_lead.experiments.fusion import run_fusion_experiment  # noqa: E402

register(
    ExperimentEntry(
        "fusion",
        "what each lead sensor adds: FK, fused EKF, link-angle lead on smooth/rough/faulty rides",
        run_fusion_experiment,
    )
)
# --- end of further experiments ---


def run_experiment(
    name: str,
    out_dir: str | Path,
    seed: int = 0,
    scenario_override: str | Path | None = None,
    ablation: str | None = None,
    progress: ProgressFn | None = None,
    *,
    max_duration: float | None = None,
    write_log: bool = True,
    tap: Callable[[object], None] | None = None,
) -> ExperimentResult:
    """Run experiment ``name`` (or one of its ablations) into ``out_dir``.

    Args:
        name: a key of :data:`EXPERIMENTS`.
        out_dir: output directory (created; must be absent or empty).
        seed: master seed.
        scenario_override: a scenario TOML replacing the experiment's.
        ablation: a key of :data:`~intelligent_lead.experiments.ablations.ABLATIONS`.
        progress: called each control tick with (simulated s, planned s, label).
        max_duration: cap on each run's simulated time, s.
        write_log: write each run's MCAP log.
        tap: receives every input and output message of each run (the Foxglove bridge).

    Raises:
        ConfigurationError: unknown experiment or ablation, or an ablation on an
            experiment without a lead.
    """
    entry = EXPERIMENTS.get(name)
    if entry is None:
        raise ConfigurationError(f"unknown experiment {name!r}; one of {sorted(EXPERIMENTS)}")
    request = ExperimentRequest(
        out_dir=Path(out_dir),
        seed=seed,
        scenario_override=Path(scenario_override) if scenario_override is not None else None,
        ablation=ablation,
        max_duration=max_duration,
        progress=progress,
        write_log=write_log,
        tap=tap,
    )
    if ablation is None:
        return entry.run(request)
    study = ABLATIONS.get(ablation)
    if study is None:
        raise ConfigurationError(f"unknown ablation {ablation!r}; one of {sorted(ABLATIONS)}")
    if entry.definition is None or entry.definition.with_user is False:
        raise ConfigurationError(
            f"ablation {ablation!r} needs an experiment with a user holding the lead, not {name!r}"
        )
    return study.run(entry.definition, request)
