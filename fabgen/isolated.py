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

from fabgen import signals

T = TypeVar("T")


#: children started and not yet joined or killed (see :func:`kill_children`)
_LIVE: set = set()


def kill_children() -> None:
    """Kill and reap every child still running: called before a staging folder is removed, so
    that no child can write into it (or make it again) afterwards, whatever was interrupted."""
    for proc in list(_LIVE):
        if proc.is_alive():
            proc.kill()
        proc.join()
        _LIVE.discard(proc)


def _sendable(exc: BaseException) -> BaseException:
    """``exc`` if it comes back whole from a pickle, else the nearest of its classes that does
    with its message alone (a fabgen error keeps its kind and exit code), else a RuntimeError
    naming it: an exception the parent could not unpickle would end it with a TypeError."""
    import pickle

    for cls in type(exc).__mro__:
        try:
            candidate = exc if cls is type(exc) else cls(str(exc))
            pickle.loads(pickle.dumps(candidate))
            return candidate
        except Exception:  # noqa: BLE001 - the next class, then the last resort
            continue
    return RuntimeError(f"{type(exc).__name__}: {exc}")


def _child(conn, fn, args, kwargs) -> None:
    try:
        conn.send((True, fn(*args, **kwargs)))
    except BaseException as exc:  # noqa: BLE001 - every error travels back to the parent
        conn.send((False, _sendable(exc)))
    finally:
        conn.close()


class Pending:
    """A call running in a forked child: :meth:`result` waits for it, :meth:`cancel` kills it.

    Use it as a context manager so that the child never outlives the block (an error or Ctrl-C
    in the parent kills it before the block is left)."""

    def __init__(self, fn: Callable[..., T], args: tuple, kwargs: dict) -> None:
        self._name = getattr(fn, "__name__", repr(fn))
        self._proc = None
        self._value = None
        self._done = False
        if ("fork" not in multiprocessing.get_all_start_methods()
                or multiprocessing.current_process().daemon):
            # no fork, or a child of this module (which may have none): run it here, now; in a
            # child, Ctrl-C reaches the parent, which kills the child and never uses its value
            self._value, self._done = fn(*args, **kwargs), True
            return
        ctx = multiprocessing.get_context("fork")
        self._receive, send = ctx.Pipe(duplex=False)
        # SIGTERM / SIGHUP between the fork and the registration are held back: a run ended by
        # one always finds the child in _LIVE and kills it before its staging folder goes
        with signals.held_back():
            self._proc = ctx.Process(target=_child, args=(send, fn, args, kwargs), daemon=True)
            self._proc.start()
            _LIVE.add(self._proc)
            send.close()

    def result(self) -> T:
        """The call's value (waiting for it), or its exception raised here."""
        if self._done:
            return self._value
        proc = self._proc
        try:
            try:
                ok, value = self._receive.recv()
            except EOFError:
                proc.join()
                raise RuntimeError(f"{self._name} died in its child process"
                                   f" (exit code {proc.exitcode})") from None
            proc.join()
            _LIVE.discard(proc)
        except BaseException:
            self.cancel()
            raise
        finally:
            self._receive.close()
        self._done = True
        if not ok:
            raise value
        self._value = value
        return value

    def cancel(self) -> None:
        """Kill the child if it still runs, and wait for it to end."""
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.kill()
            self._proc.join()
            _LIVE.discard(self._proc)

    def __enter__(self) -> "Pending":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.cancel()


def start_isolated(fn: Callable[..., T], *args, **kwargs) -> Pending:
    """Start ``fn(*args, **kwargs)`` in a forked child and return at once (see :class:`Pending`).
    The child must not print: its output would interleave with the parent's."""
    return Pending(fn, args, kwargs)


def call_isolated(fn: Callable[..., T], *args, **kwargs) -> T:
    """``fn(*args, **kwargs)`` computed in a forked child process; its exception re-raised here.

    KeyboardInterrupt (and SIGTERM through :class:`fabgen.errors.Terminated`) in the parent kills
    the child and propagates. Without ``fork`` (not POSIX) the call runs in this process.
    """
    with start_isolated(fn, *args, **kwargs) as job:
        return job.result()


def _cores() -> int:
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def may_split() -> bool:
    """Whether this process shares its work with a forked child: the command's own process
    (not a worker of a sweep's or a design's pool, nor a child of this module: those already
    run one per core) on a machine of two cores or more, where fork is there."""
    return (multiprocessing.parent_process() is None and _cores() >= 2
            and "fork" in multiprocessing.get_all_start_methods())


class _Counter:
    """The next item's index, shared by a process and its forked child (taken under a lock)."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("fork")
        self._value = ctx.RawValue("l", 0)
        self._lock = ctx.Lock()

    def take(self) -> int:
        with self._lock:
            i = self._value.value
            self._value.value = i + 1
        return i


def _take_until_raised(fn: Callable, items: list, counter: _Counter
                       ) -> tuple[dict, int | None, Exception | None]:
    """``fn`` of the items this process takes from ``counter``, until they run out or one
    raises: ({index: value}, that one's index or None, its exception or None)."""
    values = {}
    while (i := counter.take()) < len(items):
        try:
            values[i] = fn(items[i])
        except Exception as exc:  # noqa: BLE001 - raised in order by split_map
            return values, i, exc
    return values, None, None


def _taken_sent(fn: Callable, items: list, counter: _Counter) -> tuple[dict, int | None]:
    """:func:`_take_until_raised` as a child sends it: its exception stays there (it may not
    pickle; the item is computed again where it is raised)."""
    values, stop, _ = _take_until_raised(fn, items, counter)
    return values, stop


def split_map(fn: Callable[..., T], items, each: Callable | None = None) -> list[T]:
    """``[fn(x) for x in items]`` shared with a forked child beside this process where it may
    (:func:`may_split`), each taking the next item not yet taken: the same values in the same
    order, and the same exception, the first item's in order that raises (one that raised in
    the child, or that neither took once one had raised, is computed here, in order).
    ``each(item, value)`` is called in order for every value before that (a cache keeps what
    a loop would have kept)."""
    items = list(items)
    counter = None
    if len(items) >= 2 and may_split():
        try:
            counter = _Counter()
        except OSError:  # no shared semaphores here (a container without /dev/shm): alone
            counter = None
    if counter is None:
        out = []
        for x in items:
            out.append(fn(x))
            if each is not None:
                each(x, out[-1])
        return out
    with start_isolated(_taken_sent, fn, items, counter) as job:
        mine, my_stop, my_exc = _take_until_raised(fn, items, counter)
        theirs, _ = job.result() if my_stop != 0 else ({}, None)
    out = []
    for i, item in enumerate(items):
        if i in mine:
            out.append(mine[i])
        elif i in theirs:
            out.append(theirs[i])
        elif i == my_stop:
            raise my_exc
        else:  # it raised there, or came after one that raised: here, in order
            out.append(fn(item))
        if each is not None:
            each(item, out[-1])
    return out
