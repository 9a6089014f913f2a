"""A user lost by the camera while the lead is held: once the robot has stopped, it turns
on the spot toward the hand (known from the encoders), once per loss, and only then."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.lead.pipeline import LeadPipeline
from intelligent_lead.messages import (
    DriveMode,
    GateReason,
    LeadOutput,
    Source,
    StopReason,
    UserState,
    VelocityCommand,
    WheelCommand,
)
from intelligent_lead.navigation.control import ControlOutput
from intelligent_lead.navigation.look_back import LookBack, LookBackConfig
from intelligent_lead.navigation.safety import SafetyConfig, SafetyStatus
from intelligent_lead.runtime.system import GuideRobotSystem, SystemConfig

TICK = 0.05
LOST = frozenset({StopReason.USER_LOST})


@dataclass
class _Wrist:
    """Just what the look-back needs of a wrist estimator."""

    wrist_position: np.ndarray
    initialized: bool = True
    wrist_covariance: np.ndarray = field(default_factory=lambda: np.eye(3) * 1e-6)


def _system(wrist_lead: tuple[float, float, float]) -> GuideRobotSystem:
    config = SystemConfig(
        mode=DriveMode.GUIDE_DOG,
        waypoints=((3.0, 3.0),),
        safety=SafetyConfig(lead_base_offset=(-0.4, 0.0)),
    )
    system = GuideRobotSystem(config)
    system.lead = LeadPipeline(config.lead, estimator=_Wrist(np.array(wrist_lead)))  # type: ignore[arg-type]
    system._attached = True
    return system


def _lead(t: float, reason: GateReason = GateReason.NO_USER) -> LeadOutput:
    return LeadOutput(
        t=t, user_distance=math.nan, speed_command=0.0, turn_command=0.0, gate_open=False,
        reason=reason, state=UserState.NO_USER, fresh=frozenset({Source.ENCODERS}),
    )  # fmt: skip


def _stopped(t: float) -> ControlOutput:
    return ControlOutput(
        t=t, wheels=WheelCommand(t=t, left=0.0, right=0.0),
        velocity=VelocityCommand(t=t, linear=0.0, angular=0.0), mode=DriveMode.GUIDE_DOG,
        heading_error=math.nan, distance_error=math.nan, heading_reference=math.nan,
        user_speed=math.nan, blocked=False, idle=True,
    )  # fmt: skip


def _held(reasons: frozenset[StopReason] = LOST) -> SafetyStatus:
    return SafetyStatus(stop=bool(reasons), reasons=reasons, events=[], speed_limit=0.0)


def _run(
    system: GuideRobotSystem,
    seconds: float,
    reasons: frozenset[StopReason] = LOST,
    reason: GateReason = GateReason.NO_USER,
    t0: float = 0.0,
) -> list[float]:
    """Yaw rates commanded over ``seconds`` of ticks, the robot standing still."""
    rates = []
    for k in range(round(seconds / TICK)):
        t = t0 + k * TICK
        out = system._look_back(_stopped(t), _lead(t, reason), _held(reasons))
        rates.append(out.velocity.angular)
    return rates


@pytest.mark.parametrize(("x_right", "sign"), [(0.3, 1.0), (-0.3, -1.0)])
def test_turns_toward_the_hand_on_the_spot_after_standing_still(
    x_right: float, sign: float
) -> None:
    # hand behind and to the robot's right (lead_base +x): turning left (counter-clockwise)
    # swings the robot's rear, and the camera, to the right, toward the hand
    system = _system((x_right, -0.4, 0.2))
    delay = system.config.look_back.delay
    rates = _run(system, delay + 1.0)
    still = round(delay / TICK)
    assert rates[:still] == [0.0] * still  # the robot stops first
    assert math.copysign(1.0, rates[-1]) == sign
    out = system._look_back(_stopped(delay + 1.0), _lead(delay + 1.0), _held())
    assert out.velocity.linear == 0.0
    assert out.wheels.left == pytest.approx(-out.wheels.right)  # on the spot


def test_the_turn_ramps_up_from_standstill() -> None:
    system = _system((0.4, -0.3, 0.2))
    cfg = system.config.look_back
    rates = np.abs(_run(system, cfg.delay + 2.0))
    assert np.max(np.diff(rates)) <= cfg.angular_accel * TICK + 1e-12
    assert np.max(rates) == pytest.approx(cfg.rate)


@pytest.mark.parametrize(
    "reasons",
    [
        frozenset({StopReason.USER_LOST, StopReason.OPERATOR}),
        frozenset({StopReason.USER_LOST, StopReason.SENSOR_STALE}),
        frozenset({StopReason.USER_LOST, StopReason.LEAD_RELEASED}),
        frozenset(),
    ],
)
def test_no_turn_while_another_stop_holds_the_robot(reasons: frozenset[StopReason]) -> None:
    assert set(_run(_system((0.4, -0.3, 0.2)), 3.0, reasons)) == {0.0}


def test_a_turn_on_the_spot_is_allowed_beside_an_obstacle() -> None:
    reasons = frozenset({StopReason.USER_LOST, StopReason.OBSTACLE_IN_STOP_ZONE})
    assert max(_run(_system((0.4, -0.3, 0.2)), 3.0, reasons)) > 0.0


def test_no_turn_when_the_hand_is_behind_or_the_lead_released() -> None:
    assert set(_run(_system((0.0, -0.5, 0.2)), 3.0)) == {0.0}
    system = _system((0.4, -0.3, 0.2))
    assert set(_run(system, 3.0, reason=GateReason.LEAD_RELEASED)) == {0.0}
    system._attached = False
    assert set(_run(system, 3.0)) == {0.0}


def test_no_turn_while_the_robot_still_moves() -> None:
    system = _system((0.4, -0.3, 0.2))
    system._velocity = (0.1, 0.0)
    assert set(_run(system, 3.0)) == {0.0}


@settings(max_examples=40, deadline=None)
@given(
    hand=st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, -0.05), st.floats(0.0, 0.3)),
    rate=st.floats(0.05, 1.0),
)
def test_one_bounded_look_per_loss_when_the_encoders_do_not_follow(
    hand: tuple[float, float, float], rate: float
) -> None:
    # the hand's reading never changes as the robot turns (a stuck or repeating board):
    # the look turns at most the bearing error at its start plus the tolerance, then stops
    system = _system(hand)
    system.look_back = LookBack(LookBackConfig(rate=rate))
    cfg = system.look_back.config
    wx, wy, _ = hand
    error = abs(math.remainder(math.atan2(-wx, -0.4 + wy) - math.pi, 2 * math.pi))
    rates = np.array(_run(system, 30.0))
    turned = float(np.sum(np.abs(rates)) * TICK)
    assert turned <= min(math.pi, error + cfg.tolerance) + rate * TICK + 1e-9
    tail = round(2.0 / TICK)
    assert np.all(rates[-tail:] == 0.0)  # it stays still afterwards
    if error >= cfg.tolerance:
        assert turned > 0.0
    # the user is found, then lost again: a new look
    found = LeadOutput(
        t=30.0, user_distance=0.8, speed_command=0.0, turn_command=0.0, gate_open=True,
        reason=GateReason.OPEN, state=UserState.TRACKING, fresh=frozenset({Source.ENCODERS}),
    )  # fmt: skip
    system._look_back(_stopped(30.0), found, _held(frozenset()))
    again = np.array(_run(system, 5.0, t0=30.05))
    assert (np.max(np.abs(again)) > 0.0) == (error >= cfg.tolerance)


@pytest.mark.parametrize("name", ["rate", "tolerance", "delay", "angular_accel"])
def test_bad_parameters_are_refused(name: str) -> None:
    with pytest.raises(ConfigurationError):
        LookBackConfig(**{name: -1.0})
    with pytest.raises(ConfigurationError):
        LookBackConfig(**{name: math.nan})
