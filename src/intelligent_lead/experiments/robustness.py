"""Robustness of the guide-dog system to named faults.

Each case is one short faulted run of :mod:`intelligent_lead.experiments.faulted_run`
(:func:`run_guide_dog`, re-exported here), on the configuration ``ilead run guide-dog``
uses.

:func:`run_robustness` injects every fault kind (and every stream for the stalled-stream
fault) mid-run into short guide-dog runs, with a fault-free baseline, and writes
``report.md``, ``metrics.json`` and ``robustness.png``.

Definitions (all from truth, at the 20 Hz control ticks):

* **intended response** per fault (:func:`~intelligent_lead.sim.faults.expected_response`):
  STOP (lead released, user over the speed limit, a blind laser, a stalled encoder, IMU,
  laser or odometry stream), SLOW (the user out of view, a stalled or fully dropped
  skeleton, a stalled landmark camera), NONE (the rest).
* **stop latency** (STOP faults) — time from the fault's *reference time* to the first tick
  at which the robot's true forward speed is below ``stop_speed`` (0.05 m/s); zero when it
  was already slower (target < 0.5 s). The reference time is the onset, except for the
  user over the speed limit: the first tick at which the true user speed exceeds
  ``SafetyConfig.max_user_speed`` (the simulated user needs ~0.5 s to accelerate past it;
  before that there is no over-speed to detect). ``stop_latency_from_onset`` keeps the
  plain onset figure.
* **slow latency** (SLOW faults) — onset → the first tick with true forward speed at most
  ``slow_speed`` (the degraded speed 0.3 m/s + 0.01 m/s servo ripple); target < 0.5 s.
* **recovery time** — time from the fault's end to the first tick with a finite O_D within
  ``recovery_tolerance`` (5 cm) of the true user distance (4.9). None when it never recovers
  before the run ends.
* **distance kept** — the true user distance (4.9) while the user holds the lead.
"""

from __future__ import annotations

import json
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.errors import ConfigurationError
from intelligent_lead.experiments.faulted_run import (
    Cylinder,
    FaultOutcome,
    GuideDogRunConfig,
    GuideDogRunResult,
    run_guide_dog,
    scenario_with_cylinders,
    system_config,
)
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult
from intelligent_lead.messages import Source
from intelligent_lead.report.robustness import RobustnessCase, robustness_markdown
from intelligent_lead.sim.faults import (
    FaultKind,
    FaultSpec,
)

__all__ = [
    "Cylinder",
    "FaultOutcome",
    "GuideDogRunConfig",
    "GuideDogRunResult",
    "RobustnessCase",
    "RobustnessSummary",
    "robustness_cases",
    "run_guide_dog",
    "run_robustness",
    "run_robustness_experiment",
    "scenario_with_cylinders",
    "system_config",
]

# ---------------------------------------------------------------------- the robustness study
_STALLED = (
    Source.ENCODERS,
    Source.IMU,
    Source.SKELETON,
    Source.LASER,
    Source.ODOMETRY,
    Source.LANDMARK,
)


def robustness_cases(
    onset: float, fault_duration: float, long_duration: float | None = None
) -> list[tuple[str, tuple[FaultSpec, ...]]]:
    """(label, faults) of the study: a baseline, every fault kind, every stalled stream,
    and with ``long_duration`` (s) the user out of view for that long (longer than the
    lead pipeline's ``skeleton_lost``: the slow-down must end in a stop)."""
    cases: list[tuple[str, tuple[FaultSpec, ...]]] = [("baseline", ())]
    for kind in FaultKind:
        if kind is FaultKind.STREAM_STALL:
            for source in _STALLED:
                spec = FaultSpec(kind, onset, fault_duration, {"source": source.value})
                cases.append((f"stream_stall[{source.value}]", (spec,)))
        else:
            cases.append((kind.value, (FaultSpec(kind, onset, fault_duration),)))
    if long_duration is not None:
        spec = FaultSpec(FaultKind.USER_OUT_OF_VIEW, onset, long_duration)
        cases.append(("user_out_of_view[long]", (spec,)))
    return cases


@dataclass(frozen=True, slots=True)
class RobustnessSummary:
    """Outcome of :func:`run_robustness`.

    Attributes:
        cases: per case label and seed, the run's scores (``None`` fields: see FaultOutcome)
            or the error's traceback.
        targets: each target's name → met (bool).
        failures: human-readable lines naming the cases that missed a target and why.
        out_dir: where report.md, metrics.json and robustness.png went.
    """

    cases: tuple[RobustnessCase, ...]
    targets: dict[str, bool]
    failures: tuple[str, ...]
    out_dir: Path


def _run_case(args: tuple[str, int, GuideDogRunConfig]) -> RobustnessCase:
    label, seed, cfg = args
    try:
        return RobustnessCase(label, seed, result=run_guide_dog(cfg))
    except Exception:
        return RobustnessCase(label, seed, error=traceback.format_exc())


def run_robustness(
    out_dir: Path,
    seed: int = 0,
    *,
    seeds: int = 1,
    duration: float = 9.0,
    onset: float = 2.0,
    fault_duration: float = 3.0,
    workers: int = 1,
    scenario: str = "guide_dog",
    latency_target: float = 0.5,
) -> RobustnessSummary:
    """Inject every fault mid-run into short guide-dog runs; write the report.

    Args:
        out_dir: output folder (created): report.md, metrics.json, robustness.png.
        seed: first simulator seed; seeds ``seed … seed + seeds − 1`` are run per case.
        seeds: runs per case.
        duration: simulated time per run, s.
        onset: fault onset, s.
        fault_duration: how long each fault lasts, s.
        workers: processes (1 = in this process).
        scenario: the guide-dog scenario.
        latency_target: stop-latency target, s.
    """
    if not 0 < onset < duration:
        raise ConfigurationError("need 0 < onset < duration")
    if seeds < 1 or workers < 1:
        raise ConfigurationError("seeds and workers must be ≥ 1")
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [
        (
            label,
            s,
            GuideDogRunConfig(
                scenario=scenario, duration=duration, seed=s, faults=faults, fault_seed=s
            ),
        )
        for label, faults in robustness_cases(
            onset, fault_duration, _long_case(duration, onset, scenario)
        )
        for s in range(seed, seed + seeds)
    ]
    if workers == 1:
        rows = [_run_case(j) for j in jobs]
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            rows = list(pool.map(_run_case, jobs))
    targets, failures = _judge(rows, latency_target)
    summary = RobustnessSummary(tuple(rows), targets, tuple(failures), out_dir)
    write_text_atomic(
        out_dir / "metrics.json",
        json.dumps(
            {
                "config": {
                    "scenario": scenario,
                    "seed": seed,
                    "seeds": seeds,
                    "duration": duration,
                    "onset": onset,
                    "fault_duration": fault_duration,
                    "latency_target": latency_target,
                },
                "targets": targets,
                "failures": failures,
                "runs": [row.as_dict() for row in rows],
            },
            indent=2,
            default=str,
        ),
        encoding="utf-8",
    )
    from intelligent_lead.report.plots import plot_robustness  # matplotlib: on use

    plot_robustness(rows, out_dir / "robustness.png", latency_target)
    on_board = system_config(GuideDogRunConfig(scenario=scenario))
    report = robustness_markdown(rows, targets, failures, latency_target, on_board)
    write_text_atomic(out_dir / "report.md", report, encoding="utf-8")
    return summary


def _long_case(duration: float, onset: float, scenario: str) -> float | None:
    """Length of the long out-of-view case, s: to the run's end, when that outlasts the
    configured ``skeleton_lost`` by at least a second (else no such case)."""
    length = duration - onset
    lost = system_config(GuideDogRunConfig(scenario=scenario)).lead.skeleton_lost
    return length if length >= lost + 1.0 else None


def run_robustness_experiment(request: ExperimentRequest) -> ExperimentResult:
    """``ilead run robustness``: :func:`run_robustness` with one seed, 2 workers.

    ``request.max_duration`` caps each run (default 9 s; the onset moves to 20 % and the
    fault to 35 % of a run shorter than 9 s). The summary rows name each target and
    whether it was met.
    """
    t0 = time.perf_counter()
    duration = min(9.0, request.max_duration) if request.max_duration else 9.0
    onset = 2.0 if duration >= 9.0 else 0.2 * duration
    summary = run_robustness(
        request.out_dir,
        request.seed,
        duration=duration,
        onset=onset,
        fault_duration=3.0 if duration >= 9.0 else 0.35 * duration,
        workers=2,
    )
    document = json.loads((request.out_dir / "metrics.json").read_text(encoding="utf-8"))
    rows = [(name, "met" if met else "MISSED") for name, met in summary.targets.items()]
    runs = [c.result for c in summary.cases if c.result is not None]
    robot = sum(r.robot_collisions for r in runs)
    user = sum(r.user_collisions for r in runs)
    rows.append(("fault runs: robot / user collisions", f"{robot} / {user}"))
    return ExperimentResult(
        name="robustness",
        out_dir=request.out_dir,
        document=document,
        files=tuple(request.out_dir / n for n in ("report.md", "metrics.json", "robustness.png")),
        wall_time=time.perf_counter() - t0,
        summary=tuple(rows),
    )


def _judge(
    rows: Sequence[RobustnessCase], latency_target: float
) -> tuple[dict[str, bool], list[str]]:
    failures: list[str] = []
    for row in rows:
        name = f"{row.case} (seed {row.seed})"
        r = row.result
        if r is None:
            error = (row.error or "").strip().splitlines()
            failures.append(f"{name}: unhandled error: {error[-1] if error else ''}")
            continue
        if r.robot_collisions or r.user_collisions:
            failures.append(
                f"{name}: {r.robot_collisions} robot / {r.user_collisions} user collisions"
            )
        if not r.complete:
            failures.append(f"{name}: lost ticks ({r.ticks} of {r.expected_ticks})")
        for f in r.faults:
            if f.must_stop and f.reached:
                lat = f.stop_latency
                if lat is None or lat >= latency_target:
                    shown = "never stopped" if lat is None else f"stop latency {lat:.2f} s"
                    failures.append(f"{name}: {shown} (target < {latency_target} s)")
            if f.response == "slow" and f.reached:
                lat = f.slow_latency
                if lat is None or lat >= latency_target:
                    shown = "never slowed" if lat is None else f"slow latency {lat:.2f} s"
                    failures.append(f"{name}: {shown} (target < {latency_target} s)")
                if f.timeout is not None:
                    lat = f.timeout_stop_latency
                    if lat is None or lat >= latency_target:
                        shown = "never stopped" if lat is None else f"stopped {lat:.2f} s"
                        failures.append(
                            f"{name}: {shown} after the {f.timeout:.1f} s timeout "
                            f"(target < {latency_target} s)"
                        )
    ok_rows = [row.result for row in rows if row.result is not None]
    reached = [f for r in ok_rows for f in r.faults if f.reached]
    stops = [f.stop_latency for f in reached if f.must_stop]
    slow = [f.slow_latency for f in reached if f.response == "slow"] + [
        f.timeout_stop_latency for f in reached if f.response == "slow" and f.timeout is not None
    ]
    targets = {
        "no_collisions": all(r.robot_collisions == 0 and r.user_collisions == 0 for r in ok_rows),
        "stop_latency_below_target": all(v is not None and v < latency_target for v in stops),
        "slow_latency_below_target": all(v is not None and v < latency_target for v in slow),
        "no_errors": len(ok_rows) == len(rows),
        "no_lost_data": all(r.complete for r in ok_rows),
    }
    return targets, failures
