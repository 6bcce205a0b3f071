"""util/pool.py: the ordered forked map the stages run independent work on."""

from __future__ import annotations

import multiprocessing
import os
import time
from pathlib import Path

import pytest

from weldpath.util.pool import can_fork, forked_map, forked_task


def _pid_and_square(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


def test_forked_map_keeps_the_order_and_uses_other_processes() -> None:
    items = list(range(40))
    out = list(forked_map(_pid_and_square, items, 2))
    assert [v for _, v in out] == [x * x for x in items]
    if can_fork():
        assert any(pid != os.getpid() for pid, _ in out)
    serial = list(forked_map(_pid_and_square, items, 1))
    assert {pid for pid, _ in serial} == {os.getpid()}


def _fails_at_seven(x: int) -> int:
    if x == 7:
        raise ValueError("seven")
    return x


def test_an_error_in_a_worker_reaches_the_caller() -> None:
    with pytest.raises(ValueError, match="seven"):
        list(forked_map(_fails_at_seven, list(range(12)), 2))


def _nested(n: int) -> list[int]:
    return [v for _, v in forked_map(_pid_and_square, list(range(n)), 2)]


def test_a_daemonic_worker_maps_in_its_own_process() -> None:
    """A ``multiprocessing.Pool`` worker (daemonic: no children allowed) still gets its map,
    run serially."""
    if not can_fork():
        pytest.skip("no fork here")
    with multiprocessing.get_context("fork").Pool(2) as pool:
        assert pool.map(_nested, [3, 4]) == [[0, 1, 4], [0, 1, 4, 9]]


def test_a_forked_task_runs_beside_the_caller_and_returns_its_result(tmp_path: Path) -> None:
    """The task runs in another process (its pid, and a file it writes, seen by the caller),
    while the caller's block goes on; its exception reaches the caller."""
    mark = tmp_path / "ran"

    def task() -> int:
        mark.write_text("x")
        return os.getpid()

    with forked_task(task) as wait:
        pid = wait()
    assert mark.read_text() == "x"
    assert (pid != os.getpid()) == can_fork()

    def fails() -> None:
        raise ValueError("in the task")

    with pytest.raises(ValueError, match="in the task"), forked_task(fails) as wait_fail:
        wait_fail()


def test_a_failing_block_stops_its_forked_task(tmp_path: Path) -> None:
    """An exception in the block stops the task at once: it never finishes its work."""
    if not can_fork():
        pytest.skip("no fork here")
    mark = tmp_path / "finished"

    def slow() -> None:
        time.sleep(30)
        mark.write_text("x")

    t0 = time.monotonic()
    with pytest.raises(KeyError), forked_task(slow):
        time.sleep(0.2)  # (the task has started)
        raise KeyError("the caller failed")
    assert time.monotonic() - t0 < 10
    assert not mark.exists()
