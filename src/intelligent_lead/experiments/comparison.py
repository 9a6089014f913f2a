"""``ilead run all``: every chapter-5 experiment and the comparison of thesis §5.6.

Each experiment runs into ``DIR/<name>/``; ``DIR`` gets the comparison figure (Fig. 5.13:
the inputs each drive mode uses, from :data:`~intelligent_lead.runtime.system.MODE_INPUTS`,
and the four tracks side by side), a ``metrics.json`` holding every experiment's document
under ``experiments`` and a ``report.md`` with the table of our numbers beside the thesis's.
"""

from __future__ import annotations

import time
from dataclasses import replace

from intelligent_lead.atomic import write_text_atomic
from intelligent_lead.experiments.definitions import DEFINITIONS
from intelligent_lead.experiments.result import ExperimentRequest, ExperimentResult, write_json
from intelligent_lead.experiments.single import prepare_out_dir, run_single
from intelligent_lead.messages import DriveMode
from intelligent_lead.report.markdown import fmt, markdown_table
from intelligent_lead.report.metrics import SCHEMA_VERSION
from intelligent_lead.report.plots import TrackSet, plot_comparison
from intelligent_lead.report.reference import THESIS
from intelligent_lead.runtime.system import MODE_INPUTS

__all__ = ["COMPARED", "run_all"]

COMPARED = ("obstacle-avoidance", "joystick", "collaboration", "guide-dog")
"""The four drive-mode experiments of Fig. 5.13, in the thesis's order."""

_ORDER = ("sensor-outputs", *COMPARED)


def _inputs_table() -> dict[str, dict[str, bool]]:
    out: dict[str, dict[str, bool]] = {}
    for name in COMPARED:
        mode = DEFINITIONS[name].mode
        assert mode is not None
        use = MODE_INPUTS[mode]
        out[name] = {
            "VFH+": use.vfh,
            "pose": use.pose,
            "O_D": use.lead,
            "O_S / O_T": use.commands,
        }
    return out


def run_all(request: ExperimentRequest) -> ExperimentResult:
    """Run the five experiments into subdirectories and write the comparison."""
    wall0 = time.perf_counter()
    out = prepare_out_dir(request.out_dir)
    children: list[ExperimentResult] = []
    for name in _ORDER:
        child = run_single(DEFINITIONS[name], replace(request, out_dir=out / name))
        children.append(child)
    by_name = {c.name: c for c in children}
    panels = []
    for name in COMPARED:
        run = by_name[name].runs[0]
        mode = run.mode
        tracks = [TrackSet(run.trace.robot_x, run.trace.robot_y, "robot")]
        if run.trace.has_user:
            tracks.append(TrackSet(run.trace.user_x, run.trace.user_y, "user", ":"))
        panels.append(
            (
                f"{name} ({mode.value})",
                run.scenario.world,
                tracks,
                list(run.metrics.context.waypoints),
            )
        )
    fig = plot_comparison(_inputs_table(), panels, out / "fig_5_13_comparison.png")
    rows = []
    for name in _ORDER:
        doc = by_name[name].document
        ref = THESIS.get(name)
        d = doc.get("user_distance")
        dd = d if isinstance(d, dict) else {}
        th = ref.distance if ref is not None else None
        rows.append(
            [
                name,
                dd.get("mean"),
                th.mean if th is not None else None,
                dd.get("max"),
                th.max if th is not None else None,
                dd.get("min"),
                th.min if th is not None else None,
                doc.get("goal_error"),
                doc.get("finished"),
                doc.get("stop_time_fraction"),
                doc.get("route_fraction_covered"),
                _effort(doc),
                f"{_get_int(doc, 'robot')}/{_get_int(doc, 'user')}",
                "yes" if doc.get("targets_passed") else "no",
            ]
        )
    table = markdown_table(
        [
            "experiment",
            "mean m",
            "thesis",
            "max m",
            "thesis",
            "min m",
            "thesis",
            "goal error m",
            "finished",
            "stop fraction",
            "route covered",
            "effort ∫|O_S|+∫|O_T|",
            "collisions r/u",
            "targets met",
        ],
        rows,
    )
    effort_note = _effort_claim(by_name)
    lines = [
        "# Chapter 5 of the thesis, reproduced in simulation",
        "",
        "Our numbers (true user distance, m) beside the thesis's (its O_D). Each experiment's "
        "own report holds every number, its figures and what differs.",
        "",
        table,
        "",
        effort_note,
        "",
        "## Inputs used and tracks (thesis Fig. 5.13)",
        "",
        f"![Fig. 5.13]({fig.name})",
        "",
        "## Experiments",
        "",
        *[f"- [{n}]({n}/report.md)" for n in _ORDER],
        "",
    ]
    write_text_atomic(out / "report.md", "\n".join(lines), encoding="utf-8")
    document: dict[str, object] = {
        "schema_version": SCHEMA_VERSION,
        "experiment": "all",
        "experiments": {c.name: c.document for c in children},
        "collisions": {
            "robot": sum(c.collisions[0] for c in children),
            "user": sum(c.collisions[1] for c in children),
        },
        "targets_passed": all(bool(c.document.get("targets_passed")) for c in children),
        "duration": sum(_number(c.document.get("duration")) for c in children),
        "wall_time": time.perf_counter() - wall0,
        "inputs": _inputs_table(),
    }
    write_json(out / "metrics.json", document)
    summary = tuple(
        (
            c.name,
            "; ".join(
                f"{k}: {v}"
                for k, v in c.summary
                if k in ("distance mean/max/min", "collisions robot / user", "targets")
            ),
        )
        for c in children
    )
    return ExperimentResult(
        name="all",
        out_dir=out,
        document=document,
        children=tuple(children),
        files=tuple(sorted(out.iterdir())),
        wall_time=time.perf_counter() - wall0,
        summary=summary,
    )


def _number(value: object) -> float:
    return float(value) if isinstance(value, int | float) else 0.0


def _get_int(doc: dict[str, object], key: str) -> int:
    c = doc.get("collisions")
    return int(c.get(key, 0)) if isinstance(c, dict) else 0


def _effort(doc: dict[str, object]) -> float | None:
    e = doc.get("user_effort")
    if not isinstance(e, dict) or e.get("speed_command") is None:
        return None
    return float(e["speed_command"]) + float(e["turn_command"] or 0.0)


def _effort_claim(by_name: dict[str, ExperimentResult]) -> str:
    """The thesis's §5.4 claim (collaboration needs less command effort than joystick),
    per second of run so that different durations compare."""
    rates = {}
    unfinished = [
        n for n in ("joystick", "collaboration") if not by_name[n].document.get("finished")
    ]
    if unfinished:
        # a parked robot needs no commands: effort of a stalled run compares nothing
        return (
            "Command effort is not compared: "
            + ", ".join(unfinished)
            + " did not reach its natural end (see its report)."
        )
    for name in ("joystick", "collaboration"):
        doc = by_name[name].document
        effort = _effort(doc)
        duration = _number(doc.get("duration"))
        if effort is not None and duration > 0:
            rates[name] = effort / duration
    if len(rates) < 2:
        return ""
    less = rates["collaboration"] < rates["joystick"]
    return (
        f"Command effort per second (∫|O_S| + ∫|O_T| over the run's duration): joystick "
        f"{fmt(rates['joystick'])}, collaboration {fmt(rates['collaboration'])} — the thesis's "
        f"claim that collaboration needs less effort {'holds' if less else 'does not hold'} "
        f"here. Mode used by each: "
        + ", ".join(f"{n} = {DEFINITIONS[n].mode or DriveMode.AUTONOMOUS}" for n in rates)
        + "."
    )
