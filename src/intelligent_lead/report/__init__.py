"""Numbers and figures of runs: ``trace`` (per-tick arrays), ``metrics`` (pure statistics),
``summary`` (``metrics.json``), ``reference`` (the thesis's numbers and the targets),
``plots`` (the only matplotlib importer), ``markdown`` (``report.md``) and the studies'
typed results and reports: ``ablations``, ``robustness``, ``studies`` (sweeps)."""

__all__ = [
    "ablations",
    "markdown",
    "metrics",
    "plots",
    "progress",
    "reference",
    "robustness",
    "studies",
    "summary",
    "trace",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
