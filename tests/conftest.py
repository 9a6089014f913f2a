"""Test-suite settings: hypothesis is derandomised (the same examples every run) and has
no per-example deadline, so a loaded CI machine neither changes nor fails the suite; the one
CLI app fixture (``app``) every command test invokes. Without pytest-timeout (an
environment with only the core and the test tools) its ini option and marker are declared
here, so the suite still collects; the per-test time limits then do not apply."""

from __future__ import annotations

import importlib.util

import pytest
import typer
from hypothesis import HealthCheck, settings

settings.register_profile(
    "deterministic",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.load_profile("deterministic")

_HAS_PYTEST_TIMEOUT = importlib.util.find_spec("pytest_timeout") is not None


def pytest_addoption(parser: pytest.Parser) -> None:
    if not _HAS_PYTEST_TIMEOUT:
        parser.addini("timeout", "per-test time limit, s (needs pytest-timeout: not installed)")


def pytest_configure(config: pytest.Config) -> None:
    if not _HAS_PYTEST_TIMEOUT:
        config.addinivalue_line(
            "markers", "timeout(seconds): time limit (needs pytest-timeout: not installed)"
        )


@pytest.fixture
def app() -> typer.Typer:
    """The ``ilead`` command-line app, every command registered (what a user runs)."""
    from intelligent_lead.cli.main import app as ilead

    return ilead
