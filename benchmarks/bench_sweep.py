"""Sweep throughput: runs per minute of the local process pool on 1 and 2 workers.

The same small sweep (``RUNS`` short guide-dog runs of ``DURATION`` simulated seconds with
one random fault each) runs once per worker count into a fresh results file; the time
includes starting the pool (the ``spawn`` workers import the package), as a real sweep
pays it too. The ratio 2-worker / 1-worker throughput is the scaling (ideal 2.0 on two
free cores; the shared CI machine is noisy, so it is one measurement, not a median).
Ray is not timed here (its start-up dominates a sweep this small); see docs/studies.md.

On a shared machine the ratio also measures how much CPU the others leave; the *worker
busy fraction* (sum of the runs' own wall times / (workers × sweep wall time)) separates
the two: near 1 means the pool keeps every worker busy and the backend is not the
bottleneck, whatever the machine's load (printed beside it). The mean wall time of one run
on 2 workers against 1 worker shows the rest: when it grows, the runs themselves got less
CPU (other jobs on the machine), not the pool that lost time.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from benchmarks._harness import Row, check_target, pick, print_table
from intelligent_lead.studies.backends import LocalBackend, SweepProgress, run_sweep
from intelligent_lead.studies.spec import parse_spec
from intelligent_lead.studies.store import ResultStore

RUNS = 12
DURATION = 2.0
SCALING_TARGET = 1.6
"""Our reading of "close to linear" on 2 workers: at least 80 % parallel efficiency."""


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


def runs_per_minute(workers: int) -> tuple[float, float, float]:
    """(runs/min, worker busy fraction, mean wall s per run) of one sweep on ``workers``."""
    spec = parse_spec(_spec())
    busy: list[float] = []

    def progress(p: SweepProgress) -> None:
        if p.last is not None:
            busy.append(p.last.wall_time)

    with tempfile.TemporaryDirectory() as tmp, ResultStore(Path(tmp) / "bench.sqlite") as store:
        t0 = time.perf_counter()
        final = run_sweep(spec, store, LocalBackend(workers), progress=progress)
        wall = time.perf_counter() - t0
    if final.errors:
        raise RuntimeError(f"{final.errors} benchmark runs failed")
    mean_run = sum(busy) / len(busy) if busy else float("nan")
    return 60.0 * final.stored / wall, sum(busy) / (workers * wall), mean_run


def main() -> None:
    """Print runs/min on 1 and 2 workers and their ratio; check the scaling."""
    load = os.getloadavg()[0]
    one, busy1, run1 = runs_per_minute(1)
    two, busy2, run2 = runs_per_minute(2)
    print_table(
        f"sweep throughput ({_runs()} guide-dog runs of {DURATION} s, local process pool, "
        f"{os.cpu_count()} CPUs, load {load:.1f} before)",
        [
            Row("runs per minute, 1 worker", one, None, "runs/min"),
            Row("runs per minute, 2 workers", two, None, "runs/min"),
            Row("scaling 2 workers / 1 worker (ideal 2)", two / one, None, "×"),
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
