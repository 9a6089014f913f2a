"""What the user typed, for every command: numbers, empty values, paths written as folders,
and output files whose folders do not exist yet (``intelligent_lead.cli.typed``).

The option lists are generated from the commands themselves (click's parameters and the
callbacks' annotations), so a new numeric or output option is covered without a line here.
"""

from __future__ import annotations

import math
import typing
from pathlib import Path
from typing import Any

import pytest
import typer
from hypothesis import given
from hypothesis import strategies as st

from intelligent_lead.cli.typed import NUMBER, _annotations, _kind, parse_number, parse_numbers
from intelligent_lead.errors import InvalidInputError
from tests.badinput import fixtures
from tests.badinput.conftest import COMMAND_ARGV, _invoke, app, command_argv, expect_bad_input

# Where the value sits for an argument rather than an option: replaced in COMMAND_ARGV.
ARGUMENT_SLOT = {
    ("ahrs", "input_csv"): 1,
    ("gps-ins", "imu_csv"): 1,
    ("gps-ins", "gps_csv"): 2,
    ("lead", "input_csv"): 1,
    ("navigate", "map_yaml"): 1,
    ("replay", "log"): 1,
    ("run", "experiment"): 1,
    ("sweep", "target"): 1,
}


def _params(kinds: tuple[type, ...]) -> list[tuple[str, str, type]]:
    """(command, option or argument name, kind) for every parameter of those kinds."""
    group: Any = typer.main.get_command(app())
    found = []
    for name in COMMAND_ARGV:
        command = group.commands[name]
        hints = _annotations(command)
        for param in command.params:
            kind = _kind(hints.get(param.name))
            if kind not in kinds:
                continue
            if param.opts and param.opts[0].startswith("-"):
                found.append((name, max(param.opts, key=len), kind))
            elif (name, param.name) in ARGUMENT_SLOT:
                found.append((name, param.name, kind))
    return found


def _with_value(command: str, option: str, value: str, tmp: Path) -> list[str]:
    argv = command_argv(command, tmp)
    if option.startswith("-"):
        return [*argv, option, value]
    argv[ARGUMENT_SLOT[(command, option)]] = value
    return argv


NUMERIC = _params((int, float))
EVERY = _params((int, float, str, Path))


def test_the_options_are_found() -> None:
    assert len(NUMERIC) >= 40
    assert {c for c, _, _ in NUMERIC} == set(COMMAND_ARGV) - {"kinematics"}
    assert ("ahrs", "--output", Path) in EVERY
    assert ("sweep", "target", str) in EVERY


# ---- numbers: the text must be a plain finite decimal --------------------------------

BAD_NUMBERS = ["1_0", " 5 ", "5 ", "inf", "-inf", "nan", "1e999", "٣", "0x10", "1,5"]


@pytest.mark.parametrize("text", BAD_NUMBERS)
@pytest.mark.parametrize(("command", "option", "kind"), NUMERIC)
def test_numeric_option_text_refused(
    command: str, option: str, kind: type, text: str, tmp_path: Path
) -> None:
    line = expect_bad_input(_with_value(command, option, text, tmp_path), seconds=5)
    assert option in line, line
    assert repr(text) in line, line


@pytest.mark.parametrize(("command", "option"), [(c, o) for c, o, k in NUMERIC if k is int])
def test_integer_option_refuses_a_decimal_point(command: str, option: str, tmp_path: Path) -> None:
    line = expect_bad_input(_with_value(command, option, "10.0", tmp_path), seconds=5)
    assert option in line, line
    assert "'10.0'" in line, line


@pytest.mark.parametrize(
    ("argv", "label"),
    [
        (["kinematics", "--joints", "1_0,0,0,0,0,0,0,0"], "--joints"),
        (["kinematics", "--joints", ",,,,,,,,0,0,0,0,0,0,0,0"], "--joints"),
        (["kinematics", "--joints", "0,0,0,0,0,0,0,nan"], "--joints"),
        (["navigate", "M.yaml", "--start", "1_0,1,0", "--goal", "2,1"], "--start"),
        (["navigate", "M.yaml", "--start", "1,1,0", "--goal", "2,1e999"], "--goal"),
    ],
)
def test_number_lists_use_the_same_grammar(argv: list[str], label: str) -> None:
    line = expect_bad_input(argv, seconds=5)
    assert label in line, line


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_parse_number_reads_what_float_reads(x: float) -> None:
    # repr is Python's shortest round-trip spelling: the grammar must accept it as is.
    assert parse_number(repr(x), "--x") == x


@given(st.text(alphabet="0123456789_ .eE+-", max_size=8))
def test_parse_number_accepts_exactly_the_grammar(text: str) -> None:
    try:
        reference: float | None = float(text)
    except ValueError:
        reference = None
    grammatical = NUMBER.fullmatch(text) is not None
    if grammatical and reference is not None and math.isfinite(reference):
        assert parse_number(text, "--x") == reference
    else:
        with pytest.raises(InvalidInputError, match="--x"):
            parse_number(text, "--x")
    if "_" in text or text != text.strip():
        assert not grammatical


def test_parse_numbers_allows_spaces_around_commas() -> None:
    assert parse_numbers(" 1, -2.5 ,3e-1", 3, "--start") == (1.0, -2.5, 0.3)
    with pytest.raises(InvalidInputError, match="got 4"):
        parse_numbers("1,,2,3", 3, "--start")
    for text in ("1,2", "1,2,nan", "a,b,c", "1,2,3,4"):
        with pytest.raises(InvalidInputError, match="--start"):
            parse_numbers(text, 3, "--start")


# ---- empty values ----------------------------------------------------------------------


@pytest.mark.parametrize(("command", "option", "kind"), EVERY)
def test_empty_value_refused(command: str, option: str, kind: type, tmp_path: Path) -> None:
    line = expect_bad_input(_with_value(command, option, "", tmp_path), seconds=5)
    assert "empty" in line, line
    assert not any(tmp_path.iterdir()), "something was written"


def test_nul_byte_refused_in_a_string_argument() -> None:
    expect_bad_input(["sweep", "a\x00b.toml"], names=["NUL"], seconds=5)


# ---- output files: a name written as a folder, missing parents --------------------------

FILE_OUTPUTS = {
    "ahrs -o": ["ahrs", "IN.csv", "-o", "{O}"],
    "ahrs --demo": ["ahrs", "--demo", "{O}", "-o", "OUT.csv"],
    "lead -o": ["lead", "IN.csv", "-o", "{O}"],
    "lead --demo": ["lead", "--demo", "{O}", "-o", "OUT.csv"],
    "gps-ins -o": ["gps-ins", "IMU.csv", "GPS.csv", "-o", "{O}"],
    "navigate --json": ["navigate", "MAP.yaml", "--start", "0,0,0", "--goal", "1,1", "--json",
                        "{O}"],
    "navigate-benchmark --json": ["navigate-benchmark", "--no-family", "--json", "{O}"],
    "navigate-benchmark --markdown": ["navigate-benchmark", "--no-family", "--markdown", "{O}"],
    "sweep SPEC --out": ["sweep", "SPEC.toml", "--out", "{O}"],
}  # fmt: skip


def test_every_file_output_option_is_listed() -> None:
    """Every parameter the guard checks as an output file is in FILE_OUTPUTS."""
    listed = {(key.split(" ")[0], key.split(" ")[-1]) for key in FILE_OUTPUTS}
    group: Any = typer.main.get_command(app())
    checked = 0
    for name, command in group.commands.items():
        for param in getattr(command, "params", ()):
            if param.name in ("output", "json_out", "markdown_out", "demo"):
                assert any((name, opt) in listed for opt in param.opts), (name, param.opts)
                checked += 1
    assert checked == len(FILE_OUTPUTS) - 1  # sweep's --out is a file for a SPEC only


@pytest.mark.parametrize("typed", ["newdir/", "newdir/.", "newdir//"])
@pytest.mark.parametrize("where", sorted(FILE_OUTPUTS))
def test_output_file_written_as_folder_refused(where: str, typed: str, tmp_path: Path) -> None:
    target = f"{tmp_path}/{typed}"
    argv = [str(tmp_path / a) if "." in a else a for a in FILE_OUTPUTS[where]]
    argv = [target if a == "{O}" else a for a in argv]
    line = expect_bad_input(argv, seconds=5)
    assert "folder" in line, line
    assert typed.split("/")[0] in line, line
    assert not (tmp_path / "newdir").exists(), "a file named after the folder was written"


def test_output_file_dash_refused(tmp_path: Path) -> None:
    imu = fixtures.imu_csv(tmp_path / "imu.csv")
    expect_bad_input(["ahrs", str(imu), "-o", "-"], [imu], names=["standard output"], seconds=5)


def test_input_file_written_as_folder_refused(tmp_path: Path) -> None:
    imu = fixtures.imu_csv(tmp_path / "imu.csv")
    line = expect_bad_input(["ahrs", f"{imu}/", "-o", str(tmp_path / "o.csv")], [imu], seconds=5)
    assert "is a file" in line, line


def test_folder_output_may_end_with_a_slash(tmp_path: Path) -> None:
    log = fixtures.small_log(tmp_path)
    result: Any = _invoke(["replay", str(log), "--out", f"{tmp_path}/new/replayed/"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "new" / "replayed" / "outputs.csv").is_file()


def _ahrs(tmp: Path, out: str) -> list[str]:
    return ["ahrs", str(fixtures.imu_csv(tmp / "imu.csv")), "-o", out]


def _ahrs_demo(tmp: Path, out: str) -> list[str]:
    return ["ahrs", "--demo", out, "-o", str(tmp / "att.csv")]


def _lead(tmp: Path, out: str) -> list[str]:
    return ["lead", str(fixtures.lead_csv(tmp / "lead.csv")), "-o", out]


def _navigate(tmp: Path, out: str) -> list[str]:
    map_yaml = fixtures.map_yaml(tmp)
    return ["navigate", str(map_yaml), "--start", "1,0.8,0", "--goal", "2,0.8", "--json", out]


@pytest.mark.parametrize("make", [_ahrs, _ahrs_demo, _lead, _navigate], ids=lambda f: f.__name__)
def test_missing_parent_folders_of_an_output_file_are_created(
    make: typing.Callable[[Path, str], list[str]], tmp_path: Path
) -> None:
    out = tmp_path / "a" / "b" / "out.file"
    result: Any = _invoke(make(tmp_path, str(out)))
    assert result.exit_code == 0, result.output
    assert out.is_file()
    assert out.stat().st_size > 0
    assert [p.name for p in out.parent.iterdir()] == ["out.file"], "a temporary file was left"


def test_parent_that_is_a_file_refused(tmp_path: Path) -> None:
    imu = fixtures.imu_csv(tmp_path / "imu.csv")
    line = expect_bad_input(_ahrs(tmp_path, str(imu / "a" / "o.csv")), [imu], seconds=5)
    assert "is not a folder" in line, line


# ---- rates: at least one tick a day ----------------------------------------------------


@pytest.mark.parametrize("command", ["lead", "live", "replay"])
def test_rate_slower_than_a_tick_a_day_refused(command: str, tmp_path: Path) -> None:
    expect_bad_input(
        [*command_argv(command, tmp_path), "--rate", "1e-100"],
        names=["--rate", "1e-100"],
        seconds=5,
    )


# ---- inputs inside an output folder ----------------------------------------------------


def test_output_folder_holding_the_input_never_replaces_it(tmp_path: Path) -> None:
    from intelligent_lead.studies.store import ResultStore

    results = tmp_path / "summary.json"  # the name of a file the report writes
    with ResultStore(results):
        pass
    line = expect_bad_input(
        ["sweep", "report", str(results), "--out", str(tmp_path)], [results], seconds=10
    )
    assert "is the input" in line, line


def test_protected_input_is_refused_by_every_atomic_write(tmp_path: Path) -> None:
    from intelligent_lead.atomic import protect_inputs, write_text_atomic
    from intelligent_lead.errors import OutputError

    source = tmp_path / "in.csv"
    source.write_text("t\n1\n")
    (tmp_path / "other").mkdir()
    alias = tmp_path / "other" / "alias.csv"
    alias.hardlink_to(source)
    with protect_inputs([source]):
        for target in (source, alias, tmp_path / "other" / ".." / "in.csv"):
            with pytest.raises(OutputError, match="is the input"):
                write_text_atomic(target, "replaced\n")
        write_text_atomic(tmp_path / "new.csv", "fine\n")
    assert source.read_text() == "t\n1\n"
    write_text_atomic(alias, "outside the block\n")  # allowed again: the rename replaces
    assert alias.read_text() == "outside the block\n"  # the link, never the source's bytes


# ---- replay of a .mcap file: outputs beside the bag, not refused below its folder -----


def test_replay_of_a_bags_mcap_file_writes_beside_the_bag(tmp_path: Path) -> None:
    log = fixtures.small_log(tmp_path)
    mcap = next(log.glob("*.mcap"))
    result: Any = _invoke(["replay", str(mcap)])
    assert result.exit_code == 0, result.output
    assert (tmp_path / f"{log.name}_replay" / "outputs.csv").is_file()
    expect_bad_input(["replay", str(mcap), "--out", str(log / "x")], [log], names=["inside"])


def test_replay_of_a_bare_mcap_file_may_write_in_its_folder(tmp_path: Path) -> None:
    log = fixtures.small_log(tmp_path / "bag")
    bare = tmp_path / "rec.mcap"
    bare.write_bytes(next(log.glob("*.mcap")).read_bytes())
    result: Any = _invoke(["replay", str(bare), "--out", str(tmp_path / "replayed")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "replayed" / "outputs.csv").is_file()


# ---- the console entry point: the same checks in a real process ----------------------


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["ahrs", "IN.csv", "-o", "{tmp}/newdir/"], "is a folder"),
        (["ahrs", "IN.csv", "-o", "{tmp}/o.csv", "--tau-acc", "1_0"], "'1_0'"),
    ],
)
def test_real_process_gives_one_error_line(argv: list[str], expected: str, tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    imu = fixtures.imu_csv(tmp_path / "imu.csv")
    args = [str(imu) if a == "IN.csv" else a.replace("{tmp}", str(tmp_path)) for a in argv]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src")}
    proc = subprocess.run(
        [sys.executable, "-m", "intelligent_lead", *args],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ")
    assert expected in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["imu.csv"]
