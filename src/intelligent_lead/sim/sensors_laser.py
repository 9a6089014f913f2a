"""Hokuyo UTM-30LX-like scanning laser (thesis §4.3).

Defaults and their source (Hokuyo UTM-30LX datasheet as quoted by the thesis §4.3):

* field of view 270°, angular step 0.25° (1,440 steps per 360°) → 1,081 beams;
* 25 ms per scan → 40 Hz;
* range 0.1–30 m (the datasheet's guaranteed range; up to 60 m is possible but not
  guaranteed, so returns beyond 30 m are reported as no echo, ``inf``);
* "Accuracy 0.1 to 10 m: ±30 mm, 10 to 30 m: ±50 mm". The datasheet gives no confidence
  level; we read it as **1σ** (``sigma_near = 0.03``, ``sigma_far = 0.05``), the
  pessimistic reading. Set the sigmas to a third for the 3σ reading.
* dropout probability per beam (no echo: dark or specular surfaces): 0.1 %, assumed.

**What a beam reports** (ROS REP 117 with the Hokuyo's own conventions; the scan message
allows neither NaN nor negative ranges). No echo within ``range_max`` — open floor, a
hall, the sky, a dark surface — is ``inf``: free space out to the sensor's range, which is
what consumers (VFH+, the safety supervisor) read it as. A surface nearer than
``range_min`` cannot be measured: the scanner reports an *error reading*, a range below
``range_min`` (the UTM-30LX encodes its error codes as 0–19 mm), here the true slant
range, noise-free. Consumers drop readings below ``range_min``; a scan made mostly of
them is a covered, dazzled or failed scanner (the blind-laser fault).

The scan plane is the laser frame's x–y plane; with the base tilted it is tilted too, so a
beam pitched down hits the floor (the plane z = 0) at planar distance ``h / tan(pitch)``
(slant range ``h / sin(pitch)``) and a beam pitched up passes over low obstacles. Ranges are
slant ranges along each beam, in the laser frame, as :class:`~intelligent_lead.messages.LaserScan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead._checks import all_finite
from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.messages import Frame, LaserScan
from intelligent_lead.sim.world import World

__all__ = ["LaserConfig", "LaserScanner"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class LaserConfig:
    """Scanner parameters (defaults: Hokuyo UTM-30LX, sources in the module docstring).

    Attributes:
        angle_min: first beam, rad (−135°).
        angle_max: last beam, rad (+135°).
        angle_increment: beam step, rad (0.25°).
        range_min: m.
        range_max: m.
        rate_hz: scans per second.
        sigma_near: 1σ range noise up to ``near_limit``, m.
        sigma_far: 1σ range noise beyond ``near_limit``, m.
        near_limit: m.
        dropout_probability: per beam, independent.
    """

    angle_min: float = math.radians(-135.0)
    angle_max: float = math.radians(135.0)
    angle_increment: float = math.radians(0.25)
    range_min: float = 0.1
    range_max: float = 30.0
    rate_hz: float = 40.0
    sigma_near: float = 0.03
    sigma_far: float = 0.05
    near_limit: float = 10.0
    dropout_probability: float = 0.001

    def __post_init__(self) -> None:
        if not (self.angle_increment > 0 and self.angle_max > self.angle_min):
            raise ConfigurationError("need angle_increment > 0 and angle_max > angle_min")
        if not (0 <= self.range_min < self.range_max):
            raise ConfigurationError("need 0 ≤ range_min < range_max")
        if not (self.rate_hz > 0 and self.sigma_near >= 0 and self.sigma_far >= 0):
            raise ConfigurationError("rate must be positive and sigmas ≥ 0")
        if not (0 <= self.dropout_probability <= 1):
            raise ConfigurationError("dropout_probability must be in [0, 1]")

    @property
    def n_beams(self) -> int:
        """Number of beams (1,081 for the defaults)."""
        return round((self.angle_max - self.angle_min) / self.angle_increment) + 1

    @property
    def angles(self) -> FloatArray:
        """Beam angles in the laser frame, rad."""
        out: FloatArray = self.angle_min + self.angle_increment * np.arange(
            self.n_beams, dtype=np.float64
        )
        return out


class LaserScanner:
    """Scan simulator: ray casts the world from the laser's 3-D pose.

    Args:
        config: scanner parameters.
        rng: noise and dropouts.
    """

    def __init__(self, config: LaserConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._angles = config.angles
        self._dirs = np.stack(
            [np.cos(self._angles), np.sin(self._angles), np.zeros_like(self._angles)], axis=0
        )
        self._last_t = -math.inf

    @property
    def rate_hz(self) -> float:
        """Scans per second."""
        return self.config.rate_hz

    def true_ranges(self, world: World, laser_pose_world: FloatArray) -> FloatArray:
        """Noise-free slant ranges, laser frame, m: ``inf`` for no echo within range, the
        true range (below ``range_min``: an error reading) for a surface too near to measure.

        Args:
            world: obstacles.
            laser_pose_world: ``T_world_laser`` 4×4.
        """
        tf = np.asarray(laser_pose_world, dtype=np.float64)
        if tf.shape != (4, 4) or not all_finite(tf):
            raise InvalidInputError("laser_pose_world must be a finite 4x4 transform")
        d = tf[:3, :3] @ self._dirs  # beam directions in world (3, N)
        horiz = np.hypot(d[0], d[1])
        steep = horiz < 1e-9
        horiz_safe = np.where(steep, 1.0, horiz)
        headings = np.arctan2(d[1], d[0])
        slopes = d[2] / horiz_safe
        cfg = self.config
        planar = world.ray_cast(
            tf[:2, 3].copy(),
            headings,
            cfg.range_max * horiz_safe,
            origin_height=float(tf[2, 3]),
            slopes=slopes,
        )
        slant = planar / horiz_safe
        slant = np.where(steep, np.inf, slant)
        return np.where(slant <= cfg.range_max, slant, np.inf)

    def measure(self, t: float, world: World, laser_pose_world: FloatArray) -> LaserScan:
        """One scan at time ``t`` (s) from ``T_world_laser`` (4×4)."""
        if t < self._last_t:
            raise TimestampError(f"laser time went backwards: {t} < {self._last_t}")
        self._last_t = t
        cfg = self.config
        r = self.true_ranges(world, laser_pose_world)
        finite = np.isfinite(r)
        too_near = r < cfg.range_min
        sigma = np.where(r <= cfg.near_limit, cfg.sigma_near, cfg.sigma_far)
        noisy = r + sigma * self._rng.standard_normal(r.size)
        # a measured range never reads below range_min: that band carries error codes
        noisy = np.where(finite, np.maximum(noisy, cfg.range_min), np.inf)
        drop = self._rng.random(r.size) < cfg.dropout_probability
        noisy = np.where(drop, np.inf, noisy)
        noisy = np.where(too_near, r, noisy)
        return LaserScan(
            t=t,
            angle_min=cfg.angle_min,
            angle_increment=cfg.angle_increment,
            range_min=cfg.range_min,
            range_max=cfg.range_max,
            ranges=noisy,
            scan_time=1.0 / cfg.rate_hz,
            frame=Frame.LASER,
        )
