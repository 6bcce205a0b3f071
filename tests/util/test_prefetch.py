"""The software prefetch compiles for the arrays the kernels give it and changes nothing."""

from __future__ import annotations

import numpy as np
from numba import njit

from weldpath.util.prefetch import prefetch

#: A record array like the grid search's state (16-byte records).
STATE = np.dtype([("g", np.float64), ("parent", np.int32), ("mark", np.int32)])


@njit(cache=False)
def _sum_prefetched(a: np.ndarray, order: np.ndarray) -> float:
    """Sum of ``a`` (1-D) in ``order``, each element prefetched a few steps ahead."""
    total = 0.0
    for n in range(order.shape[0]):
        if n + 4 < order.shape[0]:
            prefetch(a, order[n + 4])
        total += a[order[n]]
    return total


@njit(cache=False)
def _rows_prefetched(rows: np.ndarray, state: np.ndarray) -> float:
    """Sum of the first column of ``rows`` (2-D) and of the g of ``state`` (records), each
    row and record prefetched first."""
    total = 0.0
    for r in range(rows.shape[0]):
        prefetch(rows, r)
        total += rows[r, 0]
    for v in range(state.shape[0]):
        prefetch(state, v)
        total += state[v].g
    return total


def test_prefetch_leaves_results_unchanged() -> None:
    rng = np.random.default_rng(0)
    a = rng.random(10_000)
    order = rng.permutation(a.size).astype(np.int64)
    before = a.copy()
    want = 0.0
    for i in order:  # the same additions in the same order: the same float
        want += float(a[i])
    assert _sum_prefetched(a, order) == want
    assert np.array_equal(a, before)
    rows = rng.random((257, 3))
    state = np.zeros(300, dtype=STATE)
    state["g"] = rng.random(300)
    want = 0.0
    for r in range(rows.shape[0]):
        want += float(rows[r, 0])
    for v in range(state.shape[0]):
        want += float(state[v]["g"])
    assert _rows_prefetched(rows, state) == want
