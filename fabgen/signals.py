"""SIGTERM / SIGHUP received while a command runs, remembered so they cannot be lost.

The CLI's handler raises :class:`~fabgen.errors.Terminated` at once; if that exception lands
where Python swallows it (a ``__del__``, a weakref callback), the signal is still recorded here
and :func:`check` raises it again at the next checkpoint: every progress line, and just before a
staged output is renamed into place, so a terminated run never replaces anything.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from fabgen.errors import Terminated

received: list[int] = []
#: the outputs this command has renamed into place (a signal after that is reported so)
committed: list[str] = []
#: while > 0 the CLI's handler only records a signal (see :func:`held_back`)
holding = 0


def check() -> None:
    """Raise Terminated if a termination signal arrived during this command."""
    if received:
        raise Terminated(received[0])


@contextlib.contextmanager
def held_back() -> Iterator[None]:
    """A termination signal arriving inside the block is recorded and raised when it ends: for
    steps that must not be cut in two (a child forked but not yet registered for killing)."""
    global holding
    holding += 1
    try:
        yield
    finally:
        holding -= 1
    if not holding:
        check()


@contextlib.contextmanager
def blocked() -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP wait until the block ends, then act as they would have: for
    the swap of a finished output into place, which must happen whole or not at all. (Python
    handlers that only record the signal: a thread mask would not do, since a signal sent to the
    process may land on any of numpy's threads.)"""
    import signal

    wanted = [signal.SIGINT, signal.SIGTERM] + ([signal.SIGHUP] if hasattr(signal, "SIGHUP")
                                                else [])
    pending: list[int] = []
    try:
        old = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in wanted}
    except ValueError:  # not the main thread: nothing to hold back
        yield
        return
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    if pending:
        handler = old[pending[0]]
        if callable(handler):
            handler(pending[0], None)  # the CLI's: KeyboardInterrupt or Terminated
        if pending[0] == signal.SIGINT:
            raise KeyboardInterrupt
