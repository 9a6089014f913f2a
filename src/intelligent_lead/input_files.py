"""Input files as the readers see them: special files refused, text decoded, CSV rows.

Reading a FIFO blocks until some other process writes to it (for ever, usually), and
reading ``/dev/zero`` or ``/dev/urandom`` never ends and fills the memory; neither is a
recording. Every reader that takes a whole file refuses such a path before opening it,
with one message naming the path and what it is.

Text files come from spreadsheets and loggers as well as from scripts: :func:`read_text`
accepts UTF-8 with or without a byte-order mark (Excel's "CSV UTF-8" writes one) and
UTF-16 with its mark (Excel's "Unicode text") or, for ASCII text, without it, any line
ending (LF, CRLF, CR), and names the file and the problem for anything else (a
compressed file, another encoding).
:func:`read_toml` parses a TOML file so decoded. :func:`csv_rows` gives the non-blank,
non-comment rows of a CSV file with their line numbers, quoted cells unquoted.
:func:`check_sample_interval` refuses a time column whose typical step is not that of a
sensor sampled in seconds (milliseconds given as seconds).
"""

from __future__ import annotations

import csv
import errno
import io
import itertools
import os
import stat
import tomllib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from intelligent_lead.errors import IntelligentLeadError, InvalidInputError

__all__ = [
    "MAX_MEDIAN_INTERVAL_S",
    "check_sample_interval",
    "csv_rows",
    "iter_csv_rows",
    "read_text",
    "read_toml",
    "refuse_special_file",
    "special_file_kind",
    "symlink_loop",
]

MAX_MEDIAN_INTERVAL_S = 1.0
"""Largest median step of a sensor log's time column, s. The IMUs and trackers these
logs come from sample at 10 Hz to 1 kHz; a median step of a second or more is a clock in
milliseconds (or finer) read as seconds, and integrating or resampling it as seconds
gives wrong answers or, at a fixed output rate, thousands of outputs per row."""

_SNIFF_BYTES = 64
"""Bytes looked at to recognise UTF-16 text written without a byte-order mark."""

_MIN_STEPS = 3
"""Fewest steps whose median says what the time unit is."""

_MAGIC = (
    (b"\x1f\x8b", "gzip-compressed (decompress it first)"),
    (b"PK\x03\x04", "a ZIP archive (extract the file first)"),
    (b"\x28\xb5\x2f\xfd", "zstd-compressed (decompress it first)"),
    (b"\xfd7zXZ\x00", "xz-compressed (decompress it first)"),
)

_KINDS = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def special_file_kind(path: str | Path) -> str | None:
    """What ``path`` is when it exists and is neither a regular file nor a folder
    (links followed), e.g. ``"a FIFO (named pipe)"``; None otherwise."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return None  # missing or unreadable: the reader says so in its own words
    for test, kind in _KINDS:
        if test(mode):
            return kind
    return None


def symlink_loop(path: str | Path) -> bool:
    """True when ``path`` (or a folder on the way to it) is a loop of symbolic links:
    every open of it fails, and ``Path.resolve`` raises ``RuntimeError`` before 3.13."""
    try:
        os.stat(path)
    except OSError as exc:
        return exc.errno == errno.ELOOP
    except ValueError:
        return False
    return False


def refuse_special_file(
    path: str | Path,
    what: str = "input",
    error: type[IntelligentLeadError] = InvalidInputError,
) -> None:
    """Raise ``error`` when ``path`` is a FIFO, a device or a socket.

    Args:
        path: the file about to be read.
        what: how the message names it (``"map image"``, ``"spec"``).
        error: the exception class the caller's contract promises.
    """
    kind = special_file_kind(path)
    if kind is not None:
        raise error(f"{what} {path} is {kind}, not a regular file")


def read_text(
    path: str | Path,
    what: str = "input",
    error: type[IntelligentLeadError] = InvalidInputError,
) -> str:
    """The text of ``path``: UTF-8 (a leading byte-order mark dropped) or UTF-16 (with its
    byte-order mark, or without it when the text starts with ASCII); line endings as in
    the file.

    Raises:
        error: a special file, an unreadable file, a compressed file or archive, or bytes
            that are neither (named with the offset of the first bad byte).
    """
    refuse_special_file(path, what, error)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise error(f"{what} {path}: cannot read ({exc.strerror or exc})") from None
    for magic, kind in _MAGIC:
        if data.startswith(magic):
            raise error(f"{what} {path} is {kind}, not text")
    skip = 0
    encoding = "utf-8"
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        encoding = "utf-16"  # the codec reads the mark and drops it
    elif data.startswith(b"\xef\xbb\xbf"):
        skip = 3
    else:
        encoding = _utf16_without_mark(data[:_SNIFF_BYTES]) or encoding
    try:
        return data[skip:].decode(encoding)
    except UnicodeDecodeError as exc:
        raise error(
            f"{what} {path}: not {encoding.upper()} text (byte 0x{exc.object[exc.start]:02x} "
            f"at offset {exc.start + skip}); save it as UTF-8"
        ) from None


def read_toml(
    path: str | Path,
    what: str = "TOML file",
    error: type[IntelligentLeadError] = InvalidInputError,
) -> dict[str, Any]:
    """The table of a TOML file, its text decoded as :func:`read_text` decodes it (a
    byte-order mark, as Windows editors write one, is not part of the first key).

    Raises:
        error: as :func:`read_text`, or the text is not valid TOML.
    """
    text = read_text(path, what, error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: invalid TOML: {exc}") from None


def _utf16_without_mark(head: bytes) -> str | None:
    """``"utf-16-le"``/``"utf-16-be"`` when ``head`` is ASCII text in UTF-16 without a
    byte-order mark (every other byte zero, the others not), else None."""
    even, odd = head[0::2], head[1::2]
    if len(odd) < 2:
        return None
    if not any(odd) and all(even):
        return "utf-16-le"
    if not any(even) and all(odd):
        return "utf-16-be"
    return None


def csv_rows(
    path: str | Path,
    what: str = "CSV file",
    error: type[IntelligentLeadError] = InvalidInputError,
) -> list[tuple[int, list[str]]]:
    """The rows of a comma-separated file with their 1-based line numbers, header first.

    Blank rows and rows whose first cell starts with ``#`` (comments) are left out;
    quoted cells are unquoted (``"1.5"`` reads as ``1.5``); cells are not stripped.

    Raises:
        error: as :func:`read_text`, or a malformed quoted cell.
    """
    return list(iter_csv_rows(path, what, error))


def iter_csv_rows(
    path: str | Path,
    what: str = "CSV file",
    error: type[IntelligentLeadError] = InvalidInputError,
) -> Iterator[tuple[int, list[str]]]:
    """:func:`csv_rows` one row at a time (the file is read and decoded at the first)."""
    text = read_text(path, what, error)
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        for row in reader:
            if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
                continue
            yield reader.line_num, row
    except csv.Error as exc:
        raise error(f"{what} {path}:{reader.line_num}: {exc}") from None


def check_sample_interval(
    path: str | Path,
    t: Sequence[float],
    what: str = "t",
    error: type[IntelligentLeadError] = InvalidInputError,
) -> None:
    """Refuse a time column whose median step is :data:`MAX_MEDIAN_INTERVAL_S` or more.

    Args:
        path: the file, for the message.
        t: the times of the usable rows, in file order (fewer than four rows pass).
        what: the column's name in the message.
        error: the exception class the caller's contract promises.
    """
    steps = sorted(b - a for a, b in itertools.pairwise(t))
    if len(steps) < _MIN_STEPS:
        return  # one step may be a clock jump (the readers' gap check), not a unit
    median = steps[len(steps) // 2]
    if median >= MAX_MEDIAN_INTERVAL_S:
        raise error(
            f"{path}: {what} advances by a median {median:g} per row, a sampling rate below "
            f"{1 / MAX_MEDIAN_INTERVAL_S:g} Hz if {what} is in seconds; is it in milliseconds "
            "(or finer)? Convert it to seconds"
        )
