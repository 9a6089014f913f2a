"""Input paths that are not files: FIFOs, devices and sockets.

Reading a FIFO blocks until some other process writes to it (for ever, usually), and
reading ``/dev/zero`` or ``/dev/urandom`` never ends and fills the memory; neither is a
recording. Every reader that takes a whole file refuses such a path before opening it,
with one message naming the path and what it is.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from intelligent_lead.errors import IntelligentLeadError, InvalidInputError

__all__ = ["refuse_special_file", "special_file_kind"]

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
