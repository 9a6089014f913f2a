"""Scenarios as data: TOML files describing the room, obstacles, landmarks and routes.

The shipped layouts (``sim/scenarios/*.toml``) are the thesis's experiments (thesis ch. 5):
``room_6x6`` (the bare 6 m × 6 m room), ``sensor_outputs`` (5.1), ``obstacle_avoidance``
(5.2), ``joystick`` (5.3), ``collaboration`` (5.4) and ``guide_dog`` (5.5). Each file says
which numbers come from the thesis and which were chosen.

Schema (every key optional unless noted; unknown keys are an error)::

    name, description, source      strings
    robot = "guide_robot"          a robot description in sim/scenarios/robots/
    mode = "autonomous"            a messages.DriveMode value
    duration = 120.0               s
    laps = 1                       times the waypoint sequence is driven
    map = "room.yaml"              ROS map_server occupancy map, relative to the file
    waypoints = [[x, y], ...]      m, world
    [room]   width, depth, wall_height, x0, y0  walls around [x0, x0+width] × [y0, y0+depth]
    [start]  x, y, yaw                          required
    [[walls]]     x0, y0, x1, y1, height
    [[cylinders]] x, y, radius, height, label
    [[boxes]]     x, y, size_x, size_y, yaw, height, label
    [landmarks]   x0, y0, nx, ny, spacing, height   (a grid)
    [user]        route = [[x, y], ...], lap_times = [s, ...], max_speed, behaviour
    [terrain]     any field of sim.terrain.TerrainConfig

Validation raises :class:`~intelligent_lead.errors.ScenarioError` for unknown keys, a start
whose footprint overlaps an obstacle, a waypoint or route point inside an obstacle, and a
waypoint the robot's footprint cannot reach from the start (connectivity of the free
space, rasterised at 5 cm, eroded by the footprint radius).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy import ndimage

from intelligent_lead.errors import ConfigurationError, IntelligentLeadError, ScenarioError
from intelligent_lead.messages import DriveMode, Pose2D
from intelligent_lead.sim.robot import RobotConfig, load_robot_config
from intelligent_lead.sim.sensors_landmark import Landmark, landmark_grid
from intelligent_lead.sim.terrain import TerrainConfig
from intelligent_lead.sim.world import (
    DEFAULT_BOX_HEIGHT,
    DEFAULT_CYLINDER_HEIGHT,
    DEFAULT_WALL_HEIGHT,
    Box,
    Cylinder,
    GridMap,
    Wall,
    World,
)

__all__ = ["Scenario", "UserRoute", "list_scenarios", "load_scenario", "parse_scenario"]

Point = tuple[float, float]

_TOP_KEYS = {
    "name",
    "description",
    "source",
    "robot",
    "mode",
    "duration",
    "laps",
    "map",
    "waypoints",
    "room",
    "start",
    "walls",
    "cylinders",
    "boxes",
    "landmarks",
    "user",
    "terrain",
}
_ROOM_KEYS = {"width", "depth", "wall_height", "x0", "y0"}
_START_KEYS = {"x", "y", "yaw"}
_WALL_KEYS = {"x0", "y0", "x1", "y1", "height", "label"}
_CYL_KEYS = {"x", "y", "radius", "height", "label"}
_BOX_KEYS = {"x", "y", "size_x", "size_y", "yaw", "height", "label"}
_LANDMARK_KEYS = {"x0", "y0", "nx", "ny", "spacing", "height"}
_USER_KEYS = {"route", "lap_times", "max_speed", "behaviour"}
_TERRAIN_KEYS = {f.name for f in fields(TerrainConfig)}
_RASTER = 0.05  # m, cell of the reachability check
_REACH_TOLERANCE = 0.3  # m, a waypoint counts as reached within this of a free cell


@dataclass(frozen=True, slots=True)
class UserRoute:
    """What the simulated user does (consumed by ``sim.user``).

    Attributes:
        route: points the user walks through (joystick runs), m, world; empty = follow.
        lap_times: intended time per lap, s (thesis 5.3: 120 s then 80 s).
        max_speed: the user's top walking speed, m/s.
        behaviour: name of a ``sim.user.UserBehaviour`` (e.g. "follower", "leader").
    """

    route: tuple[Point, ...] = ()
    lap_times: tuple[float, ...] = ()
    max_speed: float = 1.0
    behaviour: str = "follower"


@dataclass(frozen=True, slots=True, eq=False)
class Scenario:
    """A validated scenario (see the module docstring for the file schema)."""

    name: str
    description: str
    source: str
    world: World
    robot: RobotConfig
    start: Pose2D
    waypoints: tuple[Point, ...]
    laps: int
    landmarks: tuple[Landmark, ...]
    user: UserRoute | None
    terrain: TerrainConfig
    mode: DriveMode | None
    duration: float
    labels: Mapping[str, Point] = field(default_factory=dict)
    path: Path | None = None


def _scenario_dir() -> Path:
    return Path(str(resources.files("intelligent_lead.sim") / "scenarios"))


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in _scenario_dir().glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a shipped scenario by name or a TOML file by path.

    Raises:
        ScenarioError: unknown name, invalid TOML, or a failed validation.
    """
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = _scenario_dir() / f"{name_or_path}.toml"
    if not path.is_file():
        raise ScenarioError(f"no scenario {str(name_or_path)!r} (shipped: {list_scenarios()})")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from exc
    return parse_scenario(raw, path=path)


def _keys(where: str, table: object, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table, got {type(table).__name__}")
    unknown = set(table) - allowed
    if unknown:
        raise ScenarioError(
            f"unknown key(s) {sorted(unknown)} in {where}; allowed: {sorted(allowed)}"
        )
    return table


def _num(where: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f"{where} must be finite, got {value!r}")
    return v


def _points(where: str, value: object) -> tuple[Point, ...]:
    if not isinstance(value, list):
        raise ScenarioError(f"{where} must be a list of [x, y] pairs")
    out: list[Point] = []
    for i, p in enumerate(value):
        if not (isinstance(p, list) and len(p) == 2):
            raise ScenarioError(f"{where}[{i}] must be [x, y], got {p!r}")
        out.append((_num(f"{where}[{i}].x", p[0]), _num(f"{where}[{i}].y", p[1])))
    return tuple(out)


def _load_map(path: Path) -> GridMap:
    from intelligent_lead.navigation.occupancy import load_map_server

    return load_map_server(path)


def parse_scenario(raw: dict[str, Any], path: Path | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from a parsed TOML table.

    Args:
        raw: the TOML document as a dict.
        path: the file it came from (for relative ``map`` paths and messages).
    """
    top = _keys("the scenario", raw, _TOP_KEYS)
    try:
        return _build(top, path)
    except ScenarioError:
        raise
    except (IntelligentLeadError, TypeError, ValueError) as exc:
        raise ScenarioError(f"{path or 'scenario'}: {exc}") from exc


def _build(top: dict[str, Any], path: Path | None) -> Scenario:
    labels: dict[str, Point] = {}
    walls: list[Wall] = []
    bounds: tuple[float, float, float, float] | None = None
    if "room" in top:
        room = _keys("[room]", top["room"], _ROOM_KEYS)
        w = _num("room.width", room.get("width", 6.0))
        d = _num("room.depth", room.get("depth", 6.0))
        h = _num("room.wall_height", room.get("wall_height", DEFAULT_WALL_HEIGHT))
        if w <= 0 or d <= 0:
            raise ScenarioError("room width and depth must be positive")
        x0 = _num("room.x0", room.get("x0", 0.0))
        y0 = _num("room.y0", room.get("y0", 0.0))
        corners = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + d), (x0, y0 + d)]
        walls += [Wall(*corners[i], *corners[(i + 1) % 4], height=h) for i in range(4)]
        bounds = (x0, y0, x0 + w, y0 + d)
    for i, item in enumerate(top.get("walls", [])):
        wt = _keys(f"walls[{i}]", item, _WALL_KEYS)
        x0, y0, x1, y1 = (_num(f"walls[{i}].{k}", wt.get(k)) for k in ("x0", "y0", "x1", "y1"))
        height = _num(f"walls[{i}].height", wt.get("height", DEFAULT_WALL_HEIGHT))
        walls.append(Wall(x0, y0, x1, y1, height))
    cylinders: list[Cylinder] = []
    for i, item in enumerate(top.get("cylinders", [])):
        ct = _keys(f"cylinders[{i}]", item, _CYL_KEYS)
        c = Cylinder(
            _num(f"cylinders[{i}].x", ct["x"]),
            _num(f"cylinders[{i}].y", ct["y"]),
            _num(f"cylinders[{i}].radius", ct.get("radius", 0.25)),
            _num(f"cylinders[{i}].height", ct.get("height", DEFAULT_CYLINDER_HEIGHT)),
        )
        cylinders.append(c)
        if "label" in ct:
            labels[str(ct["label"])] = (c.x, c.y)
    boxes: list[Box] = []
    for i, item in enumerate(top.get("boxes", [])):
        bt = _keys(f"boxes[{i}]", item, _BOX_KEYS)
        b = Box(
            _num(f"boxes[{i}].x", bt["x"]),
            _num(f"boxes[{i}].y", bt["y"]),
            _num(f"boxes[{i}].size_x", bt["size_x"]),
            _num(f"boxes[{i}].size_y", bt["size_y"]),
            _num(f"boxes[{i}].yaw", bt.get("yaw", 0.0)),
            _num(f"boxes[{i}].height", bt.get("height", DEFAULT_BOX_HEIGHT)),
        )
        boxes.append(b)
        if "label" in bt:
            labels[str(bt["label"])] = (b.x, b.y)
    grid: GridMap | None = None
    if "map" in top:
        map_path = Path(str(top["map"]))
        if not map_path.is_absolute() and path is not None:
            map_path = path.parent / map_path
        grid = _load_map(map_path)
    world = World(tuple(walls), tuple(cylinders), tuple(boxes), grid=grid, bounds=bounds)

    if "start" not in top:
        raise ScenarioError("a scenario needs a [start] table with x, y, yaw")
    st = _keys("[start]", top["start"], _START_KEYS)
    start = Pose2D(
        0.0,
        _num("start.x", st["x"]),
        _num("start.y", st["y"]),
        _num("start.yaw", st.get("yaw", 0.0)),
    )
    robot = load_robot_config(str(top.get("robot", "guide_robot")))
    waypoints = _points("waypoints", top.get("waypoints", []))
    laps = top.get("laps", 1)
    if not isinstance(laps, int) or isinstance(laps, bool) or laps < 1:
        raise ScenarioError(f"laps must be a positive integer, got {laps!r}")
    mode = None
    if "mode" in top:
        try:
            mode = DriveMode(str(top["mode"]))
        except ValueError:
            raise ScenarioError(
                f"unknown mode {top['mode']!r}; one of {[m.value for m in DriveMode]}"
            ) from None
    duration = _num("duration", top.get("duration", 60.0))
    if duration <= 0:
        raise ScenarioError("duration must be positive")

    landmarks: tuple[Landmark, ...] = ()
    if "landmarks" in top:
        lt = _keys("[landmarks]", top["landmarks"], _LANDMARK_KEYS)
        nx, ny = lt.get("nx", 4), lt.get("ny", 4)
        if not (isinstance(nx, int) and isinstance(ny, int)):
            raise ScenarioError("landmarks.nx and landmarks.ny must be integers")
        try:
            landmarks = landmark_grid(
                _num("landmarks.x0", lt.get("x0", 1.5)),
                _num("landmarks.y0", lt.get("y0", 1.5)),
                nx,
                ny,
                _num("landmarks.spacing", lt.get("spacing", 1.0)),
                _num("landmarks.height", lt.get("height", 2.5)),
            )
        except ConfigurationError as exc:
            raise ScenarioError(f"[landmarks]: {exc}") from exc

    user = None
    if "user" in top:
        ut = _keys("[user]", top["user"], _USER_KEYS)
        lap_times = ut.get("lap_times", [])
        if not isinstance(lap_times, list):
            raise ScenarioError("user.lap_times must be a list of seconds")
        user = UserRoute(
            route=_points("user.route", ut.get("route", [])),
            lap_times=tuple(_num(f"user.lap_times[{i}]", v) for i, v in enumerate(lap_times)),
            max_speed=_num("user.max_speed", ut.get("max_speed", 1.0)),
            behaviour=str(ut.get("behaviour", "follower")),
        )
        if any(lt <= 0 for lt in user.lap_times) or user.max_speed <= 0:
            raise ScenarioError("user lap times and max_speed must be positive")

    terrain = TerrainConfig()
    if "terrain" in top:
        tt = _keys("[terrain]", top["terrain"], _TERRAIN_KEYS)
        kwargs: dict[str, Any] = {
            k: (int(v) if k == "n_components" else _num(f"terrain.{k}", v)) for k, v in tt.items()
        }
        try:
            terrain = TerrainConfig(**kwargs)
        except ConfigurationError as exc:
            raise ScenarioError(f"[terrain]: {exc}") from exc

    _validate(world, robot, start, waypoints, user)
    return Scenario(
        name=str(top.get("name", path.stem if path else "scenario")),
        description=str(top.get("description", "")),
        source=str(top.get("source", "")),
        world=world,
        robot=robot,
        start=start,
        waypoints=waypoints,
        laps=laps,
        landmarks=landmarks,
        user=user,
        terrain=terrain,
        mode=mode,
        duration=duration,
        labels=MappingProxyType(labels),
        path=path,
    )


def _validate(
    world: World,
    robot: RobotConfig,
    start: Pose2D,
    waypoints: tuple[Point, ...],
    user: UserRoute | None,
) -> None:
    radius = robot.footprint_radius
    c0 = float(world.clearance(np.array([start.x, start.y]))[0])
    if c0 < radius:
        raise ScenarioError(
            f"start ({start.x}, {start.y}) overlaps an obstacle: clearance {c0:.3f} m < "
            f"robot radius {radius} m"
        )
    pts = list(waypoints) + (list(user.route) if user else [])
    if pts:
        clear = world.clearance(np.array(pts))
        for i, (p, c) in enumerate(zip(pts, clear, strict=True)):
            what = (
                f"waypoint {i}" if i < len(waypoints) else f"user route point {i - len(waypoints)}"
            )
            if c < 0:
                raise ScenarioError(f"{what} {p} is inside an obstacle (clearance {c:.3f} m)")
    if not waypoints:
        return
    x_min, y_min, x_max, y_max = world.bounds
    xs = np.arange(x_min + _RASTER / 2, x_max, _RASTER)
    ys = np.arange(y_min + _RASTER / 2, y_max, _RASTER)
    if xs.size == 0 or ys.size == 0:
        return
    gx, gy = np.meshgrid(xs, ys)
    free = (world.clearance(np.stack([gx.ravel(), gy.ravel()], axis=1)) >= radius).reshape(gx.shape)
    labelled, _ = ndimage.label(free)
    dist2 = (gx - start.x) ** 2 + (gy - start.y) ** 2
    near_start = np.where(free, dist2, np.inf)
    si, sj = np.unravel_index(int(np.argmin(near_start)), free.shape)
    region = labelled == labelled[si, sj]
    for i, (wx, wy) in enumerate(waypoints):
        near = (gx - wx) ** 2 + (gy - wy) ** 2 <= _REACH_TOLERANCE**2
        if not np.any(region & near):
            raise ScenarioError(
                f"waypoint {i} ({wx}, {wy}) is unreachable from the start for a robot of "
                f"radius {radius} m"
            )
