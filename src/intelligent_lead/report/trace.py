"""The time series of one closed-loop run, as plain arrays (what metrics and plots read).

A :class:`RunTrace` holds one sample per control tick (thesis ch. 5 runs at 20 Hz): the
ground truth of the simulator (robot pose and velocity in ``world``, the user's floor
position, the true user distance (4.9) and the true wrist in ``lead_base``), what the
on-board software knew (the estimated pose, the lead's outputs O_D, O_S, O_T and its
internal angles, the fused wrist) and what it decided (commands, stop flags, waypoint
index). Missing values are NaN (no user, no pose in MOBILE_JOYSTICK, no lead output in
AUTONOMOUS); never a sentinel number.

Computing and drawing stay apart: :mod:`intelligent_lead.report.metrics` reduces a trace to
numbers and :mod:`intelligent_lead.report.plots` draws it. A trace round-trips through an
``.npz`` file (:meth:`RunTrace.save`, :meth:`RunTrace.load`) so figures can be redrawn
without re-running the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import InvalidInputError, LogFormatError

__all__ = ["JointSnapshot", "RunTrace"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class RunTrace:
    """One sample per control tick of a run (all arrays of length N, or (N, 3)).

    Attributes:
        t: tick times, s.
        robot_x, robot_y, robot_yaw: true robot pose, world, m and rad.
        robot_v, robot_omega: true forward speed (m/s) and yaw rate (rad/s), base_link.
        est_x, est_y, est_yaw: the pose the software used, world (NaN without pose).
        user_x, user_y: true floor position of the user, world, m (NaN without user).
        user_distance: true O_D, (4.9) on the true body joints, m.
        user_distance_estimated: O_D the lead reported, m (NaN when no output/no user).
        speed_command: O_S (4.7), m (0 while gated, NaN without a lead output).
        turn_command: O_T (4.8), rad.
        gate_open: 1 where the gate let O_S/O_T through, else 0.
        gate_reason: the lead's GateReason value per tick ("" without a lead output).
        user_state: the lead's UserState value per tick ("" without a lead output).
        theta_v, theta_h, theta_e: θ_V (4.3), θ_H (4.4), θ_E (4.2), rad.
        shoulder_wrist: D_SH (4.1), m.
        wrist_true: true wrist, lead_base, m, (N, 3).
        wrist_fused: the lead filter's wrist, lead_base, m, (N, 3).
        command_v, command_omega: commanded forward speed (m/s) and yaw rate (rad/s).
        stopped: 1 where the safety supervisor demanded a stop.
        waypoint_index: index of the waypoint being driven to (pose modes).
        robot_clearance: true distance from the footprint to the nearest obstacle, m.
        user_clearance: true distance from the user's body circle to an obstacle, m.
    """

    t: FloatArray
    robot_x: FloatArray
    robot_y: FloatArray
    robot_yaw: FloatArray
    robot_v: FloatArray
    robot_omega: FloatArray
    est_x: FloatArray
    est_y: FloatArray
    est_yaw: FloatArray
    user_x: FloatArray
    user_y: FloatArray
    user_distance: FloatArray
    user_distance_estimated: FloatArray
    speed_command: FloatArray
    turn_command: FloatArray
    gate_open: NDArray[np.int8]
    gate_reason: NDArray[np.str_]
    user_state: NDArray[np.str_]
    theta_v: FloatArray
    theta_h: FloatArray
    theta_e: FloatArray
    shoulder_wrist: FloatArray
    wrist_true: FloatArray
    wrist_fused: FloatArray
    command_v: FloatArray
    command_omega: FloatArray
    stopped: NDArray[np.int8]
    waypoint_index: NDArray[np.int64]
    robot_clearance: FloatArray
    user_clearance: FloatArray

    def __post_init__(self) -> None:
        n = np.asarray(self.t).shape[0] if np.ndim(self.t) == 1 else -1
        if n < 0:
            raise InvalidInputError("RunTrace.t must be one-dimensional")
        for f in fields(self):
            value = np.asarray(getattr(self, f.name))
            if value.shape[:1] != (n,):
                raise InvalidInputError(
                    f"RunTrace.{f.name} has {value.shape[:1]} samples, t has {n}"
                )
            if f.name in ("wrist_true", "wrist_fused") and value.shape != (n, 3):
                raise InvalidInputError(f"RunTrace.{f.name} must be (N, 3), got {value.shape}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def has_user(self) -> bool:
        """True when a user took part (some finite true user distance)."""
        return bool(np.any(np.isfinite(self.user_distance)))

    def save(self, path: str | Path) -> None:
        """Write the trace to an ``.npz`` file."""
        np.savez_compressed(Path(path), **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path: str | Path) -> RunTrace:
        """Read a trace written by :meth:`save`.

        Raises:
            LogFormatError: the file lacks a field or is not an npz archive.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                values = {f.name: np.array(data[f.name]) for f in fields(cls)}
        except (OSError, KeyError, ValueError) as exc:
            raise LogFormatError(f"{path}: not a RunTrace archive ({exc})") from exc
        return cls(**values)


@dataclass(frozen=True, slots=True)
class JointSnapshot:
    """The lead's joints and the user's skeleton at one instant (thesis Fig. 5.1), in
    ``lead_base`` (m).

    Attributes:
        t: time, s.
        label: what the user is doing (e.g. the gesture).
        lead: origins of the lead's link frames 0…n, shape (n+1, 3), and the handle last.
        body: the user's joints by OpenNI name (head, shoulders, elbows, wrists, torso).
    """

    t: float
    label: str
    lead: NDArray[np.float64]
    body: dict[str, tuple[float, float, float]]
