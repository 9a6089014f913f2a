"""Compiled small-matrix kernels: numba on first use, a numpy fallback otherwise.

The filters and the chain kinematics run 3 × 3 to 10 × 10 algebra hundreds of times per
simulated second, where numpy's per-call overhead (1–5 µs a call) costs more than the
arithmetic. A :class:`Kernel` pairs a plain-loop implementation, which numba compiles,
with a numpy implementation of the same maths:

* nothing is imported or compiled at import time: the first call imports numba and
  compiles the loops with ``cache=True`` (the machine code is kept on disk, so only a
  cold first run pays the compile time, about a second per kernel);
* without numba (a core dependency, but an environment may lack it), or with
  ``ILEAD_JIT=0`` in the environment, or when compiling fails, the numpy version runs;
  the results agree to rounding (tests check both paths against each other and against
  independent references).

:func:`status` says which implementation each kernel resolved to.
"""

from __future__ import annotations

import os
import types
from collections.abc import Callable
from typing import Any

__all__ = ["JIT_ENV", "Kernel", "jit_enabled", "read_only", "status", "warm_up"]

JIT_ENV = "ILEAD_JIT"
"""Environment variable: ``0`` keeps every kernel on its numpy implementation."""

_KERNELS: list[Kernel] = []


def jit_enabled() -> bool:
    """True unless ``ILEAD_JIT=0`` (numba may still be missing)."""
    return os.environ.get(JIT_ENV, "1").strip() not in ("0", "false", "no", "off")


def _numba_njit() -> Callable[..., Any] | None:
    if not jit_enabled():
        return None
    try:
        import numba
    except ImportError:
        return None
    njit: Callable[..., Any] = numba.njit
    return njit


class Kernel:
    """A function with a compiled (numba) and a numpy implementation; resolved lazily.

    Args:
        loops: the plain-loop implementation (numba-compilable).
        fallback: the numpy implementation with the same signature and results.
        helpers: plain functions ``loops`` calls (by their global name), in dependency
            order (a helper may call those before it); they are compiled with it, while the
            fallback keeps calling them as Python.
        examples: argument tuples of the types the package calls it with (numba compiles
            one version per array layout and read-only flag), for :func:`warm_up`.
    """

    __slots__ = ("_examples", "_fallback", "_fn", "_helpers", "_loops", "_reason", "name")

    def __init__(
        self,
        loops: Callable[..., Any],
        fallback: Callable[..., Any],
        helpers: tuple[Callable[..., Any], ...] = (),
        examples: Callable[[], list[tuple[Any, ...]]] | None = None,
    ) -> None:
        self._loops = loops
        self._helpers = helpers
        self._examples = examples
        self._fallback = fallback
        self._fn: Callable[..., Any] | None = None
        self._reason = "not used yet"
        self.name = loops.__name__.strip("_")
        _KERNELS.append(self)

    def __call__(self, *args: Any) -> Any:
        fn = self._fn
        if fn is None:
            return self._first_call(*args)
        return fn(*args)

    def _first_call(self, *args: Any) -> Any:
        njit = _numba_njit()
        if njit is None:
            self._fn, self._reason = self._fallback, "numpy (numba off or not installed)"
            return self._fallback(*args)
        try:
            compiled = njit(cache=True)(self._with_compiled_helpers(njit))
            result = compiled(*args)  # compiles (or loads the on-disk cache) here
        except Exception as exc:  # a typing/compile failure: keep the numpy version
            self._fn = self._fallback
            self._reason = f"numpy (numba failed: {type(exc).__name__})"
            return self._fallback(*args)
        self._fn, self._reason = compiled, "numba"
        return result

    def _with_compiled_helpers(self, njit: Callable[..., Any]) -> Callable[..., Any]:
        """``loops`` with its helpers' global names bound to their compiled versions.

        The helpers are compiled in the order given, each seeing the ones before it (a
        helper may call an earlier one)."""
        if not self._helpers:
            return self._loops
        names: dict[str, Any] = {}
        for helper in self._helpers:
            names[helper.__name__] = njit(cache=True)(_rebound(helper, names))
        return _rebound(self._loops, names)

    @property
    def implementation(self) -> str:
        """``numba``, ``numpy (…why…)`` or ``not used yet``."""
        return self._reason

    def numpy(self, *args: Any) -> Any:
        """Call the numpy implementation (the reference the tests compare against)."""
        return self._fallback(*args)

    def loops(self, *args: Any) -> Any:
        """Call the loop implementation uncompiled (slow; for tests)."""
        return self._loops(*args)


def _rebound(fn: Callable[..., Any], names: dict[str, Any]) -> Callable[..., Any]:
    """``fn`` with the global ``names`` replaced (a copy; ``fn`` itself is untouched)."""
    if not names:
        return fn
    out = types.FunctionType(fn.__code__, {**fn.__globals__, **names}, fn.__name__, fn.__defaults__)
    out.__qualname__ = fn.__qualname__
    out.__module__ = fn.__module__
    return out


def read_only(a: Any) -> Any:
    """``a`` marked read-only (as the package's message arrays are), for examples."""
    a.flags.writeable = False
    return a


def warm_up() -> dict[str, str]:
    """Resolve every kernel that has an example now (import numba, load or compile the
    machine code), so that a real-time loop does not pay it on its first tick; returns
    :func:`status`."""
    for kernel in _KERNELS:
        if kernel._examples is not None:
            for args in kernel._examples():
                kernel(*args)
    return status()


def status() -> dict[str, str]:
    """Kernel name → the implementation it resolved to."""
    return {k.name: k.implementation for k in _KERNELS}
