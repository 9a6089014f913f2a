"""Real-time factor of the guide-dog closed loop vs ir-sim on a comparable world.

Ours: the thesis §5.5 guide-dog scenario run closed loop (``Simulation`` +
``GuideRobotSystem`` + ``run_closed_loop``) with every sensor at its native rate — physics
and lead encoders 250 Hz, IMU 100 Hz, odometry 50 Hz, laser 40 Hz (1,081 beams), skeleton
camera 30 Hz, landmark camera 10 Hz, force sensor, the walking user, the lead EKF pipeline,
VFH+, the safety supervisor and the controller at 20 Hz. The room's four walls and the
scenario's two cylinders are joined by six more cylinders away from the track, so that
both simulators see four walls and eight cylinders.

Peer: ir-sim 2.x (``irsim.make``) with one differential-drive robot driving to a goal
(``dash`` behaviour), a 1,081-beam ``lidar2d`` over 270°, the same walls (a closed
``linestring``) and the same eight cylinders, stepped at the laser's 40 Hz without display.

Both are timed in this process, side by side, their runs taken in turn (the same
background load for both); the table gives wall and CPU milliseconds per simulated second
(peer/ours > 1: ours is faster) and the real-time factors (simulated seconds per wall or
CPU second). The targets are judged on CPU time, i.e. on one core: the process is single
threaded (the runner sets BLAS threads to 1) and CPU time leaves out what the shared
machine's other jobs take. ir-sim simulates far less (no user, lead, IMU, EKF or VFH), so
the ratio bounds what our full loop costs against a bare robot-and-laser simulator.

A second table (``bench_sim_world.simulators_side_by_side``) compares like with like: our
simulator without the user and lead (robot, collisions, laser, odometry, landmarks) against
ir-sim on the same scene, with the target of at least 10× less CPU per simulated second.

Run: ``.venv/bin/python -m benchmarks sim`` (the ray cast alone: ``sim_world``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import tempfile
import time
from pathlib import Path

from benchmarks._harness import Row, check_target, have, pick, print_table, version
from benchmarks.bench_sim_world import simulators_side_by_side
from intelligent_lead.sim.scenario import Scenario, load_scenario
from intelligent_lead.sim.world import Cylinder, World

SIM_SECONDS = 10.0
"""Simulated seconds per timed run of ours."""
PEER_SECONDS = SIM_SECONDS
"""Simulated seconds per timed run of ir-sim: the same span (its cost grows along the run)."""
REPEATS = 3
"""Timed runs per simulator (the median is reported)."""
_EXTRA_CYLINDERS = ((4.7, 0.0), (4.7, 1.5), (4.8, 6.0), (-0.35, 6.1), (-0.35, 0.0), (2.6, 0.0))
"""Centres (m, world) of the six cylinders added to the scenario's two, ≥ 1.5 m off the track."""
_LASER_HZ = 40.0


def _scenario() -> Scenario:
    sc = load_scenario("guide_dog")
    extra = tuple(Cylinder(x, y, 0.25) for x, y in _EXTRA_CYLINDERS)
    world = World(sc.world.walls, sc.world.cylinders + extra, bounds=sc.world.bounds)
    return dataclasses.replace(sc, world=world)


def _ours(sc: Scenario, seconds: float) -> tuple[float, float]:
    """(wall s, CPU s) of one closed-loop run of ``seconds`` simulated seconds."""
    from intelligent_lead.messages import DriveMode
    from intelligent_lead.navigation.control import ControllerConfig, DiffDriveKinematics
    from intelligent_lead.runtime.loop import run_closed_loop
    from intelligent_lead.runtime.system import GuideRobotSystem, SystemConfig
    from intelligent_lead.sim.simulation import Simulation, SimulationConfig

    sim = Simulation(SimulationConfig(scenario=sc, seed=1))
    laser = sc.robot.mounts["laser"]
    kin = DiffDriveKinematics(
        wheel_base=sc.robot.wheel_base,
        max_wheel_speed=sc.robot.max_wheel_speed,
        max_wheel_accel=sc.robot.max_wheel_accel,
    )
    system = GuideRobotSystem(
        SystemConfig(
            mode=sc.mode or DriveMode.GUIDE_DOG,
            waypoints=sc.waypoints,
            laps=sc.laps,
            laser_pose_in_base=(laser.x, laser.y, laser.yaw),
            controller=ControllerConfig(kinematics=kin, feedforward=True),
        )
    )
    wall0, cpu0 = time.perf_counter(), time.process_time()
    records = run_closed_loop(sim, system, seconds)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    if not records or records[-1].t < seconds - 0.1:
        raise RuntimeError("the closed loop stopped early")
    return wall, cpu


def _irsim_yaml(sc: Scenario) -> str:
    x0, y0, x1, y1 = sc.world.bounds
    lines = [
        "world:",
        f"  height: {y1 - y0 + 1.0}",
        f"  width: {x1 - x0 + 1.0}",
        f"  offset: [{x0 - 0.5}, {y0 - 0.5}]",
        f"  step_time: {1.0 / _LASER_HZ}",
        f"  sample_time: {1.0 / _LASER_HZ}",
        "  collision_mode: 'stop'",
        "robot:",
        "  - kinematics: {name: 'diff'}",
        f"    shape: {{name: 'circle', radius: {sc.robot.footprint_radius}}}",
        f"    state: [{sc.start.x}, {sc.start.y}, {sc.start.yaw}]",
        f"    goal: [{sc.waypoints[-1][0]}, {sc.waypoints[-1][1]}, 0]",
        "    vel_max: [1.0, 1.5]",
        "    behavior: {name: 'dash'}",
        "    sensors:",
        "      - name: 'lidar2d'",
        "        range_min: 0.1",
        "        range_max: 30.0",
        f"        angle_range: {math.radians(270.0)}",
        "        number: 1081",
        "obstacle:",
    ]
    for c in sc.world.cylinders:
        lines += [
            f"  - shape: {{name: 'circle', radius: {c.radius}}}",
            f"    state: [{c.x}, {c.y}, 0]",
            "    kinematics: {name: 'static'}",
        ]
    verts = [[w.x0, w.y0] for w in sc.world.walls] + [[sc.world.walls[0].x0, sc.world.walls[0].y0]]
    lines += [
        "  - shape: {name: 'linestring', vertices: " + str(verts) + "}",
        "    state: [0, 0, 0]",
        "    kinematics: {name: 'static'}",
    ]
    return "\n".join(lines) + "\n"


def _peer(yaml_path: Path, seconds: float) -> tuple[float, float]:
    """(wall s, CPU s) of ir-sim stepping ``seconds`` simulated seconds at 40 Hz."""
    # ir-sim prints its matplotlib backend attempts (TkAgg, Qt5Agg) on a headless machine.
    with contextlib.redirect_stdout(io.StringIO()):
        import irsim  # type: ignore[import-untyped]

        env = irsim.make(str(yaml_path), display=False, log_level="ERROR")
    steps = round(seconds * _LASER_HZ)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        env.step()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    env.end(0)
    return wall, cpu


def _median(values: list[float]) -> float:
    s = sorted(values)
    return s[len(s) // 2]


def main() -> None:
    """Print wall and CPU time per simulated second and the real-time factors; check targets."""
    sc = _scenario()
    seconds = float(pick(SIM_SECONDS, 4.0))
    peer_seconds = float(pick(PEER_SECONDS, 4.0))
    repeats = int(pick(REPEATS, 1))
    _ours(sc, 0.5)  # warm-up: imports and caches
    ours: list[tuple[float, float]] = []
    peer: list[tuple[float, float]] = []
    name = "ir-sim"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench_sim_world.yaml"
        if have("irsim"):
            name = f"ir-sim {version('irsim')}".strip()
            os.environ.setdefault("MPLBACKEND", "Agg")
            path.write_text(_irsim_yaml(sc), encoding="utf-8")
            _peer(path, 0.5)
        # In turn, so that both simulators see the same background load.
        for _ in range(repeats):
            ours.append(_ours(sc, seconds))
            if have("irsim"):
                peer.append(_peer(path, peer_seconds))
    ours_wall = _median([w for w, _ in ours]) / seconds
    ours_cpu = _median([c for _, c in ours]) / seconds
    peer_wall = _median([w for w, _ in peer]) / peer_seconds if peer else None
    peer_cpu = _median([c for _, c in peer]) / peer_seconds if peer else None
    rows = [
        Row("wall time per simulated second", 1e3 * ours_wall, _ms(peer_wall), "ms", name),
        Row("CPU time per simulated second", 1e3 * ours_cpu, _ms(peer_cpu), "ms", name),
        Row(
            "real-time factor (simulated s / wall s)",
            1.0 / ours_wall,
            None if peer_wall is None else 1.0 / peer_wall,
            "×",
            name,
            higher_better=True,
        ),
        Row(
            "real-time factor on one core (sim s / CPU s)",
            1.0 / ours_cpu,
            None if peer_cpu is None else 1.0 / peer_cpu,
            "×",
            name,
            higher_better=True,
        ),
    ]
    print_table(
        f"closed-loop simulation, {seconds:g} s (ir-sim {peer_seconds:g} s) simulated "
        f"× {repeats} (median), 4 walls + 8 cylinders, 1,081-beam laser",
        rows,
    )
    # Judged on CPU time: one single-threaded process (BLAS threads 1) is "one core", and
    # CPU time does not count the time the shared machine's other jobs take from us.
    check_target(
        "simulator real-time factor ≥ 100× on one core (CPU time)",
        f"{1.0 / ours_cpu:.1f}× (wall: {1.0 / ours_wall:.1f}×)",
        1.0 / ours_cpu >= 100.0,
        measure="real-time factor on one core (sim s / CPU s)",
    )
    check_target(
        "simulator faster than ir-sim per simulated second (CPU time)",
        "ir-sim missing"
        if peer_cpu is None or peer_wall is None
        else f"ours {1e3 * ours_cpu:.0f} ms, ir-sim {1e3 * peer_cpu:.0f} ms "
        f"(wall {1e3 * ours_wall:.0f} vs {1e3 * peer_wall:.0f} ms)",
        None if peer_cpu is None else ours_cpu < peer_cpu,
        measure="CPU time per simulated second",
    )
    simulators_side_by_side()


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else 1e3 * seconds


if __name__ == "__main__":
    main()
