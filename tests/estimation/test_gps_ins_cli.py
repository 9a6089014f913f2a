"""End-to-end tests of ``ilead gps-ins`` and its offline runner on simulated logs."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from intelligent_lead.cli import gps_ins_cmd
from intelligent_lead.cli.main import app
from intelligent_lead.errors import InvalidInputError
from intelligent_lead.estimation.gps_ins import GpsInsConfig, ImuNoise, InsState
from intelligent_lead.estimation.gps_ins_run import (
    AlignmentConfig,
    magnetic_heading,
    run_gps_ins,
)
from intelligent_lead.geometry.geodesy import llh_to_ned
from intelligent_lead.geometry.rotations import euler_to_quat, quat_to_dcm, quat_to_euler
from tests.estimation.ins_sim import GpsErrorModel, InsRun, VehicleMotion, simulate_ins

LLH0 = np.array([math.radians(37.45), math.radians(126.95), 40.0])
YAW = 0.6


@pytest.fixture(scope="module")
def run() -> InsRun:
    rng = np.random.default_rng(7)
    truth0 = InsState(LLH0, np.zeros(3), euler_to_quat(0.01, -0.02, YAW))
    motion = VehicleMotion(cruise_speed=5.0, static_time=5.0)
    return simulate_ins(truth0, motion, 60.0, 10.0, ImuNoise(), GpsErrorModel(), rng)


def _write_logs(tmp_path: Path, run: InsRun, *, mag: bool) -> tuple[Path, Path]:
    imu = tmp_path / "imu.csv"
    gps = tmp_path / "gps.csv"
    cols = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z" + (",mag_x,mag_y,mag_z" if mag else "")
    lines = [cols]
    field = np.array([0.6, 0.0, 0.8])  # dipping field, magnetic north = true north here
    for k in range(1, run.t.size):
        row = [run.t[k], *run.gyro[k], *run.accel[k]]
        if mag:
            row += list(quat_to_dcm(run.truth[k].attitude) @ field)
        lines.append(",".join(f"{v:.12g}" for v in row))
    imu.write_text("\n".join(lines) + "\n")
    g = ["t,lat,lon,height,v_n,v_e,v_d,dop"]
    for fx in run.fixes:
        assert fx.velocity_ned is not None
        g.append(
            f"{fx.t},{math.degrees(fx.latitude):.10f},{math.degrees(fx.longitude):.10f},"
            f"{fx.height:.4f},{fx.velocity_ned[0]},{fx.velocity_ned[1]},{fx.velocity_ned[2]},1.2"
        )
    gps.write_text("\n".join(g) + "\n")
    return imu, gps


def test_cli_tracks_the_simulated_vehicle(tmp_path: Path, run: InsRun) -> None:
    imu, gps = _write_logs(tmp_path, run, mag=True)
    out = tmp_path / "out.csv"
    result = CliRunner().invoke(app, ["gps-ins", str(imu), str(gps), "-o", str(out)])
    assert result.exit_code == 0, result.output
    header = out.read_text().splitlines()[0].split(",")
    assert header == list(gps_ins_cmd.OUTPUT_COLUMNS)
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    last = data[-1]
    truth = run.truth[-1]
    est = np.array([math.radians(last[1]), math.radians(last[2]), last[3]])
    err = llh_to_ned(est, truth.llh)
    # GPS noise 1.5 m / 3 m, filtered: a few metres at most.
    assert np.linalg.norm(err[:2]) < 3.0
    np.testing.assert_allclose(last[4:7], truth.velocity, atol=0.3)
    yaw = float(quat_to_euler(truth.attitude)[2])
    assert abs(math.remainder(last[9] - yaw, 2 * math.pi)) < 0.03
    assert np.all(data[:, 10:13] > 0)


def test_runner_without_magnetometer_uses_given_yaw(run: InsRun) -> None:
    track = run_gps_ins(
        run.t,
        run.gyro,
        run.accel,
        run.fixes,
        GpsInsConfig(imu=ImuNoise()),
        AlignmentConfig(duration=1.0, yaw=YAW + 0.05, yaw_std=0.1),
        decimate=10,
    )
    assert track.t.size == pytest.approx((run.t.size - 1) / 10, abs=1)
    yaw = float(quat_to_euler(run.truth[-1].attitude)[2])
    assert abs(math.remainder(track.euler[-1, 2] - yaw, 2 * math.pi)) < 0.03
    assert track.stats.accepted["gps"] == len(run.fixes) - 1


def test_magnetic_heading_level_and_tilted() -> None:
    field = np.array([0.6, 0.0, 0.8])
    for roll, pitch, yaw in [(0.0, 0.0, 1.0), (0.2, -0.1, -2.0)]:
        h_b = quat_to_dcm(euler_to_quat(roll, pitch, yaw)) @ field
        assert magnetic_heading(h_b, roll, pitch) == pytest.approx(yaw, abs=1e-12)


@pytest.mark.parametrize(
    ("imu_text", "gps_text", "message"),
    [
        ("t,gyr_x,gyr_y,acc_x,acc_y,acc_z\n0,0,0,0,0,-9.8\n", None, "missing column.*gyr_z"),
        (
            "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n1,0,x,0,0,0,-9.8\n0,0,0,0,0,0,nan\n",
            None,
            r"imu.csv:2: gyr_y = 'x' is not a number \(every one of the 2 data row",
        ),
        (None, "t,lat,lon\n0,37,127\n", "missing column.*height"),
        (None, "t,lat,lon,height\n0,37,127,nan\n", r"gps.csv:2: height = 'nan' is not finite"),
        (None, "t,lat,lon,height\n0,95,127,10\n", r"gps.csv:2: lat/lon out of range"),
    ],
)
def test_cli_bad_input_exits_2(
    tmp_path: Path, imu_text: str | None, gps_text: str | None, message: str
) -> None:
    imu = tmp_path / "imu.csv"
    gps = tmp_path / "gps.csv"
    imu.write_text(imu_text or "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,-9.8\n")
    gps.write_text(gps_text or "t,lat,lon,height\n0,37,127,10\n")
    result = CliRunner().invoke(app, ["gps-ins", str(imu), str(gps), "-o", str(tmp_path / "o.csv")])
    assert result.exit_code == 2
    assert re.search(message, result.output), result.output


def test_runner_rejects_logs_without_usable_fix(run: InsRun) -> None:
    with pytest.raises(InvalidInputError, match="DOP"):
        run_gps_ins(
            run.t,
            run.gyro,
            run.accel,
            [],
            GpsInsConfig(),
            AlignmentConfig(),
        )
