"""Test-suite settings: hypothesis is derandomised (the same examples every run) and has
no per-example deadline, so a loaded CI machine neither changes nor fails the suite; the one
CLI app fixture (``app``) every command test invokes."""

from __future__ import annotations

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


@pytest.fixture
def app() -> typer.Typer:
    """The ``ilead`` command-line app, every command registered (what a user runs)."""
    from intelligent_lead.cli.main import app as ilead

    return ilead
