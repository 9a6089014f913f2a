"""Timestamped, framed value types shared by every layer.

Every message carries ``t`` (seconds on the producer's clock, monotonic per stream), SI
units and radians, and the name of the frame its vectors are expressed in (see
:class:`Frame` and the README's *Conventions*). Constructors validate shape and
finiteness and raise :class:`~intelligent_lead.errors.InvalidInputError`: a bad sample is
refused at the boundary, so it can never reach a filter's state.

The simulator, a replayed log and a live device all produce these same types; the lead
pipeline and the motion controller consume them. That is what makes it *one pipeline*.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._checks import SMALL_ARRAY, all_finite
from intelligent_lead.errors import InvalidInputError

__all__ = [
    "CONTROL_RATE_HZ",
    "LEAD_OUTPUT_VALUES",
    "DriveMode",
    "EncoderReading",
    "ForceReading",
    "Frame",
    "GateReason",
    "GpsFix",
    "Handedness",
    "HistogramRecord",
    "ImuSample",
    "InputMessage",
    "Joint",
    "LandmarkFix",
    "LaserScan",
    "LeadKind",
    "LeadOutput",
    "LinkImuSample",
    "NamedValuesRecord",
    "Pose2D",
    "SafetyEvent",
    "SkeletonFrame",
    "Source",
    "StopReason",
    "TrimPressed",
    "UserState",
    "VelocityCommand",
    "WheelCommand",
    "WheelOdometry",
    "check_time",
    "check_vector",
]

FloatArray = NDArray[np.float64]
_FLOAT64 = np.dtype(np.float64)

CONTROL_RATE_HZ = 20.0
"""The guide robot's control rate, Hz: one control tick (and one monitor frame) each
1/20 s. Every default rate of the loops, logs, replays and the monitor is this one."""


LEAD_OUTPUT_VALUES = (
    "user_distance",
    "speed_command",
    "turn_command",
    "theta_v",
    "theta_h",
    "theta_e",
    "shoulder_wrist",
)
"""The scalar values of :class:`LeadOutput` in their one order: O_D, O_S, O_T (4.7)-(4.9),
θ_V, θ_H, θ_E (4.2)-(4.4), D_SH (4.1). Logs, CSVs, traces and the monitor list them so."""


class Handedness(Enum):
    """Which hand holds the lead (the thesis assumes RIGHT)."""

    RIGHT = "right"
    LEFT = "left"


@dataclass(frozen=True)
class HistogramRecord:
    """A VFH+ decision as logged (see ``VfhHistogram`` in docs/logs.md)."""

    t: float
    sector_width: float
    primary: np.ndarray[Any, np.dtype[np.float64]]
    binary: np.ndarray[Any, np.dtype[np.uint8]]
    masked: np.ndarray[Any, np.dtype[np.uint8]]
    candidates: np.ndarray[Any, np.dtype[np.float64]]
    direction: float | None
    speed_factor: float


@dataclass(frozen=True)
class NamedValuesRecord:
    """Named scalars at one time (simulator truth, diagnostics)."""

    t: float
    values: Mapping[str, float]


class Frame(StrEnum):
    """Named coordinate frames (README, *Conventions*)."""

    WORLD = "world"
    """Room frame: origin at the room's corner on the floor, x/y on the floor, z up."""
    BASE = "base_link"
    """Robot body: origin on the floor below the wheel-axle centre, x forward, y left, z up."""
    LEAD_BASE = "lead_base"
    """Frame B of thesis Table 2.4 at the lead's first joint: x right, y forward, z up.

    The stretched lead (q = 0) points along −y, i.e. backwards toward the user."""
    LEAD_SENSOR = "lead_sensor"
    """Frame S of Table 2.4 at the handle, where the handle IMU sits."""
    LEAD_LINK = "lead_link"
    """Body frame of one AHRS unit of the link-angle lead (:class:`LinkImuSample`); for a
    link, x runs along it from the joint nearer the robot."""
    LASER = "laser"
    LANDMARK_CAMERA = "landmark_camera"
    SKELETON_CAMERA = "skeleton_camera"
    NED = "ned"
    """Local navigation frame: x north, y east, z down (thesis default)."""
    ENU = "enu"
    """Local navigation frame: x east, y north, z up."""
    WGS84 = "wgs84"
    """Geodetic latitude/longitude (rad) and height above the ellipsoid (m)."""


class Joint(StrEnum):
    """Skeleton joints reported by an OpenNI-like tracker."""

    HEAD = "head"
    LEFT_SHOULDER = "left_shoulder"
    RIGHT_SHOULDER = "right_shoulder"
    TORSO = "torso"
    LEFT_ELBOW = "left_elbow"
    RIGHT_ELBOW = "right_elbow"
    LEFT_WRIST = "left_wrist"
    RIGHT_WRIST = "right_wrist"


class Source(StrEnum):
    """Input streams, used for freshness bookkeeping and fault injection."""

    ENCODERS = "encoders"
    IMU = "imu"
    SKELETON = "skeleton"
    FORCE = "force"
    TRIM = "trim"
    LASER = "laser"
    LANDMARK = "landmark"
    ODOMETRY = "odometry"
    GPS = "gps"
    LINK_IMU = "link_imu"


class LeadKind(StrEnum):
    """Which lead the robot carries (thesis §2.3, §2.4)."""

    SERIAL_ENCODER = "serial_encoder"
    """The 8-joint serial link with absolute encoders and the handle IMU (the lead EKF)."""
    LINK_ANGLE = "link_angle"
    """The first design: an AHRS unit on every link, the hand from (2.16)."""


class UserState(StrEnum):
    """How well the lead pipeline knows where the user is."""

    TRACKING = "tracking"
    """Skeleton and lead fresh: all outputs valid."""
    DEGRADED = "degraded"
    """Skeleton missing for a while: O_D from the fused wrist and the last body model."""
    NO_USER = "no_user"
    """No usable user: lead released or skeleton lost too long. The robot must stop."""


class GateReason(StrEnum):
    """Why O_S / O_T are (or are not) passed through (thesis §4.1 gate)."""

    OPEN = "open"
    BENT_OVER = "bent_over"
    """θ_V at or above its threshold (45° in the thesis)."""
    ARM_LOW = "arm_low"
    """Wrist at or below torso height: the arm hangs."""
    NO_SKELETON = "no_skeleton"
    NO_WRIST = "no_wrist"
    """The fused wrist is unavailable (lead encoders stale or never seen)."""
    INVALID_GEOMETRY = "invalid_geometry"
    """Coincident or collinear points: the angles are undefined."""
    LEAD_RELEASED = "lead_released"
    NO_USER = "no_user"


class DriveMode(StrEnum):
    """The four drive modes compared in thesis Fig. 5.13."""

    AUTONOMOUS = "autonomous"
    """VFH+ and pose to waypoints; the lead is not used."""
    MOBILE_JOYSTICK = "mobile_joystick"
    """User's O_S/O_T and distance keeping; no pose, no waypoints."""
    COLLABORATION = "collaboration"
    """All inputs: O_S/O_T/O_D, VFH+, pose and waypoints."""
    GUIDE_DOG = "guide_dog"
    """VFH+, pose and O_D; O_S/O_T ignored."""


class StopReason(Enum):
    """Why the safety supervisor stops the robot."""

    USER_TOO_FAST = "user_too_fast"
    USER_LOST = "user_lost"
    LEAD_RELEASED = "lead_released"
    SENSOR_STALE = "sensor_stale"
    OBSTACLE_IN_STOP_ZONE = "obstacle_in_stop_zone"
    USER_PATH_BLOCKED = "user_path_blocked"
    OPERATOR = "operator"


def check_time(t: float) -> float:
    """Return ``t`` as float or raise :class:`InvalidInputError` if it is not finite."""
    tf = float(t)
    if not math.isfinite(tf):
        raise InvalidInputError(f"timestamp must be finite, got {t!r}")
    return tf


def check_vector(name: str, value: object, size: int) -> FloatArray:
    """Return ``value`` as a finite float64 vector of ``size`` or raise InvalidInputError."""
    if type(value) is np.ndarray and value.dtype is _FLOAT64:
        arr: FloatArray = value.copy()  # np.array's copy, without its conversion machinery
    else:
        arr = np.array(value, dtype=np.float64)  # a private copy
    if arr.shape != (size,):
        raise InvalidInputError(f"{name} must have shape ({size},), got {arr.shape}")
    if not all_finite(arr):
        raise InvalidInputError(f"{name} must be finite, got {arr}")
    arr.setflags(write=False)  # read-only (setflags is cheaper than the flags attribute)
    return arr


@dataclass(frozen=True, slots=True, eq=False)
class EncoderReading:
    """Absolute joint-encoder counts of the serial link (MAE2-A2, 12 bit, 250 Hz).

    Attributes:
        t: time, s.
        counts: raw counts per joint, integers in [0, counts_per_rev).
        frame: the chain's base frame.
    """

    t: float
    counts: NDArray[np.int64]
    frame: Frame = Frame.LEAD_BASE

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        arr = np.asarray(self.counts)
        if arr.ndim != 1 or arr.size == 0 or arr.dtype.kind not in "iu":  # signed, unsigned
            raise InvalidInputError(
                f"counts must be a 1-D integer array, got {arr.dtype}{arr.shape}"
            )
        # Python's min of a few counts beats numpy's reduction (a chain has about eight)
        if (min(arr.tolist()) if arr.size <= SMALL_ARRAY else arr.min()) < 0:
            raise InvalidInputError(f"encoder counts must be non-negative, got {arr}")
        arr = arr.astype(np.int64, copy=True)
        arr.setflags(write=False)
        object.__setattr__(self, "counts", arr)


@dataclass(frozen=True, slots=True, eq=False)
class ImuSample:
    """One strapdown IMU sample in its body frame.

    Attributes:
        t: time, s.
        angular_velocity: gyro rates [p, q, r], rad/s, body frame.
        specific_force: accelerometer reading (specific force, *not* gravity), m/s².
        magnetic_field: magnetometer vector in any consistent unit, or None.
        frame: the body frame the vectors are in.
    """

    t: float
    angular_velocity: FloatArray
    specific_force: FloatArray
    magnetic_field: FloatArray | None = None
    frame: Frame = Frame.LEAD_SENSOR

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        object.__setattr__(
            self, "angular_velocity", check_vector("angular_velocity", self.angular_velocity, 3)
        )
        object.__setattr__(
            self, "specific_force", check_vector("specific_force", self.specific_force, 3)
        )
        if self.magnetic_field is not None:
            object.__setattr__(
                self, "magnetic_field", check_vector("magnetic_field", self.magnetic_field, 3)
            )


@dataclass(frozen=True, slots=True, eq=False)
class SkeletonFrame:
    """Joint positions of one tracked user; joints not seen this frame are absent.

    Attributes:
        t: time, s.
        joints: joint → position (3,), m, in ``frame``.
        frame: usually :attr:`Frame.LEAD_BASE` (the camera's extrinsics already applied).
        user_id: tracker's id of the user.
    """

    t: float
    joints: Mapping[Joint, FloatArray]
    frame: Frame = Frame.LEAD_BASE
    user_id: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        checked: dict[Joint, FloatArray] = {}
        for joint, pos in self.joints.items():
            checked[Joint(joint)] = check_vector(f"joint {joint}", pos, 3)
        object.__setattr__(self, "joints", checked)

    def get(self, joint: Joint) -> FloatArray | None:
        """Position of ``joint`` or None when it was not seen."""
        return self.joints.get(joint)


@dataclass(frozen=True, slots=True)
class ForceReading:
    """Force sensor at the lead's base: tells whether the user holds the lead (thesis §3.4).

    Attributes:
        t: time, s.
        force: pull along the lead, N.
        attached: True when the force is above the sensor's attachment threshold.
    """

    t: float
    force: float
    attached: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        if not math.isfinite(self.force):
            raise InvalidInputError(f"force must be finite, got {self.force}")


@dataclass(frozen=True, slots=True)
class TrimPressed:
    """The trim button on the handle was pressed at time ``t`` (thesis (4.6))."""

    t: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))


@dataclass(frozen=True, slots=True, eq=False)
class LaserScan:
    """A planar laser scan, counter-clockwise, angles about the laser's z axis (rad).

    ``ranges`` holds metres; a beam with no echo (beyond range, absorbed, dropout) is
    ``inf``, as ROS ``sensor_msgs/LaserScan`` consumers expect.
    """

    t: float
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: FloatArray
    scan_time: float = 0.025
    frame: Frame = Frame.LASER

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        arr = np.asarray(self.ranges, dtype=np.float64)
        if arr.ndim != 1 or arr.size == 0:
            raise InvalidInputError(f"ranges must be a non-empty 1-D array, got {arr.shape}")
        if not (arr >= 0).all():  # false for NaN as for a negative range
            raise InvalidInputError("ranges must be non-negative (inf for no echo), no NaN")
        if not (self.angle_increment > 0 and math.isfinite(self.angle_min)):
            raise InvalidInputError("angle_increment must be positive and angle_min finite")
        arr = arr.copy()
        arr.flags.writeable = False
        object.__setattr__(self, "ranges", arr)

    @property
    def angles(self) -> FloatArray:
        """Beam angles, rad."""
        out: FloatArray = self.angle_min + self.angle_increment * np.arange(
            self.ranges.size, dtype=np.float64
        )
        return out


@dataclass(frozen=True, slots=True)
class LandmarkFix:
    """Robot pose from the ceiling-landmark localiser (StarGazer-like), world frame.

    Attributes:
        t: time, s.
        x, y: position of the robot base origin, m.
        yaw: heading, rad, counter-clockwise from world x.
        landmark_id: id of the landmark the fix came from.
    """

    t: float
    x: float
    y: float
    yaw: float
    landmark_id: int = 0
    frame: Frame = Frame.WORLD

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        if not all(math.isfinite(v) for v in (self.x, self.y, self.yaw)):
            raise InvalidInputError(f"landmark fix must be finite: {self}")


@dataclass(frozen=True, slots=True)
class WheelOdometry:
    """Measured wheel rim speeds, m/s (positive drives the robot forward)."""

    t: float
    left: float
    right: float
    frame: Frame = Frame.BASE

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        if not (math.isfinite(self.left) and math.isfinite(self.right)):
            raise InvalidInputError("wheel speeds must be finite")


@dataclass(frozen=True, slots=True, eq=False)
class GpsFix:
    """A GNSS position (and optional velocity) fix.

    Attributes:
        t: time, s.
        latitude, longitude: geodetic, rad.
        height: above the WGS-84 ellipsoid, m.
        velocity_ned: (3,) m/s or None.
        dop: dilution of precision (dimensionless), or None.
    """

    t: float
    latitude: float
    longitude: float
    height: float
    velocity_ned: FloatArray | None = None
    dop: float | None = None
    frame: Frame = Frame.WGS84

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        if not all(math.isfinite(v) for v in (self.latitude, self.longitude, self.height)):
            raise InvalidInputError("GPS position must be finite")
        if self.velocity_ned is not None:
            object.__setattr__(
                self, "velocity_ned", check_vector("velocity_ned", self.velocity_ned, 3)
            )
        if self.dop is not None and not (math.isfinite(self.dop) and self.dop > 0):
            raise InvalidInputError(f"dop must be positive and finite, got {self.dop}")


@dataclass(frozen=True, slots=True, eq=False)
class LinkImuSample:
    """One sample of one AHRS unit of the link-angle lead, in that unit's body frame.

    Attributes:
        t: time, s.
        link: which unit: 0 the reference unit on the lead base (body axes those of
            ``lead_base``), 1…K the links from the robot outward, K + 1 the handle (body
            axes those of ``lead_sensor``).
        angular_velocity: gyro rates, rad/s.
        specific_force: accelerometer reading, m/s².
        magnetic_field: magnetometer vector, any consistent unit.
        frame: :attr:`Frame.LEAD_LINK`.
    """

    t: float
    link: int
    angular_velocity: FloatArray
    specific_force: FloatArray
    magnetic_field: FloatArray
    frame: Frame = Frame.LEAD_LINK

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_time(self.t))
        if isinstance(self.link, bool) or not isinstance(self.link, int) or self.link < 0:
            raise InvalidInputError(f"link must be a non-negative integer, got {self.link!r}")
        for name in ("angular_velocity", "specific_force", "magnetic_field"):
            object.__setattr__(self, name, check_vector(name, getattr(self, name), 3))


InputMessage = (
    EncoderReading
    | ImuSample
    | LinkImuSample
    | SkeletonFrame
    | ForceReading
    | TrimPressed
    | LaserScan
    | LandmarkFix
    | WheelOdometry
    | GpsFix
)
"""Any message a sensor source can produce."""


@dataclass(frozen=True, slots=True)
class Pose2D:
    """Planar pose: position (m) and heading (rad, CCW from the frame's x axis)."""

    t: float
    x: float
    y: float
    yaw: float
    frame: Frame = Frame.WORLD


@dataclass(frozen=True, slots=True)
class LeadOutput:
    """What the Intelligent Lead reports each output tick (thesis §4.1, Table 4.1).

    Attributes:
        t: time of the output, s.
        user_distance: O_D (4.9), m; NaN only when state is NO_USER.
        speed_command: O_S (4.7), m; positive = user asks for *faster*; 0 when gated.
        turn_command: O_T (4.8), rad; positive = turn *left* (CCW seen from above); 0 when gated.
        gate_open: True when O_S/O_T pass the gate.
        reason: why the gate is closed (OPEN when it is open).
        state: TRACKING, DEGRADED or NO_USER.
        theta_v, theta_h, theta_e: θ_V (4.3), θ_H (4.4), θ_E (4.2), rad (NaN if unknown).
        shoulder_wrist: D_SH (4.1), m.
        user_distance_std, speed_command_std, turn_command_std: 1-σ, propagated first order.
        fresh: the sources that were fresh when this output was made.
        latency: time from the newest input that affected this output to ``t``, s.
    """

    t: float
    user_distance: float
    speed_command: float
    turn_command: float
    gate_open: bool
    reason: GateReason
    state: UserState
    theta_v: float = math.nan
    theta_h: float = math.nan
    theta_e: float = math.nan
    shoulder_wrist: float = math.nan
    user_distance_std: float = math.nan
    speed_command_std: float = math.nan
    turn_command_std: float = math.nan
    fresh: frozenset[Source] = field(default_factory=frozenset)
    latency: float = 0.0
    frame: Frame = Frame.LEAD_BASE


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """Body velocity command: forward speed (m/s) and yaw rate (rad/s, CCW positive)."""

    t: float
    linear: float
    angular: float
    frame: Frame = Frame.BASE


@dataclass(frozen=True, slots=True)
class WheelCommand:
    """Wheel rim speed set-points for the servo controller, m/s."""

    t: float
    left: float
    right: float
    frame: Frame = Frame.BASE


@dataclass(frozen=True, slots=True)
class SafetyEvent:
    """A stop condition became active (``active``) or cleared."""

    t: float
    reason: StopReason
    active: bool
    detail: str = ""
