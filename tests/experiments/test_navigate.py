"""Tests of the offline navigation tool's library (experiments.navigate).

Reference values are closed forms: straight-line distances, the corridor's half width
minus the robot radius, ``distance / speed`` as a lower bound on time.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, InvalidInputError, ScenarioError
from intelligent_lead.experiments.navigate import (
    DEFAULT_LASER_RATE_HZ,
    IdealLocalisationPlant,
    NavigationConfig,
    NavigationResult,
    Outcome,
    check_endpoints,
    generate_test_maps,
    load_manifest,
    make_config,
    maps_dir,
    navigate,
)
from intelligent_lead.messages import DriveMode, LandmarkFix, Pose2D
from intelligent_lead.navigation import maps
from intelligent_lead.navigation.occupancy import OccupancyGrid
from intelligent_lead.sim.robot import load_robot_config
from intelligent_lead.sim.scenario import Scenario
from intelligent_lead.sim.sensors_laser import LaserConfig
from intelligent_lead.sim.simulation import Simulation, SimulationConfig
from intelligent_lead.sim.terrain import TerrainConfig
from intelligent_lead.sim.world import World

ROOM = maps.door_map(size=6.0, door_width=1.4)


FAST_LASER = LaserConfig(angle_increment=math.radians(1.0), rate_hz=DEFAULT_LASER_RATE_HZ)
"""271 beams instead of 1,081: a quarter of the ray casting, same geometry."""


def _small(**overrides: object) -> NavigationConfig:
    config = make_config("small_robot", timeout=12.0, laser=FAST_LASER)
    return replace(config, **overrides)


# ---------------------------------------------------------------------- configuration
def test_make_config_defaults_follow_the_preset() -> None:
    guide = make_config()
    assert guide.robot.name == "guide_robot"
    assert guide.robot.footprint_radius == pytest.approx(0.4)
    assert guide.max_speed == pytest.approx(0.5)  # min(cruise 0.5, wheel limit 1.2)
    assert guide.laser.rate_hz == DEFAULT_LASER_RATE_HZ
    assert guide.laser.n_beams == 1081  # the UTM-30LX: 270° at 0.25°
    small = make_config("small_robot")
    assert small.robot.footprint_radius == pytest.approx(0.18)
    assert small.robot.wheel_base == pytest.approx(0.30)
    assert small.max_speed == pytest.approx(0.5)


def test_make_config_overrides() -> None:
    config = make_config("guide_robot", robot_radius=0.25, max_speed=0.8, timeout=5.0, seed=3)
    assert config.robot.footprint_radius == 0.25
    assert config.robot.max_wheel_speed == 0.8
    assert config.max_speed == 0.8
    assert (config.timeout, config.seed) == (5.0, 3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"robot_radius": 0.0}, "radius"),
        ({"robot_radius": math.nan}, "radius"),
        ({"max_speed": -1.0}, "speed"),
        ({"timeout": 0.0}, "timeout"),
    ],
)
def test_make_config_rejects_bad_values(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        make_config("small_robot", **kwargs)


def test_unknown_robot_is_a_scenario_error() -> None:
    with pytest.raises(ScenarioError, match="no robot description"):
        make_config("no_such_robot")


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("plan_margins", (), "plan_margins"),
        ("plan_margins", (-0.1,), "plan_margins"),
        ("max_replans", -1, "max_replans"),
        ("reach_radius", 2.0, "reach_radius"),
        ("stuck_time", 0.0, "stuck_time"),
    ],
)
def test_navigation_config_validation(field: str, value: object, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        replace(make_config("small_robot"), **{field: value})


# ---------------------------------------------------------------------- input checks
@pytest.mark.parametrize(
    ("start", "goal", "match"),
    [
        ((-1.0, 3.0), (4.5, 3.0), "start .* outside the map"),
        ((1.5, 3.0), (4.5, 7.0), "goal .* outside the map"),
        ((0.02, 3.0), (4.5, 3.0), "start .* inside an obstacle"),
        ((1.5, 3.0), (3.0, 1.0), "goal .* inside an obstacle"),
        ((2.8, 1.0), (4.5, 3.0), "radius 0.4 m"),  # 0.225 m from the middle wall
    ],
)
def test_check_endpoints_refuses_bad_points(
    start: tuple[float, float], goal: tuple[float, float], match: str
) -> None:
    with pytest.raises(InvalidInputError, match=match):
        check_endpoints(ROOM, Pose2D(0.0, *start, 0.0), goal, 0.4)


def test_check_endpoints_accepts_a_free_start_and_goal() -> None:
    check_endpoints(ROOM, Pose2D(0.0, 1.5, 3.0, 0.0), (4.5, 3.0), 0.4)


def test_navigate_checks_before_simulating() -> None:
    with pytest.raises(InvalidInputError, match="outside the map"):
        navigate(ROOM, Pose2D(0.0, 1.5, 3.0, 0.0), (10.0, 3.0), _small())


# ---------------------------------------------------------------------- planning outcomes
def test_sealed_goal_has_no_path() -> None:
    sealed = maps.door_map(size=6.0, door_width=0.1)  # thinner than one cell: a solid wall
    result = navigate(sealed, Pose2D(0.0, 1.5, 3.0, 0.0), (4.5, 3.0), _small())
    assert result.reason is Outcome.NO_PATH
    assert not result.success
    assert result.path_length == 0.0
    assert result.planned_path == ()
    assert result.distance_to_goal == pytest.approx(3.0)  # straight line, closed form


def test_goal_too_near_a_wall_is_approached_within_tolerance() -> None:
    # 0.3 m from the room's wall face (x = 0.05): inside the 0.4 m inflation, but a
    # reachable point within the 1 m tolerance and in line of sight exists.
    room = maps.corridor_map(length=4.0, width=2.0)
    config = make_config("guide_robot", timeout=15.0, laser=FAST_LASER)
    result = navigate(room, Pose2D(0.0, 1.0, 1.05, 0.0), (3.6, 1.05), config)
    assert result.success, result
    assert result.distance_to_goal <= 1.0


# ---------------------------------------------------------------------- closed loop
def test_straight_corridor_run_against_closed_forms() -> None:
    width = 1.0
    corridor = maps.corridor_map(length=3.5, width=width)
    y = 0.05 + width / 2  # centre line: one 5 cm wall cell, then the free width
    config = _small()
    start, goal = Pose2D(0.0, 0.6, y, 0.0), (2.9, y)
    result = navigate(corridor, start, goal, config)
    assert result.success
    assert result.reason is Outcome.REACHED
    assert result.collisions == 0
    straight = goal[0] - start.x
    # Stops within the reach radius of the goal: travelled ≥ straight − reach; the plan
    # is one straight segment, so < 5 % detour.
    assert straight - config.reach_radius <= result.path_length <= 1.05 * straight
    assert result.distance_to_goal <= config.reach_radius + 0.1  # + braking
    # Cannot be faster than the top speed over the distance.
    assert result.time >= (straight - config.reach_radius) / config.max_speed
    # Clearance: half the free width minus the radius; the world's grid clearance is exact
    # to half a cell (2.5 cm) and slip makes the robot wander sideways: 5 cm allowed.
    half_gap = width / 2 - config.robot.footprint_radius
    assert half_gap - 0.05 <= result.min_clearance <= half_gap + 1e-9
    assert result.replans == 0


def test_runs_are_deterministic_per_seed() -> None:
    corridor = maps.corridor_map(length=2.0, width=1.0)
    start, goal = Pose2D(0.0, 0.6, 0.55, 0.0), (1.4, 0.55)
    a = navigate(corridor, start, goal, _small(seed=5))
    b = navigate(corridor, start, goal, _small(seed=5))
    assert a == b


def test_no_progress_triggers_counted_replans_then_stuck() -> None:
    # A crawl of 1 cm/s cannot gain the 0.1 m progress within 1 s: each stuck period
    # runs one recovery manoeuvre and replans; after two the run ends as stuck, well
    # before the 10 s timeout (three 1 s stalls plus two short recoveries).
    corridor = maps.corridor_map(length=5.0, width=1.0)
    config = _small(max_speed=0.01, stuck_time=1.0, max_replans=2, timeout=10.0)
    result = navigate(corridor, Pose2D(0.0, 0.6, 0.55, 0.0), (4.4, 0.55), config)
    assert result.reason is Outcome.STUCK
    assert result.replans == 2
    assert result.recoveries == 2
    assert not result.success
    assert result.time < 7.0


def test_ideal_localisation_plant_sends_true_fixes_at_its_rate() -> None:
    robot = load_robot_config("small_robot")
    world = World.from_occupancy(ROOM)
    scenario = Scenario(
        name="t",
        description="",
        source="",
        world=world,
        robot=robot,
        start=Pose2D(0.0, 1.5, 3.0, 0.0),
        waypoints=((2.0, 3.0),),
        laps=1,
        landmarks=(),
        user=None,
        terrain=TerrainConfig(),
        mode=DriveMode.AUTONOMOUS,
        duration=1.0,
    )
    sim = Simulation(SimulationConfig(scenario=scenario, with_user=False))
    plant = IdealLocalisationPlant(sim, rate_hz=10.0)
    fixes: list[LandmarkFix] = []
    for k in range(1, 21):  # 20 ticks of 50 ms = 1 s
        t = k * 0.05
        msgs = plant.advance(t)
        fixes += [m for m in msgs if isinstance(m, LandmarkFix)]
        truth = sim.truth().robot
        for m in msgs:
            if isinstance(m, LandmarkFix):
                assert (m.x, m.y, m.yaw) == (truth.x, truth.y, truth.yaw)
    # Due at k / 10 Hz; the one due at t = 0 goes out with the first advance (0.05 s).
    expected = [0.05] + [round(0.1 * i, 2) for i in range(1, 11)]
    assert [round(f.t, 2) for f in fixes] == expected
    with pytest.raises(ConfigurationError):
        IdealLocalisationPlant(sim, rate_hz=0.0)


# ---------------------------------------------------------------------- results
def test_result_json_has_the_issue_keys_and_no_infinities() -> None:
    result = NavigationResult(
        success=False,
        reason=Outcome.TIMEOUT,
        time=20.0,
        path_length=3.0,
        min_clearance=math.inf,
        collisions=0,
        replans=1,
        distance_to_goal=2.0,
        final_pose=Pose2D(20.0, 1.0, 2.0, 0.5),
        planned_path=((1.0, 2.0), (3.0, 4.0)),
    )
    out = result.to_json()
    for key in ("success", "time", "path_length", "min_clearance", "collisions", "reason"):
        assert key in out
    assert out["reason"] == "timeout"
    assert out["min_clearance"] is None
    assert out["planned_path"] == [[1.0, 2.0], [3.0, 4.0]]


# ---------------------------------------------------------------------- shipped data
def test_shipped_maps_are_what_the_generator_writes(tmp_path: Path) -> None:
    written = generate_test_maps(tmp_path)
    assert written
    for path in written:
        shipped = maps_dir() / path.name
        assert shipped.read_text() == path.read_text()
        pgm = path.with_suffix(".pgm")
        assert (maps_dir() / pgm.name).read_bytes() == pgm.read_bytes()


def test_every_manifest_map_exists_and_points_are_valid() -> None:
    runs = load_manifest()
    assert len(runs) >= 10
    assert {r.expect for r in runs} >= {Outcome.REACHED, Outcome.NO_PATH}
    from intelligent_lead.navigation.occupancy import load_map_server

    for run in runs:
        grid = load_map_server(run.map)
        radius = load_robot_config(run.robot).footprint_radius
        check_endpoints(grid, Pose2D(0.0, *run.start), run.goal, radius)
        assert run.timeout <= 20.0  # CI budget


def test_manifest_errors(tmp_path: Path) -> None:
    bad = tmp_path / "m.toml"
    bad.write_text('[[run]]\nmap = "a.yaml"\nstart = [0, 0, 0]\ngoal = [1, 1]\ncolour = 1\n')
    with pytest.raises(ScenarioError, match="unknown keys"):
        load_manifest(bad)
    bad.write_text('[[run]]\nmap = "a.yaml"\nstart = [0, 0]\ngoal = [1, 1]\n')
    with pytest.raises(ScenarioError, match="start"):
        load_manifest(bad)
    bad.write_text('[[run]]\nmap = "a.yaml"\nstart = [0, 0, 0]\ngoal = [1, 1]\nexpect = "win"\n')
    with pytest.raises(ScenarioError, match="expect"):
        load_manifest(bad)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_manifest(tmp_path / "missing.toml")


def test_unknown_cells_count_as_obstacles() -> None:
    data = np.zeros((40, 40), dtype=np.uint8)
    data[:, 20] = 255  # a wall of unknown cells
    grid = OccupancyGrid(data, 0.1)
    with pytest.raises(InvalidInputError, match="inside an obstacle"):
        check_endpoints(grid, Pose2D(0.0, 2.05, 2.0, 0.0), (3.0, 2.0), 0.18)
    result = navigate(grid, Pose2D(0.0, 1.0, 2.0, 0.0), (3.0, 2.0), _small())
    assert result.reason is Outcome.NO_PATH
