"""Figures of a sweep report: drawn by :func:`intelligent_lead.report.plots.plot_sweep`
(``draw_all`` is that function under the name this module has always given it)."""

from __future__ import annotations

from intelligent_lead.report.plots import plot_sweep as draw_all

__all__ = ["draw_all"]
