"""The closed-loop plant: world, shaking robot, walking user, lead arm and every sensor.

:class:`Simulation` is what a real robot is to the pipeline: it takes wheel commands
(:meth:`Simulation.apply`) and produces timestamped sensor messages
(:meth:`Simulation.advance`) at each sensor's native rate on one simulated clock
(:class:`~intelligent_lead.sim.clock.Scheduler`, integer nanoseconds, so 250/100/40/30/10 Hz
never drift). Physics (robot, user, lead IK) steps at ``physics_rate_hz``; each sensor
reads the state at its own instants. Ground truth is available at any time
(:meth:`Simulation.truth`) so experiments can score estimators, not only behaviour.

Times are ``tick_ns / 1e9`` exactly, the same rounding a ROS bag applies, so a recorded run
replays bit-identically. Laser values are rounded to float32 (a ROS ``LaserScan`` field type)
for the same reason.

Deterministic for a seed: one :class:`numpy.random.SeedSequence` is spawned into an
independent generator per component, so adding a sensor does not change the others' noise.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.geometry.transforms import invert_transform
from intelligent_lead.messages import (
    Frame,
    InputMessage,
    Joint,
    LaserScan,
    LeadKind,
    Pose2D,
    WheelCommand,
)
from intelligent_lead.sim.clock import Scheduler
from intelligent_lead.sim.handle import (
    LeadArmConfig,
    LeadArmSample,
    LeadArmState,
    _couple,
)
from intelligent_lead.sim.robot import DiffDriveRobot
from intelligent_lead.sim.scenario import Scenario
from intelligent_lead.sim.sensors_encoders import EncoderModel, EncoderModelConfig
from intelligent_lead.sim.sensors_force import ForceSensor, ForceSensorConfig
from intelligent_lead.sim.sensors_imu import ImuConfig, ImuModel
from intelligent_lead.sim.sensors_landmark import LandmarkConfig, LandmarkLocaliser
from intelligent_lead.sim.sensors_laser import LaserConfig, LaserScanner
from intelligent_lead.sim.sensors_link_imu import LinkImuChain, LinkImuConfig
from intelligent_lead.sim.sensors_odometry import OdometryConfig, WheelOdometrySensor
from intelligent_lead.sim.sensors_skeleton import SkeletonCamera, SkeletonCameraConfig
from intelligent_lead.sim.terrain import GroundRoughness
from intelligent_lead.sim.user import (
    GestureSegment,
    Handedness,
    LeaderRoute,
    ScheduledEvent,
    UserBehaviour,
    UserConfig,
    WalkingUser,
)
from intelligent_lead.sim.world import World

__all__ = [
    "MessageFilter",
    "SensorSuite",
    "Simulation",
    "SimulationConfig",
    "SimulationStats",
    "Truth",
]

FloatArray = NDArray[np.float64]

MessageFilter = Callable[[InputMessage], InputMessage | None]
"""A hook between a sensor and the pipeline (fault injection): return None to drop."""


@dataclass(frozen=True, slots=True)
class SensorSuite:
    """Configurations of every simulated sensor (defaults: the thesis's hardware)."""

    laser: LaserConfig = field(default_factory=LaserConfig)
    landmark: LandmarkConfig = field(default_factory=LandmarkConfig)
    skeleton: SkeletonCameraConfig = field(default_factory=SkeletonCameraConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    encoders: EncoderModelConfig = field(default_factory=EncoderModelConfig)
    force: ForceSensorConfig = field(default_factory=ForceSensorConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    link_imu: LinkImuConfig = field(default_factory=LinkImuConfig)
    """The link-angle lead's AHRS units (robots whose ``lead`` is ``link_angle``)."""


@dataclass(frozen=True, slots=True)
class SimulationConfig:
    """Everything that defines one simulated run.

    Attributes:
        scenario: world, robot, start, landmarks, user route (see ``sim.scenario``).
        seed: master seed; the run is a pure function of it.
        sensors: sensor models.
        user: anthropometry and gait; None takes the defaults with the scenario's
            maximum speed.
        behaviour: overrides the scenario's user behaviour.
        with_user: False runs without a user (autonomous mode).
        user_offset: where the user starts, behind the lead base along the robot's −x, m
            (None: the user's ``follow_distance``).
        gestures: the GESTURES script (experiment 5.1); None = the default script.
        events: user disturbances (let go, stumble, over-speed, bend).
        physics_rate_hz: rate of the robot/user/lead physics step (the encoder rate).
        message_filter: a hook on every sensor message (fault injection).
    """

    scenario: Scenario
    seed: int = 0
    sensors: SensorSuite = field(default_factory=SensorSuite)
    user: UserConfig | None = None
    behaviour: UserBehaviour | None = None
    with_user: bool | None = None
    user_offset: float | None = None
    gestures: tuple[GestureSegment, ...] | None = None
    events: tuple[ScheduledEvent, ...] = ()
    physics_rate_hz: float = 250.0
    message_filter: MessageFilter | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.physics_rate_hz) and self.physics_rate_hz > 0):
            raise ConfigurationError("physics_rate_hz must be positive")


@dataclass(frozen=True, slots=True)
class Truth:
    """Ground truth at one instant.

    Positions of the user's joints are in ``lead_base`` (the frame of the lead outputs),
    robot and user floor positions in ``world``.
    """

    t: float
    robot: Pose2D
    robot_velocity: tuple[float, float]
    base_tilt: tuple[float, float, float]
    user_position: tuple[float, float] | None
    user_speed: float
    user_holding: bool
    joints_lead: dict[Joint, FloatArray]
    wrist_lead: FloatArray | None
    user_distance: float
    """(4.9) evaluated on the true shoulders and torso, m (NaN without a user)."""
    robot_clearance: float
    """Distance from the robot's footprint to the nearest obstacle, m (negative: overlap)."""
    user_clearance: float
    """Distance from the user's body circle to the nearest obstacle, m (inf without user)."""
    joint_angles: FloatArray | None


@dataclass(slots=True)
class SimulationStats:
    """Counters of a run."""

    physics_steps: int = 0
    messages: dict[str, int] = field(default_factory=dict)
    dropped_by_filter: dict[str, int] = field(default_factory=dict)
    robot_collisions: int = 0
    user_collisions: int = 0
    robot_in_collision: bool = False
    user_in_collision: bool = False
    min_robot_clearance: float = math.inf
    min_user_clearance: float = math.inf
    lead_out_of_reach: int = 0


class Simulation:
    """One simulated run; see the module docstring.

    Args:
        config: the run's definition.
    """

    def __init__(self, config: SimulationConfig) -> None:
        self.config = config
        scenario = config.scenario
        seeds = np.random.SeedSequence(config.seed).spawn(12)
        rngs = [np.random.default_rng(s) for s in seeds]
        self.world = scenario.world
        self._terrain = GroundRoughness(scenario.terrain, rngs[0])
        self.robot = DiffDriveRobot(
            scenario.robot, replace(scenario.start, t=0.0), rngs[1], self._terrain
        )
        s = config.sensors
        self.laser = LaserScanner(s.laser, rngs[2])
        self.landmarks = (
            LandmarkLocaliser(s.landmark, scenario.landmarks, rngs[3])
            if scenario.landmarks
            else None
        )
        self.skeleton = SkeletonCamera(s.skeleton, rngs[4])
        self.imu = ImuModel(s.imu, rngs[5])
        self.encoders = EncoderModel(s.encoders, rngs[6])
        self.force = ForceSensor(s.force, rngs[7])
        self.odometry = WheelOdometrySensor(s.odometry, rngs[8])
        self.user, self.arm = self._make_user(rngs[9])
        self._user_body = _UserBodyObstacles(self.world, self.robot)
        self._command = WheelCommand(t=0.0, left=0.0, right=0.0)
        self._sample: LeadArmSample | None = None
        self._sample_t = math.nan  # the physics state _sample belongs to
        self.stats = SimulationStats()

        self._clock = Scheduler()
        self._physics = self._clock.add("physics", config.physics_rate_hz)
        self._tasks: dict[str, Callable[[float], InputMessage | None]] = {}
        self._imu_state_t = -math.inf
        self.link_imu: LinkImuChain | None = None
        if self.user is not None and scenario.robot.lead is LeadKind.LINK_ANGLE:
            # the link-angle lead: AHRS units instead of the encoders and the handle IMU
            assert self.arm is not None
            self.link_imu = LinkImuChain(s.link_imu, self.arm.config.chain, rngs[10])
            for unit in range(self.link_imu.n_units):
                self._add(f"link_imu_{unit}", s.link_imu.rate_hz, self._link_imu_task(unit))
        elif self.user is not None:
            self._add("encoders", s.encoders.spec.rate_hz, self._measure_encoders)
            self._add("imu", s.imu.rate_hz, self._measure_imu)
        if self.user is not None:
            self._add("skeleton", s.skeleton.rate_hz, self._measure_skeleton)
            self._add("force", s.force.rate_hz, self._measure_force)
        self._add("laser", s.laser.rate_hz, self._measure_laser)
        if self.landmarks is not None:
            self._add("landmark", s.landmark.rate_hz, self._measure_landmark)
        self._add("odometry", s.odometry.rate_hz, self._measure_odometry)
        self._t_ns = 0
        self._physics_step(0.0, first=True)

    # ------------------------------------------------------------------ construction
    def _make_user(
        self, rng: np.random.Generator
    ) -> tuple[WalkingUser | None, LeadArmState | None]:
        cfg = self.config
        route = cfg.scenario.user
        with_user = cfg.with_user if cfg.with_user is not None else route is not None
        if not with_user:
            return None, None
        if cfg.user is not None:
            user_cfg = cfg.user
        else:
            # a scenario's user slower than the default pace keeps to its own top speed
            top = route.max_speed if route else 1.0
            user_cfg = UserConfig(
                max_speed=top, comfortable_speed=min(UserConfig().comfortable_speed, top)
            )
        behaviour = cfg.behaviour or UserBehaviour(route.behaviour if route else "follower")
        base = self.robot.lead_base_pose_world()
        yaw = cfg.scenario.start.yaw
        # The user stands behind the lead base, facing the robot's heading.
        bx, by = base[0, 3], base[1, 3]
        offset = user_cfg.follow_distance if cfg.user_offset is None else cfg.user_offset
        start = Pose2D(
            t=0.0,
            x=float(bx - offset * math.cos(yaw)),
            y=float(by - offset * math.sin(yaw)),
            yaw=yaw,
        )
        leader_route = None
        if behaviour is UserBehaviour.LEADER:
            if route is None or not route.route:
                raise ConfigurationError("a LEADER user needs a route in the scenario")
            leader_route = LeaderRoute(waypoints=route.route, lap_times=route.lap_times or (120.0,))
        user = WalkingUser(
            user_cfg,
            behaviour,
            start,
            rng,
            route=leader_route,
            script=cfg.gestures,
            events=cfg.events,
        )
        arm = LeadArmState(LeadArmConfig())
        return user, arm

    def _add(self, name: str, rate_hz: float, fn: Callable[[float], InputMessage | None]) -> None:
        self._clock.add(name, rate_hz)
        self._tasks[name] = fn
        self.stats.messages[name] = 0
        self.stats.dropped_by_filter[name] = 0

    # ------------------------------------------------------------------ public API
    @property
    def t(self) -> float:
        """Simulated time of the state, s."""
        return self._t_ns / 1e9

    def apply(self, command: WheelCommand) -> None:
        """Hold ``command`` until the next call (the servo controller's set-points)."""
        if not (math.isfinite(command.left) and math.isfinite(command.right)):
            raise InvalidInputError("wheel command must be finite")
        self._command = command

    def advance(self, until: float) -> list[InputMessage]:
        """Run physics and sensors up to ``until`` (s); return the messages produced."""
        out: list[InputMessage] = []
        hook = self.config.message_filter
        for event in self._clock.next_events(until):
            t = event.tick_ns / 1e9
            if event.task is self._physics:
                if event.tick_ns > self._t_ns:
                    self._physics_step(t)
                continue
            msg = self._tasks[event.task.name](t)
            if msg is None:
                continue
            self.stats.messages[event.task.name] += 1
            if hook is not None:
                filtered = hook(msg)
                if filtered is None:
                    self.stats.dropped_by_filter[event.task.name] += 1
                    continue
                msg = filtered
            out.append(msg)
        return out

    def truth(self) -> Truth:
        """Ground truth now."""
        robot = self.robot.pose
        radius = self.config.scenario.robot.footprint_radius
        robot_clear = self.world.clearance_at(robot.x, robot.y) - radius
        joints: dict[Joint, FloatArray] = {}
        wrist = None
        distance = math.nan
        user_pos: tuple[float, float] | None = None
        user_clear = math.inf
        speed = 0.0
        holding = False
        q = None
        if self.user is not None:
            inv = invert_transform(self.robot.lead_base_pose_world())
            point = np.ones(4)  # homogeneous coordinates of each joint in turn
            for joint, p in self.user.skeleton_world().items():
                point[:3] = p
                joints[joint] = (inv @ point)[:3]
            wrist = joints.get(_wrist_joint(self.user))
            body = joints[Joint.LEFT_SHOULDER] + joints[Joint.RIGHT_SHOULDER] + joints[Joint.TORSO]
            distance = float(np.linalg.norm(body) / 3.0)  # (4.9) on the truth
            pose = self.user.pose
            user_pos = (pose.x, pose.y)
            user_clear = self.world.clearance_at(pose.x, pose.y) - self.user.config.body_radius
            speed = self.user.speed
            holding = self.user.holding
            q = self.arm.q if self.arm is not None else None
        return Truth(
            t=self.t,
            robot=robot,
            robot_velocity=self.robot.velocity,
            base_tilt=self.robot.base_tilt,
            user_position=user_pos,
            user_speed=speed,
            user_holding=holding,
            joints_lead=joints,
            wrist_lead=wrist,
            user_distance=distance,
            robot_clearance=robot_clear,
            user_clearance=user_clear,
            joint_angles=q,
        )

    # ------------------------------------------------------------------ physics
    def _physics_step(self, t: float, *, first: bool = False) -> None:
        dt = 1.0 / self.config.physics_rate_hz if first else t - self.t
        if not first:
            self.robot.step(self._command, dt)
            self._t_ns = round(t * 1e9)
        if self.user is not None and self.arm is not None:
            # the robot's own finite pose and times: the coupling's checks are skipped
            base = self.robot.lead_base_pose_world()
            self._sample = _couple(
                self.user,
                self.arm,
                max(t, 1e-9),
                dt,
                base,
                self.world.clearance,
                self._user_body.clearance,
            )
            self._sample_t = self.t
            if not self._sample.reached:
                self.stats.lead_out_of_reach += 1
        self.stats.physics_steps += 1
        self._check_collisions()

    def _check_collisions(self) -> None:
        st = self.stats
        rx, ry = self.robot.position
        radius = self.config.scenario.robot.footprint_radius
        clear = self.world.clearance_at(rx, ry) - radius
        st.min_robot_clearance = min(st.min_robot_clearance, clear)
        hit = clear < 0.0
        if hit and not st.robot_in_collision:
            st.robot_collisions += 1
        st.robot_in_collision = hit
        if self.user is not None:
            ux, uy = self.user.position
            uclear = self.world.clearance_at(ux, uy) - self.user.config.body_radius
            # the user touching the robot's footprint counts too
            gap = math.hypot(ux - rx, uy - ry) - radius - self.user.config.body_radius
            uclear = min(uclear, gap)
            st.min_user_clearance = min(st.min_user_clearance, uclear)
            uhit = uclear < 0.0
            if uhit and not st.user_in_collision:
                st.user_collisions += 1
            st.user_in_collision = uhit

    # ------------------------------------------------------------------ sensors
    def _measure_encoders(self, t: float) -> InputMessage | None:
        assert self.arm is not None
        return self.encoders.measure(t, self.arm.q)

    def _measure_imu(self, t: float) -> InputMessage | None:
        assert self.arm is not None
        # Differentiate the poses at the times of the physics states they belong to: at
        # 100 Hz on 250 Hz physics those are 8 and 12 ms apart in turn, and taking them
        # as 10 ms apart adds an alternating ±40 /s × speed to the acceleration.
        if self.t <= self._imu_state_t:
            return None
        self._imu_state_t = self.t
        sample = self._sample
        if sample is not None and self._sample_t == self.t:
            pose = sample.handle_pose_world  # this state's, from the physics step
        else:
            pose = self.arm.handle_pose_world(self.robot.lead_base_pose_world())
        return self.imu.measure_pose(self.t, pose)

    def _link_imu_task(self, unit: int) -> Callable[[float], InputMessage | None]:
        def measure(t: float) -> InputMessage | None:
            assert self.link_imu is not None
            assert self.arm is not None
            # the pose's own time (the physics state's), not the tick's: see sensors_link_imu
            base = self.robot.lead_base_pose_world()
            return self.link_imu.measure(unit, self.t, base, self.arm.q)

        return measure

    def _measure_skeleton(self, t: float) -> InputMessage | None:
        assert self.user is not None
        return self.skeleton.measure(
            t,
            self.user.skeleton_world(),
            self.robot.mount_pose_world("skeleton_camera"),
            self.robot.lead_base_pose_world(),
        )

    def _measure_force(self, t: float) -> InputMessage | None:
        assert self.user is not None
        tension = self._sample.tension if self._sample is not None else 0.0
        return self.force.measure(t, self.user.holding, tension)

    def _measure_laser(self, t: float) -> InputMessage | None:
        scan = self.laser.measure(t, self.world, self.robot.mount_pose_world("laser"))
        return _float32_scan(scan)

    def _measure_landmark(self, t: float) -> InputMessage | None:
        assert self.landmarks is not None
        pose = replace(self.robot.pose, t=t)
        return self.landmarks.measure(t, pose, self.robot.mount_pose_world("landmark_camera"))

    def _measure_odometry(self, t: float) -> InputMessage | None:
        return self.odometry.measure(t, self.robot)


class _UserBodyObstacles:
    """What the user's body walks round: the world's obstacles and the robot's footprint
    (a person walks round the robot; the collision check counts touching it)."""

    __slots__ = ("_radius", "_robot", "_world")

    def __init__(self, world: World, robot: DiffDriveRobot) -> None:
        self._world = world
        self._robot = robot
        self._radius = robot.config.footprint_radius

    def clearance(self, points: FloatArray) -> FloatArray:
        """Clearance of (N, 2) or (2,) world points, m, (N,)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        rx, ry = self._robot.position
        if pts.shape[0] == 1:
            # the walk's one point a tick, in floats
            x, y = pts[0].tolist()
            to_robot = math.hypot(x - rx, y - ry) - self._radius
            return np.array((min(self._world._clearance_point(x, y), to_robot),))
        to_robot_all = np.hypot(pts[:, 0] - rx, pts[:, 1] - ry) - self._radius
        out: FloatArray = np.minimum(self._world.clearance(pts), to_robot_all)
        return out


def _float32_scan(scan: LaserScan) -> LaserScan:
    """Round a scan to what a ``sensor_msgs/LaserScan`` (float32 fields) can carry."""

    def f32(v: float) -> float:
        return float(np.float32(v))

    return LaserScan(
        t=scan.t,
        angle_min=f32(scan.angle_min),
        angle_increment=f32(scan.angle_increment),
        range_min=f32(scan.range_min),
        range_max=f32(scan.range_max),
        ranges=scan.ranges.astype(np.float32).astype(np.float64),
        scan_time=f32(scan.scan_time),
        frame=Frame.LASER,
    )


def _wrist_joint(user: WalkingUser) -> Joint:
    return Joint.LEFT_WRIST if user.config.handedness is Handedness.LEFT else Joint.RIGHT_WRIST


def run_open_loop(
    sim: Simulation, commands: Sequence[tuple[float, WheelCommand]], until: float
) -> list[InputMessage]:
    """Drive ``sim`` with time-stamped commands (for tests and examples); all messages."""
    out: list[InputMessage] = []
    for t, cmd in commands:
        out.extend(sim.advance(t))
        sim.apply(cmd)
    out.extend(sim.advance(until))
    return out
