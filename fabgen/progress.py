"""Progress on stderr for the steps that take more than a moment.

Shown on a terminal; silent when stderr is not a terminal (a pipe, a log, a test) unless asked
with ``--progress``; never with ``-q``. ``-v`` adds the detail lines. Each line carries the
elapsed time since the command started, and counted steps their done/total::

    fabgen [  0.4 s] outlining the parts
    fabgen [  3.1 s] sweep points 3/8
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """A progress printer; call it with a message (``detail=True`` for ``-v`` only lines)."""

    def __init__(self, *, quiet: bool = False, verbose: bool = False, force: bool = False,
                 stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = not quiet and (tty or force or verbose)
        self.verbose = verbose and not quiet
        self.start = time.perf_counter()

    def __call__(self, message: str, *, detail: bool = False) -> None:
        from fabgen import signals

        signals.check()  # every step is a checkpoint for a swallowed SIGTERM/SIGHUP
        if not self.enabled or (detail and not self.verbose):
            return
        elapsed = time.perf_counter() - self.start
        print(f"fabgen [{elapsed:6.1f} s] {message}", file=self.stream, flush=True)

    def count(self, label: str, done: int, total: int) -> None:
        """A counted step: ``label done/total``."""
        self(f"{label} {done}/{total}")


def silent(message: str, *, detail: bool = False) -> None:
    """A progress callback that says nothing."""
