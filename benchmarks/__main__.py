"""Run the benchmarks: ``python -m benchmarks [--list] [--quick] [--json OUT] [NAME ...]``.

Every ``bench_*.py`` module beside this file is a benchmark with a ``main() -> None`` that
prints its table(s) through ``benchmarks._harness``. Without names all run, in turn, and a
summary of every peer ratio and every stated target (PASS / MISS / n/a) ends the output.
A NAME selects the module ``bench_NAME`` exactly when there is one, otherwise every module
whose name contains it (``lead`` → ``bench_lead``; ``lead_`` → ``bench_lead_ekf``).
``--quick`` (or ``ILEAD_BENCH_QUICK=1``) runs fewer repeats and shorter simulations.
``--json OUT`` (or ``--json=OUT``) also writes every table row and target to OUT as a JSON
list of objects (``benchmark``, ``measure``, ``ours``, ``peer``, ``ratio``, ``unit``,
``target``, ``status``), atomically, after the run.
numpy's BLAS is limited to one thread (``OPENBLAS_NUM_THREADS=1`` etc., unless set).
A benchmark that raises is reported in the summary and the others still run; the exit
status is 1 then, otherwise 0 (a MISSed target is a result, not a failure).
"""

from __future__ import annotations

import datetime
import importlib
import importlib.util
import os
import pkgutil
import platform
import sys
import time
import traceback
from pathlib import Path

from benchmarks import _harness


def available() -> list[str]:
    """Names (without the ``bench_`` prefix) of the benchmark modules, sorted."""
    here = Path(__file__).parent
    mods = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    return [m.removeprefix("bench_") for m in mods]


def select(names: list[str], wanted: list[str]) -> list[str]:
    """The benchmarks that ``wanted`` names (exact name first, else substring matches)."""
    if not wanted:
        return names
    chosen: list[str] = []
    for w in wanted:
        w = w.removeprefix("bench_")
        hits = [w] if w in names else [n for n in names if w in n]
        if not hits:
            raise LookupError(f"no benchmark matches {w!r}; --list shows them: {', '.join(names)}")
        chosen += [h for h in hits if h not in chosen]
    return chosen


def _first_doc_line(name: str) -> str:
    spec = importlib.util.find_spec(f"benchmarks.bench_{name}")
    if spec is None or spec.origin is None:
        return ""
    text = Path(spec.origin).read_text(encoding="utf-8")
    for quote in ('"""', "'''"):
        if text.lstrip().startswith(quote):
            return text.lstrip()[3:].split("\n", 1)[0].strip()
    return ""


def _header() -> None:
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"# intelligent-lead benchmarks, {now}")
    print(
        f"machine: {platform.machine()} {os.cpu_count()} CPUs, load average {load}; "
        f"Python {platform.python_version()}; numpy "
        f"{_harness.version('numpy')}; BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"quick mode {'on' if _harness.quick() else 'off'}"
    )


def _parse(argv: list[str]) -> tuple[list[str], set[str], Path | None]:
    """(names, flags, JSON path) from the command line; raises ValueError on bad usage."""
    args: list[str] = []
    flags: set[str] = set()
    json_out: Path | None = None
    it = iter(argv)
    for a in it:
        if a == "--json":
            value = next(it, None)
            if value is None or value.startswith("-"):
                raise ValueError("--json needs a file name (--json OUT)")
            json_out = Path(value)
        elif a.startswith("--json="):
            json_out = Path(a.removeprefix("--json="))
        elif a.startswith("-"):
            flags.add(a)
        else:
            args.append(a)
    unknown = flags - {"--list", "--quick", "--help", "-h"}
    if unknown:
        raise ValueError(f"unknown option(s): {' '.join(sorted(unknown))}")
    if json_out is not None:
        if not str(json_out) or json_out.is_dir():
            raise ValueError(f"--json {json_out}: not a file name")
        if not (json_out.parent if str(json_out.parent) else Path(".")).is_dir():
            raise ValueError(f"--json {json_out}: folder {json_out.parent} does not exist")
    return args, flags, json_out


def main(argv: list[str]) -> int:
    """Run the selected benchmarks and print the summary; returns the exit status."""
    try:
        args, flags, json_out = _parse(argv)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if "--help" in flags or "-h" in flags:
        print(__doc__)
        return 0
    names = available()
    if "--list" in flags:
        for n in names:
            print(f"{n:12s} {_first_doc_line(n)}")
        return 0
    if "--quick" in flags:
        os.environ[_harness.QUICK_ENV] = "1"
    _harness.single_thread()
    try:
        chosen = select(names, args)
    except LookupError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    _header()
    failed = False
    t_all = time.perf_counter()
    for name in chosen:
        _harness.begin(name)
        t0 = time.perf_counter()
        print(f"\n=== {name} ===", flush=True)
        try:
            module = importlib.import_module(f"benchmarks.bench_{name}")
            module.main()
        except Exception as exc:  # a crash is reported, the other benchmarks still run
            failed = True
            traceback.print_exc()
            _harness.record_failure(name, f"{type(exc).__name__}: {exc}")
        print(f"({name}: {time.perf_counter() - t0:.0f} s)", flush=True)
    _harness.begin("")
    _harness.print_summary()
    print(f"total {time.perf_counter() - t_all:.0f} s")
    if json_out is not None:
        _harness.write_json(json_out)
        print(f"JSON: {json_out} ({len(_harness.json_rows())} rows)")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
