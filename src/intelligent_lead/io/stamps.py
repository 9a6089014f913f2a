"""Per-topic statistics of message stamps in constant memory (``ilead log info``)."""

from __future__ import annotations

__all__ = ["StampStats"]


class StampStats:
    """Running count, first and last stamp, and largest forward step of one topic.

    Constant memory however long the log: the largest gap is the largest step forward of
    the newest stamp (the largest gap between consecutive stamps of a topic in time
    order); an older stamp only counts in ``out_of_order`` and moves ``first``.
    """

    __slots__ = ("count", "first", "last", "max_gap", "out_of_order")

    def __init__(self, stamp: float) -> None:
        self.count = 1
        self.first = stamp
        self.last = stamp
        self.max_gap = 0.0
        self.out_of_order = 0

    def add(self, stamp: float) -> None:
        """Count one more stamp, s."""
        self.count += 1
        if stamp >= self.last:
            self.max_gap = max(self.max_gap, stamp - self.last)
            self.last = stamp
        else:
            self.out_of_order += 1
            self.first = min(self.first, stamp)
