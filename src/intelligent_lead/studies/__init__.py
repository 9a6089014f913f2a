"""Parameter sweeps over the closed-loop simulation.

* :mod:`.spec` — sweep specs (TOML) and their deterministic expansion into runs;
* :mod:`.runner` — one run as a pure function ``run_one(RunSpec) -> RunResult``;
* :mod:`.store` — the SQLite result store (one row per run, resumable);
* :mod:`.backends` — local process pool and Ray, and :func:`~.backends.run_sweep`;
* :mod:`.report` and :mod:`.plots` — the sweep report.

See ``docs/studies.md``. The robustness study is
:mod:`intelligent_lead.experiments.robustness`.
"""

__all__ = [
    "backends",
    "plots",
    "report",
    "runner",
    "spec",
    "store",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
