"""Atomic output files: write to a temporary file beside the target, then rename.

Every file the package writes for a user goes through :func:`atomic_write`, so a failed
or interrupted run never leaves a half-written output and never destroys an existing one:
the new content replaces the old only once it is complete and flushed to disk
(``os.replace`` is atomic within one filesystem, which is why the temporary file lives in
the target's own folder).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any, Literal, overload

from intelligent_lead.errors import OutputError
from intelligent_lead.input_files import special_file_kind

__all__ = [
    "atomic_write",
    "check_output_path",
    "protect_inputs",
    "refuse_overwriting_inputs",
    "save_figure_atomic",
    "write_bytes_atomic",
    "write_text_atomic",
]


_PROTECTED: contextvars.ContextVar[tuple[Path, ...]] = contextvars.ContextVar(
    "intelligent_lead_protected_inputs", default=()
)


@contextlib.contextmanager
def protect_inputs(paths: Iterable[str | Path]) -> Iterator[None]:
    """Inside the block, no :func:`atomic_write` may replace one of ``paths``.

    A command's output folder may hold its input (``sweep report R --out DIR`` with
    ``DIR/summary.json`` the results file): the guard of every ``ilead`` command protects
    its input files here, so the write that would replace one is refused, whichever file
    name the command chose.
    """
    token = _PROTECTED.set(_PROTECTED.get() + tuple(Path(p) for p in paths))
    try:
        yield
    finally:
        _PROTECTED.reset(token)


def check_output_path(path: str | Path) -> Path:
    """``path`` as a Path after checking that a file can be created there.

    Missing parent folders are allowed: :func:`atomic_write` creates them (``mkdir -p``),
    as every command's output folder is created.

    Raises:
        OutputError: a parent is not a folder (a file), or ``path`` is a folder, a FIFO,
            a device, a socket or an input protected by :func:`protect_inputs`.
    """
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"{target}: is a directory, not an output file")
    kind = special_file_kind(target)
    if kind is not None:
        # The rename that makes a write atomic would replace the device node or FIFO
        # itself (as root, ``-o /dev/null`` would turn /dev/null into a regular file).
        raise OutputError(f"{target}: is {kind}; outputs are written as regular files")
    parent = target.parent if str(target.parent) else Path(".")
    existing = next((p for p in (parent, *parent.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        raise OutputError(f"{target}: {existing} is not a folder")
    protected = _PROTECTED.get()
    if protected and target.exists():
        refuse_overwriting_inputs([target], protected)
    return target


def refuse_overwriting_inputs(outputs: Iterable[str | Path], inputs: Iterable[str | Path]) -> None:
    """Raise :class:`OutputError` when an output resolves to one of the inputs.

    Resolution follows symbolic links and ``..``; two names of one file (hard links) are
    caught by comparing device and inode.
    """
    ins = [Path(p) for p in inputs]
    for out in outputs:
        out_path = Path(out)
        for src in ins:
            if _same_file(out_path, src):
                raise OutputError(
                    f"output {out_path} is the input {src}; an input is never overwritten"
                )


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except (OSError, RuntimeError):  # RuntimeError: a symlink loop, before Python 3.13
        return False


@overload
def atomic_write(
    path: str | Path,
    mode: Literal["w"] = "w",
    *,
    encoding: str = "utf-8",
    newline: str | None = None,
) -> contextlib.AbstractContextManager[IO[str]]: ...
@overload
def atomic_write(
    path: str | Path, mode: Literal["wb"], *, encoding: str = "utf-8", newline: str | None = None
) -> contextlib.AbstractContextManager[IO[bytes]]: ...
def atomic_write(
    path: str | Path, mode: str = "w", *, encoding: str = "utf-8", newline: str | None = None
) -> contextlib.AbstractContextManager[IO[Any]]:
    """Context manager giving a file whose content replaces ``path`` on a clean exit.

    On an exception inside the block the temporary file is removed and ``path`` keeps
    its old content (or stays absent).

    Raises:
        OutputError: a parent of ``path`` is a file, ``path`` is a folder, or the file
            (or a missing parent folder) cannot be created or renamed (permissions, a
            full disk).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', not {mode!r}")
    return _atomic(check_output_path(path), mode, encoding, newline)


@contextlib.contextmanager
def _atomic(target: Path, mode: str, encoding: str, newline: str | None) -> Iterator[IO[Any]]:
    parent = target.parent if str(target.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write ({exc.strerror or exc})") from None
    tmp = Path(tmp_name)
    try:
        if mode == "wb":
            fh: IO[Any] = os.fdopen(fd, "wb")
        else:
            fh = os.fdopen(fd, "w", encoding=encoding, newline=newline)
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600; give the output the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{target}: cannot write ({exc.strerror or exc})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str, *, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`)."""
    with atomic_write(path, "w", encoding=encoding) as fh:
        fh.write(text)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_write`)."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)


def save_figure_atomic(fig: Any, path: str | Path, **kwargs: Any) -> None:
    """``fig.savefig`` through :func:`atomic_write` (the format from the file's suffix)."""
    target = Path(path)
    fmt = kwargs.pop("format", None) or target.suffix.lstrip(".") or "png"
    with atomic_write(target, "wb") as fh:
        fig.savefig(fh, format=fmt, **kwargs)
