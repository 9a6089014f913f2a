"""Sweep throughput: runs per minute of the local process pool on 1 and 2 workers.

The same small sweep (``RUNS`` short guide-dog runs of ``DURATION`` simulated seconds with
one random fault each) runs once per worker count into a fresh results file; the time
includes starting the pool (the ``spawn`` workers import the package), as a real sweep
pays it too. The ratio 2-worker / 1-worker throughput is the scaling (ideal 2.0 on two
free cores; the shared CI machine is noisy, so it is one measurement, not a median).
The same sweep also runs through Ray (``RayBackend``, a local instance of 2 CPUs started
by the sweep, its start-up included) when the ``[cluster]`` extra is installed. Runs per
minute per core is the throughput divided by the workers. The time of a 1,000-run
guide-dog sweep on 2 local workers is extrapolated from the 2-worker throughput, scaled
from these 2-s runs to the guide-dog experiment's 23.4 simulated seconds (the per-run
start-up then weighs less, so the figure is an upper bound).

On a shared machine the ratio also measures how much CPU the others leave; the *worker
busy fraction* (sum of the runs' own wall times / (workers × sweep wall time)) separates
the two: near 1 means the pool keeps every worker busy and the backend is not the
bottleneck, whatever the machine's load (printed beside it). The mean wall time of one run
on 2 workers against 1 worker shows the rest: when it grows, the runs themselves got less
CPU (other jobs on the machine), not the pool that lost time.

The workers' CPU time per run (``getrusage`` of the finished pool processes: the runs, the
workers' imports and the pool's share) does not depend on the load, so it gives a second,
load-independent extrapolation: 1,000 runs on two cores that nobody else uses. Both scale
the whole per-run cost with the simulated time, start-up included: upper bounds.
"""

from __future__ import annotations

import math
import os
import resource
import tempfile
import time
from pathlib import Path

from benchmarks._harness import Row, check_target, have, pick, print_table
from intelligent_lead.studies.backends import (
    Backend,
    LocalBackend,
    RayBackend,
    SweepProgress,
    run_sweep,
)
from intelligent_lead.studies.spec import parse_spec
from intelligent_lead.studies.store import ResultStore

RUNS = 12
DURATION = 2.0
SCALING_TARGET = 1.6
"""Our reading of "close to linear" on 2 workers: at least 80 % parallel efficiency."""
GUIDE_DOG_SECONDS = 23.4
"""Simulated seconds of one ``ilead run guide-dog`` (it ends at the goal)."""


def _runs() -> int:
    return int(pick(RUNS, 6))


def _spec() -> dict[str, object]:
    return {
        "duration": DURATION,
        "samples": _runs(),
        "seed": 3,
        "random": {"user.comfortable_speed": {"uniform": [0.5, 0.9]}},
        "faults": {"kinds": "all", "start": {"uniform": [0.5, 1.0]}},
    }


def _children_cpu() -> float:
    """CPU seconds of this process's finished (waited-for) child processes."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def runs_per_minute(
    workers: int, backend: Backend | None = None
) -> tuple[float, float, float, float]:
    """(runs/min, worker busy fraction, mean wall s per run, worker CPU s per run) of one
    sweep on ``workers``; the CPU time is NaN for a backend whose workers are not this
    process's children (Ray)."""
    spec = parse_spec(_spec())
    cpu0 = _children_cpu()
    busy: list[float] = []

    def progress(p: SweepProgress) -> None:
        if p.last is not None:
            busy.append(p.last.wall_time)

    with tempfile.TemporaryDirectory() as tmp, ResultStore(Path(tmp) / "bench.sqlite") as store:
        t0 = time.perf_counter()
        final = run_sweep(spec, store, backend or LocalBackend(workers), progress=progress)
        wall = time.perf_counter() - t0
    if final.errors:
        raise RuntimeError(f"{final.errors} benchmark runs failed")
    mean_run = sum(busy) / len(busy) if busy else float("nan")
    cpu = (_children_cpu() - cpu0) / final.stored if backend is None else math.nan
    return 60.0 * final.stored / wall, sum(busy) / (workers * wall), mean_run, cpu


def main() -> None:
    """Print runs/min on 1 and 2 workers and their ratio; check the scaling."""
    load = os.getloadavg()[0]
    one, busy1, run1, cpu1 = runs_per_minute(1)
    two, busy2, run2, cpu2 = runs_per_minute(2)
    ray: float | None = None
    ray_note = "the [cluster] extra (ray) is not installed"
    if have("ray"):
        try:
            ray = runs_per_minute(2, RayBackend(workers=2))[0]
            ray_note = "local Ray instance, 2 CPUs, start-up included"
        except Exception as exc:  # Ray could not start here: reported, not estimated
            ray_note = f"Ray failed: {type(exc).__name__}"
    minutes_1000 = 1000.0 / two * (GUIDE_DOG_SECONDS / DURATION)
    # Load-independent: the workers' own CPU per run (pool start-up included), on two
    # cores nobody else uses.
    free_1000 = 1000.0 * cpu2 * (GUIDE_DOG_SECONDS / DURATION) / 2.0 / 60.0
    print_table(
        f"sweep throughput ({_runs()} guide-dog runs of {DURATION} s, local process pool, "
        f"{os.cpu_count()} CPUs, load {load:.1f} before)",
        [
            Row("runs per minute, 1 worker", one, None, "runs/min"),
            Row("runs per minute, 2 workers", two, None, "runs/min"),
            Row("scaling 2 workers / 1 worker (ideal 2)", two / one, None, "×"),
            Row("runs per minute per core, 1 worker", one, None, "runs/min"),
            Row("runs per minute per core, 2 workers", two / 2, None, "runs/min"),
            Row(
                "runs per minute, Ray, 2 workers",
                ray if ray is not None else math.nan,
                None,
                "runs/min",
                note=ray_note,
            ),
            Row(
                "1,000-run guide-dog sweep on 2 local workers",
                minutes_1000,
                None,
                "min",
                note=f"extrapolated: {GUIDE_DOG_SECONDS:g} s runs from {DURATION:g} s runs",
            ),
            Row(
                "1,000-run guide-dog sweep on 2 free cores (workers' CPU time)",
                free_1000,
                None,
                "min",
                note="extrapolated from the 2-worker sweep's CPU per run",
            ),
            Row("workers' CPU time per run, 1 worker", cpu1, None, "s"),
            Row("workers' CPU time per run, 2 workers", cpu2, None, "s"),
            Row("worker busy fraction, 1 worker", busy1, None, ""),
            Row("worker busy fraction, 2 workers", busy2, None, ""),
            Row("mean wall time of one run, 1 worker", run1, None, "s"),
            Row(
                "mean wall time of one run, 2 workers",
                run2,
                None,
                "s",
                note="longer: the runs got less CPU (machine load)" if run2 > 1.2 * run1 else "",
            ),
        ],
    )
    check_target(
        f"sweep scaling close to linear (2 workers ≥ {SCALING_TARGET:g}× 1 worker)",
        f"{two / one:.2f}× ({one:.0f} → {two:.0f} runs/min, load {load:.1f} before)",
        two / one >= SCALING_TARGET,
        measure="scaling 2 workers / 1 worker (ideal 2)",
    )


if __name__ == "__main__":
    main()
