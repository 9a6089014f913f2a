"""``ilead navigate``: drive the simulated robot across a ROS map_server map to a goal.

A thin layer over :func:`intelligent_lead.experiments.navigate.navigate_map` (see there and
docs/navigate.md): A* waypoints on the inflated map, VFH+ and the motion controller in
AUTONOMOUS mode on a simulated laser scanner, ideal localisation, no user. Prints the
outcome; ``--json OUT`` writes ``success``, ``time``, ``path_length``, ``min_clearance``,
``collisions``, ``reason`` (and ``replans``, ``distance_to_goal``, ``final_pose``,
``planned_path``). Exit status 0 on success, 1 on a failed run, 2 on bad input.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer

from intelligent_lead.cli.typed import parse_numbers

__all__ = ["register"]


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


MAX_START_YAW_RAD = 4 * math.pi
"""Largest |yaw| of ``--start``, rad (the bound of a map origin's yaw)."""


def navigate(
    map_yaml: Path = typer.Argument(..., help="ROS map_server YAML (with its PGM/PNG image)."),
    start: str = typer.Option(..., "--start", help="Start pose X,Y,YAW (m, m, rad; world)."),
    goal: str = typer.Option(..., "--goal", help="Goal position X,Y (m; world)."),
    robot: str = typer.Option(
        "guide_robot", "--robot", help="Robot preset (guide_robot, small_robot) or TOML path."
    ),
    robot_radius: float | None = typer.Option(
        None, "--robot-radius", help="Footprint radius, m (overrides the preset)."
    ),
    max_speed: float | None = typer.Option(
        None, "--max-speed", help="Cruise/top speed, m/s (default min(0.5, preset's limit))."
    ),
    timeout: float = typer.Option(20.0, "--timeout", help="Simulated time limit, s."),
    laser_step: float = typer.Option(0.25, "--laser-step", help="Laser beam step, degrees."),
    laser_fov: float = typer.Option(270.0, "--laser-fov", help="Laser field of view, degrees."),
    laser_range: float = typer.Option(30.0, "--laser-range", help="Laser maximum range, m."),
    seed: int = typer.Option(0, "--seed", help="Simulator seed (wheel slip, laser noise)."),
    reference_length: float | None = typer.Option(
        None,
        "--reference-length",
        help="BARN score's reference path length, m (default: shortest path on the map).",
    ),
    json_out: Path | None = typer.Option(None, "--json", help="Write the result as JSON here."),
) -> None:
    """Drive from --start to --goal on MAP.yaml; exit 0 on success, 1 on failure."""
    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.experiments.navigate import (
        DEFAULT_LASER_RATE_HZ,
        make_config,
        navigate_map,
    )
    from intelligent_lead.messages import Pose2D
    from intelligent_lead.sim.sensors_laser import LaserConfig

    try:
        sx, sy, syaw = parse_numbers(start, 3, "--start")
        if abs(syaw) > MAX_START_YAW_RAD:
            # 1e308 rad is no heading: reduced modulo 2π it is rounding noise
            raise _fail(f"--start yaw must be within ±4π rad, got {syaw:g}")
        gx, gy = parse_numbers(goal, 2, "--goal")
        if not (math.isfinite(timeout) and timeout > 0):
            raise _fail(f"--timeout must be positive, got {timeout}")
        from intelligent_lead.cli.validate import check_beam_count

        check_beam_count(laser_fov, laser_step)
        if not laser_range > 0.1:
            raise _fail(f"--laser-range must be above 0.1 m, got {laser_range:g}")
        half = math.radians(laser_fov) / 2
        laser = LaserConfig(
            angle_min=-half,
            angle_max=half,
            angle_increment=math.radians(laser_step),
            range_max=laser_range,
            rate_hz=DEFAULT_LASER_RATE_HZ,
        )
        config = make_config(
            robot,
            robot_radius=robot_radius,
            max_speed=max_speed,
            timeout=timeout,
            seed=seed,
            laser=laser,
        )
        if json_out is not None:
            from intelligent_lead.cli.validate import refuse_overwriting_map

            refuse_overwriting_map(json_out, map_yaml)
        result = navigate_map(
            map_yaml, Pose2D(0.0, sx, sy, syaw), (gx, gy), config, reference_length
        )
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None
    if json_out is not None:
        from intelligent_lead.atomic import write_text_atomic

        write_text_atomic(json_out, json.dumps(result.to_json(), indent=2) + "\n")
    verdict = "success" if result.success else "failure"
    typer.echo(
        f"{verdict} ({result.reason.value}): time {result.time:.2f} s, path "
        f"{result.path_length:.2f} m, min clearance {result.min_clearance:.3f} m, "
        f"collisions {result.collisions}, replans {result.replans}, "
        f"{result.distance_to_goal:.2f} m from the goal, BARN score {result.barn_score:.3f}, "
        f"stalled {result.stall_time:.1f} s"
    )
    if not result.success:
        raise typer.Exit(code=1)


def navigate_benchmark(
    dev: Path | None = typer.Option(
        None, "--dev", help="Folder of BARN world_N.yaml + world_N.json (e.g. shared barn-dev)."
    ),
    family: bool = typer.Option(
        True, "--family/--no-family", help="Run the generated BARN-like family."
    ),
    sample: int = typer.Option(
        0, "--sample", help="Run every N-th family world only (0 or 1: all of them)."
    ),
    workers: int = typer.Option(2, "--workers", help="Processes (at most 2 on the CI machine)."),
    json_out: Path | None = typer.Option(None, "--json", help="Write every run's row here."),
    markdown_out: Path | None = typer.Option(
        None, "--markdown", help="Write the summary table (markdown) here."
    ),
) -> None:
    """Run ilead navigate (--robot-radius 0.2 --max-speed 1.0 --timeout 100) on BARN worlds."""
    from dataclasses import asdict

    from intelligent_lead.atomic import refuse_overwriting_inputs
    from intelligent_lead.cli.validate import refuse_overwriting_map
    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.experiments.navigate_bench import (
        BenchmarkRow,
        dev_cases,
        family_cases,
        markdown_table,
        run_benchmark,
        summarise,
    )

    if not 1 <= workers <= 2:
        raise _fail(f"--workers must be 1 or 2, got {workers}")
    if sample < 0:
        raise _fail(f"--sample must be ≥ 0, got {sample}")
    try:
        cases = list(dev_cases(dev)) if dev is not None else []
        if family:
            members = family_cases()
            cases += list(members[:: max(1, sample)])
        if not cases:
            raise _fail("nothing to run: give --dev or --family")
        # A world's JSON, YAML and image are inputs, refused as outputs before the runs
        # (--json DEV/world_3.json replaced the world after the whole benchmark).
        for case in cases:
            if case.map_yaml is None:
                continue
            for target in (json_out, markdown_out):
                if target is not None:
                    refuse_overwriting_map(target, case.map_yaml)
                    refuse_overwriting_inputs([target], [case.map_yaml.with_suffix(".json")])

        def show(r: BenchmarkRow) -> None:
            typer.echo(
                f"{r.set:6s} {r.name:12s} {r.band:6s} {r.reason:9s} t={r.time:6.1f} s "
                f"score={r.barn_score:.3f} wall={r.wall_time:5.1f} s"
            )

        rows = run_benchmark(cases, workers, show)
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None
    table = markdown_table(summarise(rows))
    typer.echo(table)
    from intelligent_lead.atomic import write_text_atomic

    try:
        if json_out is not None:
            write_text_atomic(json_out, json.dumps([asdict(r) for r in rows], indent=1) + "\n")
        if markdown_out is not None:
            write_text_atomic(markdown_out, table)
    except OSError as exc:
        raise _fail(f"cannot write the output: {exc}") from None


def register(app: typer.Typer) -> None:
    """Add ``navigate`` and ``navigate-benchmark`` to the ``ilead`` app."""
    app.command("navigate")(navigate)
    app.command("navigate-benchmark")(navigate_benchmark)
