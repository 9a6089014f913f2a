"""Numbers and figures of runs: ``trace`` (per-tick arrays), ``metrics`` (pure statistics),
``summary`` (``metrics.json``), ``reference`` (the thesis's numbers and the targets),
``plots`` (the only matplotlib importer) and ``markdown`` (``report.md``)."""

__all__ = [
    "markdown",
    "metrics",
    "plots",
    "progress",
    "reference",
    "summary",
    "trace",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
