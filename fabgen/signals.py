"""SIGTERM / SIGHUP received while a command runs, remembered so they cannot be lost.

The CLI's handler raises :class:`~fabgen.errors.Terminated` at once; if that exception lands
where Python swallows it (a ``__del__``, a weakref callback), the signal is still recorded here
and :func:`check` raises it again at the next checkpoint: every progress line, and just before a
staged output is renamed into place, so a terminated run never replaces anything.
"""

from __future__ import annotations

from fabgen.errors import Terminated

received: list[int] = []


def check() -> None:
    """Raise Terminated if a termination signal arrived during this command."""
    if received:
        raise Terminated(received[0])
