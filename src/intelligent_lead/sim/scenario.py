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

Validation raises :class:`~intelligent_lead.errors.ScenarioError`, its message starting
with the file and naming the key, for unknown keys; a value of the wrong type; an unknown
``mode`` (a ``DriveMode`` value) or ``[user] behaviour`` (a ``sim.user.UserBehaviour``
value); a non-finite number or one beyond the limits below; a start, waypoint or route
point outside the room or map; a start whose footprint overlaps an obstacle; a waypoint or
route point inside an obstacle; and a waypoint the robot's footprint cannot reach from the
start (connectivity of the free space, rasterised at 5 cm, coarser for worlds of more than
``MAX_RASTER_CELLS`` cells, eroded by the footprint radius).

Limits (so a nonsensical file is refused instead of exhausting time or memory):
coordinates within ±``MAX_COORDINATE`` m; ``duration`` and lap times at most
``MAX_DURATION`` s; at most ``MAX_LAPS`` laps, ``MAX_ITEMS`` obstacles in all,
``MAX_ITEMS`` waypoints or route points, ``MAX_LANDMARKS`` landmarks (``nx × ny``);
heights at most ``MAX_HEIGHT`` m; ``max_speed`` at most ``MAX_SPEED`` m/s; integer terrain
fields at most ``MAX_TERRAIN_COMPONENTS``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from enum import Enum
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np
from scipy import ndimage

from intelligent_lead.errors import ConfigurationError, IntelligentLeadError, ScenarioError
from intelligent_lead.input_files import read_toml
from intelligent_lead.messages import DriveMode, Pose2D
from intelligent_lead.sim.robot import MOUNT_LEAD_BASE, RobotConfig, load_robot_config
from intelligent_lead.sim.sensors_landmark import Landmark, landmark_grid
from intelligent_lead.sim.terrain import TerrainConfig
from intelligent_lead.sim.user_config import UserBehaviour, UserConfig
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

__all__ = [
    "MAX_COORDINATE",
    "MAX_DURATION",
    "MAX_HEIGHT",
    "MAX_ITEMS",
    "MAX_LANDMARKS",
    "MAX_LAPS",
    "MAX_RASTER_CELLS",
    "MAX_SPEED",
    "MAX_TERRAIN_COMPONENTS",
    "Scenario",
    "UserRoute",
    "list_scenarios",
    "load_scenario",
    "parse_scenario",
    "scenario_path",
    "user_start",
]

Point = tuple[float, float]
_E = TypeVar("_E", bound=Enum)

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
_WALL_KEYS = {f.name for f in fields(Wall)} | {"label"}
_CYL_KEYS = {f.name for f in fields(Cylinder)} | {"label"}
_BOX_KEYS = {f.name for f in fields(Box)} | {"label"}
_LANDMARK_KEYS = {"x0", "y0", "nx", "ny", "spacing", "height"}
_TERRAIN_KEYS = {f.name for f in fields(TerrainConfig)}
_RASTER = 0.05  # m, cell of the reachability check
_REACH_TOLERANCE = 0.3  # m, a waypoint counts as reached within this of a free cell

MAX_COORDINATE = 10_000.0
"""m: |x|, |y| of anything in a scenario (a 20 km square is far beyond any indoor run)."""
MAX_DURATION = 86_400.0
"""s: a run's ``duration`` and each lap time (one day, the CLI's duration bound)."""
MAX_LAPS = 1_000
MAX_ITEMS = 10_000
"""Most obstacles (walls, cylinders and boxes together) and most waypoints or route points."""
MAX_LANDMARKS = 10_000
"""Most ceiling landmarks (``nx × ny``): one every metre over a 100 m × 100 m floor."""
MAX_HEIGHT = 100.0
"""m: wall, obstacle and landmark heights."""
MAX_SPEED = 10.0
"""m/s: the user's ``max_speed`` (a sprinter; a walking user is near 1.5)."""
MAX_TERRAIN_COMPONENTS = 1_000
MAX_RASTER_CELLS = 1_000_000
"""Cells of the reachability raster; a larger world is rasterised more coarsely."""
_CLEARANCE_BLOCK = 2_000_000  # points × obstacles evaluated at once by the raster check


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


_USER_KEYS = {f.name for f in fields(UserRoute)}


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


def scenario_path(name_or_path: str | Path) -> Path:
    """The TOML file of a shipped scenario's name, or ``name_or_path`` itself (a ``.toml``).

    Raises:
        ScenarioError: no such file.
    """
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = _scenario_dir() / f"{name_or_path}.toml"
    if not path.is_file():
        raise ScenarioError(f"no scenario {str(name_or_path)!r} (shipped: {list_scenarios()})")
    return path


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a shipped scenario by name or a TOML file by path.

    Raises:
        ScenarioError: unknown name, invalid TOML, or a failed validation.
    """
    path = scenario_path(name_or_path)
    return parse_scenario(read_toml(path, "scenario", ScenarioError), path=path)


def _keys(where: str, table: object, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table, got {type(table).__name__}")
    unknown = set(table) - allowed
    if unknown:
        raise ScenarioError(
            f"unknown key(s) {sorted(unknown)} in {where}; allowed: {sorted(allowed)}"
        )
    return table


def _num(
    where: str,
    value: object,
    lo: float = -MAX_COORDINATE,
    hi: float = MAX_COORDINATE,
    *,
    positive: bool = False,
) -> float:
    """``value`` as a finite float in [lo, hi] (in (0, hi] when ``positive``)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{where} must be a number, got {_show(value)}")
    try:
        v = float(value)
    except OverflowError:  # a TOML integer beyond the float range
        raise ScenarioError(f"{where} must be finite, got {_show(value)}") from None
    if not math.isfinite(v):
        raise ScenarioError(f"{where} must be finite, got {value!r}")
    if positive and v <= 0:
        raise ScenarioError(f"{where} must be positive, got {value!r}")
    if not lo <= v <= hi:
        raise ScenarioError(f"{where} must be in [{lo:g}, {hi:g}], got {_show(value)}")
    return v


def _int(where: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{where} must be an integer, got {_show(value)}")
    if not lo <= value <= hi:
        raise ScenarioError(f"{where} must be in [{lo}, {hi}], got {_show(value)}")
    return value


def _text(where: str, value: object) -> str:
    if not isinstance(value, str):
        raise ScenarioError(f"{where} must be a string, got {_show(value)}")
    return value


def _choice(where: str, value: object, kind: type[_E]) -> _E:
    """The member of ``kind`` whose value is ``value`` (the file spells choices by value)."""
    allowed = [m.value for m in kind]
    if value not in allowed:
        raise ScenarioError(f"unknown {where} {_show(value)}; one of {allowed}")
    return kind(value)


def _array(where: str, value: object, limit: int) -> list[Any]:
    if not isinstance(value, list):
        raise ScenarioError(f"{where} must be a list, got {_show(value)}")
    if len(value) > limit:
        raise ScenarioError(f"{where} has {len(value)} entries; at most {limit}")
    return value


def _show(value: object) -> str:
    """A value for a one-line message (huge integers and long strings shortened)."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10**30 else "a huge integer"
    return text if len(text) <= 60 else text[:57] + "..."


def _points(where: str, value: object) -> tuple[Point, ...]:
    if not isinstance(value, list):
        raise ScenarioError(f"{where} must be a list of [x, y] pairs")
    _array(where, value, MAX_ITEMS)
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
    where = str(path) if path is not None else "scenario"
    try:
        return _build(_keys("the scenario", raw, _TOP_KEYS), path)
    except ScenarioError as exc:
        text = str(exc)
        if path is not None and text.startswith(where):
            raise
        raise ScenarioError(f"{where}: {text}") from exc
    except (IntelligentLeadError, TypeError, ValueError, OverflowError) as exc:
        raise ScenarioError(f"{where}: {exc}") from exc


def _build(top: dict[str, Any], path: Path | None) -> Scenario:
    labels: dict[str, Point] = {}
    walls: list[Wall] = []
    bounds: tuple[float, float, float, float] | None = None
    if "room" in top:
        room = _keys("[room]", top["room"], _ROOM_KEYS)
        w = _num("room.width", room.get("width", 6.0), 0, 2 * MAX_COORDINATE, positive=True)
        d = _num("room.depth", room.get("depth", 6.0), 0, 2 * MAX_COORDINATE, positive=True)
        h = _height("room.wall_height", room.get("wall_height", DEFAULT_WALL_HEIGHT))
        x0 = _num("room.x0", room.get("x0", 0.0))
        y0 = _num("room.y0", room.get("y0", 0.0))
        if max(abs(x0 + w), abs(y0 + d)) > MAX_COORDINATE:
            raise ScenarioError(f"[room] extends beyond ±{MAX_COORDINATE:g} m")
        corners = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + d), (x0, y0 + d)]
        walls += [Wall(*corners[i], *corners[(i + 1) % 4], height=h) for i in range(4)]
        bounds = (x0, y0, x0 + w, y0 + d)
    n_obstacles = sum(len(_array(k, top.get(k, []), MAX_ITEMS)) for k in _OBSTACLE_KEYS)
    if n_obstacles > MAX_ITEMS:
        raise ScenarioError(
            f"{n_obstacles} obstacles (walls, cylinders, boxes); at most {MAX_ITEMS}"
        )
    for i, item in enumerate(top.get("walls", [])):
        where = f"walls[{i}]"
        wt = _keys(where, item, _WALL_KEYS)
        x0, y0, x1, y1 = (_num(f"{where}.{k}", _required(wt, where, k)) for k in _WALL_ENDS)
        height = _height(f"{where}.height", wt.get("height", DEFAULT_WALL_HEIGHT))
        if "label" in wt:
            _text(f"{where}.label", wt["label"])
        walls.append(Wall(x0, y0, x1, y1, height))
    cylinders: list[Cylinder] = []
    for i, item in enumerate(top.get("cylinders", [])):
        where = f"cylinders[{i}]"
        ct = _keys(where, item, _CYL_KEYS)
        c = Cylinder(
            _num(f"{where}.x", _required(ct, where, "x")),
            _num(f"{where}.y", _required(ct, where, "y")),
            _num(f"{where}.radius", ct.get("radius", 0.25), 0, MAX_COORDINATE, positive=True),
            _height(f"{where}.height", ct.get("height", DEFAULT_CYLINDER_HEIGHT)),
        )
        cylinders.append(c)
        if "label" in ct:
            labels[_text(f"{where}.label", ct["label"])] = (c.x, c.y)
    boxes: list[Box] = []
    for i, item in enumerate(top.get("boxes", [])):
        where = f"boxes[{i}]"
        bt = _keys(where, item, _BOX_KEYS)
        b = Box(
            _num(f"{where}.x", _required(bt, where, "x")),
            _num(f"{where}.y", _required(bt, where, "y")),
            _num(
                f"{where}.size_x",
                _required(bt, where, "size_x"),
                0,
                2 * MAX_COORDINATE,
                positive=True,
            ),
            _num(
                f"{where}.size_y",
                _required(bt, where, "size_y"),
                0,
                2 * MAX_COORDINATE,
                positive=True,
            ),
            _num(f"{where}.yaw", bt.get("yaw", 0.0), -4 * math.pi, 4 * math.pi),
            _height(f"{where}.height", bt.get("height", DEFAULT_BOX_HEIGHT)),
        )
        boxes.append(b)
        if "label" in bt:
            labels[_text(f"{where}.label", bt["label"])] = (b.x, b.y)
    grid: GridMap | None = None
    if "map" in top:
        map_path = Path(_text("map", top["map"]))
        if not map_path.is_absolute() and path is not None:
            map_path = path.parent / map_path
        grid = _load_map(map_path)
    world = World(tuple(walls), tuple(cylinders), tuple(boxes), grid=grid, bounds=bounds)
    enclosed = bounds is not None or grid is not None  # a room or a map bounds the world

    if "start" not in top:
        raise ScenarioError("a scenario needs a [start] table with x, y, yaw")
    st = _keys("[start]", top["start"], _START_KEYS)
    start = Pose2D(
        0.0,
        _num("start.x", _required(st, "[start]", "x")),
        _num("start.y", _required(st, "[start]", "y")),
        _num("start.yaw", st.get("yaw", 0.0), -4 * math.pi, 4 * math.pi),
    )
    robot = load_robot_config(_text("robot", top.get("robot", "guide_robot")))
    waypoints = _points("waypoints", top.get("waypoints", []))
    laps = _int("laps", top.get("laps", 1), 1, MAX_LAPS)
    mode = _choice("mode", top["mode"], DriveMode) if "mode" in top else None
    duration = _num("duration", top.get("duration", 60.0), 0, MAX_DURATION, positive=True)

    landmarks: tuple[Landmark, ...] = ()
    if "landmarks" in top:
        lt = _keys("[landmarks]", top["landmarks"], _LANDMARK_KEYS)
        nx = _int("landmarks.nx", lt.get("nx", 4), 1, MAX_LANDMARKS)
        ny = _int("landmarks.ny", lt.get("ny", 4), 1, MAX_LANDMARKS)
        if nx * ny > MAX_LANDMARKS:
            raise ScenarioError(
                f"landmarks.nx × landmarks.ny = {nx * ny} landmarks; at most {MAX_LANDMARKS}"
            )
        spacing = _num(
            "landmarks.spacing", lt.get("spacing", 1.0), 0, MAX_COORDINATE, positive=True
        )
        x0 = _num("landmarks.x0", lt.get("x0", 1.5))
        y0 = _num("landmarks.y0", lt.get("y0", 1.5))
        if max(abs(x0 + (nx - 1) * spacing), abs(y0 + (ny - 1) * spacing)) > MAX_COORDINATE:
            raise ScenarioError(f"[landmarks] grid extends beyond ±{MAX_COORDINATE:g} m")
        try:
            landmarks = landmark_grid(
                x0, y0, nx, ny, spacing, _height("landmarks.height", lt.get("height", 2.5))
            )
        except ConfigurationError as exc:
            raise ScenarioError(f"[landmarks]: {exc}") from exc

    user = None
    if "user" in top:
        ut = _keys("[user]", top["user"], _USER_KEYS)
        lap_times = _array("user.lap_times", ut.get("lap_times", []), MAX_LAPS)
        behaviour = _choice("user.behaviour", ut.get("behaviour", "follower"), UserBehaviour)
        user = UserRoute(
            route=_points("user.route", ut.get("route", [])),
            lap_times=tuple(
                _num(f"user.lap_times[{i}]", v, 0, MAX_DURATION, positive=True)
                for i, v in enumerate(lap_times)
            ),
            max_speed=_num("user.max_speed", ut.get("max_speed", 1.0), 0, MAX_SPEED, positive=True),
            behaviour=behaviour.value,
        )

    terrain = TerrainConfig()
    if "terrain" in top:
        tt = _keys("[terrain]", top["terrain"], _TERRAIN_KEYS)
        values: dict[str, Any] = {k: _terrain_value(k, v) for k, v in tt.items()}
        try:
            terrain = TerrainConfig(**values)
        except ConfigurationError as exc:
            raise ScenarioError(f"[terrain]: {exc}") from exc

    if enclosed:
        _inside(world.bounds, start, waypoints, user)
    _validate(world, robot, start, waypoints, user)
    if user is not None:
        _user_fits(world, robot, start, enclosed)
    return Scenario(
        name=_text("name", top.get("name", path.stem if path else "scenario")),
        description=_text("description", top.get("description", "")),
        source=_text("source", top.get("source", "")),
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


_OBSTACLE_KEYS = ("walls", "cylinders", "boxes")
_WALL_ENDS = ("x0", "y0", "x1", "y1")
_TERRAIN_INTS = {f.name for f in fields(TerrainConfig) if f.type in ("int", int)}


def _required(table: dict[str, Any], where: str, key: str) -> object:
    if key not in table:
        raise ScenarioError(f"{where} needs {key!r}")
    return table[key]


def _height(where: str, value: object) -> float:
    return _num(where, value, 0, MAX_HEIGHT, positive=True)


def _terrain_value(key: str, value: object) -> float | int:
    """A ``[terrain]`` value typed by its ``TerrainConfig`` field (ranges checked there)."""
    if key in _TERRAIN_INTS:
        return _int(f"terrain.{key}", value, 1, MAX_TERRAIN_COMPONENTS)
    return _num(f"terrain.{key}", value)


def _inside(
    bounds: tuple[float, float, float, float],
    start: Pose2D,
    waypoints: tuple[Point, ...],
    user: UserRoute | None,
) -> None:
    """Refuse a start, waypoint or route point outside the room or map."""
    x_min, y_min, x_max, y_max = bounds
    named = [("start", (start.x, start.y))]
    named += [(f"waypoints[{i}]", p) for i, p in enumerate(waypoints)]
    named += [(f"user.route[{i}]", p) for i, p in enumerate(user.route if user else ())]
    for what, (x, y) in named:
        if not (x_min <= x <= x_max and y_min <= y <= y_max):
            off = math.hypot(max(x_min - x, 0.0, x - x_max), max(y_min - y, 0.0, y - y_max))
            raise ScenarioError(
                f"{what} ({x:g}, {y:g}) lies {off:.3g} m outside the room/map "
                f"[{x_min:g}, {x_max:g}] × [{y_min:g}, {y_max:g}] m"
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
        clear = _clearance(world, np.array(pts))
        for i, (p, c) in enumerate(zip(pts, clear, strict=True)):
            what = (
                f"waypoint {i}" if i < len(waypoints) else f"user route point {i - len(waypoints)}"
            )
            if c < 0:
                raise ScenarioError(f"{what} {p} is inside an obstacle (clearance {c:.3f} m)")
    if not waypoints:
        return
    x_min, y_min, x_max, y_max = world.bounds
    # 5 cm cells, coarser where the world would need more than MAX_RASTER_CELLS of them
    area = max(x_max - x_min, 0.0) * max(y_max - y_min, 0.0)
    raster = max(_RASTER, math.sqrt(area / MAX_RASTER_CELLS))
    xs = np.arange(x_min + raster / 2, x_max, raster)
    ys = np.arange(y_min + raster / 2, y_max, raster)
    if xs.size == 0 or ys.size == 0:
        return
    gx, gy = np.meshgrid(xs, ys)
    cells = np.stack([gx.ravel(), gy.ravel()], axis=1)
    free = (_clearance(world, cells) >= radius).reshape(gx.shape)
    labelled, _ = ndimage.label(free)
    dist2 = (gx - start.x) ** 2 + (gy - start.y) ** 2
    near_start = np.where(free, dist2, np.inf)
    si, sj = np.unravel_index(int(np.argmin(near_start)), free.shape)
    region = labelled == labelled[si, sj]
    reach = max(_REACH_TOLERANCE, raster)
    for i, (wx, wy) in enumerate(waypoints):
        near = (gx - wx) ** 2 + (gy - wy) ** 2 <= reach**2
        if not np.any(region & near):
            raise ScenarioError(
                f"waypoint {i} ({wx}, {wy}) is unreachable from the start for a robot of "
                f"radius {radius} m"
            )


def user_start(robot: RobotConfig, start: Pose2D) -> Point:
    """Where the simulated user stands at the start: ``follow_distance`` behind the lead
    base along the robot's heading (as ``sim.simulation`` places the user), m, world."""
    lead = robot.mounts[MOUNT_LEAD_BASE]
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    back = UserConfig().follow_distance
    bx = start.x + c * lead.x - s * lead.y
    by = start.y + s * lead.x + c * lead.y
    return (bx - back * c, by - back * s)


def _user_fits(world: World, robot: RobotConfig, start: Pose2D, enclosed: bool) -> None:
    """Refuse a start that leaves no floor for the user behind the robot.

    The walls are thin segments (their clearance is never negative), so a user placed
    beyond a room's wall would walk outside the room, unseen by the collision check:
    the body's disc must lie inside the room or map as well as clear of every obstacle.
    """
    ux, uy = user_start(robot, start)
    body = UserConfig().body_radius
    x_min, y_min, x_max, y_max = world.bounds
    short = -float(_clearance(world, np.array([[ux, uy]]))[0]) + body
    if enclosed:
        short = max(short, x_min + body - ux, ux + body - x_max, y_min + body - uy)
        short = max(short, uy + body - y_max)
    if short > 0:
        raise ScenarioError(
            f"start ({start.x:g}, {start.y:g}, yaw {start.yaw:g}) leaves no room for the user "
            f"behind the robot: the user's body (radius {body:g} m) at ({ux:.2f}, {uy:.2f}) "
            f"would overlap an obstacle or leave the room/map by {short:.2f} m"
        )


def _clearance(world: World, points: np.ndarray[Any, np.dtype[np.float64]]) -> np.ndarray[Any, Any]:
    """``world.clearance`` in blocks, so points × obstacles arrays stay bounded."""
    n_obstacles = max(1, len(world.walls) + len(world.cylinders) + len(world.boxes))
    block = max(1, _CLEARANCE_BLOCK // n_obstacles)
    parts = [world.clearance(points[k : k + block]) for k in range(0, len(points), block)]
    return np.concatenate(parts) if parts else np.empty(0)
