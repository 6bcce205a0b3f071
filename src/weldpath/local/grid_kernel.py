"""The Numba best-first search kernel behind :mod:`weldpath.local.grid_search` (A*, Lazy Theta*).

One kernel with a pluggable parent rule: the modes differ only in the neighbour set, the
heuristic and how a neighbour's parent is chosen. Moves are :func:`motion.move_ok` (the motion
rule, memoised per environment) and line of sight is the segment rule
(:mod:`weldpath.environment.motion`). Ties in the open list are broken by larger ``g`` then
smaller cell index, so results are deterministic. Per-grid-size work arrays are reused between
queries (a search stamp marks which entries are valid), so a query allocates nothing
proportional to the grid.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from typing import NamedTuple

import numpy as np
from numba import njit

from weldpath.environment.clearance import BucketedMesh
from weldpath.environment.coarse import region_at
from weldpath.environment.motion import (
    MOVES,
    cell_centre,
    cell_moves,
    cell_slot,
    memo_lookup,
    move_ok,
    segment_acceptable,
    slot_cell,
    small_pages,
)

#: Search modes of the kernel.
ASTAR6, ASTAR26, LAZY_THETA = 0, 1, 2
MODE_NAMES = {ASTAR6: "astar6", ASTAR26: "astar26", LAZY_THETA: "lazy-theta"}
#: Kernel outcomes.
FOUND, NO_PATH, STOPPED = 0, 1, 2

_SQ2, _SQ3 = math.sqrt(2.0), math.sqrt(3.0)
#: Unit-cell length of each of the 26 moves, and the move sets (indices into ``MOVES``).
_DLEN = np.sqrt((MOVES * MOVES).sum(axis=1)).astype(np.float64)
_AXIS = np.flatnonzero(np.abs(MOVES).sum(axis=1) == 1).astype(np.int64)
_ALL = np.arange(26, dtype=np.int64)


class CoarseGuide(NamedTuple):
    """The coarse level as the guided heuristic reads it (:func:`_guided`,
    :class:`~weldpath.environment.coarse.CoarseGraph`)."""

    labels: np.ndarray  #: (nx, ny, nz) region of each cell within its block (0: none)
    offsets: np.ndarray  #: index of the first region of each block
    block: int  #: block edge, cells
    dist: np.ndarray  #: coarse distance of each region to the goal, mm
    floor: float  #: the distance of regions the bounded coarse search did not settle


class SearchArrays(NamedTuple):
    """The per-slot work arrays of :func:`search` (valid where ``seen`` holds the stamp)."""

    g: np.ndarray  #: cost from the start
    f: np.ndarray  #: g plus the weighted heuristic
    parent: np.ndarray  #: int64 parent slot (the start is its own parent)
    seen: np.ndarray  #: int32 stamp of the search that reached the slot
    closed: np.ndarray  #: int32 stamp of the search that expanded the slot
    heap: np.ndarray  #: int64 open list (binary heap of slots)
    hpos: np.ndarray  #: int64 position of each slot in the heap, -1 if not in it


def move_set(mode: int) -> np.ndarray:
    """Indices into ``MOVES`` of the moves a search in ``mode`` uses."""
    return _AXIS if mode == ASTAR6 else _ALL


@njit(cache=True, inline="always")
def _before(a: int, b: int, f: np.ndarray, g: np.ndarray) -> bool:
    if f[a] != f[b]:
        return f[a] < f[b]
    if g[a] != g[b]:
        return g[a] > g[b]
    return a < b


@njit(cache=True)
def _sift_up(heap: np.ndarray, hpos: np.ndarray, pos: int, f: np.ndarray, g: np.ndarray) -> None:
    node = heap[pos]
    while pos > 0:
        up = (pos - 1) >> 1
        other = heap[up]
        if not _before(node, other, f, g):
            break
        heap[pos] = other
        hpos[other] = pos
        pos = up
    heap[pos] = node
    hpos[node] = pos


@njit(cache=True)
def _pop(heap: np.ndarray, hpos: np.ndarray, size: int, f: np.ndarray, g: np.ndarray) -> int:
    top = heap[0]
    hpos[top] = -1
    size -= 1
    if size > 0:
        node = heap[size]
        pos = 0
        while True:
            child = 2 * pos + 1
            if child >= size:
                break
            if child + 1 < size and _before(heap[child + 1], heap[child], f, g):
                child += 1
            if not _before(heap[child], node, f, g):
                break
            heap[pos] = heap[child]
            hpos[heap[pos]] = pos
            pos = child
        heap[pos] = node
        hpos[node] = pos
    return top


@njit(cache=True, inline="always")
def _heuristic(mode: int, di: int, dj: int, dk: int, cell: float) -> float:
    a, b, c = abs(di), abs(dj), abs(dk)
    if mode == ASTAR6:
        return cell * (a + b + c)
    if mode == ASTAR26:  # 3D octile: sort descending a >= b >= c
        if a < b:
            a, b = b, a
        if b < c:
            b, c = c, b
        if a < b:
            a, b = b, a
        return cell * ((a - b) + _SQ2 * (b - c) + _SQ3 * c)
    return cell * math.sqrt(a * a + b * b + c * c)


@njit(cache=True, inline="always")
def _guided(h: float, i: int, j: int, k: int, guide: CoarseGuide) -> float:
    """The heuristic ``h`` raised to the coarse-level distance of cell ``(i, j, k)``'s region
    to the goal (:mod:`weldpath.environment.coarse`); ``floor`` for regions the bounded coarse
    search did not settle."""
    r = region_at(guide.labels, guide.offsets, guide.block, i, j, k)
    if r < 0:
        return h
    d = guide.dist[r]
    if not d < np.inf:
        d = guide.floor
    return max(h, d)


@njit(cache=True)
def search(
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    mesh: BucketedMesh,
    memo: np.ndarray,
    s_idx: np.ndarray,
    t_idx: np.ndarray,
    mode: int,
    dsel: np.ndarray,
    weight: float,
    max_expansions: int,
    work: SearchArrays,
    stamp: int,
    guide: CoarseGuide,
    use_guide: bool,
) -> tuple[int, int, int, float]:
    """Best-first search from cell ``s_idx`` to ``t_idx`` over the moves ``MOVES[dsel]``;
    returns (outcome, expansions, line-of-sight tests, smallest f left open). The path is left
    in ``work.parent`` (cell slots, :func:`weldpath.environment.motion.cell_slot`; the start is
    its own parent): the work arrays are indexed by slot, so a search makes resident memory for
    the blocks it touches only. ``mesh`` is the checker's bucketed mesh
    (``ClearanceChecker.mesh``), ``memo`` the environment's move memo
    (:func:`weldpath.environment.motion.move_memo`). With ``use_guide`` the heuristic is raised
    to the coarse-level distance (``guide``, see :func:`_guided`): it is then no longer
    admissible, but leads the search along the corridor the coarse level found instead of
    flooding every cell nearer the goal as the crow flies."""
    nx, ny, nz = flags.shape
    by, bz = (ny + 7) >> 3, (nz + 7) >> 3
    g, f, parent, seen, closed = work.g, work.f, work.parent, work.seen, work.closed
    heap, hpos = work.heap, work.hpos
    sel = np.uint64(0)
    for e in range(dsel.shape[0]):
        sel |= np.uint64(1) << np.uint64(dsel[e])
    s = cell_slot(s_idx[0], s_idx[1], s_idx[2], by, bz)
    t = cell_slot(t_idx[0], t_idx[1], t_idx[2], by, bz)
    ti, tj, tk = t_idx[0], t_idx[1], t_idx[2]
    p0 = np.empty(3)
    p1 = np.empty(3)
    seen[s] = stamp
    g[s] = 0.0
    h0 = _heuristic(mode, s_idx[0] - ti, s_idx[1] - tj, s_idx[2] - tk, cell)
    if use_guide:
        h0 = _guided(h0, s_idx[0], s_idx[1], s_idx[2], guide)
    f[s] = weight * h0
    parent[s] = s
    heap[0] = s
    hpos[s] = 0
    size = 1
    expansions = 0
    los = 0
    while size > 0:
        u = _pop(heap, hpos, size, f, g)
        size -= 1
        ui, uj, uk = slot_cell(u, by, bz)
        if mode == LAZY_THETA and parent[u] != u:
            # Lazy Theta* SetVertex: the inherited parent link is valid only if its segment
            # passes the exact rule
            pu = parent[u]
            pi, pj, pk = slot_cell(pu, by, bz)
            los += 1
            # (motion.line_of_sight without its end-cell test: both cells are traversable)
            if not segment_acceptable(
                cell_centre(p0, origin, cell, pi, pj, pk),
                cell_centre(p1, origin, cell, ui, uj, uk),
                clearance,
                mesh,
            ):
                # no line of sight: best expanded grid neighbour (one exists, since u was
                # reached by a legal move from an expanded cell)
                best = np.inf
                bp = u
                for e in range(dsel.shape[0]):
                    d = dsel[e]
                    vi, vj, vk = ui - MOVES[d, 0], uj - MOVES[d, 1], uk - MOVES[d, 2]
                    if vi < 0 or vj < 0 or vk < 0 or vi >= nx or vj >= ny or vk >= nz:
                        continue
                    v = cell_slot(vi, vj, vk, by, bz)
                    if closed[v] != stamp:
                        continue
                    cand = g[v] + _DLEN[d] * cell
                    if cand < best:
                        legal = memo_lookup(memo, v, d)  # decided when v was expanded
                        if legal < 0:
                            legal = (
                                1
                                if move_ok(
                                    flags, memo, vi, vj, vk, d, origin, cell, clearance, mesh
                                )
                                else 0
                            )
                        if legal:
                            best = cand
                            bp = v
                parent[u] = bp
                g[u] = best
        if u == t:
            return FOUND, expansions, los, f[u]
        closed[u] = stamp
        expansions += 1
        if max_expansions > 0 and expansions >= max_expansions:
            return STOPPED, expansions, los, f[heap[0]] if size > 0 else np.inf
        pu = parent[u]
        pi, pj, pk = slot_cell(pu, by, bz)
        mu = cell_moves(flags, memo, ui, uj, uk, sel, origin, cell, clearance, mesh)
        for e in range(dsel.shape[0]):
            d = dsel[e]
            if not mu & (np.uint64(1) << np.uint64(d)):
                continue
            vi, vj, vk = ui + MOVES[d, 0], uj + MOVES[d, 1], uk + MOVES[d, 2]
            v = cell_slot(vi, vj, vk, by, bz)
            if closed[v] == stamp:
                continue
            if seen[v] != stamp:
                seen[v] = stamp
                g[v] = np.inf
                hpos[v] = -1
            if mode == LAZY_THETA:  # path 2: inherit u's parent, line of sight checked lazily
                ei, ej, ek = vi - pi, vj - pj, vk - pk
                cand = g[pu] + cell * math.sqrt(ei * ei + ej * ej + ek * ek)
                par = pu
            else:
                cand = g[u] + _DLEN[d] * cell
                par = u
            if cand < g[v]:
                g[v] = cand
                parent[v] = par
                hv = _heuristic(mode, vi - ti, vj - tj, vk - tk, cell)
                if use_guide:
                    hv = _guided(hv, vi, vj, vk, guide)
                f[v] = cand + weight * hv
                if hpos[v] < 0:
                    heap[size] = v
                    hpos[v] = size
                    size += 1
                _sift_up(heap, hpos, hpos[v], f, g)
    return NO_PATH, expansions, los, np.inf


@njit(cache=True)
def trace(parent: np.ndarray, s: int, t: int, by: int, bz: int) -> np.ndarray:
    """Cells (k, 3) from slot ``s`` to slot ``t`` along ``parent``."""
    n = 1
    v = t
    while v != s:
        v = parent[v]
        n += 1
    out = np.empty((n, 3), dtype=np.int64)
    v = t
    for r in range(n - 1, -1, -1):
        out[r, 0], out[r, 1], out[r, 2] = slot_cell(v, by, bz)
        v = parent[v]
    return out


class _Workspace:
    """Search arrays for one grid size (one entry per cell slot), valid entries marked by
    ``stamp``. Allocated but untouched, they cost address space, not memory."""

    def __init__(self, n: int) -> None:
        with small_pages():  # touched sparsely: 4 KiB pages, not 2 MiB ones
            self.arrays = SearchArrays(
                np.empty(n),
                np.empty(n),
                np.empty(n, dtype=np.int64),
                np.zeros(n, dtype=np.int32),
                np.zeros(n, dtype=np.int32),
                np.empty(n, dtype=np.int64),
                np.empty(n, dtype=np.int64),
            )
        self.stamp = 0
        self.expansions = 0  #: expansions of all searches on it so far

    def next_stamp(self) -> int:
        if self.stamp >= 2**31 - 2:
            self.arrays.seen[:] = 0
            self.arrays.closed[:] = 0
            self.stamp = 0
        self.stamp += 1
        return self.stamp


_LOCAL = threading.local()
_MAX_WORKSPACES = 2


#: Expansions after which a workspace is dropped and allocated afresh. Its pages stay
#: resident once touched, so a worker that plans legs all over a car body would otherwise end
#: up holding state for every block it ever searched (2.5 GB per worker at 4,000 welds); a
#: fresh workspace costs only the page faults of the next searches.
WORKSPACE_EXPANSIONS = 2_000_000


def workspace(n: int) -> _Workspace:
    """The thread's work arrays for ``n`` slots (reused between searches; renewed after
    :data:`WORKSPACE_EXPANSIONS`; see :func:`note_expansions`)."""
    cache: OrderedDict[int, _Workspace] = getattr(_LOCAL, "cache", None) or OrderedDict()
    _LOCAL.cache = cache
    ws = cache.pop(n, None)
    if ws is None or ws.expansions > WORKSPACE_EXPANSIONS:
        ws = _Workspace(n)
    cache[n] = ws
    while len(cache) > _MAX_WORKSPACES:
        cache.popitem(last=False)
    return ws
