"""Offline navigation on a known map: plan, then drive the simulated robot to a goal.

The ``ilead navigate`` tool. A ROS ``map_server``
map becomes both the simulated world (:meth:`~intelligent_lead.sim.world.World.from_occupancy`)
and the planner's map. The robot (:class:`~intelligent_lead.sim.robot.DiffDriveRobot`) drives
with no user in AUTONOMOUS mode (thesis Fig. 5.13) under the same on-board software as the
experiments, :class:`~intelligent_lead.runtime.system.GuideRobotSystem`: VFH+ on the
simulated laser scan (thesis §4.2) picks the direction to the current waypoint, the motion
controller (thesis (4.10) with O_T = 0) and the safety supervisor drive the wheels.

* **Global planner.** VFH+ alone is local and can be trapped (a U-shaped dead end); the
  waypoints come from A* on the map inflated by the robot radius plus a margin
  (:func:`~intelligent_lead.navigation.planner.plan_path`). When that finds no path the
  bare radius is tried; when that fails too the run ends with reason ``"no path"``. A goal
  nearer to an obstacle than the robot radius is replaced, for planning only, by the
  nearest reachable cell within ``goal_tolerance``.
* **Replanning.** When the remaining planned distance has not shrunk by
  ``stuck_progress`` m for ``stuck_time`` s the path is re-planned from the current pose
  (counted in ``replans``); after ``max_replans`` the run ends with reason ``"stuck"``.
* **Ideal localisation.** The pose tracker gets wheel odometry from the simulator and a
  perfect pose fix (the simulator's true pose, no noise) at ``fix_rate_hz`` in place of the
  ceiling-landmark camera: this tool measures planning and obstacle avoidance, not
  localisation.
* **Scoring.** Truth from the simulator: ``path_length`` is the distance the base origin
  travelled, ``min_clearance`` the smallest gap between the footprint disc and an obstacle
  (negative: overlap), ``collisions`` the number of times the footprint entered an
  obstacle. The simulator has no contact physics (a robot would pass through a wall), so a
  run ends at its first collision. ``success`` is true when the robot ends within
  ``goal_tolerance`` (1 m) of the goal before the timeout without a collision.

Shipped test maps and their manifest live in ``sim/scenarios/maps/``
(:func:`generate_test_maps` writes them, :func:`load_manifest` reads the runs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from intelligent_lead.errors import (
    ConfigurationError,
    InvalidInputError,
    NoPathError,
    ScenarioError,
)
from intelligent_lead.experiments.navigate_plant import (
    IdealLocalisationPlant,
    RecoveringPlant,
    check_endpoints,
)
from intelligent_lead.input_files import read_toml
from intelligent_lead.messages import (
    CONTROL_RATE_HZ,
    DriveMode,
    Pose2D,
)
from intelligent_lead.navigation import maps
from intelligent_lead.navigation.control import ControllerConfig
from intelligent_lead.navigation.occupancy import (
    OccupancyGrid,
    inflate,
    load_map_server,
    obstacle_outline,
)
from intelligent_lead.navigation.path_follow import PathFallbackVFH, PathFollowConfig
from intelligent_lead.navigation.recovery import Recovery, RecoveryConfig
from intelligent_lead.navigation.replanning import (
    PlannedPath,
    ProgressWatch,
    geodesic_distance,
    plan_with_fallbacks,
    remaining_distance,
)
from intelligent_lead.navigation.vfh import VFHConfig
from intelligent_lead.navigation.waypoints import WaypointTracker
from intelligent_lead.report.progress import barn_score, stalls
from intelligent_lead.runtime.configure import build_system_config
from intelligent_lead.runtime.loop import ControlClock, LoopHooks, run_closed_loop
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord, SystemConfig
from intelligent_lead.sim.robot import RobotConfig, load_robot_config
from intelligent_lead.sim.scenario import Scenario
from intelligent_lead.sim.sensors_laser import LaserConfig
from intelligent_lead.sim.simulation import SensorSuite, Simulation, SimulationConfig
from intelligent_lead.sim.terrain import TerrainConfig
from intelligent_lead.sim.world import World

__all__ = [
    "DEFAULT_LASER_RATE_HZ",
    "IdealLocalisationPlant",
    "MapRun",
    "NavigationConfig",
    "NavigationResult",
    "Outcome",
    "check_endpoints",
    "generate_test_maps",
    "load_manifest",
    "make_config",
    "maps_dir",
    "navigate",
    "navigate_map",
    "run_manifest_entry",
]

Point = tuple[float, float]

DEFAULT_LASER_RATE_HZ = 20.0
"""Hz: the scan rate :func:`make_config` uses (the control rate; see there)."""


class Outcome(Enum):
    """How a navigation run ended (the JSON ``reason``)."""

    REACHED = "reached"
    NO_PATH = "no path"
    TIMEOUT = "timeout"
    COLLISION = "collision"
    STUCK = "stuck"


@dataclass(frozen=True, slots=True)
class NavigationConfig:
    """One robot, its laser and its limits, and the run's rules.

    Attributes:
        robot: robot description (footprint radius, wheels, laser mount).
        laser: simulated scanner.
        max_speed: cruise and top forward speed, m/s.
        timeout: simulated time limit, s.
        goal_tolerance: success radius around the goal, m [1.0].
        reach_radius: a waypoint counts as reached within this distance, m.
        plan_margins: clearances beyond the robot radius the planner tries in turn, m; the
            first that gives a path wins (wide margins keep the waypoints clear of the
            VFH+ enlargement radius r_r + d_s, so a waypoint's sector is not blocked).
        stuck_time: no progress for this long triggers a recovery and a replan, s.
        stuck_progress: progress (m of remaining planned distance) that resets the timer.
        max_replans: recoveries (each followed by a replan) allowed before the run ends
            as ``stuck``.
        slow_clearance: VFH+ slows down when the nearest obstacle in the chosen half-plane
            is closer than this beyond the robot radius, m (VFH+ default 1.0 m).
        stop_inset: the safety supervisor's stop zone is the footprint shrunk by this, m
            (default 0.06 m, 2σ of the simulated Hokuyo's range noise): a laser point
            inside it is a collision, not noise on the edge of a gap. The guide robot's
            zone (radius + 0.1 m) would stop the robot in every gap of a cylinder field
            that leaves it less than 0.1 m on each side.
        recovery: the back-up-and-rotate manoeuvre run before a replan.
        control_rate_hz: control loop rate, Hz.
        fix_rate_hz: rate of the ideal pose fixes, Hz.
        physics_rate_hz: simulator physics rate, Hz.
        seed: master seed of the simulator (slip, laser noise).
    """

    robot: RobotConfig
    laser: LaserConfig = field(default_factory=LaserConfig)
    max_speed: float = 0.5
    timeout: float = 20.0
    goal_tolerance: float = 1.0
    reach_radius: float = 0.3
    plan_margins: tuple[float, ...] = (0.3, 0.2, 0.1, 0.05, 0.0)
    stuck_time: float = 4.0
    stuck_progress: float = 0.1
    max_replans: int = 3
    slow_clearance: float = 0.3
    stop_inset: float = 0.06
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    control_rate_hz: float = CONTROL_RATE_HZ
    fix_rate_hz: float = 10.0
    physics_rate_hz: float = 100.0
    seed: int = 0

    def __post_init__(self) -> None:
        positive = {
            "max_speed": self.max_speed,
            "timeout": self.timeout,
            "goal_tolerance": self.goal_tolerance,
            "reach_radius": self.reach_radius,
            "stuck_time": self.stuck_time,
            "stuck_progress": self.stuck_progress,
            "slow_clearance": self.slow_clearance,
            "control_rate_hz": self.control_rate_hz,
            "fix_rate_hz": self.fix_rate_hz,
            "physics_rate_hz": self.physics_rate_hz,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be positive, got {value}")
        if not self.plan_margins or not all(math.isfinite(m) and m >= 0 for m in self.plan_margins):
            raise ConfigurationError(
                f"plan_margins must be non-empty and ≥ 0, got {self.plan_margins}"
            )
        if not (
            math.isfinite(self.stop_inset) and 0 <= self.stop_inset < self.robot.footprint_radius
        ):
            raise ConfigurationError(
                f"stop_inset must be in [0, robot radius), got {self.stop_inset}"
            )
        if self.max_replans < 0:
            raise ConfigurationError(f"max_replans must be ≥ 0, got {self.max_replans}")
        if self.reach_radius > self.goal_tolerance:
            raise ConfigurationError("reach_radius must not exceed goal_tolerance")


@dataclass(frozen=True, slots=True)
class NavigationResult:
    """The outcome of one run (truth from the simulator).

    Attributes:
        success: ended within ``goal_tolerance`` of the goal, before the timeout, no collision.
        reason: how the run ended.
        time: simulated time when the goal was reached, else when the run ended, s.
        path_length: distance travelled by the base origin, m.
        min_clearance: smallest footprint-to-obstacle gap, m (negative: overlap; inf in an
            empty world).
        collisions: times the footprint entered an obstacle.
        replans: re-plannings after getting stuck.
        distance_to_goal: final distance from the base origin to the goal, m.
        final_pose: true pose at the end (world).
        planned_path: the first plan's waypoints (world, m); empty without a path.
        optimal_time: the BARN score's T_opt = reference path length / max speed, s (NaN
            without a reference path).
        stall_time: time spent without progress toward the goal, s (stretches over 1 s
            in which the geodesic distance to the goal did not fall by 0.1 m; see
            :func:`~intelligent_lead.report.progress.stalls`).
        longest_stall: the longest such stretch, s.
        recoveries: recovery manoeuvres run.
        fallback_fraction: share of the VFH+ decisions the path fallback made.
    """

    success: bool
    reason: Outcome
    time: float
    path_length: float
    min_clearance: float
    collisions: int
    replans: int
    distance_to_goal: float
    final_pose: Pose2D
    planned_path: tuple[Point, ...]
    optimal_time: float = math.nan
    stall_time: float = 0.0
    longest_stall: float = 0.0
    recoveries: int = 0
    fallback_fraction: float = 0.0

    @property
    def barn_score(self) -> float:
        """``success × T_opt / clip(T, 2 T_opt, 8 T_opt)`` (BARN), NaN without T_opt."""
        if not (math.isfinite(self.optimal_time) and self.optimal_time > 0):
            return math.nan
        return barn_score(self.success, self.time, self.optimal_time)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``ilead navigate --json`` (non-finite numbers → null)."""

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        p = self.final_pose
        return {
            "success": self.success,
            "time": num(self.time),
            "path_length": num(self.path_length),
            "min_clearance": num(self.min_clearance),
            "collisions": self.collisions,
            "reason": self.reason.value,
            "replans": self.replans,
            "distance_to_goal": num(self.distance_to_goal),
            "final_pose": {"x": p.x, "y": p.y, "yaw": p.yaw},
            "planned_path": [[x, y] for x, y in self.planned_path],
            "barn_score": num(self.barn_score),
            "optimal_time": num(self.optimal_time),
            "stall_time": num(self.stall_time),
            "longest_stall": num(self.longest_stall),
            "recoveries": self.recoveries,
            "fallback_fraction": num(self.fallback_fraction),
        }


def make_config(
    robot: str | Path = "guide_robot",
    *,
    robot_radius: float | None = None,
    max_speed: float | None = None,
    timeout: float = 20.0,
    seed: int = 0,
    laser: LaserConfig | None = None,
) -> NavigationConfig:
    """A :class:`NavigationConfig` from a robot preset with optional overrides.

    Args:
        robot: shipped robot name (``guide_robot``, ``small_robot``) or a TOML path.
        robot_radius: overrides the preset's footprint radius, m.
        max_speed: cruise and top speed, m/s; also raises or lowers the wheel-speed limit to
            it. Default: min(0.5, the preset's wheel-speed limit).
        timeout: simulated time limit, s.
        seed: simulator seed.
        laser: scanner; default the Hokuyo UTM-30LX of the thesis (1,081 beams over 270°)
            read at the 20 Hz control rate: the system folds only the newest scan into
            VFH+ at each tick, so the 40 Hz scans in between would be computed and unused.

    Raises:
        ScenarioError: unknown robot. ConfigurationError: bad overrides.
    """
    preset = load_robot_config(robot)
    if robot_radius is not None:
        if not (math.isfinite(robot_radius) and robot_radius > 0):
            raise ConfigurationError(f"robot radius must be positive, got {robot_radius}")
        preset = replace(preset, footprint_radius=float(robot_radius))
    if max_speed is None:
        speed = min(ControllerConfig().cruise_speed, preset.max_wheel_speed)
    else:
        if not (math.isfinite(max_speed) and max_speed > 0):
            raise ConfigurationError(f"max speed must be positive, got {max_speed}")
        speed = float(max_speed)
        preset = replace(preset, max_wheel_speed=speed)
    return NavigationConfig(
        robot=preset,
        laser=laser if laser is not None else LaserConfig(rate_hz=DEFAULT_LASER_RATE_HZ),
        max_speed=speed,
        timeout=timeout,
        seed=seed,
    )


# ---------------------------------------------------------------------- planning
def _plan(
    grid: OccupancyGrid, start: Point, goal: Point, radius: float, config: NavigationConfig
) -> PlannedPath:
    """The margin ladder of ``config`` (see :func:`plan_with_fallbacks`)."""
    return plan_with_fallbacks(
        grid,
        start,
        goal,
        radius,
        config.plan_margins,
        start_within=config.reach_radius,
        goal_within=config.goal_tolerance,
    )


# ---------------------------------------------------------------------- the run
def _system_config(config: NavigationConfig, waypoints: Sequence[Point]) -> SystemConfig:
    """The one builder on the tool's robot; the tool states what it sets on purpose: its
    speed, reach and slow-down distance, the plain controller and VFH+ turn limits (no
    user walks behind the robot, so the guide robot's gentler turns do not apply) and
    its stop zone (see ``NavigationConfig.stop_inset``)."""
    plain_controller = ControllerConfig()
    overrides: dict[str, object] = {
        "reach_radius": config.reach_radius,
        "vfh.slow_clearance": config.slow_clearance,
        "vfh.max_yaw_rate": VFHConfig().max_yaw_rate,
        "controller.cruise_speed": config.max_speed,
        "controller.max_linear": config.max_speed,
        "controller.distance_gains": plain_controller.distance_gains,
        "controller.max_angular": plain_controller.max_angular,
        "controller.max_curvature": plain_controller.max_curvature,
        "controller.feedforward": plain_controller.feedforward,
        "safety.robot_radius": config.robot.footprint_radius - config.stop_inset,
        "safety.stop_margin": 0.0,
    }
    return build_system_config(
        config.robot, DriveMode.AUTONOMOUS, waypoints=tuple(waypoints), overrides=overrides
    )


def _reference_length(grid: OccupancyGrid, start: Point, goal: Point, radius: float) -> float:
    """Length of the shortest path on the map inflated by the bare radius, m (the BARN
    score's reference when none is given); NaN without one."""
    try:
        path = plan_with_fallbacks(
            grid,
            start,
            goal,
            radius,
            (0.0,),
            start_within=0.3,
            goal_within=1.0,
            clearance_weight=0.0,
        )
    except NoPathError:
        return math.nan
    return path.length


def navigate(
    grid: OccupancyGrid,
    start: Pose2D,
    goal: Point,
    config: NavigationConfig,
    reference_length: float | None = None,
) -> NavigationResult:
    """Drive from ``start`` to ``goal`` on ``grid`` (see the module docstring).

    Args:
        grid: the map (world frame).
        start: start pose (world, m and rad); its ``t`` is ignored.
        goal: goal position (world, m).
        config: robot, laser, limits and rules.
        reference_length: the BARN score's reference path length, m; default the shortest
            path on the map inflated by the robot radius.

    Raises:
        InvalidInputError: start or goal outside the map or inside an obstacle, a bad
            reference length.
    """
    radius = config.robot.footprint_radius
    start = Pose2D(0.0, float(start.x), float(start.y), float(start.yaw))
    goal = (float(goal[0]), float(goal[1]))
    check_endpoints(grid, start, goal, radius)
    if reference_length is not None and not (
        math.isfinite(reference_length) and reference_length > 0
    ):
        raise InvalidInputError(f"reference length must be positive, got {reference_length}")
    reference = (
        reference_length
        if reference_length is not None
        else _reference_length(grid, (start.x, start.y), goal, radius)
    )
    optimal = reference / config.max_speed
    world = World.from_occupancy(grid)
    start_clear = float(world.clearance(np.array([start.x, start.y]))[0]) - radius
    try:
        plan = _plan(grid, (start.x, start.y), goal, radius, config)
    except NoPathError:
        return NavigationResult(
            success=False,
            reason=Outcome.NO_PATH,
            time=0.0,
            path_length=0.0,
            min_clearance=start_clear,
            collisions=0,
            replans=0,
            distance_to_goal=math.dist((start.x, start.y), goal),
            final_pose=start,
            planned_path=(),
            optimal_time=optimal,
        )
    scenario = Scenario(
        name="navigate",
        description="ilead navigate run",
        source="",
        world=world,
        robot=config.robot,
        start=start,
        waypoints=plan.waypoints,
        laps=1,
        landmarks=(),
        user=None,
        terrain=TerrainConfig(),
        mode=DriveMode.AUTONOMOUS,
        duration=config.timeout,
    )
    sim = Simulation(
        SimulationConfig(
            scenario=scenario,
            seed=config.seed,
            sensors=SensorSuite(laser=config.laser),
            with_user=False,
            physics_rate_hz=config.physics_rate_hz,
        )
    )
    system_config = _system_config(config, plan.waypoints)
    system = GuideRobotSystem(system_config)
    controller = system_config.controller
    # the admissible speed brakes as the slower of the command ramp and the wheels can
    decel = min(controller.max_linear_accel, controller.kinematics.max_wheel_accel)
    follow = PathFollowConfig(cruise_speed=config.max_speed, deceleration=decel)
    vfh = PathFallbackVFH(system_config.vfh, follow)
    vfh.set_known_obstacles(obstacle_outline(grid))
    vfh.set_path(plan.dense)
    system.vfh = vfh
    recovery = Recovery(config.recovery, grid, radius)
    plant = RecoveringPlant(
        IdealLocalisationPlant(sim, config.fix_rate_hz),
        recovery,
        system_config.controller.kinematics,
    )
    monitor = _RunMonitor(grid, goal, radius, config, system, sim, recovery)
    run_closed_loop(
        plant,
        system,
        config.timeout,
        ControlClock(config.control_rate_hz),
        LoopHooks(on_step=monitor.on_step, should_stop=monitor.should_stop),
    )
    truth = sim.truth().robot
    distance = math.dist((truth.x, truth.y), goal)
    collisions = sim.stats.robot_collisions
    reason = monitor.outcome
    if reason is None:
        reached = monitor.reached_at is not None
        reason = (
            Outcome.COLLISION if collisions else Outcome.REACHED if reached else Outcome.TIMEOUT
        )
    success = reason is Outcome.REACHED and distance <= config.goal_tolerance and collisions == 0
    if reason is Outcome.REACHED and not success:
        reason = Outcome.COLLISION if collisions else Outcome.TIMEOUT
    time = monitor.reached_at if monitor.reached_at is not None else sim.t
    stall = stalls(monitor.times, monitor.to_go)
    return NavigationResult(
        success=success,
        reason=reason,
        time=time,
        path_length=sim.robot.distance,
        min_clearance=min(start_clear, sim.stats.min_robot_clearance),
        collisions=collisions,
        replans=monitor.replans,
        distance_to_goal=distance,
        final_pose=truth,
        planned_path=plan.waypoints,
        optimal_time=optimal,
        stall_time=stall.total,
        longest_stall=stall.longest,
        recoveries=recovery.count,
        fallback_fraction=vfh.fallback_ticks / vfh.decisions if vfh.decisions else 0.0,
    )


class _RunMonitor:
    """Loop hooks: goal reached, collision, progress, recovery and replanning."""

    def __init__(
        self,
        grid: OccupancyGrid,
        goal: Point,
        radius: float,
        config: NavigationConfig,
        system: GuideRobotSystem,
        sim: Simulation,
        recovery: Recovery,
    ) -> None:
        self.grid = grid
        self.goal = goal
        self.radius = radius
        self.config = config
        self.system = system
        self.sim = sim
        self.recovery = recovery
        self.outcome: Outcome | None = None
        self.reached_at: float | None = None
        self.replans = 0
        self.watch = ProgressWatch(config.stuck_time, config.stuck_progress)
        blocked = inflate(grid, radius).occupied
        cell = grid.world_to_cell(np.asarray(goal))
        self._to_go = geodesic_distance(blocked, (int(cell[0]), int(cell[1])), grid.resolution)
        self.times: list[float] = []
        self.to_go: list[float] = []
        self._pending: Pose2D | None = None

    def _distance_to_go(self, pose: Pose2D) -> float:
        cell = self.grid.world_to_cell(np.array([pose.x, pose.y]))
        if not bool(self.grid.contains(cell)):
            return math.nan
        d = float(self._to_go[int(cell[0]), int(cell[1])])
        return d if math.isfinite(d) else math.nan

    def on_step(self, record: StepRecord) -> None:
        if self.sim.stats.robot_collisions:
            self.outcome = Outcome.COLLISION
            return
        if record.finished:
            if self.reached_at is None:
                self.reached_at = record.t
            return
        pose = record.pose
        if pose is None:
            return
        self.times.append(record.t)
        self.to_go.append(self._distance_to_go(pose))
        if self.recovery.active:
            return
        if self._pending is not None:
            # the manoeuvre is over: replan from where it left the robot
            self._pending = None
            self._replan(record.t, pose)
            return
        tracker = self.system.waypoints
        if not isinstance(tracker, WaypointTracker):
            return
        remaining = remaining_distance((pose.x, pose.y), tracker.waypoints[tracker.index :])
        if not self.watch.update(record.t, remaining):
            return
        if self.replans >= self.config.max_replans:
            self.outcome = Outcome.STUCK
            return
        try:
            plan = _plan(self.grid, (pose.x, pose.y), self.goal, self.radius, self.config)
        except NoPathError:
            self.outcome = Outcome.STUCK
            return
        first = plan.dense[min(len(plan.dense) - 1, 6)]
        face = math.atan2(first[1] - pose.y, first[0] - pose.x)
        self.recovery.start(record.t, pose, face)
        self._pending = pose

    def _replan(self, t: float, pose: Pose2D) -> None:
        self.replans += 1
        try:
            plan = _plan(self.grid, (pose.x, pose.y), self.goal, self.radius, self.config)
        except NoPathError:
            self.outcome = Outcome.STUCK
            return
        self.system.waypoints = WaypointTracker(plan.waypoints, self.config.reach_radius)
        vfh = self.system.vfh
        if isinstance(vfh, PathFallbackVFH):
            vfh.set_path(plan.dense)
        self.system.vfh.reset()
        self.watch.reset(t)

    def should_stop(self, record: StepRecord) -> bool:
        if self.outcome is not None:
            return True
        if self.reached_at is not None:
            v, w = self.sim.truth().robot_velocity
            if abs(v) < 0.01 and abs(w) < 0.05:
                self.outcome = Outcome.REACHED
                return True
        return False


def navigate_map(
    yaml_path: str | Path,
    start: Pose2D,
    goal: Point,
    config: NavigationConfig,
    reference_length: float | None = None,
) -> NavigationResult:
    """:func:`navigate` on a ROS ``map_server`` map file.

    Raises:
        ScenarioError: invalid map. InvalidInputError: bad start or goal.
    """
    return navigate(load_map_server(yaml_path), start, goal, config, reference_length)


# ---------------------------------------------------------------------- shipped maps
def maps_dir() -> Path:
    """Folder of the shipped test maps and their ``manifest.toml``."""
    return Path(str(resources.files("intelligent_lead.sim") / "scenarios" / "maps"))


_MAP_FILES: dict[str, str] = {
    "corridor_wide": "A 8 m corridor 1.6 m wide.",
    "corridor_narrow": "A 6 m corridor 1.0 m wide.",
    "door": "A 6 m room split by a wall with a 1.4 m door.",
    "door_narrow": "The same room with a 0.3 m door (too narrow for both robots).",
    "clutter_1": "A 6 m room with 10 random discs (seed 1).",
    "clutter_2": "As clutter_1, seed 2.",
    "clutter_3": "As clutter_1, seed 3.",
    "dead_end": "A 6 m room with a U-shaped trap 3 m deep, 1.4 m wide, open toward −x.",
    "dead_end_narrow": "A trap 0.5 m wide: its far end is unreachable for the guide robot.",
    "thesis_room": "The 6 m × 6 m room of thesis §5.2 with its four 0.5 m cylinders.",
}


def _test_map(name: str) -> OccupancyGrid:
    if name == "corridor_wide":
        return maps.corridor_map(length=8.0, width=1.6)
    if name == "corridor_narrow":
        return maps.corridor_map(length=6.0, width=1.0)
    if name == "door":
        return maps.door_map(size=6.0, door_width=1.4)
    if name == "door_narrow":
        return maps.door_map(size=6.0, door_width=0.3)
    if name.startswith("clutter_"):
        rng = np.random.default_rng(int(name.removeprefix("clutter_")))
        return maps.cluttered_map(rng, size=6.0, count=10, keep_clear=((1.0, 1.0), (5.0, 5.0)))
    if name == "dead_end":
        return maps.dead_end_map(size=6.0, depth=3.0, width=1.4)
    if name == "dead_end_narrow":
        return maps.dead_end_map(size=6.0, depth=3.0, width=0.5)
    if name == "thesis_room":
        return maps.thesis_room_map()
    raise InvalidInputError(f"unknown test map {name!r}; known: {sorted(_MAP_FILES)}")


def generate_test_maps(directory: str | Path) -> list[Path]:
    """Write every test map as ``NAME.yaml`` + ``NAME.pgm`` into ``directory``.

    The shipped maps in :func:`maps_dir` were written by this function; a test checks that
    they still agree with it.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in _MAP_FILES:
        path = out / f"{name}.yaml"
        maps.write_map_server(_test_map(name), path)
        written.append(path)
    return written


@dataclass(frozen=True, slots=True)
class MapRun:
    """One row of the shipped manifest.

    Attributes:
        name: run name.
        map: map YAML path.
        start: (x, y, yaw), m and rad.
        goal: (x, y), m.
        robot: robot preset name.
        timeout: simulated time limit, s.
        expect: the expected :class:`Outcome`.
        note: why this run is in the set.
    """

    name: str
    map: Path
    start: tuple[float, float, float]
    goal: Point
    robot: str
    timeout: float
    expect: Outcome
    note: str = ""


def _floats(where: str, value: object, n: int) -> tuple[float, ...]:
    if not (isinstance(value, list) and len(value) == n):
        raise ScenarioError(f"{where} must be a list of {n} numbers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ScenarioError(f"{where} must hold finite numbers, got {value!r}")
        out.append(float(v))
    return tuple(out)


_RUN_KEYS = {"name", "map", "start", "goal", "robot", "timeout", "expect", "note"}


def load_manifest(path: str | Path | None = None) -> tuple[MapRun, ...]:
    """The runs of a manifest TOML (``[[run]]`` tables); default: the shipped one.

    Raises:
        ScenarioError: unreadable file, unknown keys, bad values.
    """
    file = Path(path) if path is not None else maps_dir() / "manifest.toml"
    raw = read_toml(file, "manifest", ScenarioError)
    runs = []
    for i, item in enumerate(raw.get("run", [])):
        where = f"{file} run[{i}]"
        if not isinstance(item, dict):
            raise ScenarioError(f"{where} must be a table")
        unknown = set(item) - _RUN_KEYS
        if unknown:
            raise ScenarioError(f"{where}: unknown keys {sorted(unknown)}")
        try:
            expect = Outcome(str(item.get("expect", "reached")))
        except ValueError:
            raise ScenarioError(
                f"{where}: expect must be one of {[o.value for o in Outcome]}"
            ) from None
        start = _floats(f"{where}.start", item.get("start"), 3)
        goal = _floats(f"{where}.goal", item.get("goal"), 2)
        timeout = _floats(f"{where}.timeout", [item.get("timeout", 20.0)], 1)[0]
        runs.append(
            MapRun(
                name=str(item.get("name", f"run{i}")),
                map=file.parent / str(item["map"]),
                start=(start[0], start[1], start[2]),
                goal=(goal[0], goal[1]),
                robot=str(item.get("robot", "guide_robot")),
                timeout=timeout,
                expect=expect,
                note=str(item.get("note", "")),
            )
        )
    return tuple(runs)


def run_manifest_entry(run: MapRun, seed: int = 0) -> NavigationResult:
    """Run one manifest row with its robot preset's defaults."""
    config = make_config(run.robot, timeout=run.timeout, seed=seed)
    start = Pose2D(0.0, *run.start)
    return navigate_map(run.map, start, run.goal, config)
