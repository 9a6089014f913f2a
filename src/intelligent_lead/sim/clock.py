"""Deterministic multi-rate scheduler for the simulator.

Sensors and loops run at 250 Hz (encoders, IMU), 100 Hz, 40 Hz (laser), 30 Hz (skeleton)
and 10 Hz (landmarks). Accumulating ``t += 1/rate`` in floating point drifts and makes
coincident ticks of different tasks fall in an order that depends on rounding. Here each
task's k-th event is computed from ``k`` exactly in integer nanoseconds:

    tick_k = phase_ns + floor(k · 10⁹ · den / num),   rate = num / den (a Fraction)

so events never drift (the error is below 1 ns at any k) and ties are broken by
registration order. :func:`paced` optionally releases events in step with a wall clock
(speed factor) for a live monitor.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from fractions import Fraction

from intelligent_lead.errors import ConfigurationError, InvalidInputError

__all__ = ["NS_PER_S", "Event", "Scheduler", "Task", "paced"]

NS_PER_S = 1_000_000_000


@dataclass(frozen=True, slots=True)
class Task:
    """A periodic task: its name, rate (Hz) and phase offset (s) of the first event."""

    name: str
    rate_hz: float
    phase: float = 0.0


@dataclass(frozen=True, slots=True, order=True)
class Event:
    """One due event: integer time (ns), the task's registration index, and the task."""

    tick_ns: int
    order: int
    task: Task
    index: int

    @property
    def t(self) -> float:
        """Event time, s."""
        return self.tick_ns / NS_PER_S


class Scheduler:
    """Registers periodic tasks and yields their events in time order."""

    def __init__(self) -> None:
        self._tasks: list[Task] = []
        self._period: list[Fraction] = []
        # the period as an integer ratio num/den ns: floor(k · num / den) in integers is
        # the Fraction's floor exactly, at a fraction of its cost per event
        self._period_nd: list[tuple[int, int]] = []
        self._phase_ns: list[int] = []
        self._heap: list[tuple[int, int, int]] = []  # (tick_ns, order, k)

    @property
    def tasks(self) -> tuple[Task, ...]:
        """Registered tasks in registration order."""
        return tuple(self._tasks)

    def add(self, name: str, rate_hz: float, phase: float = 0.0) -> Task:
        """Register a task; its events are at ``phase + k / rate_hz`` for k = 0, 1, ...

        Rates are taken as exact decimal fractions (``Fraction(str(rate_hz))``), so 30 Hz
        is exactly 30 and 33.3 Hz exactly 333/10.
        """
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ConfigurationError(f"task {name!r}: rate must be positive, got {rate_hz}")
        if not (math.isfinite(phase) and phase >= 0):
            raise ConfigurationError(f"task {name!r}: phase must be ≥ 0, got {phase}")
        if any(t.name == name for t in self._tasks):
            raise ConfigurationError(f"task {name!r} is already registered")
        task = Task(name, float(rate_hz), float(phase))
        order = len(self._tasks)
        self._tasks.append(task)
        period = NS_PER_S / Fraction(str(rate_hz))
        self._period.append(period)
        self._period_nd.append((period.numerator, period.denominator))
        phase_ns = round(Fraction(str(phase)) * NS_PER_S)
        self._phase_ns.append(phase_ns)
        heapq.heappush(self._heap, (phase_ns, order, 0))
        return task

    def _tick(self, order: int, k: int) -> int:
        num, den = self._period_nd[order]
        return self._phase_ns[order] + (k * num) // den

    def next_events(self, until: float) -> Iterator[Event]:
        """Events with ``t ≤ until`` (s) in time order, ties by registration order.

        The scheduler remembers where it stopped: a later call continues from there.
        """
        if not math.isfinite(until):
            raise InvalidInputError(f"until must be finite, got {until}")
        limit = math.floor(Fraction(str(until)) * NS_PER_S)
        heap = self._heap
        while heap and heap[0][0] <= limit:
            tick, order, k = heap[0]
            num, den = self._period_nd[order]
            heapq.heapreplace(heap, (self._phase_ns[order] + ((k + 1) * num) // den, order, k + 1))
            yield Event(tick, order, self._tasks[order], k)


def paced(
    events: Iterable[Event],
    speed: float = 1.0,
    *,
    monotonic: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> Iterator[Event]:
    """Release ``events`` no earlier than their simulated time divided by ``speed``.

    Args:
        events: events in time order.
        speed: simulated seconds per wall-clock second (> 0); 2.0 runs twice as fast.
        monotonic: wall clock, s (injected for tests).
        sleep: sleeper, s (injected for tests).
    """
    if not (math.isfinite(speed) and speed > 0):
        raise ConfigurationError(f"speed must be positive, got {speed}")
    start_wall = monotonic()
    start_sim: float | None = None
    for event in events:
        if start_sim is None:
            start_sim = event.t
        due = start_wall + (event.t - start_sim) / speed
        wait = due - monotonic()
        if wait > 0:
            sleep(wait)
        yield event
