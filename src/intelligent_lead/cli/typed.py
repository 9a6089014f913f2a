"""What the user typed, checked before typer converts it.

typer/click convert an option's text with Python's ``float()``/``int()`` and
``pathlib.Path()``, which lose or accept too much:

* ``float()`` reads ``1_0`` as 10, ``" 5 "`` as 5, ``١٢`` (Arabic-Indic digits) as 12,
  and ``inf``, ``nan`` and ``1e999`` as non-finite numbers; typer's integer parser reads
  ``10.0`` as 10.
* ``Path("")`` is ``Path(".")``, the current folder (``run --out "$UNSET"`` in an empty
  folder wrote there), and an empty ``--scenario`` or ``--host`` silently meant the
  default;
* ``Path("newdir/")`` is ``Path("newdir")``: the trailing ``/`` by which the user said
  "a folder" is gone before any check sees it, so ``-o newdir/`` wrote a *file* ``newdir``.

:func:`install` wraps every parameter of a click command tree (once, when the root group
is built) so that no option or argument may be empty, the text of a numeric option must
be a plain decimal number (:data:`NUMBER`, :data:`INTEGER`) that is finite, and a path
written as a folder (ending in ``/``, ``/.`` or ``/..``) is remembered in the click
context, where :func:`written_as_folder` finds it. Options holding several numbers in one
string (``--joints 0.1,0.2,…``, ``--start X,Y,YAW``) are parsed with :func:`parse_numbers`,
the same grammar.
"""

from __future__ import annotations

import inspect
import math
import os
import re
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any

from intelligent_lead.errors import InvalidInputError

__all__ = [
    "INTEGER",
    "NUMBER",
    "install",
    "number_problem",
    "parse_number",
    "parse_numbers",
    "written_as_folder",
]

NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A decimal number as the options take it: ASCII digits, optional sign, fraction and
exponent; no ``_`` digit separators, no spaces, no ``inf``/``nan``, no hexadecimal."""
INTEGER = re.compile(r"[+-]?[0-9]+")
"""An integer option's text: ASCII digits with an optional sign."""

_EMPTY = "'' is empty (an unset shell variable?); give a value or leave the option out"
_FOLDER_KEY = "intelligent_lead.folder_paths"
_CHECKED = "_ilead_typed"


def number_problem(text: str, *, integer: bool = False) -> str | None:
    """Why ``text`` is not an acceptable number (None when it is)."""
    grammar = INTEGER if integer else NUMBER
    if grammar.fullmatch(text) is None:
        kind = "an integer (digits, optional sign)" if integer else "a plain decimal number"
        extra = "; no '_', spaces, inf or nan"
        return f"{text!r} is not {kind}{extra}"
    if not integer and not math.isfinite(float(text)):
        return f"{text!r} is not finite (beyond ±1.8e308)"
    return None


def parse_number(text: str, label: str, *, integer: bool = False) -> float:
    """``text`` as a finite number, or :class:`InvalidInputError` naming ``label``."""
    problem = number_problem(text, integer=integer)
    if problem is not None:
        raise InvalidInputError(f"{label}: {problem}")
    return float(text)


def parse_numbers(text: str, count: int, label: str, unit: str = "") -> tuple[float, ...]:
    """``"1.0, 2.5"`` → (1.0, 2.5): exactly ``count`` comma-separated numbers.

    Spaces around the commas are allowed; an empty item (``"1,,2"``) is not.

    Raises:
        InvalidInputError: naming ``label`` and the text given.
    """
    what = f"{count} comma-separated numbers" + (f" ({unit})" if unit else "")
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != count:
        raise InvalidInputError(
            f"{label} must be {what}: it needs {count} values, got {len(parts)} in {text!r}"
        )
    values = []
    for k, part in enumerate(parts, start=1):
        problem = number_problem(part)
        if problem is not None:
            raise InvalidInputError(f"{label} must be {what}; item {k} of {text!r}: {problem}")
        values.append(float(part))
    return tuple(values)


def written_as_folder(name: str, ctx: Any = None) -> str | None:
    """The text of path parameter ``name`` when the user wrote it as a folder, else None.

    ``ctx`` is the command's click context (default: the current one).
    """
    if ctx is None:
        from intelligent_lead.cli.guard import current_context

        ctx = current_context()
    if ctx is None:
        return None
    found: dict[str, str] = ctx.meta.get(_FOLDER_KEY, {})
    return found.get(name)


def _is_folder_syntax(text: str) -> bool:
    seps = (os.sep, os.altsep) if os.altsep else (os.sep,)
    stripped = text.rstrip("".join(seps))
    if stripped != text:
        return True
    last = re.split("|".join(re.escape(s) for s in seps), text)[-1]
    return last in (".", "..") and len(text) > len(last)


def _kind(annotation: Any) -> type | None:
    """int, float, str or Path for a parameter annotated with one (optional, or a list)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType, list, tuple):
        kinds: set[type] = {k for k in map(_kind, typing.get_args(annotation)) if k is not None}
        return kinds.pop() if len(kinds) == 1 else None
    if annotation is bool:
        return None
    if annotation is str:
        return str
    if annotation is float:
        return float
    if annotation is int:
        return int
    if isinstance(annotation, type) and issubclass(annotation, Path):
        return Path
    return None


def _annotations(command: Any) -> dict[str, Any]:
    callback = getattr(command, "callback", None)
    if callback is None:
        return {}
    try:
        return typing.get_type_hints(inspect.unwrap(callback))
    except (NameError, TypeError):  # an annotation that cannot be evaluated: no checks
        return {}


def _wrap(param: Any, kind: type, bad_parameter: Callable[..., Exception]) -> None:
    original = param.process_value

    def process_value(ctx: Any, value: Any) -> Any:
        items = value if isinstance(value, list | tuple) else (value,)
        for item in items:
            if not isinstance(item, str):
                continue  # a default, already a number or a Path
            if not item:
                raise bad_parameter(_EMPTY, ctx=ctx, param=param)
            if "\0" in item:  # only in-process: a real argv cannot hold one
                raise bad_parameter(f"{item!r} holds a NUL byte", ctx=ctx, param=param)
            if kind is str:
                continue
            if kind is Path:
                if _is_folder_syntax(item):
                    ctx.meta.setdefault(_FOLDER_KEY, {})[param.name] = item
                continue
            problem = number_problem(item, integer=kind is int)
            if problem is not None:
                raise bad_parameter(problem, ctx=ctx, param=param)
        return original(ctx, value)

    param.process_value = process_value
    setattr(param, _CHECKED, True)


def install(command: Any, bad_parameter: Callable[..., Exception]) -> None:
    """Check the typed text of every numeric and path parameter of ``command`` and of
    its subcommands (see the module docstring); ``bad_parameter`` is click's
    ``BadParameter`` (the vendored or the installed click)."""
    hints = _annotations(command)
    for param in getattr(command, "params", ()):
        if getattr(param, _CHECKED, False) or param.name is None:
            continue
        kind = _kind(hints.get(param.name))
        if kind is not None:
            _wrap(param, kind, bad_parameter)
    for sub in getattr(command, "commands", {}).values():
        install(sub, bad_parameter)
