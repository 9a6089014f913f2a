"""What every skeleton tracker shares: axes, the camera mount, user choice, stamping.

A tracker (OpenNI2/NiTE2, a network sender, a recorded CSV) reports *tracker frames*:
its own timestamp and, per user, joint positions (m) with confidences in the tracker's
axes. :class:`SkeletonConverter` turns them into the pipeline's
:class:`~intelligent_lead.messages.SkeletonFrame` in ``lead_base``:

* axes → the robot file's camera frame (x along the optical axis toward the user, y
  left, z up; :class:`TrackerAxes`), then the mounting transform
  ``T_lead_base_camera = T_base_lead_base⁻¹ · T_base_skeleton_camera`` of the robot file
  (:func:`camera_to_lead_base`);
* joints below ``min_confidence`` are left out;
* one user is followed: the one already followed while the tracker reports them, else the
  nearest tracked user (a guide robot's user stands behind it, holding the lead); joining,
  loss and re-acquisition are counted;
* the tracker's clock is mapped onto the host's by the smallest host − tracker offset seen
  (:class:`~intelligent_lead.io.drivers.DeviceClockMapper`), so a tracker on another
  computer with its own clock gives host-time stamps.

A frame without a user yields no message: the pipeline's skeleton then goes stale and its
user state falls to DEGRADED and NO_USER, which stops the robot (safety supervisor).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers._common import Clock, DeviceClockMapper
from intelligent_lead.messages import Frame, Joint, SkeletonFrame

__all__ = [
    "JOINT_ALIASES",
    "SkeletonConverter",
    "SkeletonSourceConfig",
    "SkeletonSourceStats",
    "TrackedUser",
    "TrackerAxes",
    "TrackerFrame",
    "camera_to_lead_base",
]

FloatArray = NDArray[np.float64]

JOINT_ALIASES: Mapping[str, Joint] = {
    **{j.value: j for j in Joint},
    "left_hand": Joint.LEFT_WRIST,
    "right_hand": Joint.RIGHT_WRIST,
}
"""Joint names a tracker may send → :class:`Joint` (other names are ignored)."""


class TrackerAxes(StrEnum):
    """Axes of a tracker's positions (all in metres)."""

    CAMERA = "camera"
    """The robot file's camera frame: x optical axis toward the user, y left, z up."""
    OPTICAL = "optical"
    """The computer-vision convention (Azure Kinect, Orbbec, ZED, ROS optical frames):
    x right, y down, z along the optical axis."""
    OPENNI = "openni"
    """OpenNI/NiTE world coordinates: x right, y up, z along the optical axis."""
    LEAD_BASE = "lead_base"
    """Already in ``lead_base`` (a recorded skeleton CSV): no mount transform."""


_TO_CAMERA = {
    TrackerAxes.CAMERA: np.eye(3),
    TrackerAxes.OPTICAL: np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
    TrackerAxes.OPENNI: np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
}


def camera_to_lead_base(t_base_camera: FloatArray, t_base_lead_base: FloatArray) -> FloatArray:
    """``T_lead_base_camera`` (4×4) from the two mounts of the robot file (in base_link)."""
    return np.asarray(np.linalg.solve(t_base_lead_base, t_base_camera), dtype=np.float64)


@dataclass(frozen=True, slots=True)
class TrackedUser:
    """One user in a tracker frame.

    Attributes:
        user_id: the tracker's id (a re-acquired user usually gets a new one).
        joints: joint → (position (3,) in the frame's axes, m; confidence in [0, 1]).
    """

    user_id: int
    joints: Mapping[Joint, tuple[FloatArray, float]]


@dataclass(frozen=True, slots=True)
class TrackerFrame:
    """What a tracker reports for one camera frame.

    Attributes:
        stamp: the tracker's clock, s (any origin).
        axes: axes of the positions.
        users: the users tracked in this frame (empty: nobody).
    """

    stamp: float
    axes: TrackerAxes
    users: tuple[TrackedUser, ...] = ()


@dataclass(frozen=True, slots=True)
class SkeletonSourceConfig:
    """Settings shared by the skeleton sources.

    Attributes:
        min_confidence: joints reported with a lower confidence are left out.
        timeout: s without any tracker frame (not: without a user) before DeviceError.
        max_user_distance: users whose torso is farther from the camera are ignored, m.
        t_lead_base_camera: the mounting transform, 4×4 (see :func:`camera_to_lead_base`;
            identity: positions are taken as ``lead_base``).
    """

    min_confidence: float = 0.5
    timeout: float = 1.0
    max_user_distance: float = 4.5
    t_lead_base_camera: tuple[tuple[float, ...], ...] = field(
        default_factory=lambda: tuple(tuple(r) for r in np.eye(4).tolist())
    )

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_confidence <= 1.0:
            raise DeviceError(f"min_confidence must be in [0, 1], got {self.min_confidence}")
        if not (math.isfinite(self.timeout) and self.timeout > 0):
            raise DeviceError(f"timeout must be positive, got {self.timeout}")
        m = np.asarray(self.t_lead_base_camera, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise DeviceError("t_lead_base_camera must be a finite 4×4 transform")
        if not np.allclose(m[3], (0, 0, 0, 1)) or not np.allclose(
            m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-6
        ):
            raise DeviceError("t_lead_base_camera must be a rigid transform")

    @staticmethod
    def for_mount(transform: FloatArray, **kwargs: float) -> SkeletonSourceConfig:
        """A config with the mounting transform ``transform`` (4×4)."""
        rows = tuple(tuple(float(v) for v in r) for r in np.asarray(transform))
        return SkeletonSourceConfig(t_lead_base_camera=rows, **kwargs)


@dataclass(slots=True)
class SkeletonSourceStats:
    """Counters of a skeleton source.

    Attributes:
        frames: tracker frames received.
        published: skeleton messages produced.
        empty: frames without a usable user.
        joins: times a user started being followed (the first one included).
        losses: times the followed user disappeared.
        malformed: messages that could not be read (network source).
        low_confidence: joints left out for their confidence.
    """

    frames: int = 0
    published: int = 0
    empty: int = 0
    joins: int = 0
    losses: int = 0
    malformed: int = 0
    low_confidence: int = 0


class SkeletonConverter:
    """Tracker frames → :class:`SkeletonFrame` in ``lead_base`` (see the module docstring).

    Args:
        config: settings (its mounting transform).
        clock: the host clock the stamps are mapped onto.
        map_clock: map the tracker's clock onto the host's; False takes ``stamp`` as host time.
    """

    def __init__(self, config: SkeletonSourceConfig, clock: Clock, map_clock: bool = True) -> None:
        self.config = config
        self.stats = SkeletonSourceStats()
        self._clock = clock
        self._mapper = DeviceClockMapper(1e12) if map_clock else None
        self._t = np.asarray(config.t_lead_base_camera, dtype=np.float64)
        self._user: int | None = None

    @property
    def user_id(self) -> int | None:
        """The user followed now (None: nobody)."""
        return self._user

    def _camera_point(self, axes: TrackerAxes, p: FloatArray) -> FloatArray:
        return np.asarray(_TO_CAMERA[axes] @ p, dtype=np.float64)

    def _choose(self, frame: TrackerFrame) -> TrackedUser | None:
        candidates = []
        for user in frame.users:
            torso = user.joints.get(Joint.TORSO)
            if torso is None or torso[1] < self.config.min_confidence:
                continue
            if frame.axes is not TrackerAxes.LEAD_BASE:
                distance = float(np.linalg.norm(torso[0]))
                if distance > self.config.max_user_distance:
                    continue
            else:
                distance = 0.0
            if user.user_id == self._user:
                return user
            candidates.append((distance, user.user_id, user))
        return min(candidates, key=lambda c: (c[0], c[1]))[2] if candidates else None

    def convert(self, frame: TrackerFrame, host_time: float | None = None) -> SkeletonFrame | None:
        """The followed user's skeleton in ``lead_base``, or None (no usable user)."""
        arrival = self._clock.now() if host_time is None else host_time
        self.stats.frames += 1
        t = frame.stamp if self._mapper is None else self._mapper.to_host(frame.stamp, arrival)
        user = self._choose(frame)
        if user is None:
            if self._user is not None:
                self.stats.losses += 1
                self._user = None
            self.stats.empty += 1
            return None
        if user.user_id != self._user:
            if self._user is not None:
                self.stats.losses += 1
            self.stats.joins += 1
            self._user = user.user_id
        joints: dict[Joint, FloatArray] = {}
        for joint, (p, confidence) in user.joints.items():
            if confidence < self.config.min_confidence:
                self.stats.low_confidence += 1
                continue
            q = np.asarray(p, dtype=np.float64)
            if frame.axes is not TrackerAxes.LEAD_BASE:
                q = self._t[:3, :3] @ self._camera_point(frame.axes, q) + self._t[:3, 3]
            joints[joint] = q
        self.stats.published += 1
        return SkeletonFrame(t=t, joints=joints, frame=Frame.LEAD_BASE, user_id=user.user_id)
