"""The guide robot's on-board software as one object: the *one pipeline*.

:class:`GuideRobotSystem` is fed every sensor message (:meth:`~GuideRobotSystem.handle`) and
called at the control rate (:meth:`~GuideRobotSystem.step`); it returns wheel commands.
Inside (thesis Fig. 4.5): the Intelligent Lead pipeline (O_D, O_S, O_T), the pose tracker
(odometry + landmarks), VFH+ on the laser scan, the waypoint sequence, the safety
supervisor and the motion controller in the selected drive mode. The simulator, a replayed
log and live devices drive this same object; only the message source and the actuator
differ (see :mod:`intelligent_lead.runtime.loop`).

Everything the system decides is passed to an optional ``sink`` (the log writer, the
monitor) as messages: LeadOutput, Pose2D (estimate), HistogramRecord (VFH+),
SafetyEvent, VelocityCommand and WheelCommand.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.estimation.lead_ekf import LeadEKFConfig
from intelligent_lead.estimation.pose_ekf import LocalisationConfig, PoseTracker
from intelligent_lead.estimation.quality import QualityIndex, QualityPolicy, Sense
from intelligent_lead.lead.pipeline import LeadPipeline, LeadPipelineConfig
from intelligent_lead.messages import (
    DriveMode,
    EncoderReading,
    ForceReading,
    GateReason,
    HistogramRecord,
    ImuSample,
    InputMessage,
    LandmarkFix,
    LaserScan,
    LeadOutput,
    LinkImuSample,
    Pose2D,
    SkeletonFrame,
    Source,
    TrimPressed,
    UserState,
    VelocityCommand,
    WheelCommand,
    WheelOdometry,
)
from intelligent_lead.navigation.control import (
    ControlInputs,
    ControllerConfig,
    ControlOutput,
    DiffDriveKinematics,
    MotionController,
    PDGains,
    target_direction,
)
from intelligent_lead.navigation.look_back import LookBack, LookBackConfig
from intelligent_lead.navigation.occupancy import OccupancyGrid
from intelligent_lead.navigation.route import RouteTracker, plan_route
from intelligent_lead.navigation.safety import (
    SafetyConfig,
    SafetyInputs,
    SafetyStatus,
    SafetySupervisor,
)
from intelligent_lead.navigation.user_speed import lead_base_speed_from_user
from intelligent_lead.navigation.vfh import VFHConfig, VFHResult
from intelligent_lead.navigation.vfh_gap import make_vfh
from intelligent_lead.navigation.waypoints import WaypointTracker

__all__ = [
    "MODE_INPUTS",
    "WEIGHTED_MANIPULABILITY",
    "GuideRobotSystem",
    "ModeInputs",
    "StepRecord",
    "SystemConfig",
    "default_lead_config",
    "guide_controller_config",
    "guide_vfh_config",
]

Sink = Callable[[object], None]

WEIGHTED_MANIPULABILITY = QualityPolicy(
    QualityIndex.MANIPULABILITY, Sense.HIGHER_IS_BETTER, 0.0, 1e-4
)
"""Weight forward-kinematics updates by MOM (3.46) but never drop them.

Near the stretched (singular) pose the serial link cannot sense motion along the lead, yet
its *position* stays exact up to the encoder error that R = J Σθ Jᵀ already carries; the
thesis's drop-below-threshold rule (``DEFAULT_POLICIES``) leaves the wrist to the IMU
alone, which drifts quickly on a turning base (measured: the ``manipulability`` ablation).
"""


def guide_vfh_config(robot_radius: float = 0.4) -> VFHConfig:
    """VFH+ as the guide robot runs it: thesis weights, a yaw-rate limit the user can follow,
    and the speed reduction starting 0.5 m (not 1 m) from obstacles, so the 0.8 m robot
    keeps walking pace past the thesis's cylinders. Below 0.2 m/s the mask's turning
    circles are a turn on the spot (``spot_turn_speed``): braking from 0.2 m/s at the
    guide modes' 0.4 m/s² takes 5 cm, inside the 0.1 m safety distance, and the
    controller slows into sharp turns; with the circle of radius ``v/ω_max`` a slow robot
    beside a cylinder had the side of its next waypoint masked and turned the long way
    round, away from it, leading the user round in a loop."""
    return VFHConfig(
        robot_radius=robot_radius, slow_clearance=0.5, max_yaw_rate=0.8, spot_turn_speed=0.2
    )


def guide_controller_config(kinematics: DiffDriveKinematics | None = None) -> ControllerConfig:
    """The motion controller as the guide robot runs it (tuned in the guide-dog run).

    Turns are limited to a curvature of 1/m in the modes with a user behind, so the user,
    walking in the robot's track, stays in the skeleton camera's view; the distance PD is
    stiffer than the defaults (K_p = 2 /s) to hold p_d = 0.8 m while walking.
    """
    return ControllerConfig(
        distance_gains=PDGains(2.0, 0.05),
        max_angular=0.8,
        max_curvature=1.0,
        feedforward=True,
        kinematics=kinematics or DiffDriveKinematics(),
    )


def default_lead_config() -> LeadPipelineConfig:
    """The lead pipeline as the robot runs it.

    Forward kinematics is weighted by MOM but never dropped (see
    :data:`WEIGHTED_MANIPULABILITY`) and never gated: the absolute encoders are the
    reference, while the handle IMU's model (thesis §3.3: the lead base taken as an inertial
    frame) is violated whenever the robot turns or brakes, so an innovation gate would side
    with the drifting IMU. The unmodelled base motion enters as process noise. The
    encoders update the filter about once per control tick (every 40 ms, the IMU carrying
    the state in between): the commands are computed at 20 Hz. The handle gyro's bias is
    learnt from the FK's attitude corrections (``gyro_bias_time`` 5 s): an MTi's turn-on
    bias of 0.2 °/s otherwise holds the attitude about 1° off the FK's, which also reads as
    a stuck joint along the redundant chain's mostly rotational wrist joints.
    """
    return LeadPipelineConfig(
        skeleton_lost=5.0,
        fk_update_period=0.04,
        ekf=LeadEKFConfig(
            manipulability_policy=WEIGHTED_MANIPULABILITY,
            fk_gate=None,
            accel_model_density=1.0,
            gyro_bias_time=5.0,
        ),
    )


@dataclass(frozen=True, slots=True)
class ModeInputs:
    """Which inputs a drive mode uses (thesis Fig. 5.13)."""

    lead: bool
    """O_D (distance keeping)."""
    commands: bool
    """O_S / O_T (the user's gestures)."""
    pose: bool
    """Landmark pose and waypoints."""
    vfh: bool
    """VFH+ obstacle avoidance."""


MODE_INPUTS: dict[DriveMode, ModeInputs] = {
    DriveMode.AUTONOMOUS: ModeInputs(lead=False, commands=False, pose=True, vfh=True),
    DriveMode.MOBILE_JOYSTICK: ModeInputs(lead=True, commands=True, pose=False, vfh=False),
    DriveMode.COLLABORATION: ModeInputs(lead=True, commands=True, pose=True, vfh=True),
    DriveMode.GUIDE_DOG: ModeInputs(lead=True, commands=False, pose=True, vfh=True),
}
"""The comparison of thesis Fig. 5.13 as data."""


@dataclass(frozen=True, slots=True)
class SystemConfig:
    """The robot's software configuration.

    Attributes:
        mode: drive mode.
        waypoints: world (x, y) targets in order, m (modes that use the pose).
        laps: passes through the waypoints.
        reach_radius: a waypoint counts as reached within this distance, m.
        lead: the Intelligent Lead pipeline.
        vfh: VFH+.
        controller: the motion controller.
        safety: the safety supervisor.
        localisation: the pose tracker.
        laser_pose_in_base: (x, y, yaw) of the scan plane in base_link, m and rad.
        route_map: a known map of the area; when given, the legs between the waypoints
            are planned on it (see :mod:`intelligent_lead.navigation.route`).
        route_inflation: obstacle growth for that planning, m (robot radius + margin).
        corner_radius: reach radius of the planned corners, m.
        degraded_speed: speed limit while the lead is DEGRADED, m/s.
        look_back: the turn on the spot toward a lost user whose hand is known
            (:mod:`intelligent_lead.navigation.look_back`).
    """

    mode: DriveMode
    waypoints: tuple[tuple[float, float], ...] = ()
    laps: int = 1
    reach_radius: float = 0.15
    lead: LeadPipelineConfig = field(default_factory=default_lead_config)
    vfh: VFHConfig = field(default_factory=lambda: guide_vfh_config())
    controller: ControllerConfig = field(default_factory=lambda: guide_controller_config())
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    localisation: LocalisationConfig = field(default_factory=LocalisationConfig)
    laser_pose_in_base: tuple[float, float, float] = (0.32, 0.0, 0.0)
    degraded_speed: float = 0.3
    look_back: LookBackConfig = field(default_factory=LookBackConfig)
    route_map: OccupancyGrid | None = None
    route_inflation: float = 0.65
    corner_radius: float = 0.35

    def __post_init__(self) -> None:
        if MODE_INPUTS[self.mode].pose and not self.waypoints:
            raise ConfigurationError(f"mode {self.mode} needs at least one waypoint")
        if self.laps < 1:
            raise ConfigurationError("laps must be ≥ 1")


@dataclass(frozen=True, slots=True)
class StepRecord:
    """What the system knew and decided at one control tick."""

    t: float
    lead: LeadOutput | None
    pose: Pose2D | None
    vfh: VFHResult | None
    safety: SafetyStatus
    control: ControlOutput
    target: tuple[float, float] | None
    waypoint_index: int
    finished: bool


class GuideRobotSystem:
    """Lead pipeline + localisation + VFH+ + safety + control, fed by messages.

    Args:
        config: configuration.
        sink: receives every output message (optional).
    """

    def __init__(self, config: SystemConfig, sink: Sink | None = None) -> None:
        self.config = config
        self.inputs = MODE_INPUTS[config.mode]
        self.lead = LeadPipeline(config.lead)
        self.localiser = PoseTracker(config.localisation)
        self.vfh = make_vfh(config.vfh)
        self.controller = MotionController(config.controller)
        self.controller.set_mode(config.mode, 0.0)
        self.safety = SafetySupervisor(config.safety)
        self.look_back = LookBack(config.look_back)
        self.waypoints: WaypointTracker | RouteTracker | None = (
            WaypointTracker(config.waypoints, config.reach_radius, config.laps)
            if config.waypoints and config.route_map is None
            else None
        )
        self._sink = sink
        self._scan: LaserScan | None = None
        self._scan_used_t = -math.inf
        self._velocity = (0.0, 0.0)
        self._attached: bool | None = None
        self._last_seen: dict[Source, float] = {}
        self._last_vfh: VFHResult | None = None

    # ------------------------------------------------------------------ input
    def handle(self, msg: InputMessage) -> None:
        """Route one sensor message to the parts that use it."""
        if isinstance(
            msg, EncoderReading | ImuSample | LinkImuSample | SkeletonFrame | TrimPressed
        ):
            self.lead.handle(msg)
            source = _SOURCE[type(msg)]
        elif isinstance(msg, ForceReading):
            self.lead.handle(msg)
            self._attached = msg.attached
            source = Source.FORCE
        elif isinstance(msg, LaserScan):
            self._scan = msg
            source = Source.LASER
        elif isinstance(msg, LandmarkFix):
            self.localiser.handle_fix(msg)
            source = Source.LANDMARK
        elif isinstance(msg, WheelOdometry):
            self.localiser.handle_odometry(msg)
            self.lead.handle(msg)  # the base's motion for the lead EKF
            b = self.config.controller.kinematics.wheel_base
            self._velocity = (0.5 * (msg.left + msg.right), (msg.right - msg.left) / b)
            source = Source.ODOMETRY
        else:
            return
        self._last_seen[source] = max(self._last_seen.get(source, -math.inf), msg.t)

    # ------------------------------------------------------------------ control tick
    def step(self, t: float) -> StepRecord:
        """Decide the wheel commands at time ``t`` from everything handled so far."""
        use = self.inputs
        lead = self.lead.output(t) if use.lead else None
        pose = self.localiser.pose(t) if use.pose else None
        if pose is not None and self.waypoints is None and self.config.route_map is not None:
            self.waypoints = self._plan(pose)
        tracker = self.waypoints
        target = tracker.update(pose) if pose is not None and tracker is not None else None
        vfh = None
        if use.vfh and pose is not None and self._scan is not None:
            if self._scan.t > self._scan_used_t:
                self._scan_used_t = self._scan.t
                self.vfh.update_grid(self._scan, pose, self.config.laser_pose_in_base)
            direction = target_direction(pose, target)
            distance = math.inf if target is None else math.dist((pose.x, pose.y), target)
            vfh = self.vfh.evaluate(t, pose.yaw, direction, self._velocity[0], distance)
        along = self._lead_base_speed() if use.lead else math.nan
        safety = self.safety.evaluate(
            SafetyInputs(
                t=t,
                mode=self.config.mode,
                measured_velocity=self._velocity,
                lead=lead,
                scan=self._scan,
                laser_pose_in_base=self.config.laser_pose_in_base,
                last_seen=dict(self._last_seen),
                lead_attached=self._attached if use.lead else None,
                pose=pose,
                lead_base_speed=along,
            )
        )
        finished = use.pose and tracker is not None and tracker.finished
        control = self.controller.step(
            ControlInputs(
                t=t,
                pose=pose,
                lead=lead if use.lead else None,
                vfh=vfh,
                target=None if finished else target,
                measured_velocity=self._velocity,
                speed_limit=0.0 if finished else self._speed_limit(safety, lead),
                # an obstacle stop still lets the robot turn on the spot; others hold it
                turn_limit=None if finished or not safety.stop else safety.turn_limit,
                lead_base_speed=along,
            )
        )
        if not finished and lead is not None:
            control = self._look_back(control, lead, safety)
        record = StepRecord(
            t=t,
            lead=lead,
            pose=pose,
            vfh=vfh,
            safety=safety,
            control=control,
            target=target,
            waypoint_index=tracker.index if tracker is not None else 0,
            finished=bool(finished),
        )
        self._emit(record)
        return record

    def _look_back(
        self, control: ControlOutput, lead: LeadOutput, safety: SafetyStatus
    ) -> ControlOutput:
        """Turn on the spot toward the user the camera has lost, while the lead is held
        (:mod:`intelligent_lead.navigation.look_back`: after a standstill, once per loss)."""
        lost = (
            lead.state is UserState.NO_USER
            and lead.reason is GateReason.NO_USER
            and self._attached is True
            and (Source.ENCODERS in lead.fresh or Source.LINK_IMU in lead.fresh)
            and self.lead.estimator.initialized
        )
        error = math.nan
        if lost:
            wx, wy, _ = self.lead.estimator.wrist_position
            ox, oy = self.config.safety.lead_base_offset
            # lead_base (x right, y forward) → base_link (x forward, y left)
            bearing = math.atan2(oy - wx, ox + wy)
            error = math.remainder(bearing - math.pi, 2.0 * math.pi)
        rate = self.look_back.rate(control.t, lost, safety.reasons, self._velocity, error)
        if rate is None:
            return control
        left, right = self.config.controller.kinematics.to_wheels(0.0, rate)
        return replace(
            control,
            wheels=WheelCommand(t=control.t, left=left, right=right),
            velocity=VelocityCommand(t=control.t, linear=0.0, angular=rate),
        )

    def _lead_base_speed(self) -> float:
        """The lead base's speed away from the user (NaN without a user)."""
        centre = self.lead.user_centroid
        if centre is None:
            return math.nan
        v, w = self._velocity
        offset = self.config.safety.lead_base_offset
        return lead_base_speed_from_user((float(centre[0]), float(centre[1])), offset, v, w)

    def _speed_limit(self, safety: SafetyStatus, lead: LeadOutput | None) -> float:
        limit = safety.speed_limit
        if lead is not None and lead.state is UserState.DEGRADED:
            # a stale skeleton makes the robot slow, not blind
            limit = min(limit, self.config.degraded_speed)
        return limit

    def _plan(self, pose: Pose2D) -> RouteTracker | None:
        cfg = self.config
        if cfg.route_map is None or not cfg.waypoints:
            return None
        route = plan_route(
            cfg.route_map,
            (pose.x, pose.y),
            cfg.waypoints,
            cfg.route_inflation,
            via_radius=cfg.reach_radius,
            corner_radius=cfg.corner_radius,
            laps=cfg.laps,
        )
        return RouteTracker(route)

    def _emit(self, record: StepRecord) -> None:
        sink = self._sink
        if sink is None:
            return
        if record.lead is not None:
            sink(record.lead)
        if record.pose is not None:
            sink(record.pose)
        if record.vfh is not None:
            sink(vfh_record(record.vfh, self.config.vfh))
        for event in record.safety.events:
            sink(event)
        sink(record.control.velocity)
        sink(record.control.wheels)


_SOURCE = {
    EncoderReading: Source.ENCODERS,
    ImuSample: Source.IMU,
    LinkImuSample: Source.LINK_IMU,
    SkeletonFrame: Source.SKELETON,
    TrimPressed: Source.TRIM,
}


def vfh_record(result: VFHResult, config: VFHConfig) -> HistogramRecord:
    """The loggable form of a VFH+ decision."""
    return HistogramRecord(
        t=result.t,
        sector_width=2.0 * math.pi / config.sectors,
        primary=np.asarray(result.primary, np.float64),
        binary=np.asarray(result.binary, np.uint8),
        masked=np.asarray(result.masked, np.uint8),
        candidates=np.asarray([c.direction for c in result.candidates], np.float64),
        direction=result.chosen,
        speed_factor=float(result.speed_factor),
    )
