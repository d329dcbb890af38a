"""fabgen.isolated.split_map: work shared with a forked child gives what the loop gives (issue 26)."""

from __future__ import annotations

import os

import pytest

from fabgen import isolated
from fabgen.isolated import split_map


class Refused(Exception):
    """An exception that does not travel back from a child (its __init__ takes two values)."""

    def __init__(self, message: str, where: int) -> None:
        super().__init__(message)
        self.where = where


@pytest.fixture
def split(monkeypatch):
    monkeypatch.setattr(isolated, "may_split", lambda: True)


def test_values_in_order_some_of_them_from_a_child(split):
    import time

    def fn(x):
        time.sleep(0.02)  # long enough for the child to take some
        return x * x, os.getpid()

    pids = split_map(fn, range(9))
    assert [v for v, _ in pids] == [x * x for x in range(9)]
    by = {p for _, p in pids}
    assert os.getpid() in by and len(by) == 2


@pytest.mark.parametrize("bad", [0, 1, 2, 3, 5])
def test_the_first_failure_in_order_is_raised_here_whichever_side_made_it(split, bad):
    seen = []

    def fn(x):
        if x >= bad:
            raise Refused(f"item {x}", x)
        return x

    with pytest.raises(Refused) as err:
        split_map(fn, range(6), each=lambda x, v: seen.append((x, v)))
    assert err.value.where == bad  # the loop's own exception, with its attributes
    assert seen == [(x, x) for x in range(bad)]  # what a loop had kept before it


def test_each_sees_every_value_in_order(split):
    seen = []
    assert split_map(str, [3, 1, 2], each=lambda x, v: seen.append((x, v))) == ["3", "1", "2"]
    assert seen == [(3, "3"), (1, "1"), (2, "2")]


def test_a_worker_of_a_pool_does_its_work_itself():
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=1) as pool:
        pids = pool.submit(_pids_in_a_worker).result()
    assert len(set(pids)) == 1


def _pids_in_a_worker() -> list[int]:
    return split_map(lambda x: os.getpid(), range(4))


def test_without_shared_semaphores_the_loop_runs_here(split, monkeypatch):
    def refused():
        raise OSError(38, "Function not implemented")

    monkeypatch.setattr(isolated, "_Counter", refused)
    assert split_map(lambda x: (x, os.getpid()), range(3)) == [(x, os.getpid()) for x in range(3)]


def _raise(exc):
    raise exc


def test_a_childs_error_comes_back_whole_or_as_its_nearest_kind():
    """An error raised in a forked child is raised in the parent as itself where it pickles
    whole (CrampedCorner and SnapArmBlocked with their points), else as the nearest of its
    classes that does (a fabgen error keeps its kind, so its exit code)."""
    import numpy as np

    from fabgen.errors import GeometryError
    from fabgen.isolated import call_isolated
    from fabgen.parts.flat import CrampedCorner
    from fabgen.parts.outline import SnapArmBlocked

    with pytest.raises(CrampedCorner) as err:
        call_isolated(_raise, CrampedCorner("cramped", (1.5, 2.0)))
    assert err.value.point == (1.5, 2.0) and str(err.value) == "cramped"
    with pytest.raises(SnapArmBlocked) as err:
        call_isolated(_raise, SnapArmBlocked("blocked", np.array([[1.0, 2.0, 3.0]])))
    assert err.value.positions_mm.tolist() == [[1.0, 2.0, 3.0]]

    class Odd(GeometryError):
        def __init__(self, message, extra):
            super().__init__(message)
            self.extra = extra

    with pytest.raises(GeometryError) as err:
        call_isolated(_raise, Odd("odd one", object()))
    assert type(err.value) is GeometryError and str(err.value) == "odd one"
