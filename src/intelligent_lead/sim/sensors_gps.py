"""Optional GPS receiver for outdoor studies (thesis §3.2 GPS/INS).

The robot's world frame is taken as a local ENU frame (x east, y north, z up) about a
reference point; a fix converts the antenna's world position to WGS-84 latitude, longitude
and height with :func:`intelligent_lead.geometry.geodesy.enu_to_llh`.

Defaults (assumed, consumer single-frequency receiver): 5 Hz, horizontal 1σ 1.5 m,
vertical 1σ 3 m, velocity 1σ 0.1 m/s, DOP 1.5; reference point the SNU campus
(37.459° N, 126.952° E, 100 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, TimestampError
from intelligent_lead.geometry.geodesy import enu_to_llh
from intelligent_lead.messages import Frame, GpsFix

__all__ = ["GpsConfig", "GpsReceiver"]


@dataclass(frozen=True, slots=True)
class GpsConfig:
    """Receiver parameters.

    Attributes:
        rate_hz: fixes per second.
        reference_latitude: of the world origin, rad.
        reference_longitude: rad.
        reference_height: above the WGS-84 ellipsoid, m.
        horizontal_std: 1σ per horizontal axis, m.
        vertical_std: 1σ, m.
        velocity_std: 1σ per axis, m/s.
        dop: reported dilution of precision.
    """

    rate_hz: float = 5.0
    reference_latitude: float = math.radians(37.459)
    reference_longitude: float = math.radians(126.952)
    reference_height: float = 100.0
    horizontal_std: float = 1.5
    vertical_std: float = 3.0
    velocity_std: float = 0.1
    dop: float = 1.5

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0 and self.dop > 0):
            raise ConfigurationError("rate and dop must be positive")
        if min(self.horizontal_std, self.vertical_std, self.velocity_std) < 0:
            raise ConfigurationError("standard deviations must be ≥ 0")


class GpsReceiver:
    """Noisy GNSS fixes of a world (local ENU) position.

    Args:
        config: parameters.
        rng: noise draws.
    """

    def __init__(self, config: GpsConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._last_t = -math.inf
        self._origin = np.array(
            [config.reference_latitude, config.reference_longitude, config.reference_height]
        )

    @property
    def rate_hz(self) -> float:
        """Fixes per second."""
        return self.config.rate_hz

    def measure(
        self, t: float, position_world: NDArray[np.float64], velocity_world: NDArray[np.float64]
    ) -> GpsFix:
        """A fix at ``t`` (s) of the antenna at ``position_world`` (ENU, m).

        Args:
            t: time, s.
            position_world: (3,) antenna position, world = local ENU, m.
            velocity_world: (3,) antenna velocity, world = ENU, m/s.
        """
        if t < self._last_t:
            raise TimestampError(f"GPS time went backwards: {t} < {self._last_t}")
        self._last_t = t
        pos = np.asarray(position_world, dtype=np.float64)
        vel = np.asarray(velocity_world, dtype=np.float64)
        if pos.shape != (3,) or vel.shape != (3,) or not np.all(np.isfinite(np.r_[pos, vel])):
            raise InvalidInputError("GPS position and velocity must be finite (3,) vectors")
        cfg = self.config
        std = np.array([cfg.horizontal_std, cfg.horizontal_std, cfg.vertical_std])
        llh = enu_to_llh(pos + std * self._rng.standard_normal(3), self._origin)
        v_enu = vel + cfg.velocity_std * self._rng.standard_normal(3)
        v_ned = np.array([v_enu[1], v_enu[0], -v_enu[2]])
        return GpsFix(
            t=t,
            latitude=float(llh[0]),
            longitude=float(llh[1]),
            height=float(llh[2]),
            velocity_ned=v_ned,
            dop=cfg.dop,
            frame=Frame.WGS84,
        )
