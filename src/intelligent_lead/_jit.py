"""Compiled small-matrix kernels: numba on first use, a numpy fallback otherwise.

The filters and the chain kinematics run 3 × 3 to 10 × 10 algebra hundreds of times per
simulated second, where numpy's per-call overhead (1–5 µs a call) costs more than the
arithmetic. A :class:`Kernel` pairs a plain-loop implementation, which numba compiles,
with a numpy implementation of the same maths:

* nothing is imported or compiled at import time: the first call imports numba and
  compiles the loops with ``cache=True`` (the machine code is kept on disk, so only a
  cold first run pays the compile time, one to a few seconds per kernel);
* :func:`warm_up` resolves every kernel before a loop starts; when the first one is not
  on disk yet (a fresh install, or edited sources) it hands part of the others to
  helper processes, so that a cold start compiles on every core it may use (the
  machine code they write to the cache is then loaded here);
* without numba (a core dependency, but an environment may lack it), or with
  ``ILEAD_JIT=0`` in the environment, or when compiling fails, the numpy version runs;
  the results agree to rounding (tests check both paths against each other and against
  independent references).

:func:`status` says which implementation each kernel resolved to.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import types
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["JIT_ENV", "Kernel", "jit_enabled", "read_only", "status", "warm_up"]

JIT_ENV = "ILEAD_JIT"
"""Environment variable: ``0`` keeps every kernel on its numpy implementation."""

COMPILE_WORKERS = 4
"""At most this many processes (this one included) compile a cold cache."""

_CHILD_CODE = (
    "import sys; from intelligent_lead._jit import _compile_named; _compile_named(sys.argv[1:])"
)

_CHILD_TIMEOUT = 900.0
"""Seconds a compiling helper process may take before it is stopped (this process then
compiles what it left)."""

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

    @property
    def compiled_here(self) -> bool:
        """True when this process compiled machine code for the kernel (no cache hit)."""
        stats = getattr(self._fn, "stats", None)
        return bool(stats is not None and getattr(stats, "cache_misses", None))

    def _functions(self) -> set[Callable[..., Any]]:
        return {self._loops, *self._helpers}

    def _extra_signatures_cost(self) -> int:
        """Compile-time weight of the loops' signatures beyond the first (bytecode size)."""
        n = len(self._examples()) if self._examples else 0
        return max(n - 1, 0) * _bytecode_size(self._loops)

    def _resolve_examples(self) -> None:
        if self._examples is not None:
            for args in self._examples():
                self(*args)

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


def warm_up(workers: int | None = None) -> dict[str, str]:
    """Resolve every kernel that has an example now (import numba, load or compile the
    machine code), so that a real-time loop does not pay it on its first tick; returns
    :func:`status`.

    When the first unresolved kernel had to be compiled, the cache is taken to be cold
    and the remaining ones are shared with up to ``workers − 1`` helper processes
    (default: the usable cores, at most :data:`COMPILE_WORKERS`); a helper that fails
    only leaves its share to be compiled here.
    """
    pending = [k for k in _KERNELS if k._examples is not None and k._fn is None]
    if pending:
        first = pending.pop(0)
        first._resolve_examples()
        if pending and first.compiled_here:
            _compile_in_helpers(pending, _usable_cores() if workers is None else workers)
    for kernel in _KERNELS:
        kernel._resolve_examples()  # a cache hit for what the helpers compiled
    return status()


def _usable_cores() -> int:
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on every platform
        n = os.cpu_count() or 1
    return min(n, COMPILE_WORKERS)


def _compile_in_helpers(kernels: Sequence[Kernel], workers: int) -> None:
    """Compile ``kernels`` in ``workers`` processes, this one included.

    Kernels that share a compiled function (a helper, or one kernel's loops another's
    helper) stay in one process, which compiles the function once and loads it from the
    cache for the others; these groups are dealt out heaviest first to the least loaded
    process."""
    if workers < 2 or not sys.executable:
        return
    groups = _sharing_groups(kernels)
    shares: list[list[Kernel]] = [[] for _ in range(min(workers, len(groups)))]
    loads = [0] * len(shares)
    for group in sorted(groups, key=_group_cost, reverse=True):
        i = loads.index(min(loads))
        shares[i].extend(group)
        loads[i] += _group_cost(group)
    # the helpers import the package from where this process found it
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    children = []
    for share in shares[1:]:
        names = [f"{k._loops.__module__}:{k.name}" for k in share]
        try:
            children.append(
                subprocess.Popen(
                    [sys.executable, "-c", _CHILD_CODE, *names],
                    env=env,
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        except OSError:  # cannot start a process here: compile it all in this one
            shares[0].extend(share)
    for kernel in shares[0]:
        kernel._resolve_examples()
    for child in children:
        try:
            child.wait(timeout=_CHILD_TIMEOUT)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def _bytecode_size(fn: Callable[..., Any]) -> int:
    code = getattr(fn, "__code__", None)
    return len(code.co_code) if code is not None else 1


def _group_cost(group: Sequence[Kernel]) -> int:
    """A group's compile-time weight: the bytecode it compiles (numba's typing and
    lowering time grows with it), each shared function once."""
    functions = set().union(*(k._functions() for k in group))
    return sum(map(_bytecode_size, functions)) + sum(k._extra_signatures_cost() for k in group)


def _sharing_groups(kernels: Sequence[Kernel]) -> list[list[Kernel]]:
    """``kernels`` grouped by the functions they compile (connected components)."""
    groups: list[tuple[set[Callable[..., Any]], list[Kernel]]] = []
    for kernel in kernels:
        functions = kernel._functions()
        joined = [g for g in groups if g[0] & functions]
        for g in joined:
            groups.remove(g)
            functions |= g[0]
        members = [k for g in joined for k in g[1]] + [kernel]
        groups.append((functions, members))
    return [members for _, members in groups]


def _compile_named(names: Sequence[str]) -> None:
    """A helper process's work: resolve the kernels named ``module:name`` (writing the
    on-disk cache the parent then loads)."""
    wanted = set(names)
    for module in sorted({n.partition(":")[0] for n in names}):
        importlib.import_module(module)
    for kernel in _KERNELS:
        if f"{kernel._loops.__module__}:{kernel.name}" in wanted:
            kernel._resolve_examples()


def status() -> dict[str, str]:
    """Kernel name → the implementation it resolved to."""
    return {k.name: k.implementation for k in _KERNELS}
