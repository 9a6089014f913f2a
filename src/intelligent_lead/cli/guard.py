"""One error handler for every ``ilead`` command.

:func:`guard_app` wraps each registered command so that, before its body runs, its
options are checked (:func:`intelligent_lead.cli.validate.check_parameters`; input paths
that are FIFOs or devices, and outputs that would overwrite an input, refused), its input
files are protected from every atomic write it makes
(:func:`intelligent_lead.atomic.protect_inputs`) and, while it runs, an error caused by
the input is printed as one ``error: …`` line with exit status 2:

* the package's own errors (:class:`~intelligent_lead.errors.IntelligentLeadError`);
* ``OSError`` (a file that cannot be read or written), named by its file;
* ``UnicodeDecodeError`` (a binary file given as text), named by the input file(s);
* ``ValueError``/``ArithmeticError`` raised while parsing or computing on input values
  (``float('x')``, a TOML/JSON syntax error, ``math domain error``), and the
  YAML/SQLite/image decoders' errors.

Anything else (``TypeError``, ``KeyError``, ``AttributeError``…) is a bug in the package:
it propagates with its traceback and exit status 1, never a silent success.
:class:`GuardedGroup` also turns click's usage errors into the same one-line form.
"""

from __future__ import annotations

import functools
import importlib
import sqlite3
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

import typer
from typer.core import TyperGroup

from intelligent_lead.errors import IntelligentLeadError

__all__ = [
    "EXIT_BAD_INPUT",
    "GuardedGroup",
    "current_context",
    "describe_input_error",
    "guard_app",
    "one_line",
]

EXIT_BAD_INPUT = 2
F = TypeVar("F", bound=Callable[..., Any])


def _click_module(name: str) -> Any:
    # Recent typer vendors click as typer._click; older releases use click itself.
    try:
        return importlib.import_module(f"typer._click.{name}")
    except ImportError:
        return importlib.import_module(f"click.{name}")


_cx: Any = _click_module("exceptions")
_globals: Any = _click_module("globals")


def current_context() -> Any:
    """The running command's click context (None outside a command)."""
    return _globals.get_current_context(silent=True)


def one_line(text: object) -> str:
    """``text`` on one line (a YAML or TOML parser's message spans several)."""
    return " ".join(str(text).split()) or "invalid input"


_one_line = one_line


def _input_files(values: dict[str, Any]) -> list[str]:
    found: list[str] = []
    for value in values.values():
        items = value if isinstance(value, list | tuple) else [value]
        for item in items:
            if not isinstance(item, Path | str) or not str(item) or len(str(item)) > 4096:
                continue
            try:
                if Path(item).is_file() and str(item) not in found:
                    found.append(str(item))
            except (OSError, ValueError):
                continue
    return found


def describe_input_error(exc: BaseException, inputs: Iterable[str] = ()) -> str | None:
    """The ``error:`` text for an exception caused by bad input; None for a bug."""
    names = ", ".join(inputs) or "the input"
    if isinstance(exc, IntelligentLeadError):
        return _one_line(str(exc))
    if isinstance(exc, UnicodeDecodeError):
        return f"{names}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start})"
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else names
        return _one_line(f"{where}: {exc.strerror or exc}")
    if isinstance(exc, RecursionError):
        return f"{names}: nested too deeply"
    if isinstance(exc, MemoryError):
        return f"{names}: too large to process in memory"
    if isinstance(exc, ValueError | ArithmeticError):
        return _one_line(f"{names}: {exc}")
    if isinstance(exc, sqlite3.DatabaseError):
        return _one_line(f"{names}: not a readable results database ({exc})")
    module = type(exc).__module__.split(".")[0]
    if module in ("yaml", "PIL", "tomllib", "zstandard", "compression", "backports"):
        return _one_line(f"{names}: {exc}")
    return None


def _opts(ctx: Any) -> dict[str, str]:
    if ctx is None:
        return {}
    labels: dict[str, str] = {}
    for param in ctx.command.params:
        if param.name is None:
            continue
        longest = max(param.opts, key=len) if param.opts else param.name
        labels[param.name] = longest if longest.startswith("-") else param.name.upper()
    return labels


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=EXIT_BAD_INPUT)


def guard(func: F) -> F:
    """Wrap one command callback with the checks and the error mapping above."""
    from intelligent_lead.atomic import protect_inputs
    from intelligent_lead.cli.validate import (
        check_inputs,
        check_outputs,
        check_parameters,
        protected_files,
    )

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        ctx = current_context()
        try:
            opts = _opts(ctx)
            check_parameters(kwargs, opts)
            check_inputs(kwargs, opts, ctx)
            check_outputs(kwargs, opts, ctx)
            with protect_inputs(protected_files(kwargs)):
                return func(*args, **kwargs)
        except (typer.Exit, typer.Abort, _cx.ClickException, KeyboardInterrupt):
            raise
        except Exception as exc:
            message = describe_input_error(exc, _input_files(kwargs))
            if message is None:
                raise
            raise _fail(message) from None

    return wrapper  # type: ignore[return-value]


def guard_app(app: typer.Typer) -> None:
    """Wrap every command registered on ``app`` and on its sub-apps (once each)."""
    for info in app.registered_commands:
        if info.callback is not None and not getattr(info.callback, "_ilead_guarded", False):
            info.callback = guard(info.callback)
            info.callback._ilead_guarded = True  # type: ignore[attr-defined]
    for group in app.registered_groups:
        if group.typer_instance is not None:
            guard_app(group.typer_instance)


class GuardedGroup(TyperGroup):
    """The root group: a usage error (bad option, bad value) is one ``error:`` line, exit 2.

    Built once per run with every command below it; each numeric or path parameter then
    checks the text the user typed (:func:`intelligent_lead.cli.typed.install`).
    """

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        from intelligent_lead.cli.typed import install

        install(self, _cx.BadParameter)

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except _cx.UsageError as exc:
            hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx is not None else ""
            raise _fail(_one_line(exc.format_message()) + hint) from None
        except _cx.ClickException as exc:
            raise _fail(_one_line(exc.format_message())) from None
