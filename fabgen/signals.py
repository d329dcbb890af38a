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
