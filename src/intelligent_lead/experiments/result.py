"""What an ``ilead run`` produces: the request, the result and the exit status."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from intelligent_lead.experiments.runner import ProgressFn, SimulatedRun

__all__ = ["ExperimentRequest", "ExperimentResult", "exit_code", "write_json"]


@dataclass(frozen=True, slots=True)
class ExperimentRequest:
    """Everything a caller chooses for one ``ilead run``.

    Attributes:
        out_dir: output directory (created; must be empty or absent).
        seed: master seed (runs of one experiment use seed, seed + 1, ...).
        scenario_override: a scenario TOML (or shipped name) replacing the experiment's.
        ablation: name of an ablation study to run instead of the plain experiment.
        max_duration: cap on each run's simulated time, s (short smoke runs).
        progress: progress callback.
        write_log: write the MCAP log of each run.
        tap: receives every input and output message of each run (a live viewer).
    """

    out_dir: Path
    seed: int = 0
    scenario_override: Path | None = None
    ablation: str | None = None
    max_duration: float | None = None
    progress: ProgressFn | None = None
    write_log: bool = True
    tap: Callable[[object], None] | None = None


@dataclass(frozen=True, slots=True, eq=False)
class ExperimentResult:
    """A finished experiment (or the ``all`` comparison, or an ablation).

    Attributes:
        name: experiment name (``guide-dog``, ``all``, ``guide-dog/roughness``, ...).
        out_dir: where its files are.
        document: the ``metrics.json`` object.
        runs: the closed-loop runs made (for ``all``: none of its own).
        children: sub-experiments (``all``).
        files: every file written (figures, reports, logs' directories).
        wall_time: s.
    """

    name: str
    out_dir: Path
    document: dict[str, object]
    runs: tuple[SimulatedRun, ...] = ()
    children: tuple[ExperimentResult, ...] = ()
    files: tuple[Path, ...] = ()
    wall_time: float = 0.0
    summary: tuple[tuple[str, str], ...] = field(default_factory=tuple)
    """(label, value) rows for the CLI's closing table."""

    @property
    def collisions(self) -> tuple[int, int]:
        """(robot, user) collision episodes summed over every run, children included."""
        robot = sum(r.metrics.context.robot_collisions for r in self.runs)
        user = sum(r.metrics.context.user_collisions for r in self.runs)
        for child in self.children:
            cr, cu = child.collisions
            robot, user = robot + cr, user + cu
        return robot, user

    @property
    def safe(self) -> bool:
        """No robot or user collision in any run."""
        return self.collisions == (0, 0)

    def all_runs(self) -> list[SimulatedRun]:
        """The runs of this result and of its children."""
        out = list(self.runs)
        for child in self.children:
            out.extend(child.all_runs())
        return out


def exit_code(result: ExperimentResult) -> int:
    """The process exit status of ``ilead run``: 1 when a run failed its own safety checks
    (any robot or user collision), else 0. Missed targets (distance, waypoints) are
    reported, not turned into a failure status."""
    return 0 if result.safe else 1


def write_json(path: Path, document: dict[str, object]) -> Path:
    """Write ``document`` as indented JSON (NaN already mapped to null)."""
    from intelligent_lead.atomic import write_text_atomic

    write_text_atomic(path, json.dumps(document, indent=2, allow_nan=False) + "\n")
    return path
