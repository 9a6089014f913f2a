"""Analytic joint trajectories of the thesis's first experiment (§5.1).

The robot stands still; the user, upright 0.8 m behind the lead base and facing +y, gives
the four commands of Fig. 4.1 with the handle (push forward, pull back, wrist left, wrist
right), then bends over so that θ_V crosses 45° and comes back, then lowers the wrist
below the torso and raises it again. The hand stays on the handle while the user bends
(the wrist is fixed in space, the upper body pitches about the hip), which is what makes
θ_V grow. Every movement is a raised-cosine blend, so the trajectory is smooth.

The trajectory is written in the ``ilead lead`` wrist-form CSV by :func:`write_gesture_csv`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.lead.outputs import ArmLengths, Handedness, Trims
from intelligent_lead.messages import Joint

__all__ = [
    "EXPERIMENT_5_1_ORDER",
    "GESTURE_CSV_JOINTS",
    "GesturePhase",
    "GestureTrajectory",
    "experiment_5_1_schedule",
    "experiment_5_1_trajectory",
    "write_gesture_csv",
]

FloatArray = NDArray[np.float64]

GESTURE_CSV_JOINTS = ("head", "left_shoulder", "right_shoulder", "torso", "wrist")
"""Joint column groups of the wrist-form CSV, in order (each as ``_x _y _z``)."""


@dataclass(frozen=True, slots=True)
class GesturePhase:
    """One segment of the script: ``name`` from ``start`` to ``end``, s."""

    name: str
    start: float
    end: float


@dataclass(frozen=True, slots=True, eq=False)
class GestureTrajectory:
    """Joint positions over time, lead_base frame, m.

    Attributes:
        t: sample times, s, shape (N,).
        joints: head, shoulders, torso: each (N, 3).
        wrist: the handle-holding wrist, (N, 3).
        phases: the script's segments.
        bend_pitch: upper-body pitch about the hip at each sample, rad (N,).
    """

    t: FloatArray
    joints: dict[Joint, FloatArray]
    wrist: FloatArray
    phases: tuple[GesturePhase, ...]
    bend_pitch: FloatArray


EXPERIMENT_5_1_ORDER = ("speed_up", "slow_down", "left", "right", "bend", "lower_wrist")
"""The gestures of experiment 5.1 in order: the four commands of Fig. 4.1, then a forward
bend past 45° and a wrist lowered below the torso (both must close the gate)."""


def experiment_5_1_schedule(start: float = 2.0, hold: float = 3.0) -> tuple[GesturePhase, ...]:
    """The one timing of experiment 5.1's gestures (the simulated user's script and the
    analytic trajectory both follow it): each gesture of :data:`EXPERIMENT_5_1_ORDER` held
    ``hold`` seconds with a ``hold``-long rest between, the first at ``start``.

    The thesis describes the gestures but not their timing; this schedule is chosen here.

    Raises:
        ConfigurationError: ``start`` < 0 or ``hold`` ≤ 0.
    """
    if not (math.isfinite(start) and start >= 0 and math.isfinite(hold) and hold > 0):
        raise ConfigurationError(f"need start ≥ 0 and hold > 0, got {start}, {hold}")
    return tuple(
        GesturePhase(name, start + 2.0 * hold * i, start + 2.0 * hold * i + hold)
        for i, name in enumerate(EXPERIMENT_5_1_ORDER)
    )


def _bump(t: FloatArray, start: float, end: float) -> FloatArray:
    """0 → 1 → 0 raised-cosine bump over [start, end] (1 at the midpoint)."""
    x = np.clip((t - start) / (end - start), 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(2.0 * math.pi * x))


def experiment_5_1_trajectory(
    rate_hz: float = 30.0,
    arms: ArmLengths | None = None,
    handedness: Handedness = Handedness.RIGHT,
    distance: float = 0.8,
    gesture_amplitude: float = 0.08,
    max_bend: float = math.radians(60.0),
) -> GestureTrajectory:
    """The script of experiment 5.1 as analytic joint trajectories.

    The phases follow :func:`experiment_5_1_schedule` (2 s neutral, then each gesture held
    3 s with 3 s rests: push forward, pull back, wrist left, wrist right, bend over to
    ``max_bend`` and back, wrist down below the torso and back up; 2 s neutral at the end).

    Args:
        rate_hz: sample rate, Hz (the skeleton camera's ≈ 30 Hz).
        arms: the user's arm lengths; the neutral D_SH equals the default TRIM_SPEED (4.6).
        handedness: the hand on the handle.
        distance: the user's torso behind the lead base along −y, m.
        gesture_amplitude: wrist displacement of the four gestures, m.
        max_bend: peak upper-body pitch, rad (must exceed 45° to cross the gate).

    Returns:
        The :class:`GestureTrajectory`.
    """
    if not (rate_hz > 0 and distance > 0 and gesture_amplitude > 0 and 0 < max_bend < 1.5):
        raise ConfigurationError("rate, distance and amplitude must be > 0, max_bend in (0, 1.5)")
    arms_ = arms if arms is not None else ArmLengths()
    schedule = experiment_5_1_schedule()
    window = {p.name: (p.start, p.end) for p in schedule}
    end = schedule[-1].end + schedule[0].start
    phases = (
        GesturePhase("neutral", 0.0, schedule[0].start),
        *schedule,
        GesturePhase("neutral_end", schedule[-1].end, end),
    )
    t = np.arange(0.0, end + 0.5 / rate_hz, 1.0 / rate_hz)
    hip = np.array([0.0, -distance, 0.9])
    body = {
        Joint.HEAD: np.array([0.0, -distance, 1.65]),
        Joint.LEFT_SHOULDER: np.array([-0.2, -distance, 1.4]),
        Joint.RIGHT_SHOULDER: np.array([0.2, -distance, 1.4]),
        Joint.TORSO: np.array([0.0, -distance, 1.1]),
    }
    arm_joint = Joint.RIGHT_SHOULDER if handedness is Handedness.RIGHT else Joint.LEFT_SHOULDER
    neutral = body[arm_joint] + np.array([0.0, Trims.default(arms_).speed, 0.0])
    a = gesture_amplitude
    offset = (
        _bump(t, *window["speed_up"])[:, None] * np.array([0.0, a, 0.0])
        + _bump(t, *window["slow_down"])[:, None] * np.array([0.0, -a, 0.0])
        + _bump(t, *window["left"])[:, None] * np.array([-a, 0.0, 0.0])
        + _bump(t, *window["right"])[:, None] * np.array([a, 0.0, 0.0])
        + _bump(t, *window["lower_wrist"])[:, None] * np.array([0.0, -0.1, -0.5])
    )
    wrist = neutral + offset
    pitch = max_bend * _bump(t, *window["bend"])
    c, s = np.cos(pitch), np.sin(pitch)
    joints: dict[Joint, FloatArray] = {}
    for joint, p in body.items():
        r = p - hip
        # pitch forward about the hip's x axis: +y moves toward the robot, z drops
        y = hip[1] + c * r[1] + s * r[2]
        z = hip[2] - s * r[1] + c * r[2]
        joints[joint] = np.column_stack([np.full_like(t, p[0]), y, z])
    return GestureTrajectory(t=t, joints=joints, wrist=wrist, phases=phases, bend_pitch=pitch)


def write_gesture_csv(path: Path, trajectory: GestureTrajectory) -> None:
    """Write ``trajectory`` in the wrist-form CSV of ``ilead lead`` (docs/lead.md).

    Columns: ``t``, then ``head_x head_y head_z``, ``left_shoulder_*``, ``right_shoulder_*``,
    ``torso_*``, ``wrist_*`` (m, lead_base). Written atomically (``ilead lead --demo``
    names the file), its missing parent folders created.
    """
    from intelligent_lead.atomic import atomic_write

    header = ["t"] + [f"{j}_{ax}" for j in GESTURE_CSV_JOINTS for ax in "xyz"]
    order = [Joint.HEAD, Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.TORSO]
    with atomic_write(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for k, tk in enumerate(trajectory.t):
            row = [f"{tk:.6f}"]
            for joint in order:
                row += [f"{v:.6f}" for v in trajectory.joints[joint][k]]
            row += [f"{v:.6f}" for v in trajectory.wrist[k]]
            writer.writerow(row)
