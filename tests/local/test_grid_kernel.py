"""The grid search kernel's open list and work arrays against a plain reference search.

The kernel's banded open list (a heap for the current band of f, lists for later bands) and
its lazy deletion must expand exactly the nodes, in exactly the order, of a textbook
best-first search with the same total order (f, then larger g, then smaller slot), also when
f is not monotone (weighted heuristic) and when the arrays must grow."""

from __future__ import annotations

import heapq
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from weldpath.environment.labelling import OBSTACLE
from weldpath.environment.motion import MOVES, cell_slot, empty_checker, slot_dims
from weldpath.local import grid_kernel
from weldpath.local.grid_search import ASTAR6, ASTAR26, search_grid


def _octile(d: np.ndarray) -> float:
    a, b, c = sorted((abs(int(v)) for v in d), reverse=True)
    return (a - b) + math.sqrt(2.0) * (b - c) + math.sqrt(3.0) * c


def reference(flags: np.ndarray, s: tuple, t: tuple, mode: int, weight: float) -> tuple:
    """Best-first search with heapq on (f, -g, slot); returns (expansions, path cells)."""
    by, bz, _ = slot_dims(flags.shape)
    moves = [m for m in MOVES if mode != ASTAR6 or np.abs(m).sum() == 1]
    free = flags == 0

    def legal(u: tuple, m: np.ndarray) -> bool:
        v = np.add(u, m)
        lo, hi = np.minimum(u, v), np.maximum(u, v)
        if (lo < 0).any() or (hi >= flags.shape).any():
            return False
        return bool(free[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1, lo[2] : hi[2] + 1].all())

    def h(u: tuple) -> float:
        d = np.subtract(u, t)
        return float(np.abs(d).sum()) if mode == ASTAR6 else _octile(d)

    g = {s: 0.0}
    parent = {s: s}
    closed: set = set()
    openl = [(weight * h(s), -0.0, cell_slot(s[0], s[1], s[2], by, bz), s)]
    expansions = 0
    while openl:
        _, ng, _, u = heapq.heappop(openl)
        if u in closed or -ng != g[u]:
            continue
        if u == t:
            path = [u]
            while path[-1] != s:
                path.append(parent[path[-1]])
            return expansions, path[::-1]
        closed.add(u)
        expansions += 1
        for m in moves:
            v = tuple(int(x) for x in np.add(u, m))
            if v in closed or not legal(u, m):
                continue
            cand = g[u] + float(np.sqrt((m * m).sum()))
            if cand < g.get(v, math.inf):
                g[v] = cand
                parent[v] = u
                heapq.heappush(
                    openl, (cand + weight * h(v), -cand, cell_slot(v[0], v[1], v[2], by, bz), v)
                )
    return expansions, []


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    density=st.sampled_from([0.1, 0.25, 0.35]),
    mode=st.sampled_from([ASTAR6, ASTAR26]),
    weight=st.sampled_from([1.0, 1.5, 3.0]),
)
def test_kernel_expands_as_the_reference(
    seed: int, density: float, mode: int, weight: float
) -> None:
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(3, 13)), int(rng.integers(3, 11)), int(rng.integers(3, 10)))
    flags = np.where(rng.random(shape) < density, OBSTACLE, 0).astype(np.uint8)
    free = np.argwhere(flags == 0)
    if len(free) < 2:
        return
    s, t = (tuple(int(x) for x in free[i]) for i in rng.choice(len(free), 2, replace=False))
    res = search_grid(flags, np.zeros(3), 1.0, 0.4, empty_checker(), s, t, mode, weight=weight)
    exp, path = reference(flags, s, t, mode, weight)
    if path:
        assert res.status.name == "FOUND"
        assert res.expansions == exp
        assert [tuple(c) for c in res.cells] == path
    else:
        assert res.status.name == "NO_PATH"


def test_open_list_and_state_reused_across_queries() -> None:
    """Open-list arrays of one row grow inside the kernel; later queries reuse the state (new
    stamps, no reset) and give the same results as a fresh workspace."""
    rng = np.random.default_rng(3)
    flags = np.where(rng.random((30, 28, 26)) < 0.2, OBSTACLE, 0).astype(np.uint8)
    free = np.argwhere(flags == 0)
    pairs = [tuple(int(x) for x in free[i]) for i in rng.choice(len(free), 12, replace=False)]
    queries = list(zip(pairs[::2], pairs[1::2], strict=True))

    def run() -> list:
        out = []
        for s, t in queries:
            r = search_grid(flags, np.zeros(3), 1.0, 0.4, empty_checker(), s, t, ASTAR26)
            out.append((r.status, r.expansions, r.cells.tolist()))
        return out

    first = run()
    assert all(r[0].name == "FOUND" for r in first)
    ws = grid_kernel.workspace(slot_dims(flags.shape)[2])
    ws.arrays = ws.arrays._replace(
        heap=np.empty((1, 3)), pool=np.empty((1, 2)), link=np.empty((1, 2), dtype=np.int64)
    )
    assert run() == first
    assert ws.arrays.heap.shape[0] > 1 and ws.arrays.pool.shape[0] > 1
    assert (ws.arrays.head == -1).all()  # every band emptied at the end of each search
    grid_kernel._LOCAL.cache = None  # a fresh workspace gives the same
    assert run() == first
