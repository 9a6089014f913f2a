"""A pan (and tilt) mount under the skeleton camera that keeps the user's torso in view.

The thesis's Kinect sees about 57° × 43°, a third of a person's view, and loses the user
when the robot turns sharply; its future work (§6.3) proposes a pan/tilt unit
with face tracking. This is that unit, modelled as a servo that turns the camera about its
own z (pan) and y (tilt) axes:

* **Command.** From each frame in which the tracker saw the torso, the torso's azimuth
  (and elevation) in the *panned* camera frame gives the absolute pan that would centre it:
  ``target = pan + azimuth``. The command reaches the servo after ``latency`` (tracker,
  bus and servo controller).
* **Feed-forward.** The mount's rate gyro sees the base turn; the servo counter-rotates by
  the base's yaw rate (``feedforward``), so a robot turning on the spot does not sweep the
  user out of view while the tracker's answer is still in the delay.
* **Servo.** Pan rate ``gain · (target − pan)`` plus the feed-forward, limited to
  ``max_rate`` and to ``max_acceleration``; the pan stays within ±``pan_range``.
* **Encoder.** The pan angle is known exactly (a servo encoder), so the joints are
  reported in ``lead_base`` through the panned camera pose.

Defaults are those of a small hobby-grade pan-tilt head (about 60°/s, ±100° pan) and are
assumptions (the thesis built none); tilt is off by default (the user's torso stays within
the 43° vertical view at the lead's distances).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError

__all__ = ["CameraMount", "PanMountConfig"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PanMountConfig:
    """Pan/tilt mount parameters (rad, s).

    Attributes:
        pan_range: largest |pan| from the fixed mount's axis, rad.
        max_rate: largest |pan rate| (and |tilt rate|), rad/s.
        max_acceleration: largest |pan acceleration|, rad/s².
        gain: pan rate per rad of torso azimuth, 1/s.
        latency: delay from a frame to the servo's answer, s.
        feedforward: counter-rotate by the base's yaw rate (a gyro on the mount).
        tilt: also tilt to centre the torso's elevation.
        tilt_range: largest |tilt|, rad.
        deadband: azimuth below which the servo holds still, rad (no hunting on noise).
    """

    pan_range: float = math.radians(100.0)
    max_rate: float = math.radians(60.0)
    max_acceleration: float = math.radians(240.0)
    gain: float = 3.0
    latency: float = 0.1
    feedforward: bool = True
    tilt: bool = False
    tilt_range: float = math.radians(30.0)
    deadband: float = math.radians(2.0)

    def __post_init__(self) -> None:
        for name in ("pan_range", "max_rate", "max_acceleration", "gain", "tilt_range"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"PanMountConfig.{name} must be positive, got {value}")
        for name in ("latency", "deadband"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"PanMountConfig.{name} must be non-negative, got {value}")


def _rot_z(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class CameraMount:
    """The mount's state: pan, tilt, their rates and the commands in flight."""

    def __init__(self, config: PanMountConfig) -> None:
        """Create a centred mount."""
        self.config = config
        self.pan = 0.0
        self.tilt = 0.0
        self._rate = 0.0
        self._target_pan = 0.0
        self._target_tilt = 0.0
        self._commands: deque[tuple[float, float, float]] = deque()
        self._t: float | None = None
        self._base_yaw: float | None = None

    def camera_pose(self, fixed_pose_world: FloatArray) -> FloatArray:
        """``T_world_camera`` of the panned camera given the fixed mount's pose (4×4)."""
        out = np.array(fixed_pose_world, dtype=np.float64)
        # pan about the mount's z, then tilt about the panned y (nose down = positive)
        out[:3, :3] = out[:3, :3] @ _rot_z(self.pan) @ _rot_y(self.tilt)
        return out

    def advance(self, t: float, fixed_pose_world: FloatArray) -> None:
        """Move the servo to time ``t`` (s) given where the base holds the fixed mount."""
        cfg = self.config
        yaw = math.atan2(float(fixed_pose_world[1, 0]), float(fixed_pose_world[0, 0]))
        if self._t is None or self._base_yaw is None or t <= self._t:
            self._t, self._base_yaw = t, yaw
            return
        dt = t - self._t
        base_rate = math.atan2(math.sin(yaw - self._base_yaw), math.cos(yaw - self._base_yaw)) / dt
        self._t, self._base_yaw = t, yaw
        while self._commands and self._commands[0][0] <= t - cfg.latency + 1e-12:
            _, self._target_pan, self._target_tilt = self._commands.popleft()
        error = self._target_pan - self.pan
        wanted = 0.0 if abs(error) < cfg.deadband else cfg.gain * error
        if cfg.feedforward:
            wanted -= base_rate  # hold the camera's world heading while the base turns
        wanted = min(cfg.max_rate, max(-cfg.max_rate, wanted))
        step = cfg.max_acceleration * dt
        self._rate = min(self._rate + step, max(self._rate - step, wanted))
        pan = self.pan + self._rate * dt
        if abs(pan) > cfg.pan_range:
            pan = math.copysign(cfg.pan_range, pan)
            self._rate = 0.0
        self.pan = pan
        if cfg.tilt:
            terr = self._target_tilt - self.tilt
            tstep = cfg.max_rate * dt
            self.tilt = min(
                cfg.tilt_range, max(-cfg.tilt_range, self.tilt + min(tstep, max(-tstep, terr)))
            )

    def sighted(self, t: float, torso_camera: FloatArray) -> None:
        """The tracker saw the torso at ``torso_camera`` (panned camera frame, m) at ``t``."""
        cfg = self.config
        azimuth = math.atan2(float(torso_camera[1]), float(torso_camera[0]))
        elevation = math.atan2(float(torso_camera[2]), float(torso_camera[0]))
        target_pan = min(cfg.pan_range, max(-cfg.pan_range, self.pan + azimuth))
        target_tilt = self.tilt
        if cfg.tilt:
            # a point above the axis needs the nose up (negative tilt about y)
            target_tilt = min(cfg.tilt_range, max(-cfg.tilt_range, self.tilt - elevation))
        self._commands.append((t, target_pan, target_tilt))
