"""Shared timing and reporting for the benchmarks.

Timings are medians over repeats (the machine is shared and noisy); each comparison is
printed as ours, the peer's, and their ratio peer/ours, measured side by side in one
process. Every table printed and every target checked is also collected here, so that
``python -m benchmarks`` can end with one summary of all ratios and all targets.

Quick mode (``ILEAD_BENCH_QUICK=1`` or ``python -m benchmarks --quick``) asks each
benchmark for fewer repeats and shorter runs; the tables say so in their title.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import io
import json
import math
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

QUICK_ENV = "ILEAD_BENCH_QUICK"
"""Environment variable: ``1`` selects the quick (fewer repeats, shorter runs) mode."""
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""BLAS/OpenMP thread limits the runner sets to 1 (unless already set) before numpy loads."""


def single_thread() -> None:
    """Limit numpy's BLAS to one thread (call before numpy is imported).

    Every figure is then a one-core figure (the issue's targets are stated per core), and
    a peer's small-matrix BLAS calls cannot spin a second thread on the shared machine:
    measured with ir-sim 2.12, OpenBLAS threads doubled its CPU time and slowed its wall
    time by 10-15 %.
    """
    for var in THREAD_ENV:
        os.environ.setdefault(var, "1")


@dataclass(frozen=True)
class Row:
    """One line of a benchmark table.

    ``peer`` is None when the peer is missing (or when the row has no peer at all; then
    ``peer_name`` is empty); ``ratio`` is peer / ours. For times and errors a ratio above
    1 means ours is faster / more accurate; for rows with ``higher_better`` (rates,
    real-time factors) a ratio below 1 favours ours.
    """

    name: str
    ours: float
    peer: float | None
    unit: str
    peer_name: str = ""
    note: str = ""
    higher_better: bool = False

    @property
    def ratio(self) -> float | None:
        """peer / ours (bigger is better for us for times and errors); None without a peer."""
        if self.peer is None or self.ours == 0:
            return None
        return self.peer / self.ours


@dataclass(frozen=True)
class Target:
    """One stated target and whether this run met it (None: could not be judged)."""

    benchmark: str
    target: str
    measured: str
    passed: bool | None
    measure: str = ""
    """The table row (its ``measure`` name) the target is judged on; empty when none."""


_TABLES: list[tuple[str, list[Row]]] = []
_TARGETS: list[Target] = []
_current = [""]


def quick() -> bool:
    """True in quick mode (``ILEAD_BENCH_QUICK=1``)."""
    return os.environ.get(QUICK_ENV, "") not in ("", "0")


def pick(full: int | float, fast: int | float) -> int | float:
    """``fast`` in quick mode, ``full`` otherwise (repeat counts, simulated durations)."""
    return fast if quick() else full


def begin(benchmark: str) -> None:
    """Name the benchmark whose tables and targets are recorded next (used by the runner)."""
    _current[0] = benchmark


def median_time(fn: Callable[[], object], repeat: int = 7, number: int = 1) -> float:
    """Median wall time of ``number`` calls of ``fn``, per call, in seconds.

    In quick mode ``repeat`` is capped at 3.
    """
    if quick():
        repeat = min(repeat, 3)
    fn()  # warm-up: imports, caches, JIT
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - start) / number)
    return statistics.median(samples)


def interleaved_medians(
    fns: dict[str, Callable[[], object]], repeat: int = 7, clock: str = "cpu"
) -> dict[str, float]:
    """Median seconds per call of each function, the repeats taken in turn (round robin).

    Ours and the peer's are then timed under the same background load of the shared
    machine, so their ratio moves much less than when one is timed after the other.
    ``clock`` is ``"cpu"`` (``time.process_time``) or ``"wall"`` (``time.perf_counter``).
    In quick mode ``repeat`` is capped at 3.
    """
    if quick():
        repeat = min(repeat, 3)
    tick = time.process_time if clock == "cpu" else time.perf_counter
    for fn in fns.values():
        fn()  # warm-up
    samples: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            start = tick()
            fn()
            samples[name].append(tick() - start)
    return {name: statistics.median(v) for name, v in samples.items()}


def have(module: str) -> bool:
    """True when ``module`` can be imported (a missing peer is reported, not faked)."""
    try:
        # a dotted name imports its parents; ir-sim prints on import
        with contextlib.redirect_stdout(io.StringIO()):
            return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def version(module: str) -> str:
    """``module``'s ``__version__`` (empty when it has none or is missing)."""
    if not have(module):
        return ""
    with contextlib.redirect_stdout(io.StringIO()):  # ir-sim prints on import
        mod = importlib.import_module(module)
    return str(getattr(mod, "__version__", ""))


def _fmt(value: float | None) -> str:
    return "missing" if value is None else f"{value:.4g}"


def _ratio(r: Row) -> str:
    ratio = r.ratio
    if ratio is None:
        return ""
    return f"{ratio:.2f}" if abs(ratio) < 1000 else f"{ratio:.2e}"


def print_table(title: str, rows: list[Row]) -> None:
    """Print rows as an aligned table with the ratio peer/ours, and record them."""
    if quick():
        title += " [quick]"
    _TABLES.append((f"{_current[0]}: {title}" if _current[0] else title, rows))
    print(f"\n## {title}")
    print(f"{'measure':46s} {'ours':>11s} {'peer':>11s} {'peer/ours':>9s}  {'unit':8s} peer")
    for r in rows:
        peer = "" if r.peer is None and not r.peer_name else _fmt(r.peer)
        ratio = _ratio(r)
        line = f"{r.name:46s} {r.ours:11.4g} {peer:>11s} {ratio:>9s}  {r.unit:8s}"
        note = f"{r.note} (higher is better)".strip() if r.higher_better and r.peer_name else r.note
        print(f"{line} {r.peer_name} {note}".rstrip())


def check_target(target: str, measured: str, passed: bool | None, measure: str = "") -> None:
    """Record (and print) one stated target: PASS, MISS, or n/a when it cannot be judged.

    ``measure`` names the table row (of the same benchmark) the target is judged on; the
    JSON output then carries the target and its status on that row.
    """
    t = Target(_current[0], target, measured, passed, measure)
    _TARGETS.append(t)
    print(f"target: {target}: {measured} -> {_verdict(passed)}")


def _verdict(passed: bool | None) -> str:
    return "n/a" if passed is None else ("PASS" if passed else "MISS")


def record_failure(benchmark: str, error: str) -> None:
    """Record a benchmark that raised (reported in the summary, never hidden)."""
    _TARGETS.append(Target(benchmark, "benchmark runs", f"raised {error}", False))


def print_summary() -> None:
    """Print every recorded ratio and every target with PASS / MISS / n/a."""
    print("\n# Summary: every peer comparison (ratio = peer / ours)")
    print(f"{'benchmark':11s} {'measure':46s} {'ours':>11s} {'peer':>11s} {'ratio':>7s}  peer")
    for title, rows in _TABLES:
        bench = title.split(":", 1)[0]
        for r in rows:
            if not r.peer_name:
                continue
            ratio = _ratio(r)
            line = f"{bench:11s} {r.name:46s} {r.ours:11.4g} {_fmt(r.peer):>11s} {ratio:>7s}"
            better = " (higher is better)" if r.higher_better else ""
            print(f"{line}  {r.unit} vs {r.peer_name}{better}")
    print("\n# Summary: targets")
    for t in _TARGETS:
        print(f"{_verdict(t.passed):5s} {t.benchmark:11s} {t.target}: {t.measured}")
    n_pass = sum(t.passed is True for t in _TARGETS)
    n_miss = sum(t.passed is False for t in _TARGETS)
    n_na = sum(t.passed is None for t in _TARGETS)
    print(f"{n_pass} PASS, {n_miss} MISS, {n_na} n/a (a missing peer)")


def _number(value: float | None) -> float | None:
    """A JSON-safe number: None for a missing value, NaN or infinity."""
    if value is None or not math.isfinite(value):
        return None
    return float(value)


def json_rows() -> list[dict[str, object]]:
    """Every recorded table row and target as plain objects (the ``--json`` output).

    One object per table row with ``benchmark``, ``measure``, ``ours``, ``peer``,
    ``ratio`` (peer / ours), ``unit``, ``target`` (the target's text, null when none) and
    ``status`` (``PASS``, ``MISS``, or ``n/a`` for a row without a target or a target that
    could not be judged), plus ``peer_name``, ``note``, ``higher_better``, ``table`` and
    ``measured``. A row judged by several targets appears once per target; a target linked
    to no row (or a benchmark that raised) is an object of its own whose ``measure`` is the
    target's text and whose numbers are null.
    """
    out: list[dict[str, object]] = []
    linked: set[int] = set()
    for title, rows in _TABLES:
        bench, _, table = title.partition(": ")
        if not table:
            bench, table = "", title
        for r in rows:
            base: dict[str, object] = {
                "benchmark": bench,
                "measure": r.name,
                "ours": _number(r.ours),
                "peer": _number(r.peer),
                "ratio": _number(r.ratio),
                "unit": r.unit,
                "peer_name": r.peer_name,
                "note": r.note,
                "higher_better": r.higher_better,
                "table": table,
            }
            hits = [
                (i, t)
                for i, t in enumerate(_TARGETS)
                if t.measure and t.benchmark == bench and t.measure == r.name
            ]
            if not hits:
                out.append(base | {"target": None, "status": "n/a", "measured": ""})
            for i, t in hits:
                linked.add(i)
                out.append(
                    base
                    | {"target": t.target, "status": _verdict(t.passed), "measured": t.measured}
                )
    for i, t in enumerate(_TARGETS):
        if i in linked:
            continue
        out.append(
            {
                "benchmark": t.benchmark,
                "measure": t.target,
                "ours": None,
                "peer": None,
                "ratio": None,
                "unit": "",
                "peer_name": "",
                "note": "target not tied to one table row",
                "higher_better": False,
                "table": "",
                "target": t.target,
                "status": _verdict(t.passed),
                "measured": t.measured,
            }
        )
    return out


def write_json(path: Path) -> None:
    """Write :func:`json_rows` to ``path`` atomically (a temporary file, then a rename)."""
    path = Path(path)
    text = json.dumps(json_rows(), indent=2, ensure_ascii=False) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
