"""A host clock a test steps, and message sources that run on it (live-plant tests).

:class:`~intelligent_lead.runtime.live.LivePlant` paces the loop with an injected clock and
sleeper. :meth:`SteppedClock.sleep` moves the clock on, then waits (on the wall clock,
bounded) until every :class:`SteppedSource` has polled at the new time and its messages
are queued: what a device thread hands over at each tick is then fixed, however loaded
the machine, and the test takes no pacing time.
"""

from __future__ import annotations

import math
import threading
import time

from intelligent_lead.errors import DeviceError
from intelligent_lead.messages import InputMessage, WheelOdometry

CATCH_UP_S = 30.0
"""Wall-clock bound on a source catching up (a hung thread fails the test, never hangs it)."""


class SteppedClock:
    """Host clock, s; moves only in :meth:`sleep`.

    Args:
        start: initial time, s.
    """

    def __init__(self, start: float = 1000.0) -> None:
        self._t = start
        self.cond = threading.Condition()
        self._sources: list[SteppedSource] = []
        self.slept: list[float] = []
        """Every wait the plant asked for, s."""

    def now(self) -> float:
        """Current time, s."""
        with self.cond:
            return self._t

    def advance(self, dt: float) -> None:
        """Advance by ``dt`` s without waiting for the sources (before the run starts)."""
        with self.cond:
            self._t += dt
            self.cond.notify_all()

    def register(self, source: SteppedSource) -> None:
        """Wait for ``source`` in each :meth:`sleep`."""
        self._sources.append(source)

    def sleep(self, dt: float) -> None:
        """Advance by ``dt`` s; return once every source has caught up."""
        deadline = time.monotonic() + CATCH_UP_S
        with self.cond:
            self.slept.append(dt)
            self._t += dt
            target = self._t
            self.cond.notify_all()
            # re-checked every few ms too: a failed source's thread ends without a notify
            while not all(s.caught_up(target) for s in self._sources):
                if time.monotonic() > deadline:
                    raise AssertionError(f"a stepped source did not catch up with t = {target}")
                self.cond.wait(0.005)


class SteppedSource:
    """A device producing one message every ``period`` s of a :class:`SteppedClock`.

    A poll sees the clock's time and returns the messages produced up to it (one every
    ``period`` s from creation), stamped at their production times; the next poll marks
    them handed on (the plant's reader thread queues a poll's messages before it polls
    again). A failed source has caught up once its reader thread has ended (the thread
    records the error before it ends).

    Args:
        clock: the clock.
        period: production period, s.
        fail_after: a poll this long after creation raises DeviceError (0: never).
        backlog: messages decoded before the run (stamped at creation).
    """

    def __init__(
        self, clock: SteppedClock, period: float = 0.01, fail_after: float = 0.0, backlog: int = 0
    ) -> None:
        self.clock = clock
        self.period = period
        self.fail_after = fail_after
        self.created = clock.now()
        self.closed = False
        self.failed = False
        self.polls = 0
        self._thread: threading.Thread | None = None
        self._next = self.created + period
        self._seen = -math.inf
        self._drained = -math.inf
        self._backlog: list[InputMessage] = [
            WheelOdometry(t=self.created, left=0.0, right=0.0)
        ] * backlog
        clock.register(self)

    def caught_up(self, target: float) -> bool:
        """Whether the messages up to ``target`` are queued (or this source is done)."""
        if self.failed:
            return self._thread is None or not self._thread.is_alive()
        return self.closed or self._drained >= target

    def make(self, t: float) -> InputMessage:
        """The message produced at ``t``."""
        return WheelOdometry(t=t, left=0.1, right=0.2)

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        cond = self.clock.cond
        with cond:
            self.polls += 1
            self._thread = threading.current_thread()
            self._drained = self._seen
            cond.notify_all()
            if self._drained >= self.clock.now():  # nothing new: wait for the clock
                cond.wait_for(lambda: self.clock._t > self._seen, timeout or 0.0)
            now = self.clock._t
            self._seen = now
            if self.fail_after and now - self.created > self.fail_after:
                self.failed = True
                cond.notify_all()
                raise DeviceError("fake: cable pulled")
            if self._backlog:
                backlog, self._backlog = self._backlog, []
                return backlog
            out: list[InputMessage] = []
            while self._next <= now + 1e-12:
                out.append(self.make(self._next))
                self._next += self.period
            return out

    def close(self) -> None:
        with self.clock.cond:
            self.closed = True
            self.clock.cond.notify_all()
