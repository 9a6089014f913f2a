"""Sources and sinks around :class:`~intelligent_lead.runtime.system.GuideRobotSystem`.

The control loop is the same whatever feeds it:

* :func:`run_closed_loop` — a :class:`Plant` (the simulator, or live devices plus the wheel
  servo) produces messages up to each control tick and takes the wheel command back;
* :func:`replay` — recorded messages are handed over in time order and the control ticks
  fall at the same instants as in the recording, so a simulated run replays exactly.

Control ticks are at ``k · period`` on an integer-nanosecond grid (``tick_ns / 1e9``), the
same rounding the simulator's clock and a ROS bag use. At a tick, every message stamped at
or before it has been handled, nothing later.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Protocol

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import CONTROL_RATE_HZ, InputMessage, WheelCommand
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord

__all__ = ["ControlClock", "LoopHooks", "Plant", "replay", "run_closed_loop"]


class Plant(Protocol):
    """What the system drives: the simulator, or real sensors plus the wheel servo."""

    def advance(self, until: float) -> list[InputMessage]:
        """Produce every sensor message stamped up to ``until`` (s)."""
        ...

    def apply(self, command: WheelCommand) -> None:
        """Hold the wheel set-points until the next call."""
        ...


@dataclass(frozen=True, slots=True)
class ControlClock:
    """Control ticks at ``k / rate_hz`` on an integer-nanosecond grid."""

    rate_hz: float = CONTROL_RATE_HZ
    _period_ns: tuple[int, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ConfigurationError(f"control rate must be positive, got {self.rate_hz}")
        # the period's exact fraction of a nanosecond, as integers: the log asks for a
        # tick's time with every message
        period = Fraction(1_000_000_000) / Fraction(str(self.rate_hz))
        object.__setattr__(self, "_period_ns", (period.numerator, period.denominator))

    def tick(self, k: int) -> float:
        """Time of tick ``k``, s: ``⌊k · period⌋`` ns."""
        num, den = self._period_ns
        return (k * num // den) / 1e9

    def ticks(self, duration: float) -> Iterator[float]:
        """Ticks 1, 2, … up to ``duration`` (s)."""
        k = 1
        while (t := self.tick(k)) <= duration + 1e-12:
            yield t
            k += 1


@dataclass(frozen=True, slots=True)
class LoopHooks:
    """Optional callbacks of a loop (logging, truth recording, progress, early stop).

    Attributes:
        on_tick: the time of each control tick, before its inputs are handed over.
        on_message: every input message, before the system sees it.
        on_step: every control tick's record, after the command was applied.
        should_stop: asked after every tick; True ends the loop.
    """

    on_tick: Callable[[float], None] | None = None
    on_message: Callable[[InputMessage], None] | None = None
    on_step: Callable[[StepRecord], None] | None = None
    should_stop: Callable[[StepRecord], bool] | None = None


def run_closed_loop(
    plant: Plant,
    system: GuideRobotSystem,
    duration: float,
    clock: ControlClock | None = None,
    hooks: LoopHooks | None = None,
    ticks: Iterable[float] | None = None,
    *,
    keep_records: bool = True,
) -> list[StepRecord]:
    """Drive ``plant`` with ``system`` for up to ``duration`` seconds; the tick records.

    ``ticks`` (increasing times, s) replaces ``clock``'s ticks: a live plant's, which skip
    ticks the loop fell behind on, and a log's, which repeat them. ``keep_records=False``
    returns an empty list (a long replay hands the records to ``hooks.on_step`` only).
    """
    clock = clock or ControlClock()
    hooks = hooks or LoopHooks()
    records: list[StepRecord] = []
    for t in clock.ticks(duration) if ticks is None else ticks:
        if hooks.on_tick is not None:
            hooks.on_tick(t)
        for msg in plant.advance(t):
            if hooks.on_message is not None:
                hooks.on_message(msg)
            system.handle(msg)
        record = system.step(t)
        plant.apply(record.control.wheels)
        if keep_records:
            records.append(record)
        if hooks.on_step is not None:
            hooks.on_step(record)
        if hooks.should_stop is not None and hooks.should_stop(record):
            break
    return records


def replay(
    messages: Iterable[InputMessage],
    system: GuideRobotSystem,
    duration: float | None = None,
    clock: ControlClock | None = None,
    hooks: LoopHooks | None = None,
) -> list[StepRecord]:
    """Run ``system`` on recorded messages (time order); control ticks as when recorded.

    Args:
        messages: recorded sensor messages in time order.
        system: a freshly built system with the recording's configuration.
        duration: last tick time; None runs to the last message.
        clock: control rate of the recording.
        hooks: callbacks as for :func:`run_closed_loop`.
    """
    clock = clock or ControlClock()
    hooks = hooks or LoopHooks()
    records: list[StepRecord] = []
    it = iter(messages)
    pending: InputMessage | None = next(it, None)
    k = 1
    while True:
        t = clock.tick(k)
        if duration is not None and t > duration + 1e-12:
            break
        if duration is None and pending is None:
            break
        while pending is not None and pending.t <= t:
            if hooks.on_message is not None:
                hooks.on_message(pending)
            system.handle(pending)
            pending = next(it, None)
        record = system.step(t)
        records.append(record)
        if hooks.on_step is not None:
            hooks.on_step(record)
        if hooks.should_stop is not None and hooks.should_stop(record):
            break
        k += 1
    return records
