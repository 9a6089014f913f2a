"""Offline GPS/INS processing of logged IMU samples and GPS fixes (``ilead gps-ins``).

Initial alignment (documented in ``docs/gps-ins.md``): the position (and velocity, when
given) comes from the first GPS fix whose DOP passes the filter's threshold; roll and pitch
from accelerometer levelling (thesis (2.13)) over the first ``duration`` seconds of IMU
data, during which the IMU must be static; the heading from the magnetometer
(tilt-compensated form of (2.15), docs/errata.md E3, plus a declination) when one is
logged, else from a given yaw (default 0 with a wide initial variance). The filter starts
at the time of the first usable fix inside the IMU log's time span (earlier fixes are
ignored) and processes the IMU samples after it; a fix that falls inside an
IMU interval is applied after predicting exactly to its time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation.ekf import FilterStats
from intelligent_lead.estimation.gps_ins import GpsInsConfig, GpsInsFilter, align_static
from intelligent_lead.geometry.rotations import euler_to_quat, quat_to_euler
from intelligent_lead.messages import GpsFix

__all__ = ["AlignmentConfig", "GpsInsTrack", "magnetic_heading", "run_gps_ins"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class AlignmentConfig:
    """How the filter is initialised.

    Attributes:
        duration: length of the static levelling interval at the start of the IMU log, s.
        yaw: initial heading, rad, clockwise from north; None: from the magnetometer when
            logged, else 0.
        yaw_std: initial heading standard deviation, rad.
        declination: magnetic declination added to the magnetometer heading, rad.
    """

    duration: float = 1.0
    yaw: float | None = None
    yaw_std: float = 0.2
    declination: float = 0.0

    def __post_init__(self) -> None:
        if not (self.duration > 0 and self.yaw_std > 0 and math.isfinite(self.declination)):
            raise InvalidInputError(f"invalid alignment configuration {self}")
        if self.yaw is not None and not math.isfinite(self.yaw):
            raise InvalidInputError("alignment yaw must be finite")


@dataclass(frozen=True, slots=True, eq=False)
class GpsInsTrack:
    """The filter's output at each (decimated) IMU time after the start.

    Attributes:
        t: times (N,), s.
        llh: (N, 3) latitude rad, longitude rad, height m.
        velocity: (N, 3) NED, m/s.
        euler: (N, 3) roll, pitch, yaw, rad (NASA airplane, body FRD in NED).
        position_std: (N, 3) north, east, down standard deviations, m.
        stats: the filter's counters.
    """

    t: FloatArray
    llh: FloatArray
    velocity: FloatArray
    euler: FloatArray
    position_std: FloatArray
    stats: FilterStats


def magnetic_heading(mag: ArrayLike, roll: float, pitch: float) -> float:
    """Tilt-compensated magnetic heading (docs/errata.md E3, thesis (2.15)), rad.

    ``X = h_x cθ + h_y sφ sθ + h_z cφ sθ``, ``Y = h_y cφ − h_z sφ``, ``ψ = atan2(−Y, X)``.
    """
    h = np.asarray(mag, dtype=np.float64)
    sr, cr, sp, cp = math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch)
    x = h[0] * cp + h[1] * sr * sp + h[2] * cr * sp  # (2.15)
    y = h[1] * cr - h[2] * sr  # (2.15)
    return math.atan2(-y, x)  # (2.15)


def run_gps_ins(
    t: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    fixes: Sequence[GpsFix],
    config: GpsInsConfig,
    alignment: AlignmentConfig,
    mag: ArrayLike | None = None,
    decimate: int = 1,
) -> GpsInsTrack:
    """Align, then run :class:`GpsInsFilter` over a whole log.

    Args:
        t: IMU times (N,), s, strictly increasing.
        gyro: (N, 3) body rates, rad/s, FRD.
        accel: (N, 3) specific forces, m/s², FRD.
        fixes: GPS fixes, increasing in time.
        config: filter parameters (its yaw initial std is replaced by ``alignment``'s).
        alignment: initialisation parameters.
        mag: optional (N, 3) magnetometer samples (any unit).
        decimate: keep every ``decimate``-th output row.

    Raises:
        InvalidInputError: inconsistent shapes, no usable fix, no IMU data to align.
    """
    tt = np.asarray(t, dtype=np.float64)
    w = np.asarray(gyro, dtype=np.float64)
    f = np.asarray(accel, dtype=np.float64)
    if tt.ndim != 1 or w.shape != (tt.size, 3) or f.shape != (tt.size, 3) or tt.size < 2:
        raise InvalidInputError("need at least two IMU samples with (N,) t and (N, 3) data")
    if decimate < 1:
        raise InvalidInputError(f"decimate must be ≥ 1, got {decimate}")
    usable = [
        fx
        for fx in fixes
        if (fx.dop is None or fx.dop <= config.max_dop) and tt[0] <= fx.t < tt[-1]
    ]
    if not usable:
        raise InvalidInputError(
            "no GPS fix with an acceptable DOP inside the IMU log's time span to initialise from"
        )
    first = usable[0]
    window = tt <= tt[0] + alignment.duration
    aligned = align_static(w[window], f[window], first, yaw=0.0)
    roll, pitch, _ = quat_to_euler(aligned.attitude)
    if alignment.yaw is not None:
        yaw = alignment.yaw
    elif mag is not None:
        m = np.asarray(mag, dtype=np.float64)
        if m.shape != (tt.size, 3):
            raise InvalidInputError(f"mag must have shape ({tt.size}, 3), got {m.shape}")
        yaw = magnetic_heading(m[window].mean(axis=0), roll, pitch) + alignment.declination
    else:
        yaw = 0.0
    initial = replace(aligned, attitude=euler_to_quat(roll, pitch, yaw))
    att_std = (*config.initial_attitude_std[:2], alignment.yaw_std)
    cfg = replace(config, initial_attitude_std=att_std)
    flt = GpsInsFilter(cfg, initial, first.t)
    pending = [fx for fx in fixes if fx.t > first.t]
    j = 0
    rows_t: list[float] = []
    rows: list[FloatArray] = []  # llh, velocity, position std
    quats: list[FloatArray] = []  # turned into Euler angles in one call at the end
    for kept, k in enumerate(np.nonzero(tt > first.t)[0]):
        tk = float(tt[k])
        while j < len(pending) and pending[j].t <= tk:
            fx = pending[j]
            if fx.t > flt.t:
                flt.predict_imu(fx.t, w[k], f[k])
            flt.update_gps(fx)
            j += 1
        if tk > flt.t:
            flt.predict_imu(tk, w[k], f[k])
        if kept % decimate == 0:
            st = flt.state
            rows_t.append(tk)
            rows.append(np.concatenate([st.llh, st.velocity, flt.position_std]))
            quats.append(st.attitude)
    data = np.array(rows).reshape(-1, 9)
    return GpsInsTrack(
        t=np.array(rows_t),
        llh=data[:, 0:3],
        velocity=data[:, 3:6],
        euler=quat_to_euler(np.array(quats).reshape(-1, 4)),
        position_std=data[:, 6:9],
        stats=flt.stats,
    )
