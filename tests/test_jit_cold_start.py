"""A cold cache is compiled on several cores: warm_up hands kernels to helper processes,
whose machine code this process then loads from the on-disk cache instead of compiling."""

from __future__ import annotations

import importlib
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead import _jit

_TOY = """
import numpy as np
from intelligent_lead._jit import Kernel


def _{name}(a):
    s = 0.0
    for v in a:
        s += v * v
    return s


def _{name}_np(a):
    return float(a @ a)


{name} = Kernel(_{name}, _{name}_np, examples=lambda: [(np.arange(3.0),)])
"""


@pytest.fixture
def toy_kernels(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[list[_jit.Kernel]]:
    """Two kernels in a module of their own (a fresh source file: a cold cache)."""
    pytest.importorskip("numba", reason="numba is not installed")
    if not _jit.jit_enabled():
        pytest.skip("ILEAD_JIT=0 in the environment")
    module = f"ilead_toy_{tmp_path.name.replace('-', '_')}"
    body = "".join(textwrap.dedent(_TOY).format(name=n) for n in ("first", "second"))
    (tmp_path / f"{module}.py").write_text(body)
    monkeypatch.syspath_prepend(str(tmp_path))
    before = list(_jit._KERNELS)
    mod = importlib.import_module(module)
    yield [mod.first, mod.second]
    _jit._KERNELS[:] = before  # the toys do not join later warm-ups


def test_a_helper_process_compiles_and_this_one_loads(toy_kernels: list[_jit.Kernel]) -> None:
    first, second = toy_kernels
    _jit._compile_in_helpers([first, second], workers=2)
    # the heavier (here: the first) share stays here and is compiled here ...
    assert first.implementation == "numba"
    assert first.compiled_here
    # ... the other was compiled by the helper: resolving it here is a cache hit
    second._resolve_examples()
    assert second.implementation == "numba"
    assert not second.compiled_here
    assert second(np.arange(3.0)) == pytest.approx(5.0)  # 0² + 1² + 2²


def test_one_worker_compiles_nothing_elsewhere(toy_kernels: list[_jit.Kernel]) -> None:
    first, second = toy_kernels
    _jit._compile_in_helpers([first, second], workers=1)
    assert first.implementation == "not used yet"  # left to the caller: nothing started
    first._resolve_examples()
    second._resolve_examples()
    assert first.compiled_here
    assert second.compiled_here
