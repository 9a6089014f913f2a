"""Well-formed files that say something impossible, each found escaping an earlier corpus.

Sweep specs with a table where a list belongs (and so on), special parameters outside
their domain, fault timings beyond a day; CSV headers naming a column twice; ``--demo``
with an input (the demo overwrote it); IMU rows beyond physical range or with a dead
magnetometer in ``gps-ins``; a GPS log on another clock; map origins and resolutions no
map has, P2 pixels that are not grey levels.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.badinput import fixtures
from tests.badinput.conftest import _invoke, expect_bad_input

BASE_SPEC = 'experiment = "guide-dog"\nduration = 0.5\n'
SPECS = {
    "grid_not_a_table": ("grid = 3\n", "[grid]"),
    "random_a_list": ("random = [1]\n", "[random]"),
    "random_a_string": ('random = "x"\n', "[random]"),
    "fault_params_not_tables": ("[faults]\nparams = {laser_dropout = 1}\n", "faults.params"),
    "fault_per_run_bool": ("[faults]\nper_run = true\n", "faults.per_run"),
    "fault_start_negative": ("[faults]\nstart = {uniform = [-1e308, -1e300]}\n", "faults.start"),
    "fault_duration_huge": ("[faults]\nduration = {uniform = [1e300, 1e308]}\n", "faults.duration"),
    "fault_start_normal_mean": ("[faults]\nstart = {normal = [1e9, 1]}\n", "faults.start"),
    "scenario_a_number": ("scenario = 5\n", "scenario"),
    "scenario_missing": ('scenario = "/no/such/scenario.toml"\n', "scenario"),
    "name_a_number": ("name = 5\n", "name"),
    "name_a_path": ('name = "../../elsewhere/x"\n', "name"),
    "description_a_table": ("description = {a = 1}\n", "description"),
    "obstacle_count_huge": ('[grid]\n"obstacles.count" = [1e9]\n', "obstacles.count"),
    "obstacle_count_fraction": ('[grid]\n"obstacles.count" = [1.5]\n', "obstacles.count"),
    "obstacle_count_text": ('[grid]\n"obstacles.count" = ["x"]\n', "obstacles.count"),
    "obstacle_count_uniform": (
        '[random]\n"obstacles.count" = {uniform = [0, 1e9]}\n',
        "obstacles.count",
    ),
    "obstacle_radius_negative": ('[grid]\n"obstacles.radius" = [-1.0]\n', "obstacles.radius"),
    "noise_scale_negative": ('[grid]\n"sensors.noise_scale" = [-1.0]\n', "noise_scale"),
    "noise_scale_normal": (
        '[random]\n"sensors.noise_scale" = {normal = [-1, 0.1]}\n',
        "noise_scale",
    ),
    "noise_scale_choice": (
        '[random]\n"sensors.noise_scale" = {choice = [1.0, -2.0]}\n',
        "noise_scale",
    ),
    "roughness_huge": ('[grid]\n"terrain.roughness" = [1e308]\n', "terrain.roughness"),
}


@pytest.mark.timeout(60)
@pytest.mark.parametrize("case", sorted(SPECS))
def test_bad_sweep_spec(case: str, tmp_path: Path) -> None:
    body, key = SPECS[case]
    spec = tmp_path / "spec.toml"
    spec.write_text(BASE_SPEC + body, encoding="utf-8")
    out = tmp_path / "r.sqlite"
    argv = ["sweep", str(spec), "--out", str(out), "--quiet", "--workers", "1"]
    expect_bad_input(argv, [spec], names=[key], seconds=10)
    assert not out.exists(), "a refused spec must not leave a results file"


def test_boolean_sweep_duration(tmp_path: Path) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text('experiment = "guide-dog"\nduration = true\n', encoding="utf-8")
    argv = ["sweep", str(spec), "--out", str(tmp_path / "r.sqlite"), "--quiet"]
    expect_bad_input(argv, [spec], names=["duration"], seconds=10)


@pytest.mark.timeout(60)
def test_a_full_room_stops_the_obstacle_placement() -> None:
    """Rejection sampling of obstacles that cannot fit used to loop for ever."""
    from intelligent_lead.errors import ConfigurationError
    from intelligent_lead.studies.runner import random_cylinders

    start = time.perf_counter()
    with pytest.raises(ConfigurationError, match="cannot place 60 obstacles"):
        random_cylinders("guide_dog", 60, 2.0, np.random.default_rng(0))
    assert time.perf_counter() - start < 30


IMU_HEADER = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z"


def _imu(path: Path, header: str, row: str, rows: int = 40, dt: float = 0.01) -> Path:
    lines = [header] + [row.replace("T", f"{k * dt:.6g}") for k in range(rows)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


IMU_FILES = {
    "repeated_t": ("t,t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z", "T,T,0,0,0,0,0,-9.81", "repeated"),
    "repeated_gyr_x": (
        "t,gyr_x,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z",
        "T,5,0,0,0,0,0,-9.81",
        "gyr_x (columns 2, 3)",
    ),
    "gyro_1e308": (IMU_HEADER, "T,1e308,0,0,0,0,-9.81", "imu.csv"),
    "dead_magnetometer": (IMU_HEADER + ",mag_x,mag_y,mag_z", "T,0,0,0,0,0,-9.81,0,0,0", "imu.csv"),
    "magnetometer_1e300": (
        IMU_HEADER + ",mag_x,mag_y,mag_z",
        "T,0,0,0,0,0,-9.81,1e300,1e300,1e300",
        "imu.csv",
    ),
}


@pytest.mark.parametrize("command", ["ahrs", "gps-ins"])
@pytest.mark.parametrize("case", sorted(IMU_FILES))
def test_bad_imu_file(case: str, command: str, tmp_path: Path) -> None:
    header, row, name = IMU_FILES[case]
    imu = _imu(tmp_path / "imu.csv", header, row)
    gps = fixtures.gps_csv(tmp_path / "gps.csv")
    out = str(tmp_path / "o.csv")
    argv = (
        ["ahrs", str(imu), "-o", out]
        if command == "ahrs"
        else ["gps-ins", str(imu), str(gps), "-o", out]
    )
    expect_bad_input(argv, [imu, gps], names=[name])


def test_gps_ins_clock_jump_is_a_bad_row(tmp_path: Path) -> None:
    imu = _imu(tmp_path / "imu.csv", IMU_HEADER, "T,0,0,0,0,0,-9.81", rows=150)
    lines = imu.read_text(encoding="utf-8").splitlines()
    lines.append("1e9,0,0,0,0,0,-9.81")
    imu.write_text("\n".join(lines) + "\n", encoding="utf-8")
    gps = fixtures.gps_csv(tmp_path / "gps.csv")
    res: Any = _invoke(["gps-ins", str(imu), str(gps), "-o", str(tmp_path / "o.csv")])
    assert res.exit_code == 0, res.output
    assert "imu.csv:152: t = 1000000000.0 jumps" in res.stderr, res.stderr
    assert "1 bad row(s) skipped" in res.stdout


def test_gps_ins_every_row_after_a_jump_is_refused(tmp_path: Path) -> None:
    imu = _imu(tmp_path / "imu.csv", IMU_HEADER, "T,0,0,0,0,0,-9.81", dt=1e9)
    gps = fixtures.gps_csv(tmp_path / "gps.csv")
    argv = ["gps-ins", str(imu), str(gps), "-o", str(tmp_path / "o.csv")]
    expect_bad_input(argv, [imu, gps], names=["imu.csv", "jumps"])


def test_gps_log_on_another_clock(tmp_path: Path) -> None:
    imu = fixtures.imu_csv(tmp_path / "imu.csv")
    gps = tmp_path / "gps.csv"
    rows = [f"{1.7e9 + k:.1f},37.45,126.95,40" for k in range(5)]  # UNIX time vs 0..0.4 s
    gps.write_text("t,lat,lon,height\n" + "\n".join(rows) + "\n", encoding="utf-8")
    argv = ["gps-ins", str(imu), str(gps), "-o", str(tmp_path / "o.csv")]
    expect_bad_input(argv, [imu, gps], names=["gps.csv", "time span"])


@pytest.mark.parametrize("command", ["ahrs", "lead"])
def test_demo_with_an_input_leaves_the_input_alone(command: str, tmp_path: Path) -> None:
    src = (fixtures.imu_csv if command == "ahrs" else fixtures.lead_csv)(tmp_path / "in.csv")
    argv = [command, str(src), "--demo", str(src), "-o", str(tmp_path / "o.csv")]
    expect_bad_input(argv, [src], names=["--demo"])


@pytest.mark.parametrize("where", ["directory", "below_a_file"])
@pytest.mark.parametrize("command", ["ahrs", "lead"])
def test_input_that_is_no_file_is_named(command: str, where: str, tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x", encoding="utf-8")
    path = tmp_path if where == "directory" else tmp_path / "file" / "in.csv"
    line = expect_bad_input([command, str(path), "-o", str(tmp_path / "o.csv")])
    assert ("directory" if where == "directory" else "is a file") in line, line


def _map(folder: Path, **changes: object) -> Path:
    import yaml

    path = fixtures.map_yaml(folder)
    meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    meta.update(changes)
    path.write_text(yaml.safe_dump(meta), encoding="utf-8")
    return path


MAPS = {
    "origin_1e308": ({"origin": [1e308, 1e308, 0.0]}, "origin"),
    "origin_yaw_1e308": ({"origin": [0.0, 0.0, 1e308]}, "origin"),
    "resolution_1e-300": ({"resolution": 1e-300}, "resolution"),
    "resolution_1e300": ({"resolution": 1e300}, "resolution"),
}


@pytest.mark.parametrize("case", sorted(MAPS))
def test_bad_map_numbers(case: str, tmp_path: Path) -> None:
    changes, key = MAPS[case]
    yaml = _map(tmp_path, **changes)
    argv = ["navigate", str(yaml), "--start", "1,0.8,0", "--goal", "8,0.8"]
    expect_bad_input(argv, [yaml], names=[key])


@pytest.mark.parametrize("pixels", ["nan 0", "-5 0", "1e3 0", "0x1 0"])
def test_p2_pixels_that_are_not_grey_levels(pixels: str, tmp_path: Path) -> None:
    yaml = _map(tmp_path, image="p2.pgm")
    (tmp_path / "p2.pgm").write_text(f"P2\n2 1\n255\n{pixels}\n", encoding="ascii")
    argv = ["navigate", str(yaml), "--start", "0.01,0.01,0", "--goal", "0.05,0.01"]
    expect_bad_input(argv, [yaml], names=["p2.pgm", pixels.split()[0]])


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fixtures.small_log(tmp_path_factory.mktemp("content-log"))


@pytest.mark.parametrize("where", ["non_empty", "inside_the_log", "a_file", "below_a_file"])
def test_unusable_replay_folder(where: str, tmp_path: Path, log: Path) -> None:
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine", encoding="utf-8")
    (tmp_path / "file").write_text("mine", encoding="utf-8")
    out = {
        "non_empty": tmp_path / "full",
        "inside_the_log": log / "replay",
        "a_file": tmp_path / "file",
        "below_a_file": tmp_path / "file" / "replay",
    }[where]
    expect_bad_input(
        ["replay", str(log), "-o", str(out)], [log, tmp_path / "full"], names=["output"]
    )
    assert not (log / "replay").exists()


@pytest.mark.parametrize("where", ["folder", "the_spec"])
def test_unusable_sweep_results_file(where: str, tmp_path: Path) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(BASE_SPEC, encoding="utf-8")
    out = tmp_path if where == "folder" else spec
    argv = ["sweep", str(spec), "--out", str(out), "--quiet"]
    expect_bad_input(argv, [spec], names=[str(out)], seconds=10)


@pytest.mark.parametrize(
    ("meta", "named"),
    [("[1, 2]", "expected an object"), ("{}", "missing key 'start_pose'")],
    ids=["a_list", "no_keys"],
)
def test_barn_world_json_without_its_keys(meta: str, named: str, tmp_path: Path) -> None:
    (tmp_path / "world_0.json").write_text(meta, encoding="utf-8")
    (tmp_path / "world_0.yaml").write_text("x: 1\n", encoding="utf-8")
    argv = ["navigate-benchmark", "--dev", str(tmp_path), "--no-family", "--workers", "1"]
    expect_bad_input(argv, [tmp_path], names=["world_0.json", named])


def _dev_world(folder: Path) -> Path:
    import json

    from intelligent_lead.navigation.maps import corridor_map, write_map_server

    write_map_server(corridor_map(), folder / "world_0.yaml")
    meta = {"start_pose": [1.0, 0.8, 0.0], "goal": [8.0, 0.8], "path_length_m": 7.0,
            "checks": {"field_fill_fraction": 0.1}}  # fmt: skip
    (folder / "world_0.json").write_text(json.dumps(meta), encoding="utf-8")
    return folder


@pytest.mark.parametrize("option", ["--json", "--markdown"])
@pytest.mark.parametrize("which", ["json", "yaml", "image"])
def test_benchmark_output_onto_a_world_file(option: str, which: str, tmp_path: Path) -> None:
    """``--json DEV/world_0.json`` replaced the world after the whole benchmark had run."""
    dev = _dev_world(tmp_path)
    image = next(p for p in tmp_path.iterdir() if p.suffix in (".pgm", ".png"))
    target = {"json": dev / "world_0.json", "yaml": dev / "world_0.yaml", "image": image}[which]
    argv = ["navigate-benchmark", "--dev", str(dev), "--no-family", "--workers", "1"]
    expect_bad_input([*argv, option, str(target)], [dev], names=[str(target)], seconds=10)


def test_a_results_file_beside_the_worlds_is_no_world(tmp_path: Path) -> None:
    """``world_0.results.json`` in the folder made the sort key int('0.results') fail
    with a message naming no file."""
    from intelligent_lead.experiments.navigate_bench import dev_cases

    dev = _dev_world(tmp_path)
    (dev / "world_0.results.json").write_text("[]", encoding="utf-8")
    (dev / "world_notes.json").write_text("{}", encoding="utf-8")
    assert [case.name for case in dev_cases(dev)] == ["world_0"]


@pytest.mark.parametrize(("where", "line"), [("repeated", 13), ("backwards", 13)])
def test_ahrs_time_going_back_names_the_file_line(where: str, line: int, tmp_path: Path) -> None:
    """The message named a "valid row" index, not the line of the file (comment and
    blank lines before it made the two differ)."""
    rows = [f"{k * 0.01:.2f},0,0,0,0,0,-9.81" for k in range(30)]
    rows[9] = rows[8] if where == "repeated" else "0.01,0,0,0,0,0,-9.81"
    src = tmp_path / "imu.csv"
    src.write_text("# logger\n" + IMU_HEADER + "\n\n" + "\n".join(rows) + "\n", encoding="utf-8")
    argv = ["ahrs", str(src), "-o", str(tmp_path / "o.csv")]
    expect_bad_input(argv, [src], names=[f"imu.csv:{line}:", "not strictly increasing"])


@pytest.mark.parametrize("yaw", ["1e308", "-1e10", "13"])
def test_navigate_start_yaw_beyond_4pi(yaw: str, tmp_path: Path) -> None:
    yaml = fixtures.map_yaml(tmp_path)
    argv = ["navigate", str(yaml), "--start", f"1,0.8,{yaw}", "--goal", "8,0.8"]
    expect_bad_input(argv, [yaml], names=["--start", "yaw"])


def test_run_out_that_is_a_file_is_named_as_one(tmp_path: Path) -> None:
    """The message said the file was a non-empty directory."""
    target = tmp_path / "notes.txt"
    target.write_text("mine", encoding="utf-8")
    argv = ["run", "sensor-outputs", "--out", str(target), "--no-log", "--max-duration", "0.5"]
    expect_bad_input(argv, [target], names=[str(target), "is a file"], seconds=60)
