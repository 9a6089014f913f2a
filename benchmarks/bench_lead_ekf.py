"""Lead EKF: one predict + update cycle of LeadEKF vs FilterPy's ExtendedKalmanFilter.

Run: ``.venv/bin/python -m benchmarks lead_ekf``. Both filters run the same 10-state model
(thesis (3.34)–(3.45)): FilterPy gets our model functions (``lead_dynamics``-equivalent
Euler step as ``predict_x``, ``lead_jacobian`` for ``F = I + A dt`` with the exact
quaternion block, the same ``Q_d``) and performs its own predict/update algebra
(``P = F P Fᵀ + Q``, ``inv(S)``, Joseph update). Rows:

1. filter cycle with a given wrist position (z, R precomputed): IMU predict + 3-D position
   update (``LeadEKF.update_wrist_position``);
2. full cycle from joint angles: forward kinematics, ``R = J Σ_θ Jᵀ + floor``, update
   (ours ``update_joint_angles`` with ``use_fk_orientation=False``; FilterPy calls our
   ``wrist_kinematics`` for z and R, which it has not got itself).

Times are CPU time (``time.process_time``) per cycle, median of 7 repeats of 500 cycles,
ours and FilterPy's repeats taken in turn (so both see the same background load): on the
shared machine wall time swings by ±50 % between runs.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from benchmarks._harness import Row, check_target, have, interleaved_medians, print_table
from intelligent_lead.estimation import _quat
from intelligent_lead.estimation.lead_ekf import (
    BaseMotion,
    LeadEKF,
    LeadEKFConfig,
    lead_jacobian,
    wrist_kinematics,
)
from intelligent_lead.estimation.lead_sim import NOMINAL_POSE
from intelligent_lead.kinematics.encoder import quantisation_std
from intelligent_lead.messages import ImuSample

CYCLES = 500
DT = 0.01


def _inputs(rng: np.random.Generator, q: np.ndarray) -> tuple[list[ImuSample], np.ndarray]:
    g_n = np.array([0.0, 0.0, -9.80665])
    f0 = -_quat.dcm_nb(q) @ g_n
    samples = [
        ImuSample(
            t=DT * (k + 1),
            angular_velocity=rng.normal(0.0, 0.01, 3),
            specific_force=f0 + rng.normal(0.0, 0.02, 3),
        )
        for k in range(4 * CYCLES)
    ]
    thetas = NOMINAL_POSE + rng.normal(0.0, 1e-3, (4 * CYCLES, 8))
    return samples, thetas


def _filterpy_ekf(cfg: LeadEKFConfig, x0: np.ndarray, P0: np.ndarray) -> object:
    from filterpy.kalman import ExtendedKalmanFilter

    g_n = np.array([0.0, 0.0, -cfg.gravity])
    var_a = cfg.accel_noise_density**2 + cfg.accel_model_density**2
    var_g = cfg.gyro_noise_density**2

    class LeadModelEKF(ExtendedKalmanFilter):  # type: ignore[misc]
        """FilterPy's EKF with the lead's nonlinear propagation."""

        def __init__(self) -> None:
            super().__init__(dim_x=10, dim_z=3)
            self.x = x0.copy()
            self.P = P0.copy()
            self.omega = np.zeros(3)
            self.f = np.zeros(3)

        def set_imu(self, omega: np.ndarray, f: np.ndarray, dt: float) -> None:
            x = self.x
            v, q = x[3:6], x[6:]
            A = lead_jacobian(x, omega, g_n)
            F = np.eye(10) + A * dt
            F[6:, 6:] = _quat.right_matrix(_quat.delta_quat(omega, dt))
            Gv = _quat.skew(v)
            Gq = 0.5 * _quat.xi(q)
            Q = np.zeros((10, 10))
            Q[3:6, 3:6] = var_a * dt * np.eye(3) + var_g * dt * (Gv @ Gv.T)
            Q[6:, 6:] = var_g * dt * (Gq @ Gq.T)
            Q[3:6, 6:] = var_g * dt * (Gv @ Gq.T)
            Q[6:, 3:6] = Q[3:6, 6:].T
            self.F, self.Q = F, Q
            self.omega, self.f, self.dt = omega, f, dt

        def predict_x(self, u: object = 0) -> None:
            x = self.x
            v, q = x[3:6], x[6:]
            C_nb = _quat.dcm_nb(q)
            new = np.empty(10)
            new[:3] = x[:3] + C_nb.T @ v * self.dt
            new[3:6] = v + (self.f + C_nb @ g_n - np.cross(self.omega, v)) * self.dt
            new[6:] = _quat.normalize(_quat.right_matrix(_quat.delta_quat(self.omega, self.dt)) @ q)
            self.x = new

    return LeadModelEKF()


def _ours(cfg: LeadEKFConfig) -> LeadEKF:
    """Our filter on the peer's model: the thesis's inertial lead base (§3.3), initialised
    from the nominal pose (with the base's motion unknown, ours would add process noise
    that FilterPy's model has not got)."""
    ekf = LeadEKF(cfg)
    ekf.set_base_motion(BaseMotion.still())
    ekf.update_joint_angles(0.0, NOMINAL_POSE)
    return ekf


_SEL = np.hstack([np.eye(3), np.zeros((3, 7))])


def _h_jacobian(x: np.ndarray) -> np.ndarray:
    return _SEL


def _hx(x: np.ndarray) -> np.ndarray:
    return np.asarray(x[:3])


def main() -> None:
    """Print the comparison table."""
    rng = np.random.default_rng(0)
    cfg = LeadEKFConfig(use_fk_orientation=False)
    probe = _ours(cfg)
    samples, thetas = _inputs(rng, probe.attitude)
    z = probe.wrist_position + rng.normal(0.0, 1e-3, (4 * CYCLES, 3))
    R = 1e-6 * np.eye(3)
    sig2 = quantisation_std(cfg.encoder) ** 2
    floor = cfg.fk_position_floor**2
    rows: list[Row] = []
    peer = have("filterpy")
    name = "filterpy"
    if peer:
        import filterpy

        name = f"filterpy {filterpy.__version__}"

    def ours_position() -> None:
        ekf = _ours(cfg)
        for k in range(CYCLES):
            s = samples[k]
            ekf.predict_imu(s)
            ekf.update_wrist_position(s.t, z[k], R)

    def ours_joints() -> None:
        ekf = _ours(cfg)
        for k in range(CYCLES):
            s = samples[k]
            ekf.predict_imu(s)
            ekf.update_joint_angles(s.t, thetas[k])

    def theirs(joints: bool) -> Callable[[], None]:
        def run() -> None:
            f = _filterpy_ekf(cfg, probe.state.x, probe.state.P)
            for k in range(CYCLES):
                s = samples[k]
                f.set_imu(s.angular_velocity, s.specific_force, DT)  # type: ignore[attr-defined]
                f.predict()  # type: ignore[attr-defined]
                if joints:
                    kin = wrist_kinematics(cfg.chain, thetas[k])
                    Jv = kin.jacobian[:3]
                    Rk = sig2 * (Jv @ Jv.T) + floor * np.eye(3)
                    f.update(kin.transform[:3, 3], _h_jacobian, _hx, R=Rk)  # type: ignore[attr-defined]
                else:
                    f.update(z[k], _h_jacobian, _hx, R=R)  # type: ignore[attr-defined]

        return run

    fns: dict[str, Callable[[], object]] = {"pos": ours_position, "joint": ours_joints}
    if peer:
        fns |= {"peer_pos": theirs(False), "peer_joint": theirs(True)}
    med = {k: v / CYCLES * 1e6 for k, v in interleaved_medians(fns, repeat=7).items()}
    t_pos, t_joint = med["pos"], med["joint"]
    p_pos, p_joint = med.get("peer_pos"), med.get("peer_joint")
    rows.append(Row("predict + position update (z, R given)", t_pos, p_pos, "µs", name))
    rows.append(Row("predict + joint-angle update (FK, R = JΣJᵀ)", t_joint, p_joint, "µs", name))
    # Agreement: same inputs, both filters, position rows after CYCLES cycles.
    if peer:
        ekf = _ours(cfg)
        f = _filterpy_ekf(cfg, probe.state.x, probe.state.P)
        for k in range(CYCLES):
            s = samples[k]
            ekf.predict_imu(s)
            ekf.update_wrist_position(s.t, z[k], R)
            f.set_imu(s.angular_velocity, s.specific_force, DT)  # type: ignore[attr-defined]
            f.predict()  # type: ignore[attr-defined]
            f.update(z[k], _h_jacobian, _hx, R=R)  # type: ignore[attr-defined]
        diff = float(np.max(np.abs(ekf.wrist_position - f.x[:3])))  # type: ignore[attr-defined]
        rows.append(
            Row("max |Δ wrist| ours vs filterpy after 500", diff, None, "m", "", "same inputs")
        )
    print_table("Lead EKF (10 states): CPU time per cycle", rows)
    if peer:
        # A timing of two different models would mean nothing: they must agree.
        check_target(
            "lead EKF and FilterPy run the same model (max |Δ wrist| ≤ 1e-6 m after 500)",
            f"{diff:.2g} m",
            diff <= 1e-6,
            measure=rows[2].name,
        )
    for label, row, ours_t, peer_t in (
        ("full cycle from joint angles", rows[1].name, t_joint, p_joint),
        ("filter cycle, z and R given", rows[0].name, t_pos, p_pos),
    ):
        check_target(
            f"lead EKF {label} ≥ 5× faster than FilterPy",
            "filterpy missing" if peer_t is None else f"{peer_t / ours_t:.2f}×",
            None if peer_t is None else peer_t / ours_t >= 5.0,
            measure=row,
        )
