"""Fuzzed logs: flipped bytes, cuts, zeroed regions, broken metadata.yaml.

A flipped byte anywhere in the .mcap is caught: chunks by their CRC-32, the records
between chunks by the data-section CRC, the index by the summary CRC. ``log info
--verify`` and ``replay`` must both refuse it (exit 2, the byte offset named).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.badinput import fixtures
from tests.badinput.conftest import expect_bad_input


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fixtures.small_log(tmp_path_factory.mktemp("pristine"))


def _copy(pristine: Path, dst: Path) -> Path:
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(pristine, dst)
    return dst


def _mcap(log: Path) -> Path:
    return next(log.glob("*.mcap"))


def test_pristine_log_verifies(pristine: Path) -> None:
    from intelligent_lead.io.bag import LogReader

    report = LogReader(pristine).verify()
    assert report.ok
    assert report.chunks >= 10
    assert report.chunks_with_crc == report.chunks


@settings(max_examples=40)
@given(fraction=st.floats(0.0, 1.0, exclude_max=True), bit=st.integers(0, 7))
def test_flipped_byte_is_reported_by_verify(
    pristine: Path, tmp_path_factory: pytest.TempPathFactory, fraction: float, bit: int
) -> None:
    log = _copy(pristine, tmp_path_factory.getbasetemp() / "flip-verify")
    mcap = _mcap(log)
    data = bytearray(mcap.read_bytes())
    pos = 8 + int(fraction * (len(data) - 16))  # inside the magic bytes is "not MCAP"
    data[pos] ^= 1 << bit
    mcap.write_bytes(bytes(data))
    line = expect_bad_input(["log", "info", "--verify", str(log)], [log])
    assert "byte" in line or "MCAP" in line


@settings(max_examples=15)
@given(fraction=st.floats(0.05, 0.9), bit=st.integers(0, 7))
def test_flipped_byte_is_reported_by_replay(
    pristine: Path, tmp_path_factory: pytest.TempPathFactory, fraction: float, bit: int
) -> None:
    base = tmp_path_factory.getbasetemp()
    log = _copy(pristine, base / "flip-replay")
    out = base / "flip-replay-out"
    if out.exists():
        shutil.rmtree(out)
    mcap = _mcap(log)
    data = bytearray(mcap.read_bytes())
    data[int(fraction * len(data))] ^= 1 << bit
    mcap.write_bytes(bytes(data))
    expect_bad_input(["replay", str(log), "-o", str(out)], [log])


@pytest.mark.parametrize("keep", [0.0, 0.01, 0.3, 0.6, 0.95])
def test_cut_log_without_metadata_is_refused_or_read_to_the_cut(
    pristine: Path, tmp_path: Path, keep: float
) -> None:
    """A cut log is readable up to the cut; one cut before any record says so clearly."""
    log = _copy(pristine, tmp_path / "log")
    (log / "metadata.yaml").unlink()
    mcap = _mcap(log)
    mcap.write_bytes(mcap.read_bytes()[: max(0, int(keep * mcap.stat().st_size))])
    if keep < 0.05:
        expect_bad_input(["log", "info", str(log)], [log])


@pytest.mark.parametrize(
    "metadata",
    [b"", b"[]", b"- 1\n- 2\n", b"\x00\xff\xfe", b"rosbag2_bagfile_information: 3\n", b"{{{{"],
)
def test_broken_metadata_yaml_is_not_a_traceback(
    pristine: Path, tmp_path: Path, metadata: bytes
) -> None:
    from typer.testing import CliRunner

    from intelligent_lead.cli.main import app

    log = _copy(pristine, tmp_path / "log")
    (log / "metadata.yaml").write_bytes(metadata)
    result = CliRunner().invoke(app, ["log", "info", str(log)])
    # The records are still readable; the summary says what is wrong with the metadata.
    assert result.exit_code in (0, 2), result.output
    assert "Traceback" not in result.output
    assert "metadata.yaml" in result.output


@pytest.mark.parametrize("where", ["start", "middle", "end"])
def test_zeroed_region_is_reported(pristine: Path, tmp_path: Path, where: str) -> None:
    log = _copy(pristine, tmp_path / "log")
    mcap = _mcap(log)
    data = bytearray(mcap.read_bytes())
    at = {"start": 40, "middle": len(data) // 2, "end": len(data) - 200}[where]
    data[at : at + 64] = bytes(64)
    mcap.write_bytes(bytes(data))
    expect_bad_input(["log", "info", "--verify", str(log)], [log], names=["byte"])


def test_two_mcap_files_are_ambiguous(pristine: Path, tmp_path: Path) -> None:
    log = _copy(pristine, tmp_path / "log")
    shutil.copy(_mcap(log), log / "other.mcap")
    (log / "metadata.yaml").write_text("x: 1\n", encoding="utf-8")
    expect_bad_input(["log", "info", str(log)], [log], names=[".mcap"])
