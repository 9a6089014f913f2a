"""``report.md``: the numbers of a run beside the thesis's, the targets, the figures and
what differs.

Works on the JSON documents of :func:`intelligent_lead.report.summary.run_document` (so a
report can be rewritten from ``metrics.json`` alone) plus figure paths and the
experiment's notes. Numbers are printed with four decimals, as the thesis prints them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from intelligent_lead.report.reference import DESIRED_DISTANCE, ThesisReference

__all__ = [
    "difference_notes",
    "experiment_markdown",
    "failed_targets",
    "fmt",
    "markdown_table",
]


def fmt(value: object, digits: int = 4) -> str:
    """A number for a table: fixed decimals (tiny values in e-notation), "–" for None/NaN,
    yes/no for booleans."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "–"
        if value != 0.0 and abs(value) < 10.0 ** (-digits + 1):
            return f"{value:.2e}"  # thresholds such as 1e-5 m³ would print as 0.0000
        return f"{value:.{digits}f}"
    return str(value)


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table (``|`` inside cells escaped)."""
    head = "| " + " | ".join(_cell(h) for h in headers) + " |"
    rule = "|" + "|".join("---" for _ in headers) + "|"
    body = ["| " + " | ".join(_cell(fmt(c)) for c in row) + " |" for row in rows]
    return "\n".join([head, rule, *body])


def _cell(text: str) -> str:
    """A table cell: a literal ``|`` (as in ∫|O_S| dt) escaped so it does not split it."""
    return text.replace("|", "\\|")


def _get(doc: Mapping[str, Any], *keys: str) -> Any:
    value: Any = doc
    for key in keys:
        if not isinstance(value, Mapping):
            return None
        value = value.get(key)
    return value


def _results_table(doc: Mapping[str, Any], reference: ThesisReference | None) -> str:
    thesis = reference.distance if reference is not None else None
    rows: list[list[object]] = []

    def tval(name: str) -> object:
        if thesis is None:
            return None
        v = getattr(thesis, name)
        return None if not math.isfinite(v) else v

    if doc.get("user_distance") is not None:
        for name in ("mean", "max", "min", "std"):
            rows.append(
                [
                    f"user distance {name} (true), m",
                    _get(doc, "user_distance", name),
                    tval(name) if name != "std" else None,
                ]
            )
        if thesis is not None and math.isfinite(thesis.max):
            rows.append(
                [
                    "user distance max − min, m",
                    _spread(doc.get("user_distance")),
                    thesis.spread,
                ]
            )
        for name in ("mean", "max", "min"):
            rows.append(
                [f"O_D {name} (estimated), m", _get(doc, "user_distance_estimated", name), None]
            )
        rows.append(["O_D − truth, mean, m", _get(doc, "user_distance_error", "mean"), None])
        rows.append(["O_D − truth, RMS, m", _get(doc, "user_distance_error", "rms"), None])
        rows.append(["fused wrist error, RMS, m", _get(doc, "wrist_error", "rms"), None])
        rows.append(["user effort ∫|O_S| dt, m·s", _get(doc, "user_effort", "speed_command"), None])
        rows.append(
            ["user effort ∫|O_T| dt, rad·s", _get(doc, "user_effort", "turn_command"), None]
        )
    rows.append(["robot collisions", _get(doc, "collisions", "robot"), 0])
    rows.append(["user collisions", _get(doc, "collisions", "user"), 0])
    rows.append(["robot min clearance, m", _get(doc, "clearance", "robot_min"), None])
    rows.append(["user min clearance, m", _get(doc, "clearance", "user_min"), None])
    rows.append(["path length, m", _get(doc, "path", "length"), None])
    rows.append(["heading change ∫|ω| dt, rad", _get(doc, "path", "heading_change"), None])
    rows.append(["mean |dω/dt|, rad/s²", _get(doc, "path", "mean_angular_acceleration"), None])
    rows.append(["goal error (last waypoint), m", doc.get("goal_error"), None])
    rows.append(["time under a safety stop, s", _get(doc, "safety", "stop_time"), None])
    rows.append(["fraction of the run under a safety stop", doc.get("stop_time_fraction"), None])
    rows.append(["route fraction covered", doc.get("route_fraction_covered"), None])
    rows.append(["longest stall (no progress along the route), s", doc.get("longest_stall"), None])
    rows.append(["finished (natural end)", doc.get("finished"), None])
    rows.append(["localisation error RMS, m", _get(doc, "localisation_error", "rms"), None])
    return markdown_table(["quantity", "ours", "thesis"], rows)


def _spread(stats: object) -> float | None:
    if not isinstance(stats, Mapping):
        return None
    hi, lo = stats.get("max"), stats.get("min")
    if hi is None or lo is None:
        return None
    return float(hi) - float(lo)


def _waypoint_table(doc: Mapping[str, Any]) -> str:
    rows = [
        [
            f"P{w['index'] + 1}",
            f"({w['x']:.2f}, {w['y']:.2f})",
            w.get("visit_reached"),
            w.get("visit_error"),
            w.get("visit_closest_time"),
            w["reached"],
            w["time"],
            w["error"],
        ]
        for w in doc.get("waypoints") or []
    ]
    return markdown_table(
        [
            "waypoint",
            "(x, y) m",
            "this visit ≤ radius",
            "this visit's error m",
            "at s",
            "reached ≤ radius (any later visit)",
            "time s",
            "error m (to the run's end)",
        ],
        rows,
    )


def _run_documents(doc: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """The documents of every run of the experiment (5.2 has two; most have one)."""
    runs = doc.get("runs")
    if isinstance(runs, Sequence) and len(runs) > 1:
        return [r for r in runs if isinstance(r, Mapping)]
    return [doc]


def _target_cells(check: Mapping[str, Any]) -> list[Any]:
    return [
        check["name"],
        check["description"],
        check["value"],
        check["limit"],
        "PASS" if check["passed"] else "FAIL",
    ]


def _targets_table(doc: Mapping[str, Any]) -> str:
    headers = ["target", "criterion", "value", "limit", "result"]
    runs = _run_documents(doc)
    if len(runs) == 1:
        return markdown_table(headers, [_target_cells(c) for c in doc.get("targets") or []])
    # every run is judged (a second run's miss must not hide behind the first's pass)
    multi = [
        [f"run {k + 1} (seed {r.get('seed')})", *_target_cells(c)]
        for k, r in enumerate(runs)
        for c in r.get("targets") or []
    ]
    return markdown_table(["run", *headers], multi)


def failed_targets(doc: Mapping[str, Any]) -> list[str]:
    """Names of the targets missed, by run where the experiment has several."""
    runs = _run_documents(doc)
    failed: list[str] = []
    for k, r in enumerate(runs):
        for c in r.get("targets") or []:
            if not c["passed"]:
                failed.append(c["name"] if len(runs) == 1 else f"{c['name']} (run {k + 1})")
    return failed


def difference_notes(doc: Mapping[str, Any], reference: ThesisReference | None) -> list[str]:
    """Automatic remarks on where our numbers differ from the thesis's."""
    notes: list[str] = []
    thesis = reference.distance if reference is not None else None
    d = doc.get("user_distance")
    if thesis is not None and isinstance(d, Mapping) and d.get("mean") is not None:
        diff = float(d["mean"]) - thesis.mean
        notes.append(
            f"Mean user distance {float(d['mean']):.4f} m against the thesis's "
            f"{thesis.mean:.4f} m ({diff:+.4f} m); the controller's set-point is "
            f"{float(doc.get('desired_distance', DESIRED_DISTANCE)):g} m."
        )
        spread = _spread(d)
        if spread is not None and math.isfinite(thesis.max):
            notes.append(
                f"Spread max − min {spread:.4f} m against {thesis.spread:.4f} m "
                f"({'narrower' if spread <= thesis.spread else 'wider'})."
            )
    err = doc.get("user_distance_error")
    if isinstance(err, Mapping) and err.get("rms") is not None:
        notes.append(
            f"The distances above are the simulator's truth; the robot controlled on its own "
            f"estimate O_D, which differed from the truth by {float(err['rms']):.4f} m RMS."
        )
    if not doc.get("finished", True):
        notes.append(
            f"The run did not finish its goal: it stopped at the duration limit after "
            f"{float(doc.get('duration', 0.0)):.1f} s (stop reason '{doc.get('stop_reason')}')."
        )
    failed = failed_targets(doc)
    if failed:
        notes.append("Targets not met: " + ", ".join(failed) + ".")
    return notes


def experiment_markdown(
    title: str,
    doc: Mapping[str, Any],
    reference: ThesisReference | None,
    figures: Sequence[tuple[str, Path]],
    notes: Sequence[str],
    *,
    base: Path,
    extra_sections: Sequence[tuple[str, str]] = (),
) -> str:
    """The Markdown report of one experiment.

    Args:
        title: heading.
        doc: the experiment's ``metrics.json`` object (its primary run).
        reference: the thesis's numbers and claim (None: none printed).
        figures: (caption, png path) to embed.
        notes: set-up differences stated by the experiment definition.
        base: directory the report is written to (figure links are relative to it).
        extra_sections: (heading, Markdown body) appended before the differences.
    """
    lines = [f"# {title}", ""]
    if reference is not None:
        lines += [
            f"Thesis §{reference.section}, figures {', '.join(reference.figures)}. "
            f"Thesis result: {reference.claim}",
            "",
        ]
    rtf = doc.get("real_time_factor")
    lines += [
        f"Experiment `{doc.get('experiment')}` · scenario `{doc.get('scenario')}` · mode "
        f"`{doc.get('mode')}` · seed {doc.get('seed')} · {fmt(doc.get('duration'), 1)} s "
        f"simulated in {fmt(doc.get('wall_time'), 1)} s wall "
        f"({fmt(rtf, 2)}× real time) · ended by: {doc.get('stop_reason')}.",
        "",
        "## Results beside the thesis",
        "",
        _results_table(doc, reference),
        "",
    ]
    if doc.get("waypoints"):
        lines += ["## Waypoints", "", _waypoint_table(doc), ""]
    gate = doc.get("gate")
    if doc.get("gestures") and isinstance(gate, Mapping):
        lines += [
            "## Gate correctness (§5.1)",
            "",
            markdown_table(
                ["quantity", "value"],
                [
                    ["outputs", gate.get("samples")],
                    ["gated outputs", gate.get("gated_samples")],
                    ["gated outputs with O_S = O_T = 0", gate.get("gated_zero_fraction")],
                    ["outputs with a valid O_D", gate.get("distance_valid_fraction")],
                ],
            ),
            "",
            markdown_table(
                [
                    "gesture",
                    "window s",
                    "expected",
                    "mean O_S m",
                    "mean O_T rad",
                    "gate open",
                    "result",
                ],
                [
                    [
                        g["label"],
                        f"{g['start']:.1f}–{g['end']:.1f}",
                        g["expect"],
                        g["mean_speed_command"],
                        g["mean_turn_command"],
                        g["gate_open_fraction"],
                        "PASS" if g["passed"] else "FAIL",
                    ]
                    for g in doc.get("gestures") or []
                ],
            ),
            "",
        ]
    lines += ["## Targets", "", _targets_table(doc), ""]
    for heading, body in extra_sections:
        lines += [f"## {heading}", "", body, ""]
    if figures:
        lines += ["## Figures", ""]
        for caption, path in figures:
            rel = path.relative_to(base) if path.is_relative_to(base) else path
            lines += [f"![{caption}]({rel.as_posix()})", "", f"*{caption}*", ""]
    lines += ["## What differs from the thesis and why", ""]
    for note in [*notes, *difference_notes(doc, reference)]:
        lines.append(f"- {note}")
    lines.append("")
    return "\n".join(lines)
