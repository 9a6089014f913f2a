"""Run an emulator in its own process, as a real device runs outside the host.

Emulators are Python threads that wake every few milliseconds; inside the process under
test they compete for its interpreter lock with the loop they are meant to feed, and the
loop falls behind for reasons no robot has. :class:`RemoteEmulator` builds the emulator in
a forked child (the factory is not pickled) and forwards attribute reads, writes and
method calls over a pipe, so a test keeps writing ``servo.speeds`` or
``board.force_units = 0``.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import threading
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

_CALLABLE = "<callable>"


def _serve(factory: Callable[[], Any], conn: Connection) -> None:
    try:
        emu = factory()
        emu.start()
    except Exception:  # the parent raises it
        conn.send(("error", traceback.format_exc()))
        return
    conn.send(("ok", getattr(emu, "path", None)))
    while True:
        try:
            op, name, args = conn.recv()
        except EOFError:
            emu.stop()
            return
        try:
            if op == "get":
                value = getattr(emu, name)
                reply: Any = _CALLABLE if callable(value) else value
            elif op == "set":
                setattr(emu, name, args[0])
                reply = None
            elif op == "call":
                reply = getattr(emu, name)(*args)
            else:  # "stop"
                emu.stop()
                conn.send(("ok", None))
                return
            conn.send(("ok", reply))
        except Exception:
            conn.send(("error", traceback.format_exc()))


class RemoteEmulator:
    """An emulator built by ``factory`` in a child process; attributes forwarded.

    Args:
        factory: builds the (not yet started) emulator; called in the child.
    """

    def __init__(self, factory: Callable[[], Any]) -> None:
        ctx = multiprocessing.get_context("fork")
        parent, child = ctx.Pipe()
        object.__setattr__(self, "_conn", parent)
        object.__setattr__(self, "_lock", threading.Lock())
        proc = ctx.Process(target=_serve, args=(factory, child), daemon=True)
        object.__setattr__(self, "_proc", proc)
        proc.start()
        status, value = parent.recv()
        if status != "ok":
            raise RuntimeError(f"emulator failed to start:\n{value}")
        object.__setattr__(self, "path", value)

    def _ask(self, op: str, name: str, args: tuple[Any, ...] = ()) -> Any:
        with self._lock:
            self._conn.send((op, name, args))
            status, value = self._conn.recv()
        if status != "ok":
            raise RuntimeError(f"emulator {op} {name} failed:\n{value}")
        return value

    def __getattr__(self, name: str) -> Any:
        value = self._ask("get", name)
        if isinstance(value, str) and value == _CALLABLE:
            return lambda *args: self._ask("call", name, args)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        self._ask("set", name, (value,))

    def stop(self) -> None:
        """Stop the emulator and its process."""
        if self._proc.is_alive():
            with contextlib.suppress(EOFError, OSError, RuntimeError):
                self._ask("stop", "")
        self._proc.join(timeout=3.0)
        if self._proc.is_alive():
            self._proc.kill()
        self._conn.close()
