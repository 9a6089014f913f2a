"""A closed-loop run compiles nothing after warm_up: the kernels' examples have the
layouts and read-only flags the simulator and the on-board code pass, so a cold start pays
its compile time before the loop, never inside it."""

from __future__ import annotations

import pytest

from intelligent_lead import _jit
from intelligent_lead.experiments.registry import EXPERIMENTS
from intelligent_lead.experiments.runner import RunOptions, load_definition_scenario, simulate


@pytest.mark.parametrize("experiment", ["guide-dog", "joystick"])
def test_a_run_compiles_no_kernel_after_warm_up(experiment: str) -> None:
    pytest.importorskip("numba", reason="numba is not installed")
    if not _jit.jit_enabled():
        pytest.skip("ILEAD_JIT=0 in the environment")
    _jit.warm_up()
    kernels = [k for k in _jit._KERNELS if k._examples is not None]
    before = {k.name: len(k._fn.signatures) for k in kernels}  # type: ignore[union-attr]
    definition = EXPERIMENTS[experiment].definition
    assert definition is not None
    simulate(definition, load_definition_scenario(definition), RunOptions(max_duration=1.5))
    after = {k.name: len(k._fn.signatures) for k in kernels}  # type: ignore[union-attr]
    assert after == before
