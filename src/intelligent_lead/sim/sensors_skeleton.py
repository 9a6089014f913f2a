"""Kinect + OpenNI-like skeleton camera (thesis §4.3).

The thesis's robot carries a Kinect facing the user; OpenNI's skeleton tracker reports
head, shoulders, torso (and more). It loses the user at close range and outside its field
of view (about 57° × 43°), for example after a sharp turn of the robot (thesis §6.3).

Model (defaults and sources):

* 30 Hz frames (Kinect v1 depth stream);
* field of view 57° horizontal × 43° vertical (Kinect v1 depth camera);
  a joint is reported only inside it and between ``min_range`` (0.7 m, assumed: the
  thesis gives 0.5–0.8 m) and ``max_range`` (4 m) of depth;
* joint noise per axis, isotropic, ``σ(z) = noise_floor + noise_quadratic · z²`` with z the
  depth in m: 3 mm + 1.5 mm·z² (Khoshelham & Elberink, *Sensors* 12(2), 2012: the
  Kinect's depth error grows with the square of the distance, ≈ 1.5 mm·z² random error;
  the 3 mm floor stands for the skeleton fit's own jitter, assumed);
* tracking: the user is *in view* in a frame when the torso joint is visible. After more
  than ``lost_after_frames`` (5) consecutive frames out of view the tracker loses the
  user; once the user is back in view it needs ``reacquisition_time`` (1.5 s, OpenNI's
  calibration-free pose detection takes ~1–2 s) of continuous view before reporting again,
  under a new user id;
* whole-frame dropouts with probability ``dropout_probability`` (1 %, assumed).

Frames: the camera frame is the mount frame of ``sim.robot`` (x = optical axis toward the
user, y left, z up). Joints are converted to ``lead_base`` with the mount transforms, so
the message's frame is :attr:`Frame.LEAD_BASE` (the OpenNI-to-robot calibration applied by
the source, as on the real robot).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import Frame, Joint, SkeletonFrame
from intelligent_lead.sim.camera_mount import CameraMount, PanMountConfig

__all__ = ["SkeletonCamera", "SkeletonCameraConfig", "SkeletonCameraStats", "TrackerState"]

FloatArray = NDArray[np.float64]


class TrackerState(Enum):
    """The OpenNI-like tracker's state."""

    TRACKING = "tracking"
    LOST = "lost"
    """The user left the view too long; waiting for them to come back."""
    ACQUIRING = "acquiring"
    """The user is back in view; re-acquisition under way."""


@dataclass(frozen=True, slots=True)
class SkeletonCameraConfig:
    """Skeleton camera parameters (defaults and sources in the module docstring).

    Attributes:
        rate_hz: frames per second.
        horizontal_fov: full horizontal field of view, rad.
        vertical_fov: full vertical field of view, rad.
        min_range: closest depth at which joints are seen, m.
        max_range: farthest depth, m.
        noise_floor: depth-independent joint noise, 1σ per axis, m.
        noise_quadratic: coefficient of z² in the joint noise, m per m².
        lost_after_frames: consecutive frames without the torso before the user is lost.
        reacquisition_time: continuous view needed to re-acquire a lost user, s.
        dropout_probability: chance that a whole frame is missing.
        mount: a pan (and tilt) mount that keeps the torso in view
            (:mod:`~intelligent_lead.sim.camera_mount`); None: the thesis's fixed camera.
    """

    rate_hz: float = 30.0
    horizontal_fov: float = math.radians(57.0)
    vertical_fov: float = math.radians(43.0)
    min_range: float = 0.7
    max_range: float = 4.0
    noise_floor: float = 0.003
    noise_quadratic: float = 0.0015
    lost_after_frames: int = 5
    reacquisition_time: float = 1.5
    dropout_probability: float = 0.01
    mount: PanMountConfig | None = None

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise ConfigurationError("rate_hz must be positive")
        if not (0 < self.horizontal_fov < math.pi and 0 < self.vertical_fov < math.pi):
            raise ConfigurationError("fields of view must be in (0, π)")
        if not (0 <= self.min_range < self.max_range and math.isfinite(self.max_range)):
            raise ConfigurationError("need 0 ≤ min_range < max_range < ∞")
        if min(self.noise_floor, self.noise_quadratic, self.reacquisition_time) < 0:
            raise ConfigurationError("noise terms and reacquisition_time must be ≥ 0")
        if self.lost_after_frames < 0:
            raise ConfigurationError("lost_after_frames must be ≥ 0")
        if not 0 <= self.dropout_probability <= 1:
            raise ConfigurationError("dropout_probability must be in [0, 1]")


@dataclass(frozen=True, slots=True)
class SkeletonCameraStats:
    """Counters: frames asked for, sent, dropped, empty; losses and re-acquisitions."""

    frames: int = 0
    sent: int = 0
    dropouts: int = 0
    empty: int = 0
    losses: int = 0
    reacquisitions: int = 0


def _check_pose(name: str, value: FloatArray) -> FloatArray:
    tf = np.asarray(value, dtype=np.float64)
    if tf.shape != (4, 4) or not all_finite(tf):
        raise InvalidInputError(f"{name} must be a finite 4x4 transform")
    return tf


def _inverse(tf: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = tf[:3, :3].T
    out[:3, 3] = -tf[:3, :3].T @ tf[:3, 3]
    return out


class SkeletonCamera:
    """Simulated skeleton tracker; :meth:`measure` once per frame at :attr:`rate_hz`."""

    def __init__(self, config: SkeletonCameraConfig, rng: np.random.Generator) -> None:
        """Create the camera.

        Args:
            config: parameters.
            rng: noise and dropout draws.
        """
        self.config = config
        self._rng = rng
        self._state = TrackerState.TRACKING
        self._missed = 0
        self._acquire_start = 0.0
        self._user_id = 1
        self._last_t = -math.inf
        self._frames = 0
        self._sent = 0
        self._dropouts = 0
        self._empty = 0
        self._losses = 0
        self._reacquisitions = 0
        self._mount = CameraMount(config.mount) if config.mount is not None else None

    @property
    def rate_hz(self) -> float:
        """Frames per second."""
        return self.config.rate_hz

    @property
    def state(self) -> TrackerState:
        """The tracker's state after the last frame."""
        return self._state

    @property
    def stats(self) -> SkeletonCameraStats:
        """A snapshot of the counters."""
        return SkeletonCameraStats(
            self._frames,
            self._sent,
            self._dropouts,
            self._empty,
            self._losses,
            self._reacquisitions,
        )

    @property
    def pan(self) -> float:
        """The mount's pan angle, rad (0 for a fixed camera)."""
        return 0.0 if self._mount is None else self._mount.pan

    def noise_std(self, depth: float | FloatArray) -> float | FloatArray:
        """Joint noise 1σ per axis at ``depth`` m: ``noise_floor + noise_quadratic·z²``."""
        return self.config.noise_floor + self.config.noise_quadratic * np.square(depth)

    def visible(self, points_camera: FloatArray) -> NDArray[np.bool_]:
        """Which (N, 3) camera-frame points lie in the view frustum and depth range."""
        cfg = self.config
        depth = points_camera[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            azimuth = np.arctan2(points_camera[:, 1], depth)
            elevation = np.arctan2(points_camera[:, 2], depth)
        out: NDArray[np.bool_] = (
            (depth >= cfg.min_range)
            & (depth <= cfg.max_range)
            & (np.abs(azimuth) <= 0.5 * cfg.horizontal_fov)
            & (np.abs(elevation) <= 0.5 * cfg.vertical_fov)
        )
        return out

    def measure(
        self,
        t: float,
        joints_world: Mapping[Joint, FloatArray],
        camera_pose_world: FloatArray,
        lead_base_pose_world: FloatArray,
    ) -> SkeletonFrame | None:
        """One tracker frame at ``t``: the visible joints in ``lead_base``, or None.

        Args:
            t: time, s.
            joints_world: true joint positions, world frame, m (e.g.
                ``WalkingUser.skeleton_world()``); empty when no user is present.
            camera_pose_world: ``T_world_camera`` 4×4 (x = optical axis).
            lead_base_pose_world: ``T_world_lead_base`` 4×4.

        Returns:
            A :class:`SkeletonFrame` in :attr:`Frame.LEAD_BASE` holding only the joints
            seen, or None (dropout, user not tracked, or no joint visible).

        Raises:
            TimestampError: ``t`` earlier than the previous frame.
            InvalidInputError: a pose is not a finite 4×4 or a joint not a finite (3,).
        """
        if t < self._last_t:
            raise TimestampError(f"skeleton time went backwards: {t} < {self._last_t}")
        self._last_t = t
        self._frames += 1
        cfg = self.config
        camera_pose_world = _check_pose("camera_pose_world", camera_pose_world)
        mount = self._mount
        if mount is not None:
            # the servo moves between frames; the pan encoder gives the camera's pose
            mount.advance(t, camera_pose_world)
            camera_pose_world = mount.camera_pose(camera_pose_world)
        world_to_camera = _inverse(camera_pose_world)
        camera_to_base = (
            _inverse(_check_pose("lead_base_pose_world", lead_base_pose_world)) @ camera_pose_world
        )
        names = list(joints_world)
        if names:
            pts = np.array([np.asarray(joints_world[j], dtype=np.float64) for j in names])
            if pts.shape != (len(names), 3) or not all_finite(pts):
                raise InvalidInputError("joint positions must be finite (3,) vectors")
            cam = pts @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
            seen = self.visible(cam)
        else:
            cam = np.zeros((0, 3))
            seen = np.zeros(0, dtype=bool)
        torso_seen = Joint.TORSO in names and bool(seen[names.index(Joint.TORSO)])

        if not self._update_tracker(t, torso_seen):
            self._empty += 1
            return None
        if self._rng.random() < cfg.dropout_probability:
            self._dropouts += 1
            return None
        if not np.any(seen):
            self._empty += 1
            return None
        sigma = np.asarray(self.noise_std(cam[:, 0]), dtype=np.float64)
        noisy = cam + sigma[:, None] * self._rng.standard_normal(cam.shape)
        if mount is not None and torso_seen:
            mount.sighted(t, noisy[names.index(Joint.TORSO)])
        in_base = noisy @ camera_to_base[:3, :3].T + camera_to_base[:3, 3]
        joints = {names[i]: in_base[i] for i in range(len(names)) if seen[i]}
        self._sent += 1
        return SkeletonFrame(t=t, joints=joints, frame=Frame.LEAD_BASE, user_id=self._user_id)

    def _update_tracker(self, t: float, in_view: bool) -> bool:
        """Advance the tracker; True when it reports the user this frame."""
        cfg = self.config
        if self._state is TrackerState.TRACKING:
            self._missed = 0 if in_view else self._missed + 1
            if self._missed > cfg.lost_after_frames:
                self._state = TrackerState.LOST
                self._losses += 1
                return False
            return True
        if not in_view:
            self._state = TrackerState.LOST
            return False
        if self._state is TrackerState.LOST:
            self._state = TrackerState.ACQUIRING
            self._acquire_start = t
        if t - self._acquire_start >= cfg.reacquisition_time - 1e-9:
            self._state = TrackerState.TRACKING
            self._missed = 0
            self._user_id += 1
            self._reacquisitions += 1
            return True
        return False
