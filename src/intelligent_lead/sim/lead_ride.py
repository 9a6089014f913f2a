"""A lead riding on a moving, shaking robot: truth and every sensor the fusion study reads.

Frames (z up, world gravity aligned, ENU): the robot's axle point moves in the plane with
forward speed ``v(t) = v̄ + v_a sin(2π t / T_v)`` and yaw rate
``ψ̇(t) = ω_a sin(2π t / T_ω)`` (a weaving walk). The *nominal* lead base N is the
``lead_base`` the robot would have on a flat floor: ``lead_base_offset`` from the axle,
axes x right, y forward, z up, heading ψ. The actual ``lead_base`` B is N shaken by the
floor (:class:`~intelligent_lead.sim.iso8608.BaseShake`: heave, pitch, roll at the
distance travelled). The user's hand moves the lead's joints smoothly,
``θ(t) = θ₀ + a sin(2π f t + φ)`` plus a gait-frequency sway, so the handle's world pose is
``W(t) = T_world_N(t) · Shake(t) · FK(θ(t))`` (2.7).

Sensors, all generated from the truth:

* encoders (250 Hz, 4096 counts/rev) read θ; :class:`EncoderFault` makes one stuck at
  its last count or read 0 for a while;
* the handle IMU (100 Hz, ``lead_sensor``): ``ω = vee(W_Rᵀ Ẇ_R)``, ``f = W_Rᵀ (p̈ − g)``
  by central differences of the analytic pose, white noise of the Xsens MTi densities
  plus a constant accelerometer bias, and the magnetometer ``W_Rᵀ m`` (ENU field, dip);
* one AHRS-grade IMU (gyro, accelerometer, magnetometer) at the middle of each of the
  three 0.2 m links of the link-angle lead (thesis §2.4), whose links follow the serial
  link's joint points ``o₂ → o₃ → o₅ → o₇`` (the same hand, the same base);
* wheel odometry (50 Hz, forward speed and yaw rate with white noise) and a base yaw
  gyro (100 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.kinematics.dh import DHChain, joint_transforms
from intelligent_lead.kinematics.encoder import MAE2_A2, EncoderSpec, angles_to_counts
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.sim.iso8608 import BaseShake, FloorProfile

__all__ = [
    "LINK_POINT_FRAMES",
    "EncoderFault",
    "EncoderFaultKind",
    "RideConfig",
    "RideData",
    "simulate_ride",
]

FloatArray = NDArray[np.float64]

GRAVITY = np.array([0.0, 0.0, -9.80665])
NOMINAL_POSE = (0.2, 0.3, 0.3, -0.5, 0.2, 0.6, 0.1, 0.3)
"""A bent pose of the thesis lead (handle ≈ 0.6 m behind and right of the base)."""
LINK_POINT_FRAMES = (2, 3, 5, 7)
"""Indices of the D-H frames whose origins are the link-angle lead's joint points: the
three 0.2 m segments of Table 2.4 run along z₂, z₄ and z₆."""
_LINK_AXIS_FRAMES = (2, 4, 6)
# link body axes from the D-H frame: body x = frame z (along the link), y = frame x, z = y
_BODY_FROM_FRAME = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
_H = 1e-4  # central-difference step for the IMU, s


class EncoderFaultKind(StrEnum):
    """How an encoder fails."""

    STUCK = "stuck"
    """The count freezes at its value when the fault begins."""
    ZERO = "zero"
    """The count reads 0 (a lost magnet or a broken line)."""


@dataclass(frozen=True, slots=True)
class EncoderFault:
    """One encoder failing from ``start`` to ``end`` (s)."""

    joint: int
    start: float
    end: float
    kind: EncoderFaultKind = EncoderFaultKind.STUCK


@dataclass(frozen=True, slots=True)
class RideConfig:
    """Parameters of :func:`simulate_ride` (defaults: a weaving walk at 0.8 m/s).

    Attributes:
        duration: s.
        floor: ISO 8608 floor (None: perfectly smooth).
        speed_mean, speed_amplitude, speed_period: ``v(t)``, m/s, m/s, s.
        yaw_rate_amplitude, yaw_rate_period: ``ψ̇(t)``, rad/s, s.
        lead_base_offset: N's origin from the axle point (x right, y forward, z up), m.
        joint_amplitude: amplitude of the hand's joint motion, rad.
        gait_frequency: step frequency of the walking user, Hz.
        gait_amplitude: joint sway at the gait frequency, rad.
        encoder_faults: encoders failing during the ride.
        imu_rate: handle and link IMU rate, Hz.
        handle_gyro_density: rad/s/√Hz (Xsens MTi: 0.05 °/s/√Hz).
        handle_accel_density: m/s²/√Hz (MTi: 0.002).
        handle_accel_bias: 1-σ of the constant accelerometer bias per axis, m/s².
        link_gyro_std: link IMU gyro noise per sample, rad/s (MEMS, AHRS default).
        link_accel_std: link IMU accelerometer noise per sample, m/s².
        link_mag_std: link magnetometer noise of the normalised field per sample.
        magnetic_dip: inclination of the field below the horizon, rad (north = +y).
        odometry_rate: Hz.
        odometry_speed_std: forward-speed noise, m/s.
        odometry_yaw_rate_std: yaw-rate noise of the odometry, rad/s.
        base_gyro_std: base yaw gyro noise per sample (at ``imu_rate``), rad/s.
        chain: the serial link.
        encoder: its encoders.
    """

    duration: float = 30.0
    floor: FloorProfile | None = None
    speed_mean: float = 0.8
    speed_amplitude: float = 0.2
    speed_period: float = 7.0
    yaw_rate_amplitude: float = 0.6
    yaw_rate_period: float = 9.0
    lead_base_offset: tuple[float, float, float] = (0.0, -0.35, 0.3)
    joint_amplitude: float = 0.15
    gait_frequency: float = 1.8
    gait_amplitude: float = 0.03
    encoder_faults: tuple[EncoderFault, ...] = ()
    imu_rate: float = 100.0
    handle_gyro_density: float = math.radians(0.05)
    handle_accel_density: float = 0.002
    handle_accel_bias: float = 0.01
    link_gyro_std: float = 0.01
    link_accel_std: float = 0.05
    link_mag_std: float = 0.01
    magnetic_dip: float = math.radians(50.0)
    odometry_rate: float = 50.0
    odometry_speed_std: float = 0.005
    odometry_yaw_rate_std: float = 0.014
    base_gyro_std: float = 0.005
    chain: DHChain = field(default_factory=lambda: THESIS_LEAD)
    encoder: EncoderSpec = field(default_factory=lambda: MAE2_A2)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 1.0):
            raise ConfigurationError("duration must exceed 1 s")
        if self.chain.n_joints != len(NOMINAL_POSE):
            raise ConfigurationError("the ride drives the 8-joint thesis lead")
        for fault in self.encoder_faults:
            if not (0 <= fault.joint < self.chain.n_joints and fault.start < fault.end):
                raise ConfigurationError(f"bad encoder fault {fault}")


@dataclass(frozen=True, slots=True, eq=False)
class RideData:
    """Truth and sensor streams of one ride (world = ENU, z up; N = nominal lead base).

    Attributes:
        t_enc: encoder times (M,), s.
        counts: encoder counts (M, 8), faults applied.
        wrist_world: true handle position (M, 3), m.
        wrist_velocity_world: true handle velocity (M, 3), m/s.
        nominal_rotation: ``R_world_N`` at the encoder times (M, 3, 3).
        nominal_origin: N's origin in the world at the encoder times (M, 3), m.
        nominal_velocity: N's origin velocity (M, 3), m/s.
        yaw_rate_enc: ψ̇ at the encoder times (M,), rad/s.
        t_imu: IMU times (N,), s.
        handle_gyro, handle_accel, handle_mag: handle IMU (N, 3) in ``lead_sensor``.
        link_gyro, link_accel, link_mag: link IMUs (N, 3, 3) (time, link, axis).
        link_lengths: (3,), m.
        link_origin_nominal: first joint point ``o₂`` in N, m (3,).
        handle_offset: ``o₇ → handle`` in ``lead_sensor``, m (3,) (constant).
        t_odo, odo_speed, odo_yaw_rate: odometry (K,), s, m/s, rad/s.
        base_gyro: base yaw rate at the IMU times (N,), rad/s.
        lead_base_offset: N's origin from the axle, m (3,).
    """

    t_enc: FloatArray
    counts: NDArray[np.int64]
    wrist_world: FloatArray
    wrist_velocity_world: FloatArray
    nominal_rotation: FloatArray
    nominal_origin: FloatArray
    nominal_velocity: FloatArray
    yaw_rate_enc: FloatArray
    t_imu: FloatArray
    handle_gyro: FloatArray
    handle_accel: FloatArray
    handle_mag: FloatArray
    link_gyro: FloatArray
    link_accel: FloatArray
    link_mag: FloatArray
    link_lengths: FloatArray
    link_origin_nominal: FloatArray
    handle_offset: FloatArray
    t_odo: FloatArray
    odo_speed: FloatArray
    odo_yaw_rate: FloatArray
    base_gyro: FloatArray
    lead_base_offset: FloatArray


def _rot_z(psi: FloatArray) -> FloatArray:
    c, s = np.cos(psi), np.sin(psi)
    out = np.zeros((*psi.shape, 3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def _shake_transform(heave: FloatArray, pitch: FloatArray, roll: FloatArray) -> FloatArray:
    """``T_N_B``: pitch about x (right), then roll about y (forward), then heave."""
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    rx = np.zeros((*pitch.shape, 3, 3))
    rx[..., 0, 0] = 1.0
    rx[..., 1, 1], rx[..., 1, 2], rx[..., 2, 1], rx[..., 2, 2] = cp, -sp, sp, cp
    ry = np.zeros_like(rx)
    ry[..., 1, 1] = 1.0
    ry[..., 0, 0], ry[..., 0, 2], ry[..., 2, 0], ry[..., 2, 2] = cr, sr, -sr, cr
    out = np.zeros((*pitch.shape, 4, 4))
    out[..., :3, :3] = rx @ ry
    out[..., 2, 3] = heave
    out[..., 3, 3] = 1.0
    return out


class _Motion:
    """The analytic parts of the truth (module docstring)."""

    def __init__(self, cfg: RideConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        n = cfg.chain.n_joints
        self.freqs = rng.uniform(0.1, 0.4, n)
        self.phases = rng.uniform(0.0, 2 * math.pi, n)
        self.gait_phases = rng.uniform(0.0, 2 * math.pi, n)
        self.shake = BaseShake(cfg.floor, rng) if cfg.floor is not None else None
        self.offset = np.asarray(cfg.lead_base_offset, dtype=np.float64)

    def theta(self, t: FloatArray) -> FloatArray:
        c = self.cfg
        tt = t[..., None]
        out: FloatArray = (
            np.asarray(NOMINAL_POSE)
            + c.joint_amplitude * np.sin(2 * math.pi * self.freqs * tt + self.phases)
            + c.gait_amplitude * np.sin(2 * math.pi * c.gait_frequency * tt + self.gait_phases)
        )
        return out

    def speed(self, t: FloatArray) -> FloatArray:
        c = self.cfg
        out: FloatArray = c.speed_mean + c.speed_amplitude * np.sin(
            2 * math.pi * t / c.speed_period
        )
        return out

    def distance(self, t: FloatArray) -> FloatArray:
        c = self.cfg
        w = 2 * math.pi / c.speed_period
        out: FloatArray = c.speed_mean * t + c.speed_amplitude / w * (1.0 - np.cos(w * t))
        return out

    def yaw_rate(self, t: FloatArray) -> FloatArray:
        c = self.cfg
        out: FloatArray = c.yaw_rate_amplitude * np.sin(2 * math.pi * t / c.yaw_rate_period)
        return out

    def yaw(self, t: FloatArray) -> FloatArray:
        c = self.cfg
        w = 2 * math.pi / c.yaw_rate_period
        out: FloatArray = c.yaw_rate_amplitude / w * (1.0 - np.cos(w * t))
        return out

    def shake_transform(self, t: FloatArray) -> FloatArray:
        if self.shake is None:
            zero = np.zeros_like(t)
            return _shake_transform(zero, zero, zero)
        heave, pitch, roll = self.shake.sample(self.distance(t))
        return _shake_transform(heave, pitch, roll)

    def relative(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Frames in the axle frame A (heading axes): ``T_A_B · T_B_k`` for every D-H frame
        and the handle, shapes (..., n+1, 4, 4) and (..., 4, 4)."""
        frames = joint_transforms(self.cfg.chain, self.theta(t))
        tab = self.shake_transform(t)
        tab[..., :3, 3] += self.offset
        handle = tab @ frames[..., -1, :, :] @ self.cfg.chain.tool
        return tab[..., None, :, :] @ frames, handle

    def axle_velocity(self, t: FloatArray) -> FloatArray:
        psi = self.yaw(t)
        v = self.speed(t)
        # heading ψ = direction of N's y axis (forward): forward = (−sin ψ, cos ψ)
        return np.stack([-v * np.sin(psi), v * np.cos(psi), np.zeros_like(v)], axis=-1)

    def axle_acceleration(self, t: FloatArray) -> FloatArray:
        c = self.cfg
        psi, v, w = self.yaw(t), self.speed(t), self.yaw_rate(t)
        vdot = (
            c.speed_amplitude
            * (2 * math.pi / c.speed_period)
            * np.cos(2 * math.pi * t / c.speed_period)
        )
        fwd = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)
        left = np.stack([-np.cos(psi), -np.sin(psi), np.zeros_like(psi)], axis=-1)
        out: FloatArray = vdot[..., None] * fwd + (v * w)[..., None] * left
        return out


def _axle_position(motion: _Motion, t: FloatArray) -> FloatArray:
    """∫ axle velocity (Simpson on a 1 kHz grid), only for plotting-grade world positions."""
    grid = np.arange(0.0, float(t.max()) + 2e-3, 1e-3)
    vel = motion.axle_velocity(grid)
    inc = 0.5 * (vel[1:] + vel[:-1]) * 1e-3
    pos = np.vstack([np.zeros(3), np.cumsum(inc, axis=0)])
    return np.stack([np.interp(t, grid, pos[:, k]) for k in range(3)], axis=-1)


def _vee_rates(r_minus: FloatArray, r0: FloatArray, r_plus: FloatArray) -> FloatArray:
    om = np.swapaxes(r0, -1, -2) @ ((r_plus - r_minus) / (2 * _H))
    return 0.5 * np.stack(
        [
            om[..., 2, 1] - om[..., 1, 2],
            om[..., 0, 2] - om[..., 2, 0],
            om[..., 1, 0] - om[..., 0, 1],
        ],
        axis=-1,
    )


def simulate_ride(config: RideConfig, rng: np.random.Generator) -> RideData:
    """Generate the truth and the sensor streams of one ride (module docstring).

    Args:
        config: the ride.
        rng: every random draw (motion phases, floor, sensor noise).
    """
    cfg = config
    motion = _Motion(cfg, rng)
    mag_world = np.array([0.0, math.cos(cfg.magnetic_dip), -math.sin(cfg.magnetic_dip)])

    # --- IMUs: world poses at t − h, t, t + h
    t_imu = np.arange(1, int(cfg.duration * cfg.imu_rate) + 1) / cfg.imu_rate
    stacks = [motion.relative(t_imu + d) for d in (-_H, 0.0, _H)]
    rots = [_rot_z(motion.yaw(t_imu + d)) for d in (-_H, 0.0, _H)]
    acc_axle = motion.axle_acceleration(t_imu)

    def world_rot(k: int, rel: FloatArray) -> FloatArray:
        out: FloatArray = rots[k] @ rel[..., :3, :3]
        return out

    def world_acc(rel_m: FloatArray, rel_0: FloatArray, rel_p: FloatArray) -> FloatArray:
        # p = p_axle + R_ψ m: p̈ = p̈_axle + d²(R_ψ m)/dt² (central difference)
        pm = np.einsum("nij,nj->ni", rots[0], rel_m)
        p0 = np.einsum("nij,nj->ni", rots[1], rel_0)
        pp = np.einsum("nij,nj->ni", rots[2], rel_p)
        out: FloatArray = acc_axle + (pp - 2 * p0 + pm) / (_H * _H)
        return out

    handle = [s[1] for s in stacks]
    hr = [world_rot(k, handle[k]) for k in range(3)]
    h_gyro = _vee_rates(hr[0], hr[1], hr[2])
    h_acc_w = world_acc(handle[0][:, :3, 3], handle[1][:, :3, 3], handle[2][:, :3, 3])
    h_f = np.einsum("nji,nj->ni", hr[1], h_acc_w - GRAVITY)
    sg = cfg.handle_gyro_density * math.sqrt(cfg.imu_rate)
    sa = cfg.handle_accel_density * math.sqrt(cfg.imu_rate)
    bias = rng.normal(0.0, cfg.handle_accel_bias, 3)
    h_gyro_m = h_gyro + rng.normal(0.0, sg, h_gyro.shape)
    h_f_m = h_f + bias + rng.normal(0.0, sa, h_f.shape)
    h_mag = np.einsum("nji,j->ni", hr[1], mag_world)
    h_mag_m = h_mag + rng.normal(0.0, cfg.link_mag_std, h_mag.shape)

    # link IMUs (middle of each link of the link-angle lead)
    pts = LINK_POINT_FRAMES
    l_gyro, l_acc, l_mag = [], [], []
    for k, axis_frame in enumerate(_LINK_AXIS_FRAMES):
        rk = [world_rot(j, stacks[j][0][:, axis_frame]) @ _BODY_FROM_FRAME for j in range(3)]
        mids = [
            0.5 * (stacks[j][0][:, pts[k], :3, 3] + stacks[j][0][:, pts[k + 1], :3, 3])
            for j in range(3)
        ]
        acc_w = world_acc(mids[0], mids[1], mids[2])
        l_gyro.append(_vee_rates(rk[0], rk[1], rk[2]))
        l_acc.append(np.einsum("nji,nj->ni", rk[1], acc_w - GRAVITY))
        l_mag.append(np.einsum("nji,j->ni", rk[1], mag_world))
    link_gyro = np.stack(l_gyro, axis=1)
    link_accel = np.stack(l_acc, axis=1)
    link_mag = np.stack(l_mag, axis=1)
    link_gyro = link_gyro + rng.normal(0.0, cfg.link_gyro_std, link_gyro.shape)
    link_accel = link_accel + rng.normal(0.0, cfg.link_accel_std, link_accel.shape)
    link_mag = link_mag + rng.normal(0.0, cfg.link_mag_std, link_mag.shape)

    # --- encoders and truth at the encoder times
    t_enc = np.arange(0, int(cfg.duration * cfg.encoder.rate_hz)) / cfg.encoder.rate_hz
    counts = angles_to_counts(motion.theta(t_enc), cfg.encoder).astype(np.int64)
    for fault in cfg.encoder_faults:
        inside = (t_enc >= fault.start) & (t_enc < fault.end)
        if not inside.any():
            continue
        if fault.kind is EncoderFaultKind.STUCK:
            counts[inside, fault.joint] = counts[int(np.argmax(inside)), fault.joint]
        else:
            counts[inside, fault.joint] = 0
    rel_enc = [motion.relative(t_enc + d)[1][:, :3, 3] for d in (-_H, 0.0, _H)]
    rot_enc = [_rot_z(motion.yaw(t_enc + d)) for d in (-_H, 0.0, _H)]
    p_rel = [np.einsum("nij,nj->ni", rot_enc[k], rel_enc[k]) for k in range(3)]
    axle = _axle_position(motion, t_enc)
    wrist_world = axle + p_rel[1]
    wrist_vel = motion.axle_velocity(t_enc) + (p_rel[2] - p_rel[0]) / (2 * _H)
    origin_rel = np.einsum("nij,j->ni", rot_enc[1], motion.offset)
    psi_dot = motion.yaw_rate(t_enc)
    nominal_velocity = motion.axle_velocity(t_enc) + np.cross(
        np.stack([np.zeros_like(psi_dot), np.zeros_like(psi_dot), psi_dot], axis=-1), origin_rel
    )

    frames0 = joint_transforms(cfg.chain, np.asarray(NOMINAL_POSE))
    tool = frames0[-1] @ cfg.chain.tool
    handle_offset = tool[:3, :3].T @ (tool[:3, 3] - frames0[pts[-1]][:3, 3])
    lengths = np.array(
        [
            float(np.linalg.norm(frames0[pts[k + 1]][:3, 3] - frames0[pts[k]][:3, 3]))
            for k in range(3)
        ]
    )

    # --- odometry and base gyro
    t_odo = np.arange(0, int(cfg.duration * cfg.odometry_rate)) / cfg.odometry_rate
    odo_speed = motion.speed(t_odo) + rng.normal(0.0, cfg.odometry_speed_std, t_odo.shape)
    odo_yaw = motion.yaw_rate(t_odo) + rng.normal(0.0, cfg.odometry_yaw_rate_std, t_odo.shape)
    base_gyro = motion.yaw_rate(t_imu) + rng.normal(0.0, cfg.base_gyro_std, t_imu.shape)

    return RideData(
        t_enc=t_enc,
        counts=counts,
        wrist_world=wrist_world,
        wrist_velocity_world=wrist_vel,
        nominal_rotation=rot_enc[1],
        nominal_origin=axle + origin_rel,
        nominal_velocity=nominal_velocity,
        yaw_rate_enc=psi_dot,
        t_imu=t_imu,
        handle_gyro=h_gyro_m,
        handle_accel=h_f_m,
        handle_mag=h_mag_m,
        link_gyro=link_gyro,
        link_accel=link_accel,
        link_mag=link_mag,
        link_lengths=lengths,
        link_origin_nominal=frames0[pts[0]][:3, 3].copy(),
        handle_offset=handle_offset,
        t_odo=t_odo,
        odo_speed=odo_speed,
        odo_yaw_rate=odo_yaw,
        base_gyro=base_gyro,
        lead_base_offset=motion.offset.copy(),
    )
