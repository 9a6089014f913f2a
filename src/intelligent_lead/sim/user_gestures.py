"""The scripted gestures of thesis experiment 5.1 (Fig. 4.1, §5.1): the script and its player.

With the robot still the user plays speed-up, slow-down, left and right with the wrist,
then bends forward past the gate's 45° and lets the wrist drop below the torso. Each
gesture ramps in and out over 0.3 s so the handle is never teleported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.lead.gestures import experiment_5_1_schedule
from intelligent_lead.sim.user_config import Gesture, GestureSegment, UserConfig

__all__ = ["ScriptPose", "experiment_5_1_script", "lowered_offset", "script_gesture"]

FloatArray = NDArray[np.float64]

_RAMP = 0.3
"""Ramp-in and ramp-out time of every scripted gesture, s."""

ScriptPose = tuple[FloatArray, bool, bool]
"""(wrist offset from the neutral grip in the body frame m, bending, lowering)."""


def experiment_5_1_script(start: float = 2.0, hold: float = 3.0) -> tuple[GestureSegment, ...]:
    """The gesture sequence of thesis experiment 5.1 (robot still), on the one schedule
    :func:`~intelligent_lead.lead.gestures.experiment_5_1_schedule`.

    Speed-up, slow-down, left, right, then a forward bend past 45° and a lowered wrist,
    each held ``hold`` seconds with a ``hold``-long rest between.

    Args:
        start: time of the first gesture, s.
        hold: duration of each gesture and of each rest, s.
    """
    return tuple(
        GestureSegment(p.start, p.end - p.start, Gesture(p.name))
        for p in experiment_5_1_schedule(start, hold)
    )


def lowered_offset(config: UserConfig) -> FloatArray:
    """Offset from the neutral grip that lets the forearm hang: wrist 0.1 m ahead of and
    0.38 m below the shoulder (below the torso joint, 0.144 H below the shoulders, for any
    stature under 2.6 m)."""
    return np.array([0.10 - config.neutral_wrist_forward, 0.0, config.neutral_wrist_drop - 0.38])


def script_gesture(script: Sequence[GestureSegment], t: float, config: UserConfig) -> ScriptPose:
    """What the script asks for at ``t`` (s): wrist offset (body frame, m), bend, lowered."""
    amp = config.gesture_amplitude
    for seg in script:
        if seg.start <= t < seg.start + seg.duration:
            ramp = min(1.0, (t - seg.start) / _RAMP, (seg.start + seg.duration - t) / _RAMP)
            g = seg.gesture
            if g is Gesture.SPEED_UP:
                return np.array([amp * ramp, 0.0, 0.0]), False, False
            if g is Gesture.SLOW_DOWN:
                return np.array([-amp * ramp, 0.0, 0.0]), False, False
            if g is Gesture.LEFT:
                return np.array([0.0, amp * ramp, 0.0]), False, False
            if g is Gesture.RIGHT:
                return np.array([0.0, -amp * ramp, 0.0]), False, False
            if g is Gesture.BEND:
                return np.zeros(3), True, False
            return lowered_offset(config) * ramp, False, True
    return np.zeros(3), False, False
