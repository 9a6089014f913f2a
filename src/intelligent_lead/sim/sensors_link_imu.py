"""The AHRS units of the link-angle lead (thesis §2.4): one on the lead base, one on every
link, one on the handle.

The link-angle lead replaces the serial link's encoders by attitude sensors. Its three
0.2 m links follow the thesis lead's joint points ``o₂ → o₃ → o₅ → o₇`` (Table 2.4: the
segments run along ``z₂``, ``z₄`` and ``z₆``), so the same simulated arm drives both leads.
Each unit reads, in its body frame,

* the gyro ``ω = vee(Rᵀ Ṙ)`` and the specific force ``f = Rᵀ (p̈ − g)``, from the unit's
  world pose by the central differences of :class:`~intelligent_lead.sim.sensors_imu.
  PoseDifferentiator` (one-sample latency, each sample stamped with its true time). The
  poses are taken at the times of the physics states they come from, not at the sensor's
  ticks: at 100 Hz on 250 Hz physics the states are 8 and 12 ms apart in turn, and
  differencing them as if 10 ms apart would add an alternating ``v · 40 /s`` to the
  acceleration;
* the magnetometer ``Rᵀ m`` of the Earth's field ``m`` (``world`` y taken as north, so a
  unit's ENU attitude is its attitude in ``world``);

plus white noise per sample and a constant turn-on gyro bias per unit (MEMS AHRS grade:
the defaults are the noise the project's AHRS assumes). Link units sit at the middle of
their link, body x along it; the base unit has the axes of ``lead_base``, the handle unit
those of ``lead_sensor``. Unit numbering is that of
:class:`~intelligent_lead.messages.LinkImuSample`: 0 base, 1…K links, K + 1 handle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.kinematics.dh import DHChain, joint_transforms
from intelligent_lead.messages import Frame, LinkImuSample
from intelligent_lead.sim.sensors_imu import PoseDifferentiator

__all__ = [
    "LINK_AXIS_FRAMES",
    "LINK_POINT_FRAMES",
    "LinkImuChain",
    "LinkImuConfig",
    "link_unit_poses",
]

FloatArray = NDArray[np.float64]

LINK_POINT_FRAMES = (2, 3, 5, 7)
"""D-H frames whose origins are the link-angle lead's joint points."""
LINK_AXIS_FRAMES = (2, 4, 6)
"""D-H frames whose z axes run along the three links."""
# link body axes from the D-H frame: body x = frame z (along the link), y = frame x, z = y
_BODY_FROM_FRAME = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True, slots=True)
class LinkImuConfig:
    """Parameters of the link-angle lead's AHRS units.

    Attributes:
        rate_hz: samples per second of every unit.
        gyro_std: gyro white noise per sample, rad/s.
        accel_std: accelerometer white noise per sample, m/s².
        mag_std: magnetometer noise per sample (normalised field).
        gyro_bias_std: 1-σ of each unit's constant gyro bias per axis, rad/s.
        magnetic_dip: inclination of the field below the horizon, rad (north = world +y).
    """

    rate_hz: float = 100.0
    gyro_std: float = 0.01
    accel_std: float = 0.05
    mag_std: float = 0.01
    gyro_bias_std: float = math.radians(0.1)
    magnetic_dip: float = math.radians(50.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ConfigurationError("rate_hz must be positive")
        noise = (self.gyro_std, self.accel_std, self.mag_std, self.gyro_bias_std)
        if not all(math.isfinite(v) and v >= 0 for v in noise):
            raise ConfigurationError("noise parameters must be finite and ≥ 0")
        if not (math.isfinite(self.magnetic_dip) and abs(self.magnetic_dip) < math.pi / 2):
            raise ConfigurationError("magnetic_dip must lie in (−π/2, π/2)")

    @property
    def field_world(self) -> FloatArray:
        """The Earth's field in ``world`` (unit length, north = +y, pointing down by the dip)."""
        dip = self.magnetic_dip
        return np.array([0.0, math.cos(dip), -math.sin(dip)])


def link_unit_poses(chain: DHChain, q: FloatArray) -> list[FloatArray]:
    """Poses ``T_lead_base_unit`` (4×4) of the units: base, the links' middles, the handle.

    Args:
        chain: the serial lead whose joint points the links follow (8 joints).
        q: its joint angles, rad.
    """
    frames = joint_transforms(chain, np.asarray(q, dtype=np.float64))
    if len(frames) <= max(LINK_POINT_FRAMES):
        raise InvalidInputError("the chain has too few joints for the link-angle lead")
    poses = [np.eye(4)]
    for k, axis in enumerate(LINK_AXIS_FRAMES):
        tf = np.eye(4)
        tf[:3, :3] = frames[axis][:3, :3] @ _BODY_FROM_FRAME
        a, b = LINK_POINT_FRAMES[k], LINK_POINT_FRAMES[k + 1]
        tf[:3, 3] = 0.5 * (frames[a][:3, 3] + frames[b][:3, 3])
        poses.append(tf)
    poses.append(frames[-1] @ chain.tool)
    return poses


class LinkImuChain:
    """Truth → noisy :class:`LinkImuSample` of every unit (see the module docstring).

    Call :meth:`measure` once per unit at each sample instant; the unit poses are computed
    once per instant.

    Args:
        config: the units.
        chain: the serial lead the links follow.
        rng: noise and bias draws.
    """

    def __init__(self, config: LinkImuConfig, chain: DHChain, rng: np.random.Generator) -> None:
        self.config = config
        self._chain = chain
        self._rng = rng
        self.n_units = len(LINK_AXIS_FRAMES) + 2
        self._diff = [PoseDifferentiator() for _ in range(self.n_units)]
        self._bias = config.gyro_bias_std * rng.standard_normal((self.n_units, 3))
        self._field = config.field_world
        self._t: float | None = None
        self._last_state_t = -math.inf
        self._pending: list[LinkImuSample | None] = [None] * self.n_units

    def _sample_all(self, t: float, lead_base_pose_world: FloatArray, q: FloatArray) -> None:
        cfg = self.config
        if t <= self._last_state_t:  # no new physics state since the last tick
            self._pending = [None] * self.n_units
            return
        self._last_state_t = t
        base = np.asarray(lead_base_pose_world, dtype=np.float64)
        for k, rel in enumerate(link_unit_poses(self._chain, q)):
            truth = self._diff[k].push(t, base @ rel)
            if truth is None:
                self._pending[k] = None
                continue
            rot = truth.rotation
            noise = self._rng.standard_normal((3, 3))
            gyro = truth.angular_velocity_body + self._bias[k] + cfg.gyro_std * noise[0]
            self._pending[k] = LinkImuSample(
                t=truth.t,
                link=k,
                angular_velocity=gyro,
                specific_force=truth.specific_force_body() + cfg.accel_std * noise[1],
                magnetic_field=rot.T @ self._field + cfg.mag_std * noise[2],
                frame=Frame.LEAD_LINK,
            )

    def measure(
        self, unit: int, t: float, lead_base_pose_world: FloatArray, q: FloatArray
    ) -> LinkImuSample | None:
        """Unit ``unit``'s sample for the previous state (None for the first two).

        Args:
            unit: 0 … K + 1.
            t: time of the physics state the pose and angles belong to, s.
            lead_base_pose_world: ``T_world_lead_base`` now (4×4).
            q: the serial lead's joint angles now, rad.
        """
        if not 0 <= unit < self.n_units:
            raise InvalidInputError(f"unit must be in [0, {self.n_units}), got {unit}")
        if self._t != t:
            self._t = t
            self._sample_all(t, lead_base_pose_world, q)
        return self._pending[unit]
