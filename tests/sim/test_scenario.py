"""Scenario files: the shipped thesis layouts and every validation error."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import ScenarioError
from intelligent_lead.messages import DriveMode
from intelligent_lead.navigation.occupancy import OccupancyGrid
from intelligent_lead.sim.scenario import list_scenarios, load_scenario, parse_scenario

BASE = """
robot = "guide_robot"
{top}
[room]
width = 6.0
depth = 6.0
[start]
x = 1.0
y = 1.0
yaw = 0.0
{rest}
"""


def _parse(top: str = "", rest: str = "") -> object:
    return parse_scenario(tomllib.loads(BASE.format(top=top, rest=rest)))


def test_shipped_scenarios_load() -> None:
    names = list_scenarios()
    for expected in (
        "room_6x6",
        "sensor_outputs",
        "obstacle_avoidance",
        "joystick",
        "collaboration",
        "guide_dog",
    ):
        assert expected in names
        load_scenario(expected)


def test_obstacle_avoidance_layout_is_the_thesis() -> None:
    sc = load_scenario("obstacle_avoidance")
    assert sc.mode is DriveMode.AUTONOMOUS
    assert sc.waypoints == ((1.0, 4.5), (4.0, 4.5), (4.0, 1.5), (1.0, 1.5))
    assert (sc.start.x, sc.start.y) == (1.0, 1.5)
    centres = sorted((c.x, c.y, c.radius) for c in sc.world.cylinders)
    assert centres == [(2.0, 2.5, 0.25), (2.0, 3.5, 0.25), (3.5, 2.5, 0.25), (3.5, 3.5, 0.25)]
    # Clutter lies outside the waypoint square [1, 4] × [1.5, 4.5].
    for b in sc.world.boxes:
        assert not (1.0 <= b.x <= 4.0 and 1.5 <= b.y <= 4.5)
    assert len(sc.landmarks) == 16
    assert all(lm.z == 2.5 for lm in sc.landmarks)


def test_joystick_and_guide_dog() -> None:
    joy = load_scenario("joystick")
    assert joy.laps == 2
    assert joy.user is not None
    assert joy.user.lap_times == (120.0, 80.0)
    dog = load_scenario("guide_dog")
    assert (dog.start.x, dog.start.y) == (1.5, 1.3)
    assert dog.waypoints == ((1.0, 2.5), (2.0, 5.5), (4.0, 4.0))
    assert dog.labels["O1"] == (1.5, 3.5)
    o1 = np.array(dog.labels["O1"])
    a, b = np.array([1.0, 2.5]), np.array([2.0, 5.5])
    # O1 lies on the straight leg to the second point (within its radius).
    u, w = b - a, o1 - a
    d = abs(u[0] * w[1] - u[1] * w[0]) / np.linalg.norm(u)
    assert d < 0.25
    # O2 (our choice) is clear of every straight leg by more than 1.5 m.
    legs = ((1.5, 1.3, 1.0, 2.5), (1.0, 2.5, 2.0, 5.5), (2.0, 5.5, 4.0, 4.0))
    o2 = np.array(dog.labels["O2"])
    for x0, y0, x1, y1 in legs:
        p, q = np.array([x0, y0]), np.array([x1, y1])
        lam = np.clip((o2 - p) @ (q - p) / ((q - p) @ (q - p)), 0.0, 1.0)
        assert np.linalg.norm(o2 - (p + lam * (q - p))) > 1.5
    # The passage on O1's left near (0.8, 3.5) is free for the robot's footprint.
    assert dog.world.clearance(np.array([0.8, 3.5]))[0] >= dog.robot.footprint_radius


def test_unknown_keys() -> None:
    with pytest.raises(ScenarioError, match=r"unknown key\(s\) \['colour'\] in the scenario"):
        _parse(top='colour = "red"')
    with pytest.raises(ScenarioError, match=r"unknown key\(s\) \['r'\] in cylinders\[0\]"):
        _parse(rest="[[cylinders]]\nx = 3.0\ny = 3.0\nr = 0.2")
    with pytest.raises(ScenarioError, match="terrain"):
        _parse(rest="[terrain]\nbumpiness = 1.0")


def test_overlapping_start() -> None:
    with pytest.raises(ScenarioError, match=r"start .* overlaps an obstacle"):
        _parse(rest="[[cylinders]]\nx = 1.3\ny = 1.0\nradius = 0.25")


def test_waypoint_inside_obstacle() -> None:
    with pytest.raises(ScenarioError, match=r"waypoint 0 \(3.0, 3.0\) is inside an obstacle"):
        _parse(
            top="waypoints = [[3.0, 3.0]]",
            rest="[[boxes]]\nx = 3.0\ny = 3.0\nsize_x = 1\nsize_y = 1",
        )


def test_unreachable_waypoint() -> None:
    wall = "[[walls]]\nx0 = 3.0\ny0 = 0.0\nx1 = 3.0\ny1 = 6.0"
    with pytest.raises(ScenarioError, match=r"waypoint 0 \(5.0, 5.0\) is unreachable"):
        _parse(top="waypoints = [[5.0, 5.0]]", rest=wall)
    # A gap narrower than the 0.8 m robot also blocks it.
    gap = "[[walls]]\nx0 = 3.0\ny0 = 0.0\nx1 = 3.0\ny1 = 5.4"
    with pytest.raises(ScenarioError, match="unreachable"):
        _parse(top="waypoints = [[5.0, 5.0]]", rest=gap)
    wide = "[[walls]]\nx0 = 3.0\ny0 = 0.0\nx1 = 3.0\ny1 = 4.5"
    assert _parse(top="waypoints = [[5.0, 5.0]]", rest=wide) is not None


def test_bad_values() -> None:
    with pytest.raises(ScenarioError, match="unknown mode"):
        _parse(top='mode = "teleport"')
    with pytest.raises(ScenarioError, match="must be a number"):
        _parse(rest='[[cylinders]]\nx = "a"\ny = 3.0')
    with pytest.raises(ScenarioError, match="no scenario"):
        load_scenario("no_such_scenario")
    with pytest.raises(ScenarioError, match="needs a \\[start\\]"):
        parse_scenario({"room": {"width": 6.0}})


def test_map_file(tmp_path: Path) -> None:
    from intelligent_lead.navigation.occupancy import CellState

    data = np.full((120, 120), CellState.FREE, dtype=np.uint8)
    data[:, 80:] = CellState.OCCUPIED  # obstacle from x = 4 m
    pgm = tmp_path / "room.pgm"
    img = np.where(data == CellState.OCCUPIED, 0, 254).astype(np.uint8)[::-1]
    pgm.write_bytes(b"P5\n120 120\n255\n" + img.tobytes())
    (tmp_path / "room.yaml").write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "s.toml").write_text('map = "room.yaml"\n[start]\nx = 1.0\ny = 3.0\nyaw = 0.0\n')
    sc = load_scenario(tmp_path / "s.toml")
    assert isinstance(sc.world.grid, OccupancyGrid)
    r = sc.world.ray_cast(np.array([1.0, 3.0]), np.array([0.0]), 30.0)[0]
    assert r == pytest.approx(3.0, abs=0.05)
    assert math.isfinite(r)


# The guide robot's lead base sits 0.40 m behind and 0.15 m right of the axle centre
# (sim/scenarios/robots/guide_robot.toml); the simulated user starts 0.69 m behind it
# (UserConfig.follow_distance) with a 0.25 m body radius. Facing +x from (x, 1.0), the
# body's back edge is at x − 0.40 − 0.69 − 0.25 = x − 1.34: the west wall (x = 0) needs
# x ≥ 1.34.
_USER = '[user]\nbehaviour = "follower"'


def test_start_without_room_for_the_user_behind_is_refused() -> None:
    start = "[start]\nx = {x}\ny = 1.0\nyaw = 0.0"

    def parse(x: float, rest: str = _USER) -> object:
        text = BASE.format(top="", rest="").replace("[start]\nx = 1.0\ny = 1.0\nyaw = 0.0", "")
        return parse_scenario(tomllib.loads(text + start.format(x=x) + "\n" + rest))

    with pytest.raises(ScenarioError, match=r"no room for the user .* by 0\.04 m"):
        parse(1.30)
    assert parse(1.36) is not None
    # without a user the robot alone fits (its own radius is 0.4 m)
    assert parse(0.5, rest="") is not None
    # a cylinder where the user would stand is refused too
    with pytest.raises(ScenarioError, match="no room for the user"):
        parse(3.0, rest=_USER + "\n[[cylinders]]\nx = 1.91\ny = 0.85\nradius = 0.2")


def test_user_start_is_where_the_simulation_puts_the_user() -> None:
    from intelligent_lead.sim.scenario import user_start
    from intelligent_lead.sim.simulation import Simulation, SimulationConfig

    scenario = load_scenario("guide_dog")
    sim = Simulation(SimulationConfig(scenario=scenario))
    assert sim.user is not None
    # the body's pose carries the gait's sway (≤ 0.015 m), a few µm at the first instant
    assert user_start(scenario.robot, scenario.start) == pytest.approx(
        (sim.user.pose.x, sim.user.pose.y), abs=1e-3
    )
    # closed form for the shipped start (1.5, 1.3) facing +y: lead base at
    # (1.5 + 0.15, 1.3 − 0.40), the user 0.69 m further back
    assert user_start(scenario.robot, scenario.start) == pytest.approx((1.65, 0.21), abs=1e-9)
