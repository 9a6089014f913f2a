"""Ray casting of a 1,081-beam UTM-30LX scan: ours (broadcast numpy) vs ir-sim and shapely.

Two peers, each fed the same walls, cylinders and boxes:

- ir-sim 2.12's own ray-casting kernel, ``irsim.lib.algorithm.ray_casting_2d.
  cast_ray_segments`` (what its ``Lidar2D.step`` calls), given the obstacles' boundary
  segments (``boundary_segments``; cylinders as ir-sim builds them, ``Point.buffer(r)``,
  64 segments). Only the kernel is timed: the scene query and the beam geometry its
  sensor also builds every step are left out (a favour to the peer).
- a shapely overlay: each beam a ``LineString`` intersected with the union of the
  obstacles, the range the distance to the intersection (ir-sim's method before its
  analytic kernel; cylinders with 256 segments).

The polygonal cylinders make the peers' ranges differ from our exact circles by < 1 mm;
the largest difference is printed in the note.

A second table runs the two *simulators* side by side on the shared scene of ``sim``
(four walls, eight cylinders, a 1,081-beam laser at 40 Hz), each simulating what the
other simulates: ours is ``Simulation`` without the user and lead (robot dynamics with
wheel-speed limits and terrain at 250 Hz, collision checks, the tilted noisy laser at
40 Hz, odometry at 50 Hz, the landmark camera at 10 Hz) driving a constant wheel command,
ir-sim 2.12 its differential-drive robot (``dash`` to the goal) with a ``lidar2d`` stepped
at 40 Hz. CPU time per simulated second, runs taken in turn (median of 3, 1 in quick
mode); the target is at least 10× less CPU than ir-sim. That table is printed by the ``sim``
benchmark (``python -m benchmarks sim``), beside the full closed loop against the same peer.

Run: ``.venv/bin/python -m benchmarks sim_world``.
"""

from __future__ import annotations

import contextlib
import io
import math

import numpy as np

from benchmarks._harness import Row, check_target, have, median_time, pick, print_table, version
from intelligent_lead.sim.robot import pose_matrix
from intelligent_lead.sim.scenario import load_scenario
from intelligent_lead.sim.sensors_laser import LaserConfig, LaserScanner
from intelligent_lead.sim.world import Box, Cylinder, World

_IRSIM_KERNEL = "irsim.lib.algorithm.ray_casting_2d"
"""ir-sim's analytic ray-casting module (2.12; where a release lacks it: reported missing)."""


def _heavy_world(base: World) -> World:
    cyl = tuple(Cylinder(1.0 + 0.6 * i, 4.8 - 0.5 * (i % 3), 0.25) for i in range(8))
    boxes = (
        Box(5.4, 3.0, 0.7, 1.4),
        Box(2.5, 5.6, 1.2, 0.6),
        Box(5.4, 0.6, 0.45, 0.45, 0.3),
        Box(0.4, 5.5, 0.45, 0.45, 0.5),
    )
    return World(base.walls, cyl, boxes, bounds=base.bounds)


def _shapely_caster(world: World, origin: np.ndarray, angles: np.ndarray, max_range: float):  # type: ignore[no-untyped-def]
    import shapely

    parts = _obstacle_parts(world, 64)
    obstacles = shapely.union_all(parts)
    ends = origin + max_range * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    coords = np.stack([np.broadcast_to(origin, ends.shape), ends], axis=1)
    start = shapely.Point(*origin)

    def cast() -> np.ndarray:
        beams = shapely.linestrings(coords)
        hits = shapely.intersection(beams, obstacles)
        d = shapely.distance(start, hits)
        return np.where(np.isnan(d) | shapely.is_empty(hits), np.inf, d)

    return cast


def _obstacle_parts(world: World, quad_segs: int) -> list[object]:
    import shapely

    parts: list[object] = [shapely.LineString([(w.x0, w.y0), (w.x1, w.y1)]) for w in world.walls]
    parts += [
        shapely.Point(c.x, c.y).buffer(c.radius, quad_segs=quad_segs).exterior
        for c in world.cylinders
    ]
    for b in world.boxes:
        hx, hy = b.size_x / 2, b.size_y / 2
        ca, sa = math.cos(b.yaw), math.sin(b.yaw)
        corners = [
            (b.x + ca * u - sa * v, b.y + sa * u + ca * v)
            for u, v in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        ]
        parts.append(shapely.LinearRing(corners))
    return parts


def _irsim_caster(world: World, origin: np.ndarray, angles: np.ndarray, max_range: float):  # type: ignore[no-untyped-def]
    with contextlib.redirect_stdout(io.StringIO()):  # ir-sim prints its matplotlib backend
        from irsim.lib.algorithm.ray_casting_2d import boundary_segments, cast_ray_segments

    segments = [boundary_segments(p) for p in _obstacle_parts(world, 16)]
    seg_start = np.concatenate([a for a, _ in segments])
    seg_end = np.concatenate([b for _, b in segments])
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)

    def cast() -> np.ndarray:
        ranges, hit = cast_ray_segments(origin, directions, seg_start, seg_end, max_range)
        return np.where(hit >= 0, ranges, np.inf)

    return cast


def _max_diff_mm(a: np.ndarray, b: np.ndarray) -> float:
    both = np.isfinite(a) & np.isfinite(b)
    return float(np.max(np.abs(a[both] - b[both]), initial=0.0)) * 1e3


def main() -> None:
    scenario = load_scenario("guide_dog")
    cfg = LaserConfig()
    angles = cfg.angles + scenario.start.yaw
    origin = np.array([scenario.start.x, scenario.start.y])
    rows: list[Row] = []
    for label, world in (
        ("2 cyl", scenario.world),
        ("8 cyl + 4 boxes", _heavy_world(scenario.world)),
    ):
        ours = median_time(
            lambda w=world: w.ray_cast(origin, angles, cfg.range_max), repeat=21, number=20
        )
        exact = world.ray_cast(origin, angles, cfg.range_max)
        peers = (
            (_IRSIM_KERNEL, "ray_cast vs ir-sim kernel", "ir-sim", _irsim_caster, 21, 20),
            ("shapely", "ray_cast vs shapely overlay", "shapely", _shapely_caster, 7, 3),
        )
        for module, row, peer_label, make, repeat, number in peers:
            peer = None
            note = ""
            if have(module):
                cast = make(world, origin, angles, cfg.range_max)
                peer = median_time(cast, repeat=repeat, number=number)
                note = f"max |diff| {_max_diff_mm(cast(), exact):.2f} mm"
            rows.append(
                Row(
                    f"{row}, {label}",
                    ours * 1e3,
                    None if peer is None else peer * 1e3,
                    "ms",
                    f"{peer_label} {version(module.split('.')[0])}".strip(),
                    note,
                )
            )
        pitched = pose_matrix(origin[0], origin[1], 0.35, 0.01, 0.02, scenario.start.yaw)
        scanner = LaserScanner(cfg, np.random.default_rng(0))
        full = median_time(
            lambda w=world, sc=scanner, tf=pitched: sc.measure(0.0, w, tf), repeat=21, number=10
        )
        rows.append(
            Row(
                f"LaserScanner.measure, {label}",
                full * 1e3,
                None,
                "ms",
                "",
                "tilted laser + noise; no peer models tilt",
            )
        )
    print_table(
        "sim world: ray casting a 1,081-beam UTM-30LX scan, guide_dog room (4 walls) with "
        "2 cylinders (cyl) or 8 cylinders and 4 boxes",
        rows,
    )


SIM_SECONDS = 10.0
"""Simulated seconds per timed run of each simulator (4 in quick mode)."""


def _ours_robot_laser(seconds: float) -> float:
    """CPU seconds of ``seconds`` simulated seconds of our robot + laser simulator."""
    import time

    from benchmarks.bench_sim import _scenario
    from intelligent_lead.messages import WheelCommand
    from intelligent_lead.sim.simulation import Simulation, SimulationConfig

    sim = Simulation(SimulationConfig(scenario=_scenario(), seed=1, with_user=False))
    sim.apply(WheelCommand(t=0.0, left=0.3, right=0.32))
    steps = round(seconds * 40.0)
    cpu0 = time.process_time()
    for k in range(1, steps + 1):
        sim.advance(k / 40.0)  # the laser's period, as ir-sim steps
    return time.process_time() - cpu0


def simulators_side_by_side() -> None:
    """Ours (robot + laser, no user) vs ir-sim on the shared scene, CPU per simulated s."""
    import os
    import statistics
    import tempfile
    from pathlib import Path

    from benchmarks.bench_sim import _irsim_yaml, _peer, _scenario

    seconds = float(pick(SIM_SECONDS, 4.0))
    repeats = int(pick(3, 1))
    _ours_robot_laser(0.5)  # warm-up
    ours: list[float] = []
    peer: list[float] = []
    name = "ir-sim"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.yaml"
        if have("irsim"):
            name = f"ir-sim {version('irsim')}".strip()
            os.environ.setdefault("MPLBACKEND", "Agg")
            path.write_text(_irsim_yaml(_scenario()), encoding="utf-8")
            _peer(path, 0.5)
        for _ in range(repeats):  # in turn: the same background load for both
            ours.append(_ours_robot_laser(seconds) / seconds)
            if have("irsim"):
                peer.append(_peer(path, seconds)[1] / seconds)
    o = statistics.median(ours)
    pr = statistics.median(peer) if peer else None
    measure = "robot + 1,081-beam laser at 40 Hz, CPU per simulated s"
    print_table(
        f"simulators side by side: 4 walls + 8 cylinders, {seconds:g} s simulated × {repeats}",
        [Row(measure, 1e3 * o, None if pr is None else 1e3 * pr, "ms", name)],
    )
    check_target(
        "robot + laser simulator ≥ 10× less CPU per simulated second than ir-sim",
        "ir-sim missing"
        if pr is None
        else f"ours {1e3 * o:.1f} ms, ir-sim {1e3 * pr:.0f} ms ({pr / o:.1f}×)",
        None if pr is None else pr >= 10.0 * o,
        measure=measure,
    )


if __name__ == "__main__":
    main()
