"""Simulated data for the lead EKF: a smoothly moving wrist on a shaking robot (demo, tests).

The joints move smoothly, ``θ(t) = θ₀ + a sin(2π f t + φ)``; the robot's rear (frame
``lead_base``) vibrates about its nominal pose with a small rotation and heave
``B(t)``. The handle's true pose in the nominal (locally inertial) ``lead_base`` is
``W(t) = B(t) · FK(θ(t))``. The handle IMU (frame ``lead_sensor``, 100 Hz) is generated
from ``W(t)`` by central differences: ``ω_b = vee(W_Rᵀ Ẇ_R)``,
``f_b = W_Rᵀ (p̈ − g_n)``, plus white noise of the configured densities. The encoders
(250 Hz) read ``θ(t)`` quantised to 4096 counts/rev. Forward kinematics alone therefore
carries the base vibration as error; the EKF, fed the IMU's real motion, removes most of
it. :func:`simulate_lead_demo` returns the arrays for the figure (report/ draws it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation.lead_ekf import BaseMotion, LeadEKF, LeadEKFConfig
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.encoder import angles_to_counts, counts_to_angles
from intelligent_lead.messages import ImuSample

__all__ = ["LeadDemoResult", "ShakeSpec", "simulate_lead_demo"]

FloatArray = NDArray[np.float64]

NOMINAL_POSE = np.array([0.2, 0.3, 0.3, -0.5, 0.2, 0.6, 0.1, 0.3])
"""A bent pose of the thesis lead (handle ≈ (0.21, −0.55, 0.05) m, MOM ≈ 0.01 m³)."""


@dataclass(frozen=True, slots=True)
class ShakeSpec:
    """Vibration of the robot's rear about its nominal pose.

    Attributes:
        tilt_amplitude: roll and pitch amplitude, rad.
        heave_amplitude: vertical amplitude, m.
        frequency: vibration frequency, Hz.
    """

    tilt_amplitude: float = math.radians(0.5)
    heave_amplitude: float = 0.004
    frequency: float = 8.0


@dataclass(frozen=True, slots=True, eq=False)
class LeadDemoResult:
    """Wrist tracks at the encoder times (figure data), positions in ``lead_base``, m.

    Attributes:
        t: encoder sample times (N,), s.
        truth: true handle position (N, 3).
        fk: forward kinematics of the quantised encoders alone (N, 3).
        fused: EKF estimate after each encoder update (N, 3).
        fused_std: 1-σ of the estimate per axis (N, 3).
    """

    t: FloatArray
    truth: FloatArray
    fk: FloatArray
    fused: FloatArray
    fused_std: FloatArray

    def rms_error(self, which: str) -> float:
        """3-D RMS error (m) of ``"fk"`` or ``"fused"`` against the truth."""
        est = {"fk": self.fk, "fused": self.fused}.get(which)
        if est is None:
            raise InvalidInputError(f"which must be 'fk' or 'fused', got {which!r}")
        return float(np.sqrt(np.mean(np.sum((est - self.truth) ** 2, axis=1))))


def _rot_xy(roll: float, pitch: float) -> FloatArray:
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    out: FloatArray = rx @ ry
    return out


def simulate_lead_demo(
    seconds: float,
    rng: np.random.Generator,
    config: LeadEKFConfig | None = None,
    shake: ShakeSpec | None = None,
    imu_rate: float = 100.0,
    joint_amplitude: float = 0.15,
) -> LeadDemoResult:
    """Run :class:`LeadEKF` on simulated encoders + handle IMU and return the tracks.

    Args:
        seconds: duration, s.
        rng: random generator (IMU noise, motion phases).
        config: filter configuration (its noise densities also drive the IMU noise).
        shake: base vibration (default :class:`ShakeSpec`).
        imu_rate: IMU rate, Hz (encoders at the config's encoder rate).
        joint_amplitude: amplitude of the joint motion, rad.
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise InvalidInputError(f"seconds must be positive, got {seconds}")
    cfg = config if config is not None else LeadEKFConfig()
    sh = shake if shake is not None else ShakeSpec()
    chain = cfg.chain
    n = chain.n_joints
    nominal = NOMINAL_POSE if n == NOMINAL_POSE.size else np.zeros(n)
    freqs = rng.uniform(0.1, 0.4, n)
    phases = rng.uniform(0, 2 * math.pi, n)
    shake_phase = rng.uniform(0, 2 * math.pi, 3)
    w = 2 * math.pi * sh.frequency
    g_n = np.array([0.0, 0.0, -cfg.gravity])

    def theta(t: FloatArray) -> FloatArray:
        return np.asarray(
            nominal + joint_amplitude * np.sin(2 * math.pi * freqs * t[:, None] + phases)
        )

    def world_pose(t: FloatArray) -> FloatArray:
        T = forward_kinematics(chain, theta(t))
        B = np.zeros_like(T)
        B[:, 3, 3] = 1.0
        for k, tk in enumerate(t):
            roll = sh.tilt_amplitude * math.sin(w * tk + shake_phase[0])
            pitch = sh.tilt_amplitude * math.sin(1.3 * w * tk + shake_phase[1])
            B[k, :3, :3] = _rot_xy(roll, pitch)
            B[k, 2, 3] = sh.heave_amplitude * math.sin(0.8 * w * tk + shake_phase[2])
        return np.asarray(B @ T)

    h = 1e-4
    t_imu = np.arange(1, int(seconds * imu_rate) + 1) / imu_rate
    Wm, W0, Wp = world_pose(t_imu - h), world_pose(t_imu), world_pose(t_imu + h)
    R0 = W0[:, :3, :3]
    Rdot = (Wp[:, :3, :3] - Wm[:, :3, :3]) / (2 * h)
    Om = np.swapaxes(R0, 1, 2) @ Rdot
    omega = 0.5 * np.stack(
        [Om[:, 2, 1] - Om[:, 1, 2], Om[:, 0, 2] - Om[:, 2, 0], Om[:, 1, 0] - Om[:, 0, 1]], axis=1
    )
    acc_n = (Wp[:, :3, 3] - 2 * W0[:, :3, 3] + Wm[:, :3, 3]) / (h * h)
    f_b = np.einsum("kji,kj->ki", R0, acc_n - g_n)
    sg = cfg.gyro_noise_density * math.sqrt(imu_rate)
    sa = cfg.accel_noise_density * math.sqrt(imu_rate)
    omega_m = omega + rng.normal(0.0, sg, omega.shape)
    f_m = f_b + rng.normal(0.0, sa, f_b.shape)

    enc_rate = cfg.encoder.rate_hz
    t_enc = np.arange(0, int(seconds * enc_rate)) / enc_rate
    theta_true = theta(t_enc)
    theta_q = counts_to_angles(angles_to_counts(theta_true, cfg.encoder), cfg.encoder)
    # Quantised angles wrap to (−π, π]; unwrap around the true angle.
    theta_q = theta_true + np.mod(theta_q - theta_true + math.pi, 2 * math.pi) - math.pi
    truth = world_pose(t_enc)[:, :3, 3]
    fk = forward_kinematics(chain, theta_q)[:, :3, 3]

    ekf = LeadEKF(cfg)
    ekf.set_base_motion(BaseMotion.still())  # the nominal base is still; only its shake is not
    fused = np.empty_like(truth)
    std = np.empty_like(truth)
    i = 0
    for k, tk in enumerate(t_enc):
        while i < t_imu.size and t_imu[i] <= tk:
            ekf.predict_imu(
                ImuSample(t=float(t_imu[i]), angular_velocity=omega_m[i], specific_force=f_m[i])
            )
            i += 1
        ekf.update_joint_angles(float(tk), theta_q[k])
        fused[k] = ekf.wrist_position
        std[k] = np.sqrt(np.diagonal(ekf.wrist_covariance))
    return LeadDemoResult(t_enc, truth, fk, fused, std)
