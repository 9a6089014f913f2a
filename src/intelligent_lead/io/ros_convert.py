"""Conversions between intelligent_lead messages and ROS 2 message objects (rosbags).

One function pair per type. Encoder counts travel as ``sensor_msgs/JointState``
positions in radians (``2π·count/counts_per_rev``) and are recovered exactly by rounding.
Laser ranges travel as ``float32`` like every ROS scan: the simulator emits
float32-representable ranges so a replay sees bit-identical input.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from intelligent_lead.io.msgdefs import CUSTOM_MSGDEFS, PACKAGE
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    Frame,
    GateReason,
    GpsFix,
    HistogramRecord,
    ImuSample,
    Joint,
    LandmarkFix,
    LaserScan,
    LeadOutput,
    NamedValuesRecord,
    Pose2D,
    SafetyEvent,
    SkeletonFrame,
    Source,
    StopReason,
    TrimPressed,
    UserState,
    VelocityCommand,
    WheelCommand,
    WheelOdometry,
)

__all__ = [
    "COUNTS_PER_REV",
    "DEFAULT_TOPICS",
    "RECORD_TOPICS",
    "HistogramRecord",
    "NamedValuesRecord",
    "RosConverter",
    "custom_typestore",
    "ns_to_seconds",
    "seconds_to_ns",
    "stamp_parts",
]

COUNTS_PER_REV = 4096

DEFAULT_TOPICS: Mapping[type, tuple[str, str]] = {
    EncoderReading: ("/lead/joint_states", "sensor_msgs/msg/JointState"),
    ImuSample: ("/lead/imu", "sensor_msgs/msg/Imu"),
    SkeletonFrame: ("/skeleton", f"{PACKAGE}/msg/Skeleton"),
    ForceReading: ("/lead/force", f"{PACKAGE}/msg/ForceReading"),
    TrimPressed: ("/lead/trim", f"{PACKAGE}/msg/TrimPressed"),
    LaserScan: ("/scan", "sensor_msgs/msg/LaserScan"),
    LandmarkFix: ("/landmark/fix", f"{PACKAGE}/msg/LandmarkFix"),
    WheelOdometry: ("/odom/wheels", f"{PACKAGE}/msg/WheelSpeeds"),
    GpsFix: ("/gps/fix", f"{PACKAGE}/msg/GpsFix"),
    LeadOutput: ("/lead/output", f"{PACKAGE}/msg/LeadOutput"),
    VelocityCommand: ("/cmd_vel", "geometry_msgs/msg/TwistStamped"),
    WheelCommand: ("/wheel_cmd", f"{PACKAGE}/msg/WheelSpeeds"),
    SafetyEvent: ("/safety", f"{PACKAGE}/msg/SafetyEvent"),
    Pose2D: ("/robot/pose", "geometry_msgs/msg/PoseStamped"),
}
"""Message class → (default topic, ROS type)."""

RECORD_TOPICS: Mapping[type, tuple[str, str]] = {
    HistogramRecord: ("/vfh", f"{PACKAGE}/msg/VfhHistogram"),
    NamedValuesRecord: ("/truth", f"{PACKAGE}/msg/NamedValues"),
}
"""Record class (a log's diagnostics, not a message) → (default topic, ROS type)."""


def seconds_to_ns(t: float) -> int:
    """Seconds → integer nanoseconds (rounded)."""
    return round(t * 1e9)


def stamp_parts(t: float) -> tuple[int, int]:
    """A header stamp's (sec, nanosec) for ``t`` s (``builtin_interfaces/Time``)."""
    ns = seconds_to_ns(t)
    return ns // 1_000_000_000, ns % 1_000_000_000


def ns_to_seconds(ns: int) -> float:
    """Integer nanoseconds → seconds, the inverse the simulator's clock also uses."""
    return ns / 1e9


class RosConverter:
    """Builds ROS message objects from our messages and back, for one rosbags typestore."""

    def __init__(self, typestore: Any) -> None:
        self.store = typestore
        self._t = typestore.types

    # -- helpers ---------------------------------------------------------------------
    def _header(self, t: float, frame: str) -> Any:
        sec, nanosec = stamp_parts(t)
        stamp = self._t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
        return self._t["std_msgs/msg/Header"](stamp=stamp, frame_id=str(frame))

    @staticmethod
    def joint_positions(counts: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
        """Encoder counts as the ``JointState`` positions they travel as, rad."""
        out: np.ndarray[Any, Any] = counts.astype(np.float64) * (2.0 * math.pi / COUNTS_PER_REV)
        return out

    @staticmethod
    def stamp_seconds(msg: Any) -> float:
        """Header stamp of a ROS message, seconds."""
        stamp = msg.header.stamp
        return ns_to_seconds(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))

    def _vec3(self, v: Sequence[float] | np.ndarray[Any, Any]) -> Any:
        return self._t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def _quat_yaw(self, yaw: float) -> Any:
        return self._t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)
        )

    # -- ours → ROS ----------------------------------------------------------------
    def to_ros(self, msg: object) -> Any:
        """Our message → ROS message object of the type in DEFAULT_TOPICS."""
        T = self._t
        if isinstance(msg, EncoderReading):
            n = msg.counts.size
            return T["sensor_msgs/msg/JointState"](
                header=self._header(msg.t, msg.frame),
                name=[f"lead_joint_{i + 1}" for i in range(n)],
                position=self.joint_positions(msg.counts),
                velocity=np.zeros(0, np.float64),
                effort=np.zeros(0, np.float64),
            )
        if isinstance(msg, ImuSample):
            unknown = np.zeros(9, np.float64)
            unknown[0] = -1.0  # REP 145: orientation not provided
            return T["sensor_msgs/msg/Imu"](
                header=self._header(msg.t, msg.frame),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=unknown,
                angular_velocity=self._vec3(msg.angular_velocity),
                angular_velocity_covariance=np.zeros(9, np.float64),
                linear_acceleration=self._vec3(msg.specific_force),
                linear_acceleration_covariance=np.zeros(9, np.float64),
            )
        if isinstance(msg, SkeletonFrame):
            point = T["geometry_msgs/msg/Point"]
            names = [str(j) for j in msg.joints]
            return T[f"{PACKAGE}/msg/Skeleton"](
                header=self._header(msg.t, msg.frame),
                user_id=int(msg.user_id),
                joint_names=names,
                positions=[
                    point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in msg.joints.values()
                ],
            )
        if isinstance(msg, ForceReading):
            return T[f"{PACKAGE}/msg/ForceReading"](
                header=self._header(msg.t, Frame.LEAD_BASE),
                force=float(msg.force),
                attached=bool(msg.attached),
            )
        if isinstance(msg, TrimPressed):
            return T[f"{PACKAGE}/msg/TrimPressed"](header=self._header(msg.t, Frame.LEAD_SENSOR))
        if isinstance(msg, LaserScan):
            return T["sensor_msgs/msg/LaserScan"](
                header=self._header(msg.t, msg.frame),
                angle_min=float(msg.angle_min),
                angle_max=float(msg.angle_min + msg.angle_increment * (msg.ranges.size - 1)),
                angle_increment=float(msg.angle_increment),
                time_increment=float(msg.scan_time / max(msg.ranges.size, 1)),
                scan_time=float(msg.scan_time),
                range_min=float(msg.range_min),
                range_max=float(msg.range_max),
                ranges=msg.ranges.astype(np.float32),
                intensities=np.zeros(0, np.float32),
            )
        if isinstance(msg, LandmarkFix):
            return T[f"{PACKAGE}/msg/LandmarkFix"](
                header=self._header(msg.t, msg.frame),
                x=msg.x,
                y=msg.y,
                yaw=msg.yaw,
                landmark_id=int(msg.landmark_id),
            )
        if isinstance(msg, WheelOdometry | WheelCommand):
            return T[f"{PACKAGE}/msg/WheelSpeeds"](
                header=self._header(msg.t, msg.frame), left=float(msg.left), right=float(msg.right)
            )
        if isinstance(msg, GpsFix):
            vel = msg.velocity_ned
            return T[f"{PACKAGE}/msg/GpsFix"](
                header=self._header(msg.t, msg.frame),
                latitude=msg.latitude,
                longitude=msg.longitude,
                height=msg.height,
                has_velocity=vel is not None,
                velocity_ned=np.zeros(3) if vel is None else np.asarray(vel, np.float64),
                dop=math.nan if msg.dop is None else float(msg.dop),
            )
        if isinstance(msg, LeadOutput):
            return T[f"{PACKAGE}/msg/LeadOutput"](
                header=self._header(msg.t, msg.frame),
                user_distance=msg.user_distance,
                speed_command=msg.speed_command,
                turn_command=msg.turn_command,
                gate_open=bool(msg.gate_open),
                reason=str(msg.reason),
                state=str(msg.state),
                theta_v=msg.theta_v,
                theta_h=msg.theta_h,
                theta_e=msg.theta_e,
                shoulder_wrist=msg.shoulder_wrist,
                user_distance_std=msg.user_distance_std,
                speed_command_std=msg.speed_command_std,
                turn_command_std=msg.turn_command_std,
                fresh=sorted(str(s) for s in msg.fresh),
                latency=float(msg.latency),
            )
        if isinstance(msg, VelocityCommand):
            zero = self._vec3((0.0, 0.0, 0.0))
            return T["geometry_msgs/msg/TwistStamped"](
                header=self._header(msg.t, msg.frame),
                twist=T["geometry_msgs/msg/Twist"](
                    linear=self._vec3((msg.linear, 0.0, 0.0)),
                    angular=self._vec3((0.0, 0.0, msg.angular)) if msg.angular else zero,
                ),
            )
        if isinstance(msg, SafetyEvent):
            return T[f"{PACKAGE}/msg/SafetyEvent"](
                header=self._header(msg.t, "base_link"),
                reason=msg.reason.value,
                active=bool(msg.active),
                detail=msg.detail,
            )
        if isinstance(msg, Pose2D):
            return T["geometry_msgs/msg/PoseStamped"](
                header=self._header(msg.t, msg.frame),
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=msg.x, y=msg.y, z=0.0),
                    orientation=self._quat_yaw(msg.yaw),
                ),
            )
        if isinstance(msg, HistogramRecord):
            return T[f"{PACKAGE}/msg/VfhHistogram"](
                header=self._header(msg.t, Frame.WORLD),
                sector_width=msg.sector_width,
                primary=np.asarray(msg.primary, np.float64),
                binary=np.asarray(msg.binary, np.uint8),
                masked=np.asarray(msg.masked, np.uint8),
                candidates=np.asarray(msg.candidates, np.float64),
                has_direction=msg.direction is not None,
                direction=math.nan if msg.direction is None else float(msg.direction),
                speed_factor=float(msg.speed_factor),
            )
        if isinstance(msg, NamedValuesRecord):
            return T[f"{PACKAGE}/msg/NamedValues"](
                header=self._header(msg.t, Frame.WORLD),
                names=list(msg.values),
                values=np.asarray(list(msg.values.values()), np.float64),
            )
        raise TypeError(f"no ROS conversion for {type(msg).__name__}")

    # -- ROS → ours ----------------------------------------------------------------
    def from_ros(self, msgtype: str, ros: Any, topic: str = "") -> object:
        """ROS message object → our message (or a record). Raises KeyError if unknown.

        ``topic`` disambiguates types that share a ROS type (wheel commands and odometry).
        """
        t = self.stamp_seconds(ros)
        frame = str(ros.header.frame_id)
        if msgtype == "sensor_msgs/msg/JointState":
            counts = np.rint(np.asarray(ros.position) * (COUNTS_PER_REV / (2.0 * math.pi))).astype(
                np.int64
            )
            return EncoderReading(
                t=t, counts=np.mod(counts, COUNTS_PER_REV), frame=_frame(frame, Frame.LEAD_BASE)
            )
        if msgtype == "sensor_msgs/msg/Imu":
            av, la = ros.angular_velocity, ros.linear_acceleration
            return ImuSample(
                t=t,
                angular_velocity=np.array([av.x, av.y, av.z]),
                specific_force=np.array([la.x, la.y, la.z]),
                frame=_frame(frame, Frame.LEAD_SENSOR),
            )
        if msgtype == f"{PACKAGE}/msg/Skeleton":
            joints = {
                Joint(n): np.array([p.x, p.y, p.z])
                for n, p in zip(ros.joint_names, ros.positions, strict=True)
            }
            return SkeletonFrame(
                t=t, joints=joints, frame=_frame(frame, Frame.LEAD_BASE), user_id=int(ros.user_id)
            )
        if msgtype == f"{PACKAGE}/msg/ForceReading":
            return ForceReading(t=t, force=float(ros.force), attached=bool(ros.attached))
        if msgtype == f"{PACKAGE}/msg/TrimPressed":
            return TrimPressed(t=t)
        if msgtype == "sensor_msgs/msg/LaserScan":
            ranges = np.asarray(ros.ranges, dtype=np.float64)
            ranges = np.where(np.isnan(ranges) | (ranges < 0), np.inf, ranges)
            return LaserScan(
                t=t,
                angle_min=float(ros.angle_min),
                angle_increment=float(ros.angle_increment),
                range_min=float(ros.range_min),
                range_max=float(ros.range_max),
                ranges=ranges,
                scan_time=float(ros.scan_time),
                frame=_frame(frame, Frame.LASER),
            )
        if msgtype == f"{PACKAGE}/msg/LandmarkFix":
            return LandmarkFix(
                t=t,
                x=float(ros.x),
                y=float(ros.y),
                yaw=float(ros.yaw),
                landmark_id=int(ros.landmark_id),
            )
        if msgtype == f"{PACKAGE}/msg/WheelSpeeds":
            if topic.endswith(DEFAULT_TOPICS[WheelCommand][0]):  # also /replay/wheel_cmd
                return WheelCommand(t=t, left=float(ros.left), right=float(ros.right))
            return WheelOdometry(t=t, left=float(ros.left), right=float(ros.right))
        if msgtype == f"{PACKAGE}/msg/GpsFix":
            return GpsFix(
                t=t,
                latitude=float(ros.latitude),
                longitude=float(ros.longitude),
                height=float(ros.height),
                velocity_ned=np.asarray(ros.velocity_ned, np.float64) if ros.has_velocity else None,
                dop=None if math.isnan(ros.dop) else float(ros.dop),
            )
        if msgtype == f"{PACKAGE}/msg/LeadOutput":
            return LeadOutput(
                t=t,
                user_distance=float(ros.user_distance),
                speed_command=float(ros.speed_command),
                turn_command=float(ros.turn_command),
                gate_open=bool(ros.gate_open),
                reason=GateReason(ros.reason),
                state=UserState(ros.state),
                theta_v=float(ros.theta_v),
                theta_h=float(ros.theta_h),
                theta_e=float(ros.theta_e),
                shoulder_wrist=float(ros.shoulder_wrist),
                user_distance_std=float(ros.user_distance_std),
                speed_command_std=float(ros.speed_command_std),
                turn_command_std=float(ros.turn_command_std),
                fresh=frozenset(Source(s) for s in ros.fresh),
                latency=float(ros.latency),
            )
        if msgtype == "geometry_msgs/msg/TwistStamped":
            return VelocityCommand(
                t=t, linear=float(ros.twist.linear.x), angular=float(ros.twist.angular.z)
            )
        if msgtype == f"{PACKAGE}/msg/SafetyEvent":
            return SafetyEvent(
                t=t, reason=StopReason(ros.reason), active=bool(ros.active), detail=str(ros.detail)
            )
        if msgtype == "geometry_msgs/msg/PoseStamped":
            q = ros.pose.orientation
            yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
            return Pose2D(
                t=t,
                x=float(ros.pose.position.x),
                y=float(ros.pose.position.y),
                yaw=yaw,
                frame=_frame(frame, Frame.WORLD),
            )
        if msgtype == f"{PACKAGE}/msg/VfhHistogram":
            return HistogramRecord(
                t=t,
                sector_width=float(ros.sector_width),
                primary=np.asarray(ros.primary, np.float64),
                binary=np.asarray(ros.binary, np.uint8),
                masked=np.asarray(ros.masked, np.uint8),
                candidates=np.asarray(ros.candidates, np.float64),
                direction=float(ros.direction) if ros.has_direction else None,
                speed_factor=float(ros.speed_factor),
            )
        if msgtype == f"{PACKAGE}/msg/NamedValues":
            return NamedValuesRecord(
                t=t, values=dict(zip(ros.names, map(float, ros.values), strict=True))
            )
        raise KeyError(msgtype)


def _frame(name: str, default: Frame) -> Frame:
    try:
        return Frame(name)
    except ValueError:
        return default


def custom_typestore() -> Any:
    """A rosbags typestore (ROS 2 Humble) with the project's message types registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in CUSTOM_MSGDEFS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store
