"""Without pyserial (the ``[drivers]`` extra), the tests that open a real or pseudo serial
port skip with the reason; the decoders' and the fake port's tests still run."""

from __future__ import annotations

import inspect
import re

import pytest

_OPENS_A_PORT = re.compile(r"\bopen_(serial|device|hokuyo|xsens|servo|stargazer)\b|\bemulator\b")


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
        if function is not None and _OPENS_A_PORT.search(inspect.getsource(function)):
            item.add_marker(skip)
