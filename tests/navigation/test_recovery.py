"""Recovery manoeuvre: back up when the floor behind is clear, then rotate to the path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.messages import Pose2D
from intelligent_lead.navigation.occupancy import OccupancyGrid, inflate
from intelligent_lead.navigation.recovery import (
    Recovery,
    RecoveryConfig,
    RecoveryPhase,
    rear_is_clear,
)


def _room() -> OccupancyGrid:
    occ = np.zeros((60, 60), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return OccupancyGrid(occ, 0.05)


def test_rear_clear_in_the_open_and_not_against_a_wall() -> None:
    grid = inflate(_room(), 0.25)
    assert rear_is_clear(grid, Pose2D(0.0, 1.5, 1.5, 0.0), 0.3)
    # 0.4 m from the west wall facing east: backing 0.3 m leaves 0.1 m < 0.25 m
    assert not rear_is_clear(grid, Pose2D(0.0, 0.45, 1.5, 0.0), 0.3)
    assert rear_is_clear(grid, Pose2D(0.0, 0.45, 1.5, math.pi), 0.3)  # facing the wall


def _drive(rec: Recovery, pose: Pose2D, dt: float = 0.05) -> list[tuple[float, float]]:
    """Integrate the commands (unicycle) until the manoeuvre ends; the commands given."""
    out = []
    t = pose.t
    while True:
        cmd = rec.command(t, pose)
        if cmd is None:
            return out
        out.append(cmd)
        v, w = cmd
        yaw = pose.yaw + w * dt
        pose = Pose2D(
            t + dt, pose.x + v * math.cos(pose.yaw) * dt, pose.y + v * math.sin(pose.yaw) * dt, yaw
        )
        t += dt
        assert t < 20.0


def test_manoeuvre_backs_up_then_rotates_to_the_path() -> None:
    cfg = RecoveryConfig(back_up_distance=0.3, back_up_speed=0.15, rotate_rate=0.8)
    rec = Recovery(cfg, _room(), 0.2)
    rec.start(0.0, Pose2D(0.0, 1.5, 1.5, 0.0), face=math.pi / 2)
    assert rec.phase is RecoveryPhase.BACK_UP
    cmds = _drive(rec, Pose2D(0.0, 1.5, 1.5, 0.0))
    back = [c for c in cmds if c[0] < 0]
    turn = [c for c in cmds if c[1] != 0]
    # 0.3 m at 0.15 m/s in 0.05 s steps: 40 steps; then π/2 − 10° at 0.8 rad/s
    assert len(back) == pytest.approx(40, abs=1)
    assert all(c == (0.0, 0.8) for c in turn)
    assert len(turn) * 0.05 * 0.8 == pytest.approx(math.pi / 2 - math.radians(10), abs=0.05)
    assert not rec.active
    assert rec.count == 1


def test_manoeuvre_skips_backing_into_a_wall() -> None:
    rec = Recovery(RecoveryConfig(), _room(), 0.2)
    rec.start(0.0, Pose2D(0.0, 0.4, 1.5, 0.0), face=-math.pi / 2)
    assert rec.phase is RecoveryPhase.ROTATE
    cmds = _drive(rec, Pose2D(0.0, 0.4, 1.5, 0.0))
    assert all(v == 0.0 and w < 0 for v, w in cmds)
