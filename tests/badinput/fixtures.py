"""Small valid inputs for the corpus (a bad case changes one thing about a good input)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def imu_csv(path: Path, rows: int = 40) -> Path:
    t = np.arange(rows) * 0.01
    lines = ["t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z"]
    lines += [f"{ti:.3f},0.01,0,0,0,0,-9.81" for ti in t]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def gps_csv(path: Path) -> Path:
    lines = ["t,lat,lon,height"] + [f"{k * 0.1:.1f},37.45,126.95,40" for k in range(5)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def lead_csv(path: Path) -> Path:
    cols = ["t"] + [f"{g}_{a}" for g in ("head", "left_shoulder", "right_shoulder", "torso",
                                         "wrist") for a in "xyz"]  # fmt: skip
    pts = [0.0, -1.0, 1.7, -0.2, -1.0, 1.45, 0.2, -1.0, 1.45, 0.0, -1.0, 1.1, 0.25, -0.5, 1.0]
    rows = [",".join([f"{k / 30:.4f}", *(f"{v:.3f}" for v in pts)]) for k in range(10)]
    path.write_text(",".join(cols) + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def map_yaml(folder: Path) -> Path:
    from intelligent_lead.navigation.maps import corridor_map, write_map_server

    write_map_server(corridor_map(), folder / "map.yaml")
    return folder / "map.yaml"


def small_log(folder: Path) -> Path:
    """A closed log of several chunks (flushed at every message), run metadata included."""
    from intelligent_lead.io.bag import LogWriter
    from intelligent_lead.messages import DriveMode, ImuSample, LaserScan
    from intelligent_lead.runtime.replay import RunMetadata, write_run_metadata
    from intelligent_lead.runtime.system import SystemConfig

    path = folder / "log"
    rng = np.random.default_rng(3)
    with LogWriter(path, flush_interval=0.0) as writer:
        write_run_metadata(
            writer,
            RunMetadata(config=SystemConfig(mode=DriveMode.MOBILE_JOYSTICK), control_rate_hz=20),
        )
        for k in range(12):
            writer.write(
                ImuSample(
                    t=k * 0.05,
                    angular_velocity=rng.normal(0, 0.01, 3),
                    specific_force=np.array([0.0, 0.0, 9.81]),
                )
            )
            writer.write(
                LaserScan(
                    t=k * 0.05,
                    angle_min=-math.pi / 2,
                    angle_increment=math.pi / 60,
                    range_min=0.1,
                    range_max=30.0,
                    ranges=rng.uniform(0.5, 5.0, 61),
                    scan_time=0.05,
                )
            )
    return path
