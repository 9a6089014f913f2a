"""The bad-input corpus: every case must fail cleanly.

:func:`expect_bad_input` runs ``ilead ARGV`` in-process (typer's CliRunner: fast enough for
hundreds of cases) and asserts what every bad input must give: exit status 2, one
``error: …`` line (naming ``names`` when given), the last line on stderr, no traceback,
at most ``seconds`` of wall time and ``megabytes`` of growth of the process's peak
resident memory (``ru_maxrss``, a high-water mark, so a transient spike counts), and
input files byte-for-byte unchanged.
A sample runs as a real process under an address-space limit (``test_processes.py``).
"""

from __future__ import annotations

import hashlib
import resource
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pytest
import typer
import typer.testing
from typer.testing import CliRunner

from tests.badinput import fixtures

SECONDS = 20.0
MEGABYTES = 200.0


COMMAND_ARGV: dict[str, list[str]] = {
    "ahrs": ["ahrs", "IN.csv", "-o", "OUT.csv"],
    "gps-ins": ["gps-ins", "IMU.csv", "GPS.csv", "-o", "OUT.csv"],
    "kinematics": ["kinematics"],
    "lead": ["lead", "IN.csv", "-o", "OUT.csv"],
    "live": ["live", "--mode", "autonomous"],
    "monitor": ["monitor"],
    "navigate": ["navigate", "MAP.yaml", "--start", "0,0,0", "--goal", "1,1"],
    "navigate-benchmark": ["navigate-benchmark", "--no-family"],
    "replay": ["replay", "LOG"],
    "run": ["run", "sensor-outputs"],
    "sweep": ["sweep", "robustness"],
}
"""For each command, argv that parses and reaches its checks (an option under test is
appended); file-like words (upper case or with a dot) become paths under a test folder."""


def command_argv(command: str, folder: Path) -> list[str]:
    """:data:`COMMAND_ARGV` of ``command`` with its file-like words placed in ``folder``."""
    return [str(folder / a) if a.isupper() or "." in a else a for a in COMMAND_ARGV[command]]


def app() -> typer.Typer:
    from intelligent_lead.cli.main import app as ilead

    return ilead


_COMMANDS: dict[int, object] = {}


def _invoke(argv: list[str]) -> object:
    """CliRunner.invoke with the click command built once (typer rebuilds it per call,
    which would dominate the corpus's time)."""
    build = typer.testing._get_command
    ilead = app()
    command = _COMMANDS.setdefault(id(ilead), build(ilead))
    typer.testing._get_command = lambda _app: command  # type: ignore[assignment,return-value]
    try:
        return CliRunner().invoke(ilead, argv)
    finally:
        typer.testing._get_command = build


def _digest(paths: Iterable[Path]) -> dict[Path, str]:
    out = {}
    for p in paths:
        if p.is_file():
            out[p] = hashlib.sha256(p.read_bytes()).hexdigest()
        elif p.is_dir():
            for f in sorted(p.rglob("*")):
                if f.is_file():
                    out[f] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def expect_bad_input(
    argv: Sequence[str],
    inputs: Iterable[Path] = (),
    names: Iterable[str] = (),
    *,
    seconds: float = SECONDS,
    megabytes: float = MEGABYTES,
) -> str:
    """Run ``ilead argv`` and assert a clean bad-input failure; returns the error line."""
    inputs = list(inputs)
    before = _digest(inputs)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    start = time.perf_counter()
    result: Any = _invoke(list(argv))
    elapsed = time.perf_counter() - start
    peak = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss_before) * 1024
    text = result.output
    shown = f"ilead {' '.join(argv)}\n{text}"
    assert result.exit_code == 2, shown + f"\nexception: {result.exception!r}"
    assert result.exception is None or isinstance(result.exception, SystemExit), shown
    assert "Traceback" not in text, shown
    errors = [line for line in text.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1, shown
    # One line: nothing (a YAML parser's second line, say) follows it on stderr.
    assert result.stderr.rstrip().splitlines()[-1] == errors[0], shown
    for name in names:
        assert name in errors[0], f"{name!r} not named: {shown}"
    assert elapsed < seconds, f"{elapsed:.1f} s: {shown}"
    assert peak / 2**20 < megabytes, f"{peak / 2**20:.0f} MB: {shown}"
    assert _digest(inputs) == before, "an input changed: " + shown
    return errors[0]


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Well-formed inputs beside the bad one of a case: IMU and GPS CSVs, a map, a log."""
    root = tmp_path_factory.mktemp("good")
    return {
        "imu": fixtures.imu_csv(root / "imu.csv"),
        "gps": fixtures.gps_csv(root / "gps.csv"),
        "map": fixtures.map_yaml(root),
        "log": fixtures.small_log(root),
    }
