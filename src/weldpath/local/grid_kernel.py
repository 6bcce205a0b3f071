"""The Numba best-first search kernel behind :mod:`weldpath.local.grid_search` (A*, Lazy Theta*).

One kernel with a pluggable parent rule: the modes differ only in the neighbour set, the
heuristic and how a neighbour's parent is chosen. Moves follow the motion rule
(:mod:`weldpath.environment.motion`): every cell of a move's bounding box traversable, and the
exact segment rule (memoised per environment, :func:`~weldpath.environment.motion.cell_moves`)
when either end is NEAR. Ties in the open list are broken by larger ``g`` then smaller cell
slot, so results are deterministic.

What makes it fast on car-body grids (tens of millions of cells, searches of millions of
expansions), measured in ``benchmarks/bench_local.py --large``:

* **One 16-byte record per cell slot** (``g``, parent, mark): a node costs one cache line and
  one page, not one in each of seven arrays. The mark is ``2 * stamp`` once the search reached
  the slot and ``2 * stamp + 1`` once it expanded it, so a new query invalidates everything
  without touching the arrays.
* **The open list holds its keys**: rows ``(f, g, slot)`` of a 4-ary heap for the current
  half-cell band of f, compared without reading the per-cell state; an improved node in the
  heap is pushed again and the stale row is dropped when it surfaces (no position index).
  Later bands are lists of ``(h, slot)`` entries in 64-entry chunks, one per node and band,
  read with the node's g when the band is moved into the heap (:func:`_q_push`), so a node
  improved five times before it is expanded (typical on an open map) costs one entry, not
  five rows. The order of expansions is the same as with a decrease-key heap, since the key
  ``(f, -g, slot)`` is a total order.
* **No reference counting and fewer cache misses in the loop**: the loop's helpers are
  compiled without Numba's reference counts (:data:`_hot`), the loop returns to grow an
  array instead of rebinding it, and the neighbourhood of the likely next node is
  prefetched while this one is expanded (:mod:`weldpath.util.prefetch`).
* **Moves from the 3 x 3 x 3 neighbourhood**: one pass over the 27 cells gives a traversable
  and a NEAR mask; a move is legal by cells when its bounding-box mask is covered, and only
  moves with a NEAR end go to the move memo (and the mesh). Neighbour slots inside a block are
  the cell's slot plus a constant.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from typing import NamedTuple

import numpy as np
from numba import njit

from weldpath.environment.coarse import region_at
from weldpath.environment.labelling import BLOCKED, NEAR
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
from weldpath.local.kernel_types import GridMotion
from weldpath.util.jit import hot
from weldpath.util.prefetch import prefetch

#: Search modes of the kernel.
ASTAR6, ASTAR26, LAZY_THETA = 0, 1, 2
MODE_NAMES = {ASTAR6: "astar6", ASTAR26: "astar26", LAZY_THETA: "lazy-theta"}
#: Kernel outcomes.
FOUND, NO_PATH, STOPPED = 0, 1, 2

_SQ2, _SQ3 = math.sqrt(2.0), math.sqrt(3.0)
_BLOCKED, _NEAR = np.uint8(BLOCKED), np.uint8(NEAR)
#: Unit-cell length of each of the 26 moves, and the move sets (indices into ``MOVES``).
_DLEN = np.sqrt((MOVES * MOVES).sum(axis=1)).astype(np.float64)
_AXIS = np.flatnonzero(np.abs(MOVES).sum(axis=1) == 1).astype(np.int64)
_ALL = np.arange(26, dtype=np.int64)


def _box_masks() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per move: the 27-bit mask of its bounding box in the 3 x 3 x 3 neighbourhood (bit
    ``9 (a + 1) + 3 (b + 1) + (c + 1)`` for the cell at offset ``(a, b, c)``), the bit of its end
    cell, and its slot offset inside a block (:func:`~weldpath.environment.motion.cell_slot`)."""
    box = np.zeros(26, dtype=np.int64)
    end = np.zeros(26, dtype=np.int64)
    for d, (di, dj, dk) in enumerate(MOVES):
        for a in range(min(0, di), max(0, di) + 1):
            for b in range(min(0, dj), max(0, dj) + 1):
                for c in range(min(0, dk), max(0, dk) + 1):
                    box[d] |= 1 << (9 * (a + 1) + 3 * (b + 1) + (c + 1))
        end[d] = 1 << (9 * (di + 1) + 3 * (dj + 1) + (dk + 1))
    step = (MOVES[:, 0] << 6) + (MOVES[:, 1] << 3) + MOVES[:, 2]
    return box, end, step.astype(np.int64)


_BOX, _END, _STEP = _box_masks()
#: The inner loop's helpers: compiled without reference counts (:data:`weldpath.util.jit.hot`).
_hot = hot
_CENTRE = 1 << 13  #: the cell itself in the 27-bit neighbourhood masks
#: dtype of the per-slot search record (``parent`` int64 on grids of 2**31 slots or more).
STATE = np.dtype([("g", np.float64), ("parent", np.int32), ("mark", np.int32)])
STATE64 = np.dtype([("g", np.float64), ("parent", np.int64), ("mark", np.int64)])
#: Band width of the open list, in cells of f (:func:`_q_push`).
_BAND_CELLS = 0.5
#: Columns of an open-list row: f, g, slot (exact in a float64 below 2**53).
_HEAP_COLS = 3
#: Rows per chunk of the pool (:func:`_q_push`): a band's rows are written and read in runs of
#: this many consecutive rows.
CHUNK = 64


class CoarseGuide(NamedTuple):
    """The coarse level as the guided heuristic reads it (:func:`_guided`,
    :class:`~weldpath.environment.coarse.CoarseGraph`)."""

    labels: np.ndarray  #: (nx, ny, nz) region of each cell within its block (0: none)
    offsets: np.ndarray  #: index of the first region of each block
    block: int  #: block edge, cells
    dist: np.ndarray  #: coarse distance of each region to the goal, mm
    floor: float  #: the distance of regions the bounded coarse search did not settle
    hop: np.ndarray  #: each region's next region towards the goal (-1: none, or the goal's)
    cell: float  #: cell size, mm
    origin: np.ndarray  #: (3,) centre of cell (0, 0, 0), mm
    centroids: np.ndarray  #: (R, 3) region centroids, mm


class Query(NamedTuple):
    """One search: its ends, mode and limits."""

    start: np.ndarray  #: (3,) int64 start cell
    goal: np.ndarray  #: (3,) int64 goal cell
    mode: int  #: ASTAR6, ASTAR26 or LAZY_THETA
    weight: float  #: heuristic inflation (>= 1)
    max_expansions: int  #: stop with STOPPED after this many expansions (0: no limit)
    stamp: int  #: this search's stamp in the work arrays (:meth:`_Workspace.next_stamp`)
    guided: bool  #: raise the heuristic to the coarse distance (``guide``)


class SearchArrays(NamedTuple):
    """The work arrays of :func:`search`: one :data:`STATE` record per cell slot (valid where
    ``mark`` holds the search's stamp) and the open list (:func:`_q_push`, :func:`_q_refill`).
    The kernel grows the open-list arrays when they are full and returns them."""

    state: np.ndarray  #: (slots,) records g, parent slot, mark
    heap: np.ndarray  #: (capacity, 3) float64 rows (f, g, slot): binary heap of the current band
    pool: np.ndarray  #: (CHUNK * chunks, 2) float64 entries (h, slot) of the nodes in a later
    #: band, by chunks (:func:`_q_push`)
    link: np.ndarray  #: (chunks, 2) int64 per chunk: next chunk of the same band (or of the
    #: free list), rows used
    head: np.ndarray  #: (MAX_BAND + 1,) int64 newest pool chunk of each band, -1 if empty (all
    #: -1 between searches)


class SearchResult(NamedTuple):
    """What :func:`search` returns."""

    outcome: int  #: FOUND, NO_PATH or STOPPED
    expansions: int  #: nodes expanded
    los_tests: int  #: exact line-of-sight tests (Lazy Theta*)
    f_open: float  #: smallest f left open (inf if none)
    work: SearchArrays  #: the work arrays (larger open-list arrays if they grew)
    memo_cells: int  #: cells whose NEAR moves were asked of the move memo


def move_set(mode: int) -> np.ndarray:
    """Indices into ``MOVES`` of the moves a search in ``mode`` uses."""
    return _AXIS if mode == ASTAR6 else _ALL


@njit(cache=True, inline="always")
def _before(f: float, g: float, x: float, fb: float, gb: float, xb: float) -> bool:
    """The row ``(f, g, x)`` of the open list comes before the row ``(fb, gb, xb)``: smaller
    f, then larger g, then smaller slot ``x``."""
    if f != fb:
        return f < fb
    if g != gb:
        return g > gb
    return x < xb


@_hot
def _move(heap: np.ndarray, to: int, frm: int) -> None:
    for c in range(_HEAP_COLS):
        heap[to, c] = heap[frm, c]


#: Children per node of the open list's heap: a 4-ary heap has half the levels of a binary
#: one, and a node's children are adjacent rows (one or two cache lines).
_ARITY = 4


@_hot
def _push(heap: np.ndarray, size: int, f: float, g: float, slot: int) -> None:
    """Add the row ``(f, g, slot)`` to a heap of ``size`` rows (the caller made room): rows
    that come after it move down along its path to the root, and it fills the hole."""
    x = float(slot)
    pos = size
    while pos > 0:
        up = (pos - 1) // _ARITY
        if not _before(f, g, x, heap[up, 0], heap[up, 1], heap[up, 2]):
            break
        _move(heap, pos, up)
        pos = up
    heap[pos, 0] = f
    heap[pos, 1] = g
    heap[pos, 2] = x


@njit(cache=True)
def _grown(rows: np.ndarray, need: int) -> np.ndarray:
    """Open-list ``rows`` (n, 3) copied into an array of at least ``need`` rows (2 n)."""
    out = np.empty((max(2 * rows.shape[0], need), _HEAP_COLS))
    out[: rows.shape[0]] = rows
    return out


@njit(cache=True)
def _grown_pool(pool: np.ndarray, link: np.ndarray, need: int) -> tuple[np.ndarray, np.ndarray]:
    """The pool and its chunk links copied into arrays of at least ``need`` chunks (twice as
    many)."""
    chunks = max(2 * link.shape[0], need)
    out = np.empty((chunks * CHUNK, 2))
    out[: pool.shape[0]] = pool
    lo = np.empty((chunks, 2), dtype=np.int64)
    lo[: link.shape[0]] = link
    return out, lo


@_hot
def _best_child(heap: np.ndarray, size: int, pos: int) -> int:
    """The first in order of the children of row ``pos`` in a heap of ``size`` rows (-1 if
    it has none)."""
    first = _ARITY * pos + 1
    if first >= size:
        return -1
    best = first
    for c in range(first + 1, min(first + _ARITY, size)):
        if _before(heap[c, 0], heap[c, 1], heap[c, 2], heap[best, 0], heap[best, 1], heap[best, 2]):
            best = c
    return best


@_hot
def _sift_down(heap: np.ndarray, size: int, f: float, g: float, x: float) -> None:
    """Put the row ``(f, g, x)`` in place of row 0 of a heap of ``size`` rows: the first
    child moves up into the hole until the row fits there."""
    pos = 0
    while True:
        best = _best_child(heap, size, pos)
        if best < 0 or not _before(heap[best, 0], heap[best, 1], heap[best, 2], f, g, x):
            break
        _move(heap, pos, best)
        pos = best
    heap[pos, 0] = f
    heap[pos, 1] = g
    heap[pos, 2] = x


@_hot
def _pop(heap: np.ndarray, size: int) -> None:
    """Remove row 0 from a heap of ``size`` rows (the last row takes its place)."""
    size -= 1
    if size > 0:
        _sift_down(heap, size, heap[size, 0], heap[size, 1], heap[size, 2])


#: Band of a row: ``int(f * inv)``, capped (at a fixed value, so the band stays monotone in f)
#: so the band index stays within the workspace's ``head`` array.
MAX_BAND = 1 << 20


@njit(cache=True, inline="always")
def _band(f: float, inv: float) -> int:
    x = f * inv
    return int(x) if x < MAX_BAND else MAX_BAND


#: The search's scalars, kept in a small int64 array: rows in the heap, current band, last
#: band used, first free pool chunk, pool chunks used, whether row 0 of the heap is the node
#: being expanded (taken, but not yet removed: :func:`_q_push`); expansions, line-of-sight
#: tests, cells whose moves were asked of the memo, outcome, whether the search stopped, and
#: the rows an array must grow to (:func:`_run`).
_SIZE, _BAND, _LAST, _FREE, _USED, _TAKEN = 0, 1, 2, 3, 4, 5
_EXP, _LOS, _MEMO, _OUT, _STOP, _NEED = 6, 7, 8, 9, 10, 11
#: Why :func:`_run` returned: the search ended, or the heap or the pool must grow first.
_ENDED, _GROW_HEAP, _GROW_POOL = 0, 1, 2


@_hot
def _q_push(
    heap: np.ndarray,
    pool: np.ndarray,
    link: np.ndarray,
    head: np.ndarray,
    qs: np.ndarray,
    inv: float,
    f: float,
    g: float,
    h: float,
    slot: int,
    was: int,
) -> None:
    """Add node ``slot`` with the row ``(f, g, slot)`` to the open list, ``f = g + weight *
    h`` (the caller made room in ``heap`` and for a chunk in ``pool``), ``was`` the band of
    its previous row (-1 if it had none): into the heap if its band :func:`_band` is the
    current one or earlier, else into its band's newest chunk in the pool as ``(h, slot)``,
    unless it is already there (``was`` the same band). Since the band never decreases with
    f, every row in a later band comes after every row in the heap, so the heap's top is the
    open list's first row in the total order.

    A pool entry stands for the node's row as the node is when its band is moved into the
    heap (:func:`_refill_chunk` reads its g then and computes f with the same expression,
    so the row is the one pushed last): a node improved several times before it is expanded
    (on an open map, five times on average) keeps one entry per band instead of one row per
    improvement. A band's entries lie in runs of :data:`CHUNK` consecutive rows, so writing
    them (a few bands at a time) and reading them back at the refill stream through memory
    instead of jumping from row to row.

    The first row into the heap while its top is the node being expanded replaces that row
    (one sift down instead of a pop and a push: on an open map the successor that carries on
    along a plateau of f is usually the next node, and then it stays at the top)."""
    b = _band(f, inv)
    if b <= qs[_BAND]:
        if qs[_TAKEN]:  # the first row into the heap takes the expanded node's place
            _sift_down(heap, qs[_SIZE], f, g, float(slot))
            qs[_TAKEN] = 0
        else:
            _push(heap, qs[_SIZE], f, g, slot)
            qs[_SIZE] += 1
        return
    if b == was:
        return
    c = head[b]
    if c < 0 or link[c, 1] == CHUNK:
        n = qs[_FREE]
        if n >= 0:
            qs[_FREE] = link[n, 0]
        else:
            n = qs[_USED]
            qs[_USED] = n + 1
        link[n, 0] = c
        link[n, 1] = 0
        head[b] = n
        c = n
    r = c * CHUNK + link[c, 1]
    link[c, 1] += 1
    pool[r, 0] = h
    pool[r, 1] = slot
    if b > qs[_LAST]:
        qs[_LAST] = b


@_hot
def _refill_chunk(
    heap: np.ndarray,
    pool: np.ndarray,
    link: np.ndarray,
    qs: np.ndarray,
    state: np.ndarray,
    closed: int,
    weight: float,
    c: int,
) -> None:
    """Push the rows of the nodes of pool chunk ``c`` into the heap (the caller made room),
    with their g as it is now. A node expanded already is left out: it was improved into an
    earlier band since (each node has at most one entry per band, and one that is not
    expanded by the time its band is moved in is still in that band: f only decreases)."""
    r0 = c * CHUNK
    r1 = r0 + link[c, 1]
    nc = link[c, 0]
    if nc >= 0:  # the band's next chunk, while this one is read
        for r in range(nc * CHUNK, (nc + 1) * CHUNK, 4):
            prefetch(pool, r)
    for r in range(r0, r1):  # their records, all at once
        prefetch(state, int(pool[r, 1]))
    n = r0
    for r in range(r0, r1):  # the open ones to the front (no branch on the answer)
        v = int(pool[r, 1])
        pool[n, 0] = pool[r, 0]
        pool[n, 1] = pool[r, 1]
        n += 1 if state[v].mark != closed else 0
    for r in range(r0, n):
        v = int(pool[r, 1])
        g = state[v].g
        _push(heap, qs[_SIZE], g + weight * pool[r, 0], g, v)
        qs[_SIZE] += 1


@_hot
def _q_refill(
    heap: np.ndarray,
    pool: np.ndarray,
    link: np.ndarray,
    head: np.ndarray,
    qs: np.ndarray,
    state: np.ndarray,
    closed: int,
    weight: float,
) -> bool:
    """With the heap empty, move the next non-empty band's live rows into it (its chunks go
    to the free list). A row is dropped here when its node was expanded already or has
    reached a smaller g since (``state``; the kernel would skip it when it surfaced, so the
    order of expansions is the same): on an open map most rows of a band are such stale
    copies (a node is improved several times before it is expanded), and each would cost a
    pop from a heap of many thousands of rows. A band's chunks leave its list one by one;
    False (with ``qs[_NEED]`` set) when the heap has no room for the next chunk and the
    successors of one expansion: the caller grows it and calls again, and the band goes on
    (the heap must hold all of the current band before a row is taken)."""
    while True:
        c = head[qs[_BAND]]
        if c < 0:  # the current band is all in the heap: the next one if the heap is empty
            if qs[_SIZE] > 0 or qs[_BAND] >= qs[_LAST]:
                return True
            qs[_BAND] += 1
            continue
        if qs[_SIZE] + CHUNK + 26 > heap.shape[0]:
            qs[_NEED] = qs[_SIZE] + CHUNK + 26
            return False
        _refill_chunk(heap, pool, link, qs, state, closed, weight, c)
        head[qs[_BAND]] = link[c, 0]
        link[c, 0] = qs[_FREE]
        qs[_FREE] = c


@njit(cache=True)
def _q_clear(head: np.ndarray, qs: np.ndarray) -> None:
    """Empty the bands left at the end of a search (their pool rows are simply forgotten)."""
    for b in range(qs[_BAND], qs[_LAST] + 1):
        head[b] = -1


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


@_hot
def _guided(h: float, i: int, j: int, k: int, guide: CoarseGuide) -> float:
    """The heuristic ``h`` raised to the coarse-level distance to the goal from cell
    ``(i, j, k)`` through its region's next hop ``P`` (:mod:`weldpath.environment.coarse`):
    ``|x - c(P)| + d(P)``, the region's own distance at its centroid, falling along the
    corridor (the region's distance alone is flat over the block, a plateau the search would
    fill); ``floor`` for regions the bounded coarse search did not settle."""
    r = region_at(guide.labels, guide.offsets, guide.block, i, j, k)
    if r < 0:
        return h
    d = guide.dist[r]
    if not d < np.inf:
        return max(h, guide.floor)
    p = guide.hop[r]
    if p < 0:
        return max(h, d)
    c, o, cell = guide.centroids, guide.origin, guide.cell
    x = o[0] + i * cell - c[p, 0]
    y = o[1] + j * cell - c[p, 1]
    z = o[2] + k * cell - c[p, 2]
    return max(h, math.sqrt(x * x + y * y + z * z) + guide.dist[p])


@_hot
def _prefetch_node(
    flat: np.ndarray, state: np.ndarray, w: int, by: int, bz: int, ny: int, nz: int
) -> None:
    """Prefetch what expanding the node in slot ``w`` reads: the nine rows of three cells
    of its neighbourhood in ``flat`` (the flags, flattened) and in ``state`` (both ends of
    each row, whose records may lie in two lines). Cells off the grid are clamped to it."""
    wi, wj, wk = slot_cell(w, by, bz)
    nx = flat.shape[0] // (ny * nz)
    k0, k1 = max(wk - 1, 0), min(wk + 1, nz - 1)
    for a in range(max(wi - 1, 0), min(wi + 2, nx)):
        for b in range(max(wj - 1, 0), min(wj + 2, ny)):
            prefetch(flat, (a * ny + b) * nz + wk)
            prefetch(state, cell_slot(a, b, k0, by, bz))
            prefetch(state, cell_slot(a, b, k1, by, bz))


@_hot
def _neighbourhood(flags: np.ndarray, i: int, j: int, k: int) -> tuple[int, int]:
    """27-bit masks of the traversable and of the NEAR cells around ``(i, j, k)`` (bit layout
    of :func:`_box_masks`; cells outside the grid are not traversable)."""
    nx, ny, nz = flags.shape
    free = 0
    near = 0
    bit = 1
    inside = 0 < i < nx - 1 and 0 < j < ny - 1 and 0 < k < nz - 1
    for a in range(i - 1, i + 2):
        for b in range(j - 1, j + 2):
            for c in range(k - 1, k + 2):
                if inside or (0 <= a < nx and 0 <= b < ny and 0 <= c < nz):
                    fl = flags[a, b, c]
                    if (fl & _BLOCKED) == 0:
                        free |= bit
                    if (fl & _NEAR) != 0:
                        near |= bit
                bit <<= 1
    return free, near


@_hot
def _cell_moves(sel: int, free: int, near: int) -> tuple[int, int]:
    """Bit masks of the moves among ``sel`` whose bounding box is traversable (the
    neighbourhood masks ``free`` and ``near``): those legal by cells alone, and those with a
    NEAR end, to be decided by the move memo (:func:`_asked_moves`)."""
    legal = 0
    ask = 0
    for d in range(26):
        bit = 1 << d
        if sel & bit and (free & _BOX[d]) == _BOX[d]:
            if near & (_CENTRE | _END[d]):
                ask |= bit
            else:
                legal |= bit
    return legal, ask


@njit(cache=True)
def _asked_moves(motion: GridMotion, i: int, j: int, k: int, u: int, ask: int) -> int:
    """Bit mask of the legal moves among ``ask`` (moves with a NEAR end) out of cell
    ``(i, j, k)`` (slot ``u``): from the move memo, decided there first by
    :func:`~weldpath.environment.motion.cell_moves` (the segment rule against the mesh) if it
    has not decided all of them yet. (Compiled with reference counting: it may allocate.)"""
    m = np.uint64(motion.memo[u])
    known = np.uint64(ask) << np.uint64(32)
    if (m & known) == known:  # decided before: no call
        return int(m & np.uint64(ask))
    return int(
        cell_moves(
            motion.flags,
            motion.memo,
            i,
            j,
            k,
            np.uint64(ask),
            motion.origin,
            motion.cell,
            motion.clearance,
            motion.mesh,
        )
    )


@njit(cache=True)
def _set_vertex(
    motion: GridMotion,
    state: np.ndarray,
    u: int,
    ui: int,
    uj: int,
    uk: int,
    sel: int,
    free: int,
    near: int,
    closed: int,
    p0: np.ndarray,
    p1: np.ndarray,
) -> int:
    """Lazy Theta*'s SetVertex for the popped node ``u``: keep its inherited parent if the
    segment between the two passes the exact rule, else take the best expanded grid
    neighbour (one exists: ``u`` was reached by a legal move from an expanded cell). Returns
    the line-of-sight tests run (1)."""
    _, ny, nz = motion.flags.shape
    by, bz = (ny + 7) >> 3, (nz + 7) >> 3
    cell = motion.cell
    pu = state[u].parent
    pi, pj, pk = slot_cell(pu, by, bz)
    # (motion.line_of_sight without its end-cell test: both cells are traversable)
    if segment_acceptable(
        cell_centre(p0, motion.origin, cell, pi, pj, pk),
        cell_centre(p1, motion.origin, cell, ui, uj, uk),
        motion.clearance,
        motion.mesh,
    ):
        return 1
    best = np.inf
    bp = u
    for d in range(26):
        r = 25 - d  # v = u - MOVES[d] = u + MOVES[r]; v -> u is move d, same bounding box as r
        if not sel & (1 << d) or (free & _BOX[r]) != _BOX[r]:
            continue
        vi, vj, vk = ui - MOVES[d, 0], uj - MOVES[d, 1], uk - MOVES[d, 2]
        v = cell_slot(vi, vj, vk, by, bz)
        if state[v].mark != closed:
            continue
        cand = state[v].g + _DLEN[d] * cell
        if cand < best:
            legal = 1
            if near & (_CENTRE | _END[r]):  # a NEAR end: the memo (decided when v was expanded)
                legal = memo_lookup(motion.memo, v, d)
                if legal < 0:
                    legal = (
                        1
                        if move_ok(
                            motion.flags,
                            motion.memo,
                            vi,
                            vj,
                            vk,
                            d,
                            motion.origin,
                            cell,
                            motion.clearance,
                            motion.mesh,
                        )
                        else 0
                    )
            if legal:
                best = cand
                bp = v
    state[u].parent = bp
    state[u].g = best
    return 1


def search(
    motion: GridMotion, query: Query, work: SearchArrays, guide: CoarseGuide
) -> SearchResult:
    """Best-first search from cell ``query.start`` to ``query.goal`` over the moves of
    ``query.mode``. The path is left in ``work.state["parent"]`` (cell slots,
    :func:`weldpath.environment.motion.cell_slot`; the start is its own parent): the state is
    indexed by slot, so a search makes resident memory for the blocks it touches only. With
    ``query.guided`` the heuristic is raised to the coarse-level distance (``guide``, see
    :func:`_guided`): it is then no longer admissible, but leads the search along the corridor
    the coarse level found instead of flooding every cell nearer the goal as the crow flies.

    The compiled :func:`search_kernel` returns a plain tuple, wrapped here: Numba boxes a
    named tuple by calling its Python class, and a Ctrl-C whose handler runs inside that call
    leaves the boxing half done and the process crashing (seen as a segmentation fault in about
    3 % of Ctrl-Cs during the legs stage; tests/trust/test_kernel_returns.py)."""
    out, expansions, los, f_open, state, heap, pool, link, head, memo = search_kernel(
        motion, query, work, guide
    )
    return SearchResult(
        out, expansions, los, f_open, SearchArrays(state, heap, pool, link, head), memo
    )


@njit(cache=True)
def search_kernel(
    motion: GridMotion, query: Query, work: SearchArrays, guide: CoarseGuide
) -> tuple[int, int, int, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """:func:`search`, compiled; returns (outcome, expansions, line-of-sight tests, smallest f
    left open, the five work arrays, memo cells) as a plain tuple.

    The loop itself is :func:`_run`, which returns to grow the open-list arrays: an array
    variable rebound inside the loop would make Numba count references on every iteration."""
    flags = motion.flags
    cell = motion.cell
    _, ny, nz = flags.shape
    by, bz = (ny + 7) >> 3, (nz + 7) >> 3
    mode, weight = query.mode, query.weight
    state, heap, pool, link, head = work.state, work.heap, work.pool, work.link, work.head
    inv = 1.0 / (_BAND_CELLS * cell)
    qs = np.zeros(12, dtype=np.int64)
    qs[_FREE] = -1
    qs[_OUT] = NO_PATH
    f_open = np.full(1, np.inf)
    opened = 2 * query.stamp
    si, sj, sk = query.start[0], query.start[1], query.start[2]
    ti, tj, tk = query.goal[0], query.goal[1], query.goal[2]
    s = cell_slot(si, sj, sk, by, bz)
    p0 = np.empty(3)
    p1 = np.empty(3)
    state[s].mark = opened
    state[s].g = 0.0
    state[s].parent = s
    h0 = _heuristic(mode, si - ti, sj - tj, sk - tk, cell)
    if query.guided:
        h0 = _guided(h0, si, sj, sk, guide)
    qs[_BAND] = _band(weight * h0, inv)
    qs[_LAST] = qs[_BAND]
    _q_push(heap, pool, link, head, qs, inv, weight * h0, 0.0, h0, s, -1)
    while True:
        why = _run(motion, query, guide, state, heap, pool, link, head, qs, f_open, p0, p1)
        if why == _GROW_HEAP:
            heap = _grown(heap, qs[_NEED])
        elif why == _GROW_POOL:
            pool, link = _grown_pool(pool, link, qs[_NEED])
        else:
            break
    _q_clear(head, qs)
    return (
        int(qs[_OUT]),
        int(qs[_EXP]),
        int(qs[_LOS]),
        f_open[0],
        state,
        heap,
        pool,
        link,
        head,
        int(qs[_MEMO]),
    )


@njit(cache=True)
def _run(
    motion: GridMotion,
    query: Query,
    guide: CoarseGuide,
    state: np.ndarray,
    heap: np.ndarray,
    pool: np.ndarray,
    link: np.ndarray,
    head: np.ndarray,
    qs: np.ndarray,
    f_open: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
) -> int:
    """The loop of :func:`search`, from the open list in ``heap``, ``pool`` and ``qs`` as it
    is: returns ``_ENDED`` (outcome and counts in ``qs``, the smallest f left open in
    ``f_open``) or, before an expansion that might not fit, ``_GROW_HEAP`` / ``_GROW_POOL``
    with the size needed in ``qs[_NEED]``."""
    flags = motion.flags
    cell = motion.cell
    _, ny, nz = flags.shape
    by, bz = (ny + 7) >> 3, (nz + 7) >> 3
    flat = flags.reshape(flags.size)
    mode, weight, use_guide = query.mode, query.weight, query.guided
    inv = 1.0 / (_BAND_CELLS * cell)
    opened = 2 * query.stamp
    closed = opened + 1
    sel = 0
    for d in range(26):
        if mode != ASTAR6 or abs(MOVES[d, 0]) + abs(MOVES[d, 1]) + abs(MOVES[d, 2]) == 1:
            sel |= 1 << d
    ti, tj, tk = query.goal[0], query.goal[1], query.goal[2]
    t = cell_slot(ti, tj, tk, by, bz)
    while True:
        if qs[_TAKEN]:  # the last node taken is still row 0: remove it
            _pop(heap, qs[_SIZE])
            qs[_SIZE] -= 1
            qs[_TAKEN] = 0
        if qs[_SIZE] + 26 > heap.shape[0]:  # room for every successor of the next node
            qs[_NEED] = qs[_SIZE] + 26
            return _GROW_HEAP
        if qs[_USED] + 26 > link.shape[0]:  # a new chunk for every successor
            qs[_NEED] = qs[_USED] + 26
            return _GROW_POOL
        if qs[_SIZE] == 0 or head[qs[_BAND]] >= 0:  # (a band half moved in: a heap grown)
            if not _q_refill(heap, pool, link, head, qs, state, closed, weight):
                return _GROW_HEAP
            if qs[_SIZE] == 0:
                break
        u = int(heap[0, 2])
        gu = heap[0, 1]
        fu = heap[0, 0]
        qs[_TAKEN] = 1
        if state[u].mark == closed or gu != state[u].g:  # expanded already, or a stale row
            continue
        if qs[_STOP]:
            f_open[0] = fu
            break
        ui, uj, uk = slot_cell(u, by, bz)
        nxt = _best_child(heap, qs[_SIZE], 0)
        if nxt > 0:  # the next node to expand unless a successor is: start loading its cells
            _prefetch_node(flat, state, int(heap[nxt, 2]), by, bz, ny, nz)
        free, near = _neighbourhood(flags, ui, uj, uk)
        if mode == LAZY_THETA and state[u].parent != u:
            qs[_LOS] += _set_vertex(motion, state, u, ui, uj, uk, sel, free, near, closed, p0, p1)
        if u == t:
            qs[_OUT] = FOUND
            f_open[0] = fu
            break
        state[u].mark = closed
        qs[_EXP] += 1
        if query.max_expansions > 0 and qs[_EXP] >= query.max_expansions:
            qs[_OUT] = STOPPED
            qs[_STOP] = 1  # (the loop goes on only to find the smallest f left open)
            continue
        mu, ask = _cell_moves(sel, free, near)
        if ask:
            mu |= _asked_moves(motion, ui, uj, uk, u, ask)
            qs[_MEMO] += 1
        gu = state[u].g
        pu = state[u].parent
        pi, pj, pk, gp = 0, 0, 0, 0.0
        if mode == LAZY_THETA:  # (A*: the parent's record, often a cache miss, is not read)
            pi, pj, pk = slot_cell(pu, by, bz)
            gp = state[pu].g
        li, lj, lk = ui & 7, uj & 7, uk & 7
        inner = 0 < li < 7 and 0 < lj < 7 and 0 < lk < 7  # every neighbour in u's block
        for d in range(26):
            if not mu & (1 << d):
                continue
            vi, vj, vk = ui + MOVES[d, 0], uj + MOVES[d, 1], uk + MOVES[d, 2]
            v = u + _STEP[d] if inner else cell_slot(vi, vj, vk, by, bz)
            mv = state[v].mark
            if mv == closed:
                continue
            gv = state[v].g if mv == opened else np.inf
            if mode == LAZY_THETA:  # path 2: inherit u's parent, line of sight checked lazily
                ei, ej, ek = vi - pi, vj - pj, vk - pk
                cand = gp + cell * math.sqrt(ei * ei + ej * ej + ek * ek)
                par = pu
            else:
                cand = gu + _DLEN[d] * cell
                par = u
            if cand < gv:
                hv = _heuristic(mode, vi - ti, vj - tj, vk - tk, cell)
                if use_guide:
                    hv = _guided(hv, vi, vj, vk, guide)
                was = _band(gv + weight * hv, inv) if mv == opened else -1
                state[v].mark = opened
                state[v].g = cand
                state[v].parent = par
                _q_push(heap, pool, link, head, qs, inv, cand + weight * hv, cand, hv, v, was)
    return _ENDED


@njit(cache=True)
def trace(state: np.ndarray, s: int, t: int, by: int, bz: int) -> np.ndarray:
    """Cells (k, 3) from slot ``s`` to slot ``t`` along the parents in ``state``."""
    n = 1
    v = t
    while v != s:
        v = state[v].parent
        n += 1
    out = np.empty((n, 3), dtype=np.int64)
    v = t
    for r in range(n - 1, -1, -1):
        out[r, 0], out[r, 1], out[r, 2] = slot_cell(v, by, bz)
        v = state[v].parent
    return out


class _Workspace:
    """Search state for one grid size (one record per cell slot), valid entries marked by
    ``stamp``. Allocated but untouched, it costs address space, not memory."""

    def __init__(self, n: int) -> None:
        dtype = STATE if n < 2**31 - 1 else STATE64
        with small_pages():  # touched sparsely: 4 KiB pages, not 2 MiB ones
            state = np.zeros(n, dtype=dtype)
        self.arrays = SearchArrays(
            state,
            np.empty((1024, _HEAP_COLS)),
            np.empty((64 * CHUNK, 2)),
            np.empty((64, 2), dtype=np.int64),
            np.full(MAX_BAND + 1, -1, dtype=np.int64),
        )
        self.stamp = 0
        self.expansions = 0  #: expansions of all searches on it so far

    def next_stamp(self) -> int:
        if self.stamp >= 2**30 - 2:
            self.arrays.state["mark"][:] = 0
            self.stamp = 0
        self.stamp += 1
        return self.stamp

    def keep(self, arrays: SearchArrays) -> None:
        """Keep the work arrays a search returned (its open-list arrays may have grown)."""
        self.arrays = arrays


_LOCAL = threading.local()
_MAX_WORKSPACES = 2


#: Expansions after which a workspace is dropped and allocated afresh. Its pages stay
#: resident once touched, so a worker that plans legs all over a car body would otherwise end
#: up holding state for every block it ever searched; a fresh workspace costs only the page
#: faults of the next searches. (16 bytes per slot: the same memory as the 2 M expansions of
#: the earlier 48-byte layout.)
WORKSPACE_EXPANSIONS = 6_000_000


def workspace(n: int) -> _Workspace:
    """The thread's work arrays for ``n`` slots (reused between searches; renewed after
    :data:`WORKSPACE_EXPANSIONS`)."""
    cache: OrderedDict[int, _Workspace] = getattr(_LOCAL, "cache", None) or OrderedDict()
    _LOCAL.cache = cache
    ws = cache.pop(n, None)
    if ws is None or ws.expansions > WORKSPACE_EXPANSIONS:
        ws = _Workspace(n)
    cache[n] = ws
    while len(cache) > _MAX_WORKSPACES:
        cache.popitem(last=False)
    return ws
