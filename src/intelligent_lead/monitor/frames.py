"""What the monitor shows at one instant: a :class:`MonitorFrame`, and how it is built.

A frame is assembled from what the pipeline already computed (thesis Fig. 4.11, the
monitoring program: the serial link and the user's body in 3-D, the computed values listed
below) — the monitor never computes a lead output itself. The only geometry done here is
for drawing:

* the serial link's joint positions, forward kinematics of the encoder angles
  (:func:`~intelligent_lead.kinematics.dh.joint_transforms`, thesis (2.7)) in ``lead_base``,
  and the same points moved into ``world`` with the lead base's pose;
* the laser scan's end points in ``world`` from the robot pose and the laser mount;
* the skeleton's joints moved from ``lead_base`` into ``world``.

Frames are values; :func:`frame_to_json` turns one into the JSON the page reads (SI units,
radians, ``null`` for unknown values).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.kinematics.dh import DHChain, forward_kinematics, joint_transforms
from intelligent_lead.messages import (
    LEAD_OUTPUT_VALUES,
    HistogramRecord,
    Joint,
    LaserScan,
    LeadOutput,
    Pose2D,
    StopReason,
    VelocityCommand,
)

__all__ = [
    "SCALAR_NAMES",
    "MonitorFrame",
    "frame_scalars",
    "frame_to_json",
    "lead_base_pose_from_planar",
    "link_points",
    "planar_pose_matrix",
    "scan_points_world",
    "skeleton_to_world",
    "transform_points",
]

FloatArray = NDArray[np.float64]

SCALAR_NAMES: tuple[str, ...] = (
    LEAD_OUTPUT_VALUES[0],
    "user_distance_std",
    *LEAD_OUTPUT_VALUES[1:],
    "gate",
    "safety_stop",
    "state_code",
    "linear_velocity",
    "angular_velocity",
    "robot_x",
    "robot_y",
    "robot_yaw",
    "vfh_direction",
    "vfh_speed_factor",
    "latency",
    "true_user_distance",
)
"""Names accepted by :func:`frame_scalars` and ``/api/series`` (SI units, rad).

``gate`` and ``safety_stop`` are 0/1; ``state_code`` is 2 tracking, 1 degraded, 0 no user;
``true_user_distance`` is the simulator's truth of (4.9) (NaN when not known)."""

_STATE_CODE = {"tracking": 2.0, "degraded": 1.0, "no_user": 0.0}


def planar_pose_matrix(pose: Pose2D) -> FloatArray:
    """``T_world_base`` 4×4 of a planar pose (z = 0, no tilt)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    out = np.eye(4)
    out[:2, :2] = ((c, -s), (s, c))
    out[:2, 3] = (pose.x, pose.y)
    return out


def lead_base_pose_from_planar(pose: Pose2D, lead_mount: FloatArray) -> FloatArray:
    """``T_world_lead_base`` from the robot's planar pose and ``T_base_lead_base`` (4×4).

    Used on replay, where the terrain's tilt is not recorded; the simulator's own
    ``lead_base_pose_world`` (with tilt and heave) is used when it is known.
    """
    mount = np.asarray(lead_mount, dtype=np.float64)
    if mount.shape != (4, 4):
        raise InvalidInputError(f"lead mount must be 4x4, got {mount.shape}")
    out: FloatArray = planar_pose_matrix(pose) @ mount
    return out


def transform_points(transform: FloatArray, points: FloatArray) -> FloatArray:
    """Apply a 4×4 homogeneous transform to points (N, 3) → (N, 3)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out: FloatArray = pts @ transform[:3, :3].T + transform[:3, 3]
    return out


def link_points(chain: DHChain, joint_angles: FloatArray) -> FloatArray:
    """Positions of the serial link's joint frames and its handle in the chain's base frame.

    Forward kinematics (thesis (2.7)): the origins of ``T_0 … T_n`` followed by the tool
    (handle IMU) origin, shape (n + 2, 3), m, in ``lead_base``.

    Args:
        chain: the lead's D-H chain (base ``lead_base``).
        joint_angles: encoder angles q, rad, (n,).
    """
    frames = joint_transforms(chain, joint_angles)  # (2.7), every prefix of the product
    tool = forward_kinematics(chain, joint_angles)  # (2.7)
    return np.vstack([frames[:, :3, 3], tool[:3, 3][None, :]])


def scan_points_world(
    scan: LaserScan, robot: Pose2D, laser_pose_in_base: tuple[float, float, float]
) -> FloatArray:
    """End points (N, 2), m, world frame, of the beams of ``scan`` that returned an echo.

    Args:
        scan: the scan (ranges in m, angles in the laser frame, CCW).
        robot: base_link pose in world.
        laser_pose_in_base: (x, y, yaw) of the scan plane in base_link, m and rad.
    """
    ranges = np.asarray(scan.ranges, dtype=np.float64)
    ok = np.isfinite(ranges) & (ranges >= scan.range_min) & (ranges <= scan.range_max)
    r = ranges[ok]
    lx, ly, lyaw = laser_pose_in_base
    c, s = math.cos(robot.yaw), math.sin(robot.yaw)
    ox = robot.x + c * lx - s * ly
    oy = robot.y + s * lx + c * ly
    ang = scan.angles[ok] + lyaw + robot.yaw
    return np.column_stack([ox + r * np.cos(ang), oy + r * np.sin(ang)])


def skeleton_to_world(
    joints: Mapping[Joint, FloatArray], lead_base_world: FloatArray
) -> dict[Joint, FloatArray]:
    """Skeleton joints moved from ``lead_base`` into ``world`` with ``T_world_lead_base``."""
    return {
        joint: transform_points(lead_base_world, np.asarray(p, np.float64))[0]
        for joint, p in joints.items()
    }


@dataclass(frozen=True, slots=True, eq=False)
class MonitorFrame:
    """Everything the page draws at one control tick.

    Attributes:
        t: time of the tick, s.
        robot: the robot pose drawn on the map (the simulator's truth when known, else the
            estimate), world.
        estimate: the pose tracker's estimate, world (None when the mode does not use it).
        lead_base_world: ``T_world_lead_base`` used for the 3-D world coordinates, 4×4.
        scan: the newest laser scan handled at or before ``t``.
        laser_pose_in_base: (x, y, yaw) of the scan plane in base_link, m and rad.
        link_lead: serial-link joint positions and the handle, (n + 2, 3), m, lead_base.
        skeleton_lead: the newest skeleton joints, m, lead_base.
        wrist_estimate: the lead EKF's wrist, m, lead_base (None before initialisation).
        lead: the pipeline's output at ``t``.
        safety_stop: the safety supervisor stops the robot.
        safety_reasons: the stop reasons holding.
        histogram: the VFH+ decision at ``t``.
        velocity: the commanded body velocity.
        truth: named ground-truth values (simulator), SI units.
        target: the current waypoint, world (x, y), m.
    """

    t: float
    robot: Pose2D | None
    estimate: Pose2D | None
    lead_base_world: FloatArray | None
    scan: LaserScan | None
    laser_pose_in_base: tuple[float, float, float]
    link_lead: FloatArray | None
    skeleton_lead: Mapping[Joint, FloatArray]
    wrist_estimate: FloatArray | None
    lead: LeadOutput | None
    safety_stop: bool
    safety_reasons: frozenset[StopReason]
    histogram: HistogramRecord | None
    velocity: VelocityCommand | None
    truth: Mapping[str, float] = field(default_factory=dict)
    target: tuple[float, float] | None = None

    @property
    def link_world(self) -> FloatArray | None:
        """Serial-link points in world, (n + 2, 3), m (None without encoders or pose)."""
        if self.link_lead is None or self.lead_base_world is None:
            return None
        return transform_points(self.lead_base_world, self.link_lead)

    @property
    def skeleton_world(self) -> dict[Joint, FloatArray]:
        """Skeleton joints in world, m (empty without a pose)."""
        if self.lead_base_world is None:
            return {}
        return skeleton_to_world(self.skeleton_lead, self.lead_base_world)

    @property
    def scan_world(self) -> FloatArray:
        """Laser end points in world, (N, 2), m (empty without a scan or pose)."""
        if self.scan is None or self.robot is None:
            return np.zeros((0, 2))
        return scan_points_world(self.scan, self.robot, self.laser_pose_in_base)


def frame_scalars(frame: MonitorFrame) -> dict[str, float]:
    """The frame's scalar values by :data:`SCALAR_NAMES` (NaN where unknown)."""
    nan = math.nan
    lead = frame.lead
    out = dict.fromkeys(SCALAR_NAMES, nan)
    if lead is not None:
        out.update(
            user_distance=lead.user_distance,
            user_distance_std=lead.user_distance_std,
            speed_command=lead.speed_command,
            turn_command=lead.turn_command,
            theta_v=lead.theta_v,
            theta_h=lead.theta_h,
            theta_e=lead.theta_e,
            shoulder_wrist=lead.shoulder_wrist,
            gate=1.0 if lead.gate_open else 0.0,
            state_code=_STATE_CODE[lead.state.value],
            latency=lead.latency,
        )
    out["safety_stop"] = 1.0 if frame.safety_stop else 0.0
    if frame.velocity is not None:
        out["linear_velocity"] = frame.velocity.linear
        out["angular_velocity"] = frame.velocity.angular
    if frame.robot is not None:
        out.update(robot_x=frame.robot.x, robot_y=frame.robot.y, robot_yaw=frame.robot.yaw)
    hist = frame.histogram
    if hist is not None:
        out["vfh_direction"] = nan if hist.direction is None else hist.direction
        out["vfh_speed_factor"] = hist.speed_factor
    out["true_user_distance"] = float(frame.truth.get("user_distance", nan))
    return {k: float(v) for k, v in out.items()}


def _num(value: float | None, digits: int = 6) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), digits)


def _points(arr: FloatArray | None, digits: int = 4) -> list[list[float]] | None:
    if arr is None:
        return None
    return np.round(np.asarray(arr, np.float64), digits).tolist()  # type: ignore[no-any-return]


def _pose(pose: Pose2D | None) -> dict[str, float | None] | None:
    if pose is None:
        return None
    return {"x": _num(pose.x), "y": _num(pose.y), "yaw": _num(pose.yaw)}


def frame_to_json(frame: MonitorFrame) -> dict[str, object]:
    """The JSON object of ``/api/state`` (SI units, rad; ``null`` where unknown)."""
    lead = frame.lead
    hist = frame.histogram
    values = {name: _num(v) for name, v in frame_scalars(frame).items()}
    skeleton_world = frame.skeleton_world
    return {
        "t": frame.t,
        "values": values,
        "lead": None
        if lead is None
        else {
            "t": lead.t,
            "gate_open": lead.gate_open,
            "reason": lead.reason.value,
            "state": lead.state.value,
            "fresh": sorted(s.value for s in lead.fresh),
        },
        "safety": {
            "stop": frame.safety_stop,
            "reasons": sorted(r.value for r in frame.safety_reasons),
        },
        "robot": _pose(frame.robot),
        "estimate": _pose(frame.estimate),
        "target": None if frame.target is None else [float(v) for v in frame.target],
        "scan_world": _points(frame.scan_world, 3),
        "link_lead": _points(frame.link_lead),
        "link_world": _points(frame.link_world),
        "skeleton_lead": {j.value: _points(p) for j, p in frame.skeleton_lead.items()},
        "skeleton_world": {j.value: _points(p) for j, p in skeleton_world.items()},
        "wrist_estimate": _points(frame.wrist_estimate),
        "histogram": None
        if hist is None
        else {
            "t": hist.t,
            "sector_width": hist.sector_width,
            "primary": np.round(np.asarray(hist.primary, np.float64), 4).tolist(),
            "binary": np.asarray(hist.binary, np.int64).tolist(),
            "masked": np.asarray(hist.masked, np.int64).tolist(),
            "candidates": [float(c) for c in hist.candidates],
            "direction": None if hist.direction is None else float(hist.direction),
            "speed_factor": float(hist.speed_factor),
        },
        "truth": {k: _num(v) for k, v in frame.truth.items()},
    }
