"""util/pool.py: the ordered forked map the stages run independent work on."""

from __future__ import annotations

import multiprocessing
import os

import pytest

from weldpath.util.pool import can_fork, forked_map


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
