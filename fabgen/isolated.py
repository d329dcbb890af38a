"""Run a function in a child process so that Ctrl-C always reaches fabgen.

Some native optimisers (spyrrow's nester) install their own SIGINT handler: Ctrl-C then ends
their search early and they return a *different* result, and Python never sees the interrupt.
:func:`call_isolated` runs such a function in a forked child; the parent keeps Python's own
handler, so Ctrl-C raises KeyboardInterrupt here, the child is killed and its result, if any,
is never used.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def _child(conn, fn, args, kwargs) -> None:
    try:
        conn.send((True, fn(*args, **kwargs)))
    except BaseException as exc:  # noqa: BLE001 - every error travels back to the parent
        try:
            conn.send((False, exc))
        except Exception:  # an exception that does not pickle
            conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        conn.close()


def call_isolated(fn: Callable[..., T], *args, **kwargs) -> T:
    """``fn(*args, **kwargs)`` computed in a forked child process; its exception re-raised here.

    KeyboardInterrupt (and SIGTERM through :class:`fabgen.errors.Terminated`) in the parent kills
    the child and propagates. Without ``fork`` (not POSIX) the call runs in this process.
    """
    if "fork" not in multiprocessing.get_all_start_methods():
        return fn(*args, **kwargs)
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, fn, args, kwargs), daemon=True)
    proc.start()
    send.close()
    try:
        try:
            ok, value = receive.recv()
        except EOFError:
            proc.join()
            raise RuntimeError(f"{getattr(fn, '__name__', fn)} died in its child process"
                               f" (exit code {proc.exitcode})") from None
        proc.join()
    except BaseException:
        if proc.is_alive():
            proc.kill()
            proc.join()
        raise
    finally:
        receive.close()
    if not ok:
        raise value
    return value
