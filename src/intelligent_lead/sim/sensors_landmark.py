"""StarGazer-like ceiling-landmark localiser (thesis §4.3).

The Hagisonic StarGazer projects infrared light up, a camera on the robot reads the id of
a retro-reflective landmark on the ceiling and reports the robot's pose relative to it. The
thesis used 16 landmarks at 2.5 m height, 1 m apart, and reports that the pose fails or
jumps when the robot tilts, at hand-overs between landmarks and where landmarks are not
level (events "E1", "D1").

Defaults and sources:

* 10 Hz update rate — typical StarGazer output rate, assumed (the thesis prints none);
* position noise 1.5 cm and heading noise 1° (1σ) — within the brief's "1–2 cm, ~1°";
* field of view: half-angle 40° about the camera's up axis, assumed; with the camera at
  0.95 m and landmarks at 2.5 m that sees landmarks within 1.3 m horizontally, so a 1 m
  grid always leaves one in view below the grid;
* tilt: the device assumes a vertical camera, so a base tilted by α shifts the apparent
  position by ``H·tan α`` (H = landmark height above the camera) — modelled always; beyond
  ``max_tilt`` (5°, assumed) no fix is produced, or with ``TiltBehaviour.JUMP`` the fix
  jumps by N(0, 0.2² m²) per axis (assumed);
* hand-over glitch: when the chosen landmark changes, with probability 0.3 the fix jumps by
  ``N(0, 0.05² m²)`` (assumed);
* wrong fix ("E1"): with probability 0.002 per fix the id is misread as a grid neighbour and
  the pose is offset by one grid spacing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import LandmarkFix, Pose2D

__all__ = ["Landmark", "LandmarkConfig", "LandmarkLocaliser", "TiltBehaviour", "landmark_grid"]

FloatArray = NDArray[np.float64]


class TiltBehaviour(Enum):
    """What the localiser does when the base tilts beyond ``max_tilt``."""

    NO_FIX = "no_fix"
    """Produce no fix (the device loses the landmark)."""
    JUMP = "jump"
    """Produce a fix that jumps by N(0, tilt_jump_std²) per axis."""


@dataclass(frozen=True, slots=True)
class Landmark:
    """A ceiling landmark: id, position (m, world) and yaw (rad)."""

    id: int
    x: float
    y: float
    z: float = 2.5
    yaw: float = 0.0


def landmark_grid(
    x0: float, y0: float, nx: int, ny: int, spacing: float, height: float, first_id: int = 1
) -> tuple[Landmark, ...]:
    """A row-major ``nx × ny`` grid of landmarks with its first corner at (x0, y0), m."""
    if nx < 1 or ny < 1 or not (spacing > 0 and height > 0):
        raise ConfigurationError("landmark grid needs nx, ny ≥ 1 and positive spacing, height")
    return tuple(
        Landmark(first_id + j * nx + i, x0 + i * spacing, y0 + j * spacing, height)
        for j in range(ny)
        for i in range(nx)
    )


@dataclass(frozen=True, slots=True)
class LandmarkConfig:
    """Localiser parameters (defaults and sources in the module docstring).

    Attributes:
        rate_hz: fixes per second.
        position_std: 1σ per axis, m.
        heading_std: 1σ, rad.
        fov_half_angle: half-angle of the upward view cone, rad.
        max_tilt: base tilt beyond which the fix fails or jumps, rad.
        tilt_behaviour: fail (no fix) or jump beyond ``max_tilt``.
        tilt_jump_std: 1σ per axis of a tilt jump, m.
        handover_probability: chance of a glitch when the landmark changes.
        handover_std: 1σ per axis of the glitch, m.
        wrong_fix_probability: chance per fix of a misread id (thesis "E1").
        grid_spacing: offset of a wrong fix, m.
    """

    rate_hz: float = 10.0
    position_std: float = 0.015
    heading_std: float = math.radians(1.0)
    fov_half_angle: float = math.radians(40.0)
    max_tilt: float = math.radians(5.0)
    tilt_behaviour: TiltBehaviour = TiltBehaviour.NO_FIX
    tilt_jump_std: float = 0.2
    handover_probability: float = 0.3
    handover_std: float = 0.05
    wrong_fix_probability: float = 0.002
    grid_spacing: float = 1.0

    def __post_init__(self) -> None:
        probs = (self.handover_probability, self.wrong_fix_probability)
        if not all(0 <= p <= 1 for p in probs):
            raise ConfigurationError("probabilities must be in [0, 1]")
        if not (self.rate_hz > 0 and 0 < self.fov_half_angle < math.pi / 2):
            raise ConfigurationError("rate must be positive and 0 < fov_half_angle < 90°")
        stds = (self.position_std, self.heading_std, self.handover_std, self.tilt_jump_std)
        if min(*stds, self.max_tilt) < 0:
            raise ConfigurationError("standard deviations and max_tilt must be ≥ 0")


class LandmarkLocaliser:
    """Pose fixes from ceiling landmarks.

    Args:
        config: parameters.
        landmarks: the ceiling layout (world frame).
        rng: noise and fault draws.
    """

    def __init__(
        self, config: LandmarkConfig, landmarks: tuple[Landmark, ...], rng: np.random.Generator
    ) -> None:
        if not landmarks:
            raise ConfigurationError("the landmark localiser needs at least one landmark")
        self.config = config
        self.landmarks = tuple(landmarks)
        self._pos = np.array([[lm.x, lm.y, lm.z] for lm in self.landmarks])
        self._rng = rng
        self._last_id: int | None = None
        self._last_t = -math.inf
        self.fixes = 0
        self.no_fix = 0
        self.handovers = 0
        self.wrong_fixes = 0
        self.tilt_jumps = 0

    @property
    def rate_hz(self) -> float:
        """Fixes per second."""
        return self.config.rate_hz

    def visible(self, camera_pose_world: FloatArray) -> NDArray[np.bool_]:
        """Which landmarks lie inside the camera's view cone (about its z axis)."""
        tf = np.asarray(camera_pose_world, dtype=np.float64)
        if tf.shape != (4, 4) or not np.all(np.isfinite(tf)):
            raise InvalidInputError("camera_pose_world must be a finite 4x4 transform")
        rel = self._pos - tf[:3, 3]
        dist = np.linalg.norm(rel, axis=1)
        cos_angle = (rel @ tf[:3, 2]) / np.maximum(dist, 1e-12)
        out: NDArray[np.bool_] = cos_angle >= math.cos(self.config.fov_half_angle)
        return out

    def measure(
        self, t: float, base_pose: Pose2D, camera_pose_world: FloatArray
    ) -> LandmarkFix | None:
        """A fix of the robot base pose at ``t`` (s), or None when no fix is possible.

        Args:
            t: time, s.
            base_pose: the true planar pose of the robot base (world).
            camera_pose_world: ``T_world_landmark_camera`` 4×4 (tilt included).
        """
        if t < self._last_t:
            raise TimestampError(f"landmark time went backwards: {t} < {self._last_t}")
        self._last_t = t
        cfg = self.config
        tf = np.asarray(camera_pose_world, dtype=np.float64)
        seen = self.visible(tf)
        up = tf[:3, 2]
        tilt = math.acos(max(-1.0, min(1.0, float(up[2]))))
        too_tilted = tilt > cfg.max_tilt
        if not np.any(seen) or (too_tilted and cfg.tilt_behaviour is TiltBehaviour.NO_FIX):
            self.no_fix += 1
            return None
        horiz = np.hypot(self._pos[:, 0] - tf[0, 3], self._pos[:, 1] - tf[1, 3])
        idx = int(np.argmin(np.where(seen, horiz, np.inf)))
        lm = self.landmarks[idx]
        # A vertical-camera assumption turns tilt into a position bias H·tan(α) along the
        # direction the camera axis leans.
        height = lm.z - float(tf[2, 3])
        bias = height * up[:2] / max(float(up[2]), 1e-9)
        x = base_pose.x + float(bias[0]) + cfg.position_std * float(self._rng.standard_normal())
        y = base_pose.y + float(bias[1]) + cfg.position_std * float(self._rng.standard_normal())
        yaw = base_pose.yaw + cfg.heading_std * float(self._rng.standard_normal())
        if too_tilted:
            self.tilt_jumps += 1
            x += cfg.tilt_jump_std * float(self._rng.standard_normal())
            y += cfg.tilt_jump_std * float(self._rng.standard_normal())
        if self._last_id is not None and lm.id != self._last_id:
            self.handovers += 1
            if self._rng.random() < cfg.handover_probability:
                x += cfg.handover_std * float(self._rng.standard_normal())
                y += cfg.handover_std * float(self._rng.standard_normal())
        self._last_id = lm.id
        if self._rng.random() < cfg.wrong_fix_probability:
            # E1: a neighbour's position was used for this id; the device cannot tell.
            self.wrong_fixes += 1
            direction = int(self._rng.integers(4))
            dx, dy = ((1, 0), (-1, 0), (0, 1), (0, -1))[direction]
            x += dx * cfg.grid_spacing
            y += dy * cfg.grid_spacing
        self.fixes += 1
        return LandmarkFix(t=t, x=x, y=y, yaw=math.remainder(yaw, 2 * math.pi), landmark_id=lm.id)
