"""Gap-aware VFH+: a second look with a smaller safety distance when the way on is closed.

VFH+ enlarges every cell by ``r_{r+s}`` = robot radius + safety distance (VFH+ eq. 4). A
straight ray is free only when it passes every cell centre of the window by ``r_{r+s}``;
with 0.1 m cells and 5° sectors that closes gaps the robot fits through with room to
spare: the thesis's 0.8 m robot in the 1.3 m gap between a cylinder and a desk (experiment
5.2) sees no valley toward its target, while a near-target candidate (see
:meth:`VFHPlus.evaluate`) appears and disappears as the scan window turns with the robot,
and the choice flips between the target and a wide valley behind it: the robot turns on
the spot for a minute.

:class:`GapAwareVFH` keeps the thesis's VFH+ decision whenever it offers a straight run to
the target. Otherwise it evaluates the same certainty grid once more with the enlargement
``robot radius + gap_safety_distance`` (the valley width tied to the gap the robot's body
actually needs) and takes that decision when it costs less (eq. 10: nearer the target).
Once taken, the gap decision is kept (hysteresis) until the full enlargement opens a free
run to the target again or the gap look finds no direction at all, so the choice cannot
flip between the two views every tick. The speed reduction of the gap decision uses the
measured clearance ahead (VFH's distance factor), so the robot slows in the gap.
"""

from __future__ import annotations

import math
from dataclasses import replace

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.navigation.vfh import (
    VFHConfig,
    VFHPlus,
    VFHResult,
    window_geometry,
)

__all__ = ["GapAwareVFH", "make_vfh"]


def _best_cost(result: VFHResult) -> float:
    return min((c.cost for c in result.candidates), default=math.inf)


def _free_run_to_target(result: VFHResult) -> bool:
    """True when the target sector is free in the full masked histogram (a straight run
    to the target, not only the near-target view of :meth:`VFHPlus.evaluate`)."""
    n = result.masked.size
    k = round(result.target_direction / (2.0 * math.pi / n)) % n
    return result.chosen is not None and not bool(result.masked[k])


class GapAwareVFH(VFHPlus):
    """VFH+ with a gap-aware second evaluation (see the module docstring).

    Args:
        config: parameters; ``gap_safety_distance`` must be set.
    """

    def __init__(self, config: VFHConfig) -> None:
        super().__init__(config)
        if config.gap_safety_distance is None:
            raise ConfigurationError("GapAwareVFH needs gap_safety_distance")
        self._full_config = config
        self._full_geometry = self.geometry
        self._gap_config = replace(
            config, safety_distance=config.gap_safety_distance, gap_safety_distance=None
        )
        self._gap_geometry = window_geometry(self._gap_config)
        self._gap_binary = self._binary.copy()
        self._in_gap = False

    def reset(self) -> None:
        """Forget the grid, both hysteresis states and the previous choice."""
        super().reset()
        self._gap_binary[:] = False
        self._in_gap = False

    @property
    def in_gap(self) -> bool:
        """True while the gap-aware decision is the one in use."""
        return self._in_gap

    def evaluate(
        self,
        t: float,
        heading: float,
        target_direction: float,
        speed: float,
        target_distance: float = math.inf,
    ) -> VFHResult:
        """One decision: VFH+ with the full enlargement, or the gap look (module docstring)."""
        full = super().evaluate(t, heading, target_direction, speed, target_distance)
        full_previous = self._previous
        if _free_run_to_target(full):
            self._in_gap = False
            return full
        full_binary = self._binary
        self.config, self.geometry, self._binary = (
            self._gap_config,
            self._gap_geometry,
            self._gap_binary,
        )
        try:
            gap = super().evaluate(t, heading, target_direction, speed, target_distance)
        finally:
            self._gap_binary = self._binary
            self.config, self.geometry, self._binary = (
                self._full_config,
                self._full_geometry,
                full_binary,
            )
        if gap.chosen is None:
            self._in_gap = False
        elif self._in_gap or full.chosen is None or _best_cost(gap) < _best_cost(full):
            self._in_gap = True
        if self._in_gap:
            return gap
        self._previous = full_previous
        return full


def make_vfh(config: VFHConfig) -> VFHPlus:
    """The thesis's VFH+, or :class:`GapAwareVFH` when ``config.gap_safety_distance`` is set."""
    if config.gap_safety_distance is None:
        return VFHPlus(config)
    return GapAwareVFH(config)
