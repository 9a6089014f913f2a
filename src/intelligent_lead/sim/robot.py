"""Differential-drive guide robot with wheel servos, slip and a shaking base.

Thesis §4.3: two driven 13-inch wheels (Mitsubishi 400 W AC servos behind a
10:1 bevel gearbox, driven by a TMS320F2811 servo controller) and two casters; the robot
is about 0.8 m across. The description (wheel base, limits, mounts of the laser, the
landmark camera, the skeleton camera and the lead base) is data: a TOML file in
``sim/scenarios/robots/``.

Model per step ``dt`` with a wheel set-point ``u`` (rim speed, m/s):

* servo: first-order lag ``ẇ = (u − w)/τ`` stepped exactly,
  ``w ← u + (w − u)·e^(−dt/τ)``, with ``|u| ≤ v_max`` and ``|Δw| ≤ a_max·dt``;
* slip: the ground speed of each wheel is ``w·(1 + ε)``, ``ε ~ N(0, σ_slip²)`` per step;
  the encoders (odometry) see ``w``, the ground sees the slipped speed;
* exact unicycle integration of the constant ``(v, ω)`` over the step,
  ``v = (r + l)/2``, ``ω = (r − l)/b``;
* base tilt and heave from :class:`~intelligent_lead.sim.terrain.GroundRoughness` at the
  distance travelled.

Poses of mounts are 4×4 homogeneous transforms ``T_world_mount`` (columns: the mount's
axes in world, then its origin). Rotations use the README's angles: ``R = (C_n^b)ᵀ`` with
``C_n^b = Rx(φ) Ry(θ) Rz(ψ)`` (thesis (2.1)), i.e. ``R = Rz(ψ)·Ry(θ)·Rx(φ)`` as active
rotations in the z-up frames.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError, InvalidInputError, ScenarioError
from intelligent_lead.geometry.rotations import euler_to_dcm
from intelligent_lead.input_files import read_toml
from intelligent_lead.messages import LeadKind, Pose2D, WheelCommand
from intelligent_lead.sim.terrain import GroundRoughness, TerrainConfig

__all__ = [
    "MOUNT_LANDMARK_CAMERA",
    "MOUNT_LASER",
    "MOUNT_LEAD_BASE",
    "MOUNT_SKELETON_CAMERA",
    "DiffDriveRobot",
    "MountPose",
    "RobotConfig",
    "list_robots",
    "load_robot_config",
    "pose_matrix",
]

FloatArray = NDArray[np.float64]

MOUNT_LASER = "laser"
MOUNT_LANDMARK_CAMERA = "landmark_camera"
MOUNT_SKELETON_CAMERA = "skeleton_camera"
MOUNT_LEAD_BASE = "lead_base"
_REQUIRED_MOUNTS = (MOUNT_LASER, MOUNT_LANDMARK_CAMERA, MOUNT_SKELETON_CAMERA, MOUNT_LEAD_BASE)


def pose_matrix(x: float, y: float, z: float, roll: float, pitch: float, yaw: float) -> FloatArray:
    """4×4 transform of a frame at (x, y, z) with README angles (φ, θ, ψ), rad.

    ``R = (C_n^b)ᵀ`` with ``C_n^b`` of thesis (2.1); positive pitch lowers the frame's x
    axis in a z-up parent.
    """
    if not (type(roll) is float and type(pitch) is float and type(yaw) is float):
        t = np.eye(4)
        t[:3, :3] = np.asarray(euler_to_dcm(roll, pitch, yaw)).T  # (2.1)
        t[:3, 3] = (x, y, z)
        return t
    if not (math.isfinite(roll) and math.isfinite(pitch) and math.isfinite(yaw)):
        raise InvalidInputError("roll, pitch or yaw has a NaN or an infinity")
    # the robot's base pose at every physics step: euler_to_dcm's products in floats,
    # written transposed straight into the transform
    cf, ct, cp = math.cos(roll), math.cos(pitch), math.cos(yaw)
    sf, st, sp = math.sin(roll), math.sin(pitch), math.sin(yaw)
    return np.array(  # (2.1): R = (C_n^b)ᵀ
        (
            (ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp, x),
            (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp, y),
            (-st, sf * ct, cf * ct, z),
            (0.0, 0.0, 0.0, 1.0),
        ),
        dtype=np.float64,
    )


@dataclass(frozen=True, slots=True)
class MountPose:
    """Pose of a sensor mount in ``base_link``: position (m) and README angles (rad)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        vals = (self.x, self.y, self.z, self.roll, self.pitch, self.yaw)
        if not all(math.isfinite(v) for v in vals):
            raise ConfigurationError(f"mount pose must be finite: {self}")

    def matrix(self) -> FloatArray:
        """``T_base_mount``, 4×4."""
        return pose_matrix(self.x, self.y, self.z, self.roll, self.pitch, self.yaw)


@dataclass(frozen=True, slots=True)
class RobotConfig:
    """Robot description (see ``sim/scenarios/robots/guide_robot.toml`` for the sources).

    Attributes:
        name: description name.
        wheel_base: distance between the driven wheels' contact points, m.
        wheel_radius: m (13-inch wheels: 0.1651 m).
        footprint_radius: radius of the disc covering the robot, m.
        max_wheel_speed: rim speed limit, m/s.
        max_wheel_accel: rim acceleration limit, m/s².
        servo_time_constant: first-order lag τ of the wheel servo loop, s.
        slip_std: σ of the multiplicative wheel slip per step (dimensionless).
        mounts: mount name → pose in base_link; must hold laser, landmark_camera,
            skeleton_camera and lead_base.
        lead: which lead the robot carries: ``serial_encoder`` (the 8-joint link with
            encoders and the handle IMU) or ``link_angle`` (an AHRS on every link).
    """

    name: str = "custom"
    wheel_base: float = 0.56
    wheel_radius: float = 0.1651
    footprint_radius: float = 0.4
    max_wheel_speed: float = 1.2
    max_wheel_accel: float = 1.5
    servo_time_constant: float = 0.08
    slip_std: float = 0.01
    mounts: Mapping[str, MountPose] = field(
        default_factory=lambda: {name: MountPose() for name in _REQUIRED_MOUNTS}
    )
    lead: LeadKind = LeadKind.SERIAL_ENCODER

    def __post_init__(self) -> None:
        positive = (
            self.wheel_base,
            self.wheel_radius,
            self.footprint_radius,
            self.max_wheel_speed,
            self.max_wheel_accel,
            self.servo_time_constant,
        )
        if not all(math.isfinite(v) and v > 0 for v in positive):
            raise ConfigurationError(f"robot dimensions and limits must be positive: {self}")
        if not (math.isfinite(self.slip_std) and self.slip_std >= 0):
            raise ConfigurationError("slip_std must be ≥ 0")
        object.__setattr__(self, "mounts", MappingProxyType(dict(self.mounts)))
        missing = [m for m in _REQUIRED_MOUNTS if m not in self.mounts]
        if missing:
            raise ConfigurationError(f"robot description lacks mounts: {missing}")


_ROBOT_KEYS = {
    "name",
    "description",
    "source",
    "wheel_base",
    "wheel_radius",
    "footprint_radius",
    "max_wheel_speed",
    "max_wheel_accel",
    "servo_time_constant",
    "slip_std",
    "mounts",
    "lead",
}
_MOUNT_KEYS = {"x", "y", "z", "roll", "pitch", "yaw", "note"}


def _robots_dir() -> Path:
    return Path(str(resources.files("intelligent_lead.sim") / "scenarios" / "robots"))


def list_robots() -> list[str]:
    """Names of the shipped robot descriptions."""
    return sorted(p.stem for p in _robots_dir().glob("*.toml"))


def load_robot_config(name_or_path: str | Path) -> RobotConfig:
    """Load a robot description by shipped name or TOML path.

    Raises:
        ScenarioError: unknown file, unknown keys, bad values.
    """
    path = Path(name_or_path)
    if not path.suffix:
        path = _robots_dir() / f"{name_or_path}.toml"
    if not path.is_file():
        raise ScenarioError(f"no robot description {name_or_path!r} (shipped: {list_robots()})")
    raw = read_toml(path, "robot description", ScenarioError)
    unknown = set(raw) - _ROBOT_KEYS
    if unknown:
        raise ScenarioError(f"{path}: unknown robot keys {sorted(unknown)}")
    mounts: dict[str, MountPose] = {}
    for mname, mraw in dict(raw.get("mounts", {})).items():
        bad = set(mraw) - _MOUNT_KEYS
        if bad:
            raise ScenarioError(f"{path}: mount {mname!r} has unknown keys {sorted(bad)}")
        vals = {k: float(v) for k, v in mraw.items() if k != "note"}
        mounts[mname] = MountPose(**vals)
    kwargs = {
        k: float(v)
        for k, v in raw.items()
        if k not in {"name", "description", "source", "mounts", "lead"}
    }
    try:
        lead = LeadKind(str(raw.get("lead", LeadKind.SERIAL_ENCODER.value)))
    except ValueError:
        raise ScenarioError(
            f"{path}: lead must be one of {[k.value for k in LeadKind]}, got {raw['lead']!r}"
        ) from None
    try:
        return RobotConfig(
            name=str(raw.get("name", path.stem)),
            mounts=mounts,
            lead=lead,
            **kwargs,
        )
    except (ConfigurationError, TypeError) as exc:
        raise ScenarioError(f"{path}: {exc}") from exc


class DiffDriveRobot:
    """The simulated robot's true state.

    Args:
        config: robot description.
        start: initial pose in world (its ``t`` starts the robot's clock).
        rng: for wheel slip.
        terrain: floor roughness; ``None`` = smooth floor.
    """

    def __init__(
        self,
        config: RobotConfig,
        start: Pose2D,
        rng: np.random.Generator,
        terrain: GroundRoughness | None = None,
    ) -> None:
        if not all(math.isfinite(v) for v in (start.t, start.x, start.y, start.yaw)):
            raise InvalidInputError(f"start pose must be finite: {start}")
        self.config = config
        self._rng = rng
        self._terrain = terrain or GroundRoughness(TerrainConfig(), np.random.default_rng(0))
        self._t = float(start.t)
        self._x = float(start.x)
        self._y = float(start.y)
        self._yaw = float(start.yaw)
        self._wheels = (0.0, 0.0)  # servo rim speeds (left, right), m/s
        self._ground = (0.0, 0.0)  # slipped ground speeds (left, right), m/s
        self._distance = 0.0
        self._mount_tf = {name: m.matrix() for name, m in config.mounts.items()}
        # poses of the base and the mounts at the current state; cleared by step()
        self._pose_cache: dict[str, FloatArray] = {}

    @property
    def t(self) -> float:
        """Simulated time of the state, s."""
        return self._t

    @property
    def pose(self) -> Pose2D:
        """True planar pose in world."""
        return Pose2D(self._t, self._x, self._y, self._yaw)

    @property
    def position(self) -> tuple[float, float]:
        """True planar position (x, y) in world, m (:attr:`pose` without the heading)."""
        return (self._x, self._y)

    @property
    def velocity(self) -> tuple[float, float]:
        """True body velocity (v m/s, ω rad/s) over the last step, slip included."""
        left, right = self._ground
        return ((left + right) / 2.0, (right - left) / self.config.wheel_base)

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Servo rim speeds (left, right), m/s: what the wheel encoders measure."""
        return self._wheels

    @property
    def distance(self) -> float:
        """Path length travelled by the base origin, m."""
        return self._distance

    @property
    def base_tilt(self) -> tuple[float, float, float]:
        """(roll rad, pitch rad, heave m) of the base from the floor roughness."""
        return self._terrain.sample(self._distance, self._t, self.velocity[0])

    def step(self, command: WheelCommand, dt: float) -> None:
        """Advance by ``dt`` seconds holding the wheel set-points of ``command``."""
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be positive and finite, got {dt}")
        cfg = self.config
        # the servo lag and limits in plain floats (the same operations as on arrays)
        vmax, amax = cfg.max_wheel_speed, cfg.max_wheel_accel * dt
        decay = math.exp(-dt / cfg.servo_time_constant)
        wl, wr = self._wheels
        ul = min(max(command.left, -vmax), vmax)
        ur = min(max(command.right, -vmax), vmax)
        dl = min(max(ul + (wl - ul) * decay - wl, -amax), amax)
        dr = min(max(ur + (wr - ur) * decay - wr, -amax), amax)
        wl, wr = wl + dl, wr + dr
        self._wheels = (wl, wr)
        if cfg.slip_std > 0:
            nl, nr = self._rng.standard_normal(2).tolist()
            gl, gr = wl * (1.0 + cfg.slip_std * nl), wr * (1.0 + cfg.slip_std * nr)
        else:
            gl, gr = wl, wr
        self._ground = (gl, gr)
        v, w = (gl + gr) / 2.0, (gr - gl) / cfg.wheel_base  # self.velocity
        th = self._yaw
        if abs(w) > 1e-9:
            self._x += v / w * (math.sin(th + w * dt) - math.sin(th))
            self._y -= v / w * (math.cos(th + w * dt) - math.cos(th))
        else:
            self._x += v * dt * math.cos(th + 0.5 * w * dt)
            self._y += v * dt * math.sin(th + 0.5 * w * dt)
        self._yaw = math.remainder(th + w * dt, 2.0 * math.pi)
        self._distance += abs(v) * dt
        self._t += dt
        self._pose_cache.clear()

    def base_pose_world(self) -> FloatArray:
        """``T_world_base`` 4×4 including the terrain's roll, pitch and heave."""
        return self._base_pose().copy()

    def _base_pose(self) -> FloatArray:
        """The cached ``T_world_base`` (computed once per state; do not modify)."""
        base = self._pose_cache.get("")
        if base is None:
            roll, pitch, heave = self.base_tilt
            base = pose_matrix(self._x, self._y, heave, roll, pitch, self._yaw)
            self._pose_cache[""] = base
        return base

    def mount_pose_world(self, name: str) -> FloatArray:
        """``T_world_mount`` 4×4 of a named mount (laser, lead_base, ...)."""
        out = self._pose_cache.get(name)
        if out is None:
            try:
                tf = self._mount_tf[name]
            except KeyError:
                raise InvalidInputError(
                    f"robot {self.config.name!r} has no mount {name!r}: {sorted(self._mount_tf)}"
                ) from None
            out = self._base_pose() @ tf
            self._pose_cache[name] = out
        return out.copy()

    def lead_base_pose_world(self) -> FloatArray:
        """``T_world_lead_base`` 4×4 (frame B of thesis Table 2.4)."""
        return self.mount_pose_world(MOUNT_LEAD_BASE)
