"""``ilead sweep``: parameter sweeps, their reports, and the robustness study.

* ``ilead sweep SPEC.toml [--backend local|ray] [--address ADDR] [--workers N] [--out DB]``
  runs a sweep into a SQLite results file (resumable: rerun the same command);
* ``ilead sweep report RESULTS.sqlite [--out DIR]`` writes report.md and figures;
* ``ilead sweep robustness [--out DIR] [--seed S] [--seeds N] [--workers N]`` injects every
  fault into short guide-dog runs and writes report.md, metrics.json and a figure.
"""

from __future__ import annotations

from pathlib import Path

import typer

__all__ = ["register"]


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app``."""
    app.command(name="sweep", no_args_is_help=True)(sweep)


def sweep(
    target: str = typer.Argument(
        ..., help="SPEC.toml to run, or 'report' (then RESULTS), or 'robustness'."
    ),
    results: Path | None = typer.Argument(None, help="With 'report': the results file."),
    backend: str = typer.Option("local", "--backend", help="local (process pool) or ray."),
    address: str | None = typer.Option(None, "--address", help="Ray cluster address."),
    workers: int = typer.Option(2, "--workers", min=1, help="Parallel runs."),
    out: Path | None = typer.Option(
        None, "--out", help="Results file (sweep) or output folder (report, robustness)."
    ),
    seed: int = typer.Option(0, "--seed", help="robustness: first simulator seed."),
    seeds: int = typer.Option(1, "--seeds", min=1, help="robustness: runs per fault."),
    duration: float = typer.Option(9.0, "--duration", help="robustness: seconds per run."),
    onset: float = typer.Option(2.0, "--onset", help="robustness: fault onset, s."),
    fault_duration: float = typer.Option(
        3.0, "--fault-duration", help="robustness: how long each fault lasts, s."
    ),
    quiet: bool = typer.Option(False, "--quiet", help="No per-run progress lines."),
) -> None:
    """Run a parameter sweep, report on one, or run the robustness study."""
    from intelligent_lead.errors import IntelligentLeadError

    try:
        if target == "report":
            if results is None:
                raise typer.BadParameter("'ilead sweep report' needs the results file")
            _report(results, out)
        elif target == "robustness":
            _robustness(
                out or Path("runs/robustness"),
                seed,
                seeds,
                duration,
                onset,
                fault_duration,
                workers,
            )
        else:
            if results is not None:
                raise typer.BadParameter(f"unexpected argument {results}")
            _run(Path(target), backend, address, workers, out, quiet)
    except IntelligentLeadError as exc:
        from intelligent_lead.cli.guard import one_line

        typer.echo(f"error: {one_line(exc)}", err=True)
        raise typer.Exit(2) from exc


def _run(
    spec_path: Path, backend: str, address: str | None, workers: int, out: Path | None, quiet: bool
) -> None:
    from intelligent_lead.errors import ConfigurationError
    from intelligent_lead.studies.backends import (
        BackendKind,
        SweepProgress,
        make_backend,
        run_sweep,
    )
    from intelligent_lead.studies.spec import load_spec
    from intelligent_lead.studies.store import ResultStore

    try:
        kind = BackendKind(backend)
    except ValueError:
        raise ConfigurationError(
            f"--backend must be one of {[k.value for k in BackendKind]}"
        ) from None
    if out is not None:
        from intelligent_lead.cli.typed import written_as_folder
        from intelligent_lead.cli.validate import check_output_file

        check_output_file(out, "--out", written_as_folder("out"))  # the results file
    spec = load_spec(spec_path)
    from intelligent_lead.sim.scenario import load_scenario

    load_scenario(spec.scenario)  # a missing or invalid scenario: refused once, not per run
    db = out or Path("runs") / f"sweep-{spec.name}.sqlite"

    def progress(p: SweepProgress) -> None:
        if quiet:
            return
        if p.last is None:
            typer.echo(f"{p.total} runs, {p.skipped} already stored in {db}")
            return
        r = p.last
        typer.echo(
            f"[{p.skipped + p.stored}/{p.total}] {r.run_id} {r.status.value} {r.wall_time:.1f} s"
            + (f"  ({p.errors} errors)" if p.errors else "")
        )

    with ResultStore(db) as store:
        final = run_sweep(spec, store, make_backend(kind, workers, address), progress=progress)
        total = store.count()
    typer.echo(
        f"done: {total}/{final.total} runs stored in {db} ({final.stored} new, "
        f"{final.errors} errors this time)"
    )
    if final.stored and final.errors >= final.stored:
        raise ConfigurationError(
            f"every one of the {final.stored} run(s) of {spec_path} failed; "
            f"see the errors stored in {db}"
        )


def _report(results: Path, out: Path | None) -> None:
    from intelligent_lead.studies.report import write_report
    from intelligent_lead.studies.store import ResultStore

    folder = out or results.with_name(results.stem + "-report")
    with ResultStore(results, readonly=True) as store:
        s = write_report(store, folder)
    typer.echo(
        f"{s.stored}/{s.size} runs, success {s.success_rate:.3f}, errors {s.errors}, "
        f"collisions {s.robot_collisions} robot / {s.user_collisions} user"
    )
    typer.echo(f"report: {folder / 'report.md'}")


def _robustness(
    out: Path,
    seed: int,
    seeds: int,
    duration: float,
    onset: float,
    fault_duration: float,
    workers: int,
) -> None:
    from intelligent_lead.experiments.robustness import run_robustness

    summary = run_robustness(
        out,
        seed,
        seeds=seeds,
        duration=duration,
        onset=onset,
        fault_duration=fault_duration,
        workers=workers,
    )
    for name, met in summary.targets.items():
        typer.echo(f"{name}: {'met' if met else 'MISSED'}")
    for line in summary.failures:
        typer.echo(f"  {line}")
    typer.echo(f"report: {out / 'report.md'}")
