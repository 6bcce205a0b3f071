"""Process pools for the stages' independent work: the start method, a clean stop on an
interruption, and an ordered map over forked workers that inherit the caller's state.

Coal and the Numba kernels hold the GIL, so threads do not help; with ``fork`` the workers
share the parent's memory (collision scenes, grids) instead of receiving copies.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")

#: The state :func:`forked_map` hands its workers (set in the parent just before the fork).
_STATE: dict[str, Any] = {}


def pool_context() -> Any:
    """``fork`` where the platform has it (the caller's state is then shared, not copied),
    else the platform's default (spawn on macOS and Windows)."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context(
        "fork" if "fork" in methods and sys.platform != "darwin" else None
    )


def can_fork() -> bool:
    """Whether :func:`forked_map` can run in processes here (else it runs in this one): the
    platform forks, and this process may have children (a daemonic one, such as a Dask
    worker's or a ``multiprocessing.Pool``'s, may not)."""
    if multiprocessing.current_process().daemon:
        return False
    return pool_context().get_start_method() == "fork"


def stop_pool(pool: Executor) -> None:
    """Terminate a process pool's workers at once (an interruption: their work is lost)."""
    procs = getattr(pool, "_processes", None) or {}
    for proc in list(procs.values()):
        if proc.is_alive():
            proc.terminate()
    for proc in list(procs.values()):
        proc.join(timeout=2.0)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (Ctrl-C is the parent's to handle)


def _call(key: str, item: Any) -> Any:
    return _STATE[key](item)


def forked_map(fn: Callable[[Any], T], items: Sequence[Any], workers: int) -> Iterator[T]:
    """``fn(item)`` for every item, yielded in order: in this process when ``workers`` <= 1,
    for fewer than two items, or where processes cannot fork; else in ``workers`` forked
    processes, which inherit ``fn`` and everything it reaches (nothing is pickled but the
    items and the results). On an interruption the workers are stopped at once before the
    exception goes on."""
    if workers <= 1 or len(items) < 2 or not can_fork():
        for item in items:
            yield fn(item)
        return
    key = f"fn{id(fn)}"
    _STATE[key] = fn
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(items)), mp_context=pool_context(), initializer=_ignore_sigint
    )
    futures: list[Future] = []
    try:
        futures = [pool.submit(_call, key, item) for item in items]
        for fut in futures:
            yield fut.result()
    except BaseException:
        stop_pool(pool)  # (no cancel(): the pool would then fail on the cancelled futures)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _STATE.pop(key, None)


@contextlib.contextmanager
def forked_task(fn: Callable[[], T]) -> Iterator[Callable[[], T]]:
    """Run ``fn()`` in a forked process while the block goes on; the block gets a function
    that waits for it and returns its result (or raises its exception). Where processes
    cannot fork, that function runs ``fn()`` here. If the block raises, the process is
    stopped at once before the exception goes on."""
    if not can_fork():
        yield fn
        return
    key = f"task{id(fn)}"
    _STATE[key] = lambda _: fn()
    pool = ProcessPoolExecutor(max_workers=1, mp_context=pool_context(), initializer=_ignore_sigint)
    try:
        fut = pool.submit(_call, key, None)
        yield fut.result
    except BaseException:
        stop_pool(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _STATE.pop(key, None)
