"""Without pyserial (the ``[drivers]`` extra), the tests that open a real or pseudo serial
port skip with the reason: those on a pty emulator (the ``emulator`` and ``board``
fixtures, or an emulator's ``.path``) and those calling ``open_serial``. The decoders',
the fake port's and the manual-clock emulator tests (``emulator.port()``) still run."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

_HERE = Path(__file__).parent
_PTY_FIXTURES = frozenset({"emulator", "board"})
_OPENS_A_PORT = re.compile(r"\bopen_serial\(|\b(emu|emulator|board)\.path\b")


def _has_pyserial() -> bool:
    try:
        import serial  # noqa: F401
    except ImportError:
        return False
    return True


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    if _has_pyserial():
        return
    skip = pytest.mark.skip(reason="opens a serial port: needs pyserial (the [drivers] extra)")
    for item in items:
        function = getattr(item, "function", None)
        if function is None or not item.path.is_relative_to(_HERE):  # the hook sees all items
            continue
        fixtures = set(getattr(item, "fixturenames", ()))
        if fixtures & _PTY_FIXTURES or _OPENS_A_PORT.search(inspect.getsource(function)):
            item.add_marker(skip)
