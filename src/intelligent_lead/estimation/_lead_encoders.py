"""The lead EKF's encoder measurement: the FK innovation and faulty-joint handling.

Measurement (a) of :mod:`~intelligent_lead.estimation.lead_ekf` (thesis §3.3): the joint
angles through the forward kinematics (2.7) give the handle position (and attitude), with
``R = J Σ_θ Jᵀ + floor`` (docs/errata.md E9). :class:`EncoderModel` holds the parts of
:class:`~intelligent_lead.estimation.lead_ekf.LeadEKF` that work on that measurement
alone: the FK and its innovation (compiled, :mod:`~intelligent_lead.estimation.
_lead_kernels`), the stuck-encoder clock and score, the isolation of the one joint whose
reading explains a failed innovation and its marginalisation.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.estimation._lead_kernels import fk_innovation, track_still
from intelligent_lead.estimation.ekf import Gate
from intelligent_lead.estimation.ekf_kernels import innovation
from intelligent_lead.estimation.lead_config import LeadEKFConfig
from intelligent_lead.estimation.lead_model import (
    WristKinematics,
    half_xi_dcm,
    revolute_wrist_kinematics,
    wrist_kinematics,
)

__all__ = ["EncoderModel"]

FloatArray = NDArray[np.float64]

_COLS_P = slice(0, 3)
_COLS_PQ = np.array([0, 1, 2, 6, 7, 8, 9])
_IX_PQ = np.ix_(_COLS_PQ, _COLS_PQ)
"""Indexes the (7, 7) block ``P[_COLS_PQ][:, _COLS_PQ]`` in one step."""
_H_P: FloatArray = np.eye(10)[:3]
_H_PQ: FloatArray = np.eye(10)[_COLS_PQ]


def _selection(m: int, cols: slice | FloatArray) -> FloatArray:
    """``H`` of a measurement of the state's ``cols`` (m of them) themselves."""
    if m == 3 and isinstance(cols, slice) and cols == _COLS_P:
        return _H_P
    if m == 7 and cols is _COLS_PQ:
        return _H_PQ
    H = np.zeros((m, 10))
    H[:, cols] = np.eye(m)
    return H


class EncoderModel:
    """The encoder measurement's model and fault handling (a base of ``LeadEKF``).

    The attributes are the filter's (set by its constructor).
    """

    _cfg: LeadEKFConfig
    _x: FloatArray
    _P: FloatArray
    _var_theta: float
    _floor_p2: float
    _floor_q2: float
    _revolute: NDArray[np.bool_]
    _base_known: bool
    _last_theta: FloatArray | None
    _still_since: FloatArray
    _turned: FloatArray
    _evidence: FloatArray
    _marginalised: NDArray[np.bool_]
    _n_still: int

    def _kinematics(self, theta: FloatArray) -> WristKinematics | None:
        """FK, Jacobian and MOM at θ (n,); None when an angle is not finite."""
        chain = self._cfg.chain
        if chain._all_revolute:
            return revolute_wrist_kinematics(chain, theta)
        if not math.isfinite(float(theta.sum())):
            return None
        return wrist_kinematics(chain, theta, self._revolute)

    def _fk_innovation(
        self, kin: WristKinematics, r_scale: float
    ) -> tuple[FloatArray, FloatArray, slice | FloatArray]:
        """Innovation, R and state columns of the FK update at ``kin`` (the compiled
        :data:`~intelligent_lead.estimation._lead_kernels.fk_innovation`)."""
        cfg = self._cfg
        m = 7 if cfg.use_fk_orientation else 3
        e, R = np.empty(m), np.empty((m, m))
        fk_innovation(
            kin.transform, kin.jacobian, self._x, self._var_theta, self._floor_p2,
            self._floor_q2, e, R,
        )  # fmt: skip
        if r_scale != 1.0:
            R *= r_scale
        return e, R, (_COLS_PQ if m == 7 else _COLS_P)

    def _track_still(self, t: float, theta: FloatArray) -> None:
        """Note when each joint's reading last changed (the stuck detector's clock)."""
        last = self._last_theta
        if last is None or last.shape != theta.shape:
            self._last_theta = theta.copy()
            self._still_since = np.full(theta.shape, t)
            self._turned = np.zeros(theta.shape)
            self._evidence = np.zeros((2, theta.size))
            self._marginalised = np.zeros(theta.size, dtype=bool)
            self._n_still = 0
            return
        self._n_still = track_still(theta, last, self._still_since, self._turned, self._evidence, t)
        self._last_theta = theta.copy()

    def _stuck_joints(
        self, t: float, e: FloatArray, R: FloatArray, cols: slice | FloatArray, J: FloatArray
    ) -> list[int]:
        """Joints whose reading is frozen while the handle turns and the FK disagrees.

        Time and rotation alone also flag a joint that is merely still while the others
        carry the handle's motion (a redundant chain does that often). The sequential score
        ``|Σ a_k| / √(Σ b_k)``, with ``a = u_jᵀ S⁻¹ e`` and ``b = u_jᵀ S⁻¹ u_j`` (``var a = b``
        for white innovations), stays near N(0, 1) for a still joint and grows with the
        motion a stuck one misses. With the base's motion unknown the IMU cannot carry the
        joint, the innovations cannot tell, and time and rotation alone flag it (the reading
        is then kept, see :meth:`update_joint_angles`).
        """
        if not self._n_still:
            return []
        # per joint in Python floats (a chain has about eight): the same comparisons and
        # sums as the array expressions, without a dozen small numpy calls
        since = self._still_since.tolist()
        still = [s < t for s in since]
        if not any(still):
            return []
        cfg = self._cfg
        after, rotation = cfg.stuck_after, cfg.stuck_rotation
        turned = self._turned.tolist()
        frozen = [t - s >= after and r >= rotation for s, r in zip(since, turned, strict=True)]
        if self._base_known:
            # A marginalised joint no longer drags the state, so its innovations grow by
            # themselves: its score stays where it was until the reading changes.
            marginalised = self._marginalised.tolist()
            pairs = enumerate(zip(still, marginalised, strict=True))
            acc = [j for j, (s, m) in pairs if s and not m]
            ev = self._evidence
            if acc:
                U = self._joint_columns(J, e.size)[:, acc]
                S = (self._P[_IX_PQ] if cols is _COLS_PQ else self._P[cols][:, cols]) + R
                SiU = np.linalg.solve(S, U)
                ev_a, ev_b = ev[0], ev[1]
                for j, da, db in zip(
                    acc, (e @ SiU).tolist(), np.einsum("ij,ij->j", U, SiU).tolist(), strict=True
                ):
                    ev_a[j] += da
                    ev_b[j] += db
            k = cfg.stuck_evidence
            for j, (a, b) in enumerate(zip(ev[0].tolist(), ev[1].tolist(), strict=True)):
                # np.sqrt of a negative b is NaN, and the comparison then False
                frozen[j] = frozen[j] and b >= 0.0 and abs(a) >= k * math.sqrt(b)
        return [j for j, f in enumerate(frozen) if f]

    def _joint_columns(self, J: FloatArray, m: int) -> FloatArray:
        """Each joint's effect on the measurement, (m, n): ``J_v`` and ``½ Ξ C J_ω``."""
        if m == 3:
            out: FloatArray = J[:3]
            return out
        return np.vstack((J[:3], half_xi_dcm(self._x[6:]) @ J[3:]))

    def _isolate(
        self,
        theta: FloatArray,
        e: FloatArray,
        cols: slice | FloatArray,
        R: FloatArray,
        J: FloatArray,
        gate: Gate,
        r_scale: float,
    ) -> int | None:
        """The joint whose encoder alone explains a failed innovation, or None.

        With ``u_j`` the measurement column of joint j and ``σ_f`` ``faulty_joint_std``,
        ``R_j = R + σ_f² u_j u_jᵀ``; by Sherman–Morrison
        ``d²_j = d² − (u_jᵀ S⁻¹ e)² / (σ_f⁻² + u_jᵀ S⁻¹ u_j)`` ranks the joints. The three
        best are re-linearised at their re-estimated angle (:meth:`_marginalise`: a wrong
        reading of tenths of a radian is far outside the linear range) and the one with the
        smallest ``d²`` is returned when that passes the gate and the full innovation does
        not.
        """
        thr = gate.threshold(e.size)
        _, _, S_inv, d2 = innovation(self._P, _selection(e.size, cols), R, e)
        if not d2 > thr:  # passes (or NaN: _apply raises)
            return None
        U = self._joint_columns(J, e.size)
        SiU = S_inv @ U
        a = e @ SiU  # u_jᵀ S⁻¹ e
        b = np.einsum("ij,ij->j", U, SiU)  # u_jᵀ S⁻¹ u_j
        d2_lin = d2 - a * a / (1.0 / self._cfg.faulty_joint_std**2 + b)
        best, best_d2 = None, thr
        for j in np.argsort(d2_lin)[:3].tolist():
            _, e_j, R_j = self._marginalise(theta, [int(j)], r_scale, cols)
            S_j = self._P[cols][:, cols] + R_j
            d2_j = float(e_j @ np.linalg.solve(S_j, e_j))
            if d2_j <= best_d2:
                best, best_d2 = int(j), d2_j
        return best

    def _marginalise(
        self, theta: FloatArray, joints: list[int], r_scale: float, cols: slice | FloatArray
    ) -> tuple[WristKinematics, FloatArray, FloatArray]:
        """Re-estimate the faulty joints' angles from the prediction, then widen R along them.

        Gauss–Newton on ``e(θ_f)``: ``Δθ_f = (Uᵀ S⁻¹ U)⁻¹ Uᵀ S⁻¹ e`` (three iterations, steps
        clipped to 0.5 rad), so
        the FK is linearised near the true angle; then ``R += σ_f² U Uᵀ``.
        """
        th = theta.copy()
        idx = np.asarray(joints)
        cfg = self._cfg
        kin = wrist_kinematics(cfg.chain, th, self._revolute)
        e, R, _ = self._fk_innovation(kin, r_scale)
        P_cols = self._P[cols][:, cols]
        for _ in range(3):
            U = self._joint_columns(kin.jacobian, e.size)[:, idx]
            SiU = np.linalg.solve(P_cols + R, U)
            N = U.T @ SiU
            # a little damping keeps the step finite when two faulty joints' columns align
            N.flat[:: N.shape[0] + 1] += 1e-9 * (1.0 + float(N.trace()))
            step = np.clip(np.linalg.solve(N, SiU.T @ e), -0.5, 0.5)
            th[idx] -= step  # e = FK(θ) − prediction: move θ_f against it
            kin = wrist_kinematics(cfg.chain, th, self._revolute)
            e, R, _ = self._fk_innovation(kin, r_scale)
        U = self._joint_columns(kin.jacobian, e.size)[:, idx]
        R = R + cfg.faulty_joint_std**2 * (U @ U.T)
        return kin, e, R
