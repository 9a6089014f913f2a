"""``ilead ahrs``: CSV round trip on simulated data, and clear failures on bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from intelligent_lead.estimation.ahrs_sim import simulate_imu_csv
from intelligent_lead.geometry.quaternion import quat_angle_between


def test_round_trip(tmp_path: Path, app: typer.Typer) -> None:
    src = tmp_path / "imu.csv"
    sim = simulate_imu_csv(src, 20.0, np.random.default_rng(0))
    out = tmp_path / "att.csv"
    res = CliRunner().invoke(
        app, ["ahrs", str(src), "-o", str(out), "--estimate-bias", "--model", "thesis"]
    )
    assert res.exit_code == 0, res.output
    header = out.read_text().splitlines()[0]
    assert header == "t,qw,qx,qy,qz,roll,pitch,yaw"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (sim.t.size, 8)
    np.testing.assert_allclose(data[:, 0], sim.t)
    err = np.degrees(quat_angle_between(data[200:, 1:5], sim.q_true[200:]))
    assert float(np.sqrt(np.mean(err**2))) < 1.0


def test_enu_and_no_magnetometer(tmp_path: Path, app: typer.Typer) -> None:
    src = tmp_path / "imu.csv"
    simulate_imu_csv(src, 2.0, np.random.default_rng(1))
    lines = src.read_text().splitlines()
    cut = "\n".join(",".join(line.split(",")[:7]) for line in lines) + "\n"
    src.write_text(cut)
    out = tmp_path / "att.csv"
    res = CliRunner().invoke(app, ["ahrs", str(src), "-o", str(out), "--frame", "enu"])
    assert res.exit_code == 0, res.output
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape == (200, 8)


def test_nan_rows_skipped_and_counted(tmp_path: Path, app: typer.Typer) -> None:
    src = tmp_path / "imu.csv"
    simulate_imu_csv(src, 1.0, np.random.default_rng(2))
    lines = src.read_text().splitlines()
    parts = lines[10].split(",")
    parts[2] = "nan"
    lines[10] = ",".join(parts)
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "att.csv"
    res = CliRunner().invoke(app, ["ahrs", str(src), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "1 row(s) with NaN/inf skipped" in res.output
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape == (99, 8)


def test_missing_column_and_time_backwards(tmp_path: Path, app: typer.Typer) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t,gyr_x,gyr_y,acc_x,acc_y,acc_z\n0,0,0,0,0,-9.8\n")
    res = CliRunner().invoke(app, ["ahrs", str(bad), "-o", str(tmp_path / "o.csv")])
    assert res.exit_code == 2
    assert "missing column(s) gyr_z" in res.output
    back = tmp_path / "back.csv"
    back.write_text(
        "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,-9.8\n0.02,0,0,0,0,0,-9.8\n"
        "0.01,0,0,0,0,0,-9.8\n"
    )
    res = CliRunner().invoke(app, ["ahrs", str(back), "-o", str(tmp_path / "o.csv")])
    assert res.exit_code == 2
    assert "not strictly increasing" in res.output


def test_demo_writes_input_and_output(tmp_path: Path, app: typer.Typer) -> None:
    out = tmp_path / "att.csv"
    res = CliRunner().invoke(app, ["ahrs", "--demo", str(tmp_path / "imu.csv"), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "imu.csv").is_file()
    assert out.is_file()


def test_units_are_converted(tmp_path: Path, app: typer.Typer) -> None:
    """deg/s and g input give the same attitude as rad/s and m/s² (robust default model)."""
    src = tmp_path / "imu.csv"
    simulate_imu_csv(src, 5.0, np.random.default_rng(3))
    data = np.loadtxt(src, delimiter=",", skiprows=1)
    header = src.read_text().splitlines()[0]
    scaled = data.copy()
    scaled[:, 1:4] = np.degrees(scaled[:, 1:4])
    scaled[:, 4:7] /= 9.80665
    src2 = tmp_path / "imu_deg_g.csv"
    np.savetxt(src2, scaled, delimiter=",", header=header, comments="", fmt="%.12g")
    out1, out2 = tmp_path / "a.csv", tmp_path / "b.csv"
    assert CliRunner().invoke(app, ["ahrs", str(src), "-o", str(out1)]).exit_code == 0
    res = CliRunner().invoke(
        app, ["ahrs", str(src2), "-o", str(out2), "--gyro-unit", "deg/s", "--acc-unit", "g"]
    )
    assert res.exit_code == 0, res.output
    a = np.loadtxt(out1, delimiter=",", skiprows=1)
    b = np.loadtxt(out2, delimiter=",", skiprows=1)
    np.testing.assert_allclose(a[:, 1:5], b[:, 1:5], atol=1e-6)


@pytest.mark.parametrize(
    ("option", "value"),
    [("--gyro-unit", "rpm"), ("--acc-unit", "ft/s2"), ("--model", "kalman")],
)
def test_bad_choice_is_one_line_error(
    tmp_path: Path, app: typer.Typer, option: str, value: str
) -> None:
    src = tmp_path / "imu.csv"
    simulate_imu_csv(src, 0.5, np.random.default_rng(4))
    res = CliRunner().invoke(app, ["ahrs", str(src), "-o", str(tmp_path / "o.csv"), option, value])
    assert res.exit_code == 2
    assert res.output.strip().startswith("error: ")
    assert len(res.output.strip().splitlines()) == 1
