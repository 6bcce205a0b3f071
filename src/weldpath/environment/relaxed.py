"""A relaxation of the free space whose grid distances are proven lower bounds on every leg.

The proof is in docs/lower-bound.md; in short:

* **Relaxed set S.** A cell (box of side ``p`` = the grid's cell round a lattice centre) is in
  S unless it provably holds no *free* point (a point at least ``clearance`` from the mesh).
  A cell whose centre is free (the grid's non-obstacle cells) is in S. An obstacle cell is in
  S when one of the centres of its eight half-size sub-boxes is at least
  ``clearance - p * sqrt(3) / 4`` from the mesh (exact point-triangle distances): a free point
  lies in some sub-box, within ``p * sqrt(3) / 4`` of its centre, and distance is 1-Lipschitz.
  Cells outside the grid are in S (they are farther than the clearance from the mesh).
* **Graph.** 26-connected moves between cells of S, weighted by the distance of the centres.
* **Covering.** A continuous free path of length ``l`` splits into ``floor(l / p) + 1`` pieces
  shorter than ``p``; the ends of a piece lie in cells whose indices differ by at most 1 per
  axis, both in S (each holds a free point), so the graph has a walk of at most
  ``sqrt(3) * p`` per piece: ``D <= sqrt(3) * (l + p)``, i.e. ``l >= D / sqrt(3) - p``.
* **Approach zones.** The leg rule (:mod:`weldpath.environment.rules`) lets a leg come closer
  than the clearance within ``zone`` mm of its two ends. The free part starts on the sphere of
  radius ``zone`` round one end and ends on the one round the other, so the search starts from
  every cell of S within ``zone + p * sqrt(3) / 2`` of the first end, stops at such a cell of
  the second, and the leg is at least ``2 * zone`` longer than its free part.

A search is A* with the admissible heuristic "distance to the target ball"; it runs in a
dense local box that holds every cell whose ``g + h`` can stay below the cap, so its work and
memory follow the cap, never the grid. When the cap is reached first, ``D >= cap`` is proven
(the smallest key left), and the bound uses the cap.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numba import njit

from weldpath.environment.clearance import BucketedMesh, ClearanceChecker, bucket_min_dist2
from weldpath.environment.grid import VoxelGrid
from weldpath.environment.labelling import OBSTACLE
from weldpath.util.jit import hot

log = logging.getLogger(__name__)

_T = TypeVar("_T")
_R = TypeVar("_R")

#: Ratio of the relaxed graph length to the length of the free path it covers (proof above).
K = math.sqrt(3.0)
#: Safety margin of the relaxed threshold, mm (the leg rule's tolerance is 1e-6 mm).
MARGIN = 1e-5
#: Largest local box side, in cells, of one search (about 8 M cells: 100 MB of search state).
MAX_BOX = 200
#: Escape floods: block side in cells (clear blocks are one node) and the largest radius, mm.
BLOCK = 8
_SHIFT = 3  #: log2(BLOCK): block indices by shifts (cell indices may be negative)
_MASK = BLOCK - 1
_B3 = BLOCK**3
ESCAPE_CAP = 2000.0
#: Ellipse floods: the largest leg length one proves, mm (its local box is about this wide).
ELLIPSE_CAP = 4000.0
#: Blocks whose cell and face tests the escape floods remember (2 KB each: 20,000 blocks are
#: 40 MB; past that the tests are just run).
MEMO_BLOCKS = 20_000

_MOVES = np.array(
    [
        (di, dj, dk)
        for di in (-1, 0, 1)
        for dj in (-1, 0, 1)
        for dk in (-1, 0, 1)
        if (di, dj, dk) != (0, 0, 0)
    ],
    dtype=np.int64,
)


#: The searches' cell and face tests: compiled without reference counts
#: (:data:`weldpath.util.jit.hot`: with them, the atomic count updates of every array passed, the
#: mesh's too, took most of the escape flood's time). They allocate nothing.
_hot = hot


@_hot
def _dist2(x: float, y: float, z: float, q: np.ndarray, mesh: BucketedMesh) -> float:
    """The capped squared distance of (x, y, z) to the mesh, through the scratch point ``q``
    (:func:`~weldpath.environment.clearance.bucket_min_dist2`, without reference counts)."""
    q[0], q[1], q[2] = x, y, z
    return bucket_min_dist2(q, mesh)


@_hot
def _in_s(
    i: int,
    j: int,
    k: int,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    thr2: float,
    mesh: BucketedMesh,
    q: np.ndarray,
) -> bool:  # pragma: no cover
    """May cell (i, j, k) hold a free point? (conservative: True unless proven not).
    ``q``: a scratch point."""
    nx, ny, nz = flags.shape
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return True
    if (flags[i, j, k] & OBSTACLE) == 0:
        return True
    h = 0.25 * cell
    for a in (-1.0, 1.0):
        for b in (-1.0, 1.0):
            for c in (-1.0, 1.0):
                x = origin[0] + i * cell + a * h
                y = origin[1] + j * cell + b * h
                z = origin[2] + k * cell + c * h
                if _dist2(x, y, z, q, mesh) >= thr2:
                    return True
    return False


@_hot
def _obstacle(i: int, j: int, k: int, flags: np.ndarray) -> bool:  # pragma: no cover
    nx, ny, nz = flags.shape
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return False
    return (flags[i, j, k] & OBSTACLE) != 0


@_hot
def _face_open(
    i: int,
    j: int,
    k: int,
    ax: int,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    fthr2: float,
    mesh: BucketedMesh,
    q: np.ndarray,
) -> bool:  # pragma: no cover
    """May the face between cell (i, j, k) and its neighbour +1 along ``ax`` hold a free
    point? True unless proven not: a free point of the face lies in one of its four quarter
    squares, within ``cell / (2 sqrt 2)`` of its centre. Faces between two cells whose centres
    are free are taken as open without a test. ``q``: a scratch point."""
    di = 1 if ax == 0 else 0
    dj = 1 if ax == 1 else 0
    dk = 1 if ax == 2 else 0
    if not _obstacle(i, j, k, flags) and not _obstacle(i + di, j + dj, k + dk, flags):
        return True
    base0 = origin[0] + (i + 0.5 * di) * cell
    base1 = origin[1] + (j + 0.5 * dj) * cell
    base2 = origin[2] + (k + 0.5 * dk) * cell
    h = 0.25 * cell
    for a in (-1.0, 1.0):
        for b in (-1.0, 1.0):
            x, y, z = base0, base1, base2
            if ax == 0:
                y += a * h
                z += b * h
            elif ax == 1:
                x += a * h
                z += b * h
            else:
                x += a * h
                y += b * h
            if _dist2(x, y, z, q, mesh) >= fthr2:
                return True
    return False


@njit(cache=True)
def _local_in_s(
    li: int,
    lj: int,
    lk: int,
    lo: np.ndarray,
    dims: np.ndarray,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    thr2: float,
    mesh: BucketedMesh,
    ins: np.ndarray,
    q: np.ndarray,
) -> bool:  # pragma: no cover
    """:func:`_in_s` of a cell of the local box, cached in ``ins``."""
    if li < 0 or lj < 0 or lk < 0 or li >= dims[0] or lj >= dims[1] or lk >= dims[2]:
        return False
    idx = (li * dims[1] + lj) * dims[2] + lk
    s = ins[idx]
    if s < 0:
        ok = _in_s(li + lo[0], lj + lo[1], lk + lo[2], flags, origin, cell, thr2, mesh, q)
        s = 1 if ok else 0
        ins[idx] = s
    return s == 1


@njit(cache=True)
def _reach27(
    li: int,
    lj: int,
    lk: int,
    lo: np.ndarray,
    dims: np.ndarray,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    thr2: float,
    fthr2: float,
    mesh: BucketedMesh,
    ins: np.ndarray,
    fo: np.ndarray,
    reach: np.ndarray,
    q: np.ndarray,
) -> None:  # pragma: no cover
    """``reach[m]``: the neighbour ``_MOVES[m]`` of local cell (li, lj, lk) can be reached
    from it through cells of S and open faces without leaving its 3 x 3 x 3 neighbourhood
    (where a free path shorter than one cell stays)."""
    gi, gj, gk = li + lo[0], lj + lo[1], lk + lo[2]
    clear = True
    for a in range(-1, 2):
        for b in range(-1, 2):
            for c in range(-1, 2):
                if _obstacle(gi + a, gj + b, gk + c, flags):
                    clear = False
    if clear:  # every centre free: all in S, every face open
        reach[:] = True
        return
    seen = np.zeros(27, dtype=np.bool_)
    queue = np.empty(27, dtype=np.int64)
    seen[13] = True
    queue[0] = 13
    head, tail = 0, 1
    while head < tail:
        o = queue[head]
        head += 1
        a, b, c = o // 9 - 1, (o // 3) % 3 - 1, o % 3 - 1
        for ax in range(3):
            for sgn in (-1, 1):
                na, nb, nc = a, b, c
                if ax == 0:
                    na += sgn
                elif ax == 1:
                    nb += sgn
                else:
                    nc += sgn
                if na < -1 or na > 1 or nb < -1 or nb > 1 or nc < -1 or nc > 1:
                    continue
                no = (na + 1) * 9 + (nb + 1) * 3 + (nc + 1)
                if seen[no]:
                    continue
                if not _local_in_s(
                    li + na, lj + nb, lk + nc, lo, dims, flags, origin, cell, thr2, mesh, ins, q
                ):
                    continue
                # the face between the lower of the two cells along ax and the upper one
                fa, fb, fc = (a, b, c) if sgn > 0 else (na, nb, nc)
                fidx = ((li + fa) * dims[1] + (lj + fb)) * dims[2] + (lk + fc)
                f = fo[ax, fidx]
                if f < 0:
                    ok = _face_open(
                        gi + fa, gj + fb, gk + fc, ax, flags, origin, cell, fthr2, mesh, q
                    )
                    f = 1 if ok else 0
                    fo[ax, fidx] = f
                if f == 0:
                    continue
                seen[no] = True
                queue[tail] = no
                tail += 1
    m = 0
    for o in range(27):
        if o == 13:
            continue
        reach[m] = seen[o]
        m += 1


@njit(cache=True)
def _heap_push(keys: np.ndarray, vals: np.ndarray, size: int, key: float, val: int) -> int:
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        p = (i - 1) // 2
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        vals[p], vals[i] = vals[i], vals[p]
        i = p
    return size + 1


@njit(cache=True)
def _heap_pop(keys: np.ndarray, vals: np.ndarray, size: int) -> int:
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    i = 0
    while True:
        lft = 2 * i + 1
        if lft >= size:
            break
        m = lft
        if lft + 1 < size and keys[lft + 1] < keys[lft]:
            m = lft + 1
        if keys[i] <= keys[m]:
            break
        keys[m], keys[i] = keys[i], keys[m]
        vals[m], vals[i] = vals[i], vals[m]
        i = m
    return size


@njit(cache=True)
def relaxed_search(
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    thr2: float,
    fthr2: float,
    mesh: BucketedMesh,
    a: np.ndarray,
    b: np.ndarray,
    radius: float,
    cap: float,
    lo: np.ndarray,
    dims: np.ndarray,
    moves: np.ndarray,
) -> tuple[float, bool, int]:  # pragma: no cover
    """Relaxed graph distance from the S-cells within ``radius`` of ``a`` to those within
    ``radius`` of ``b``, searched in the local box ``lo`` + ``dims`` (cell indices).

    Returns (distance or the proven lower bound ``cap``, reached, expansions)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    ncell = nx * ny * nz
    g = np.full(ncell, np.inf)
    done = np.zeros(ncell, dtype=np.bool_)
    ins = np.full(ncell, -1, dtype=np.int8)
    fo = np.full((3, ncell), -1, dtype=np.int8)
    reach = np.zeros(26, dtype=np.bool_)
    q = np.empty(3)  # scratch point of the cell and face tests
    cap_heap = 1 << 16
    keys = np.empty(cap_heap)
    vals = np.empty(cap_heap, dtype=np.int64)
    size = 0
    wlen = np.empty(26)
    for m in range(26):
        wlen[m] = cell * math.sqrt(moves[m, 0] ** 2 + moves[m, 1] ** 2 + moves[m, 2] ** 2)
    r = int(np.ceil(radius / cell)) + 1
    ca = np.empty(3, dtype=np.int64)
    for ax in range(3):
        ca[ax] = int(np.rint((a[ax] - origin[ax]) / cell))
    p = np.empty(3)
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            for dk in range(-r, r + 1):
                gi, gj, gk = ca[0] + di, ca[1] + dj, ca[2] + dk
                li, lj, lk = gi - lo[0], gj - lo[1], gk - lo[2]
                if li < 0 or lj < 0 or lk < 0 or li >= nx or lj >= ny or lk >= nz:
                    continue
                p[0] = origin[0] + gi * cell
                p[1] = origin[1] + gj * cell
                p[2] = origin[2] + gk * cell
                da = math.sqrt((p[0] - a[0]) ** 2 + (p[1] - a[1]) ** 2 + (p[2] - a[2]) ** 2)
                if da > radius:
                    continue
                idx = (li * ny + lj) * nz + lk
                ok = _in_s(gi, gj, gk, flags, origin, cell, thr2, mesh, q)
                ins[idx] = 1 if ok else 0
                if not ok:
                    continue
                db = math.sqrt((p[0] - b[0]) ** 2 + (p[1] - b[1]) ** 2 + (p[2] - b[2]) ** 2)
                g[idx] = 0.0
                if size >= keys.shape[0]:
                    keys = np.concatenate((keys, np.empty(keys.shape[0])))
                    vals = np.concatenate((vals, np.empty(vals.shape[0], dtype=np.int64)))
                size = _heap_push(keys, vals, size, max(0.0, db - radius), idx)
    expanded = 0
    while size > 0:
        f = keys[0]
        idx = vals[0]
        size = _heap_pop(keys, vals, size)
        if done[idx]:
            continue
        if f >= cap:
            return cap, False, expanded
        done[idx] = True
        expanded += 1
        lk = idx % nz
        lj = (idx // nz) % ny
        li = idx // (ny * nz)
        gi, gj, gk = li + lo[0], lj + lo[1], lk + lo[2]
        p[0] = origin[0] + gi * cell
        p[1] = origin[1] + gj * cell
        p[2] = origin[2] + gk * cell
        db = math.sqrt((p[0] - b[0]) ** 2 + (p[1] - b[1]) ** 2 + (p[2] - b[2]) ** 2)
        if db <= radius:
            return g[idx], True, expanded
        gu = g[idx]
        _reach27(li, lj, lk, lo, dims, flags, origin, cell, thr2, fthr2, mesh, ins, fo, reach, q)
        for m in range(26):
            if not reach[m]:
                continue
            ni, nj, nk = li + moves[m, 0], lj + moves[m, 1], lk + moves[m, 2]
            if ni < 0 or nj < 0 or nk < 0 or ni >= nx or nj >= ny or nk >= nz:
                continue
            nidx = (ni * ny + nj) * nz + nk
            if done[nidx]:
                continue
            ng = gu + wlen[m]
            if ng >= g[nidx]:
                continue
            g[nidx] = ng
            q0 = origin[0] + (ni + lo[0]) * cell
            q1 = origin[1] + (nj + lo[1]) * cell
            q2 = origin[2] + (nk + lo[2]) * cell
            h = math.sqrt((q0 - b[0]) ** 2 + (q1 - b[1]) ** 2 + (q2 - b[2]) ** 2) - radius
            if size >= keys.shape[0]:
                keys = np.concatenate((keys, np.empty(keys.shape[0])))
                vals = np.concatenate((vals, np.empty(vals.shape[0], dtype=np.int64)))
            size = _heap_push(keys, vals, size, ng + max(0.0, h), nidx)
    # the box is exhausted; a path through a cell outside it costs more than the cap
    return cap, False, expanded


@dataclass(frozen=True)
class RelaxedResult:
    """One relaxed query: ``bound`` <= the length of every leg between the two points."""

    bound: float
    reached: bool  #: the search reached the target (else ``bound`` rests on the cap)
    expansions: int


@dataclass(frozen=True)
class EscapeResult:
    """One escape flood (:meth:`RelaxedSpace.escape`): ``bound[t]`` <= the length of every leg
    from the source to target ``t``; ``radius[t]`` the proven escape radius."""

    bound: np.ndarray
    radius: np.ndarray
    reached: int  #: cells the flood reached


@dataclass(frozen=True)
class EllipseResult:
    """One ellipse flood (:meth:`RelaxedSpace.ellipse`): ``bound`` <= the length of every leg
    between the two ends; ``settled`` when the flood reached the target below its cap (the
    bound is then the relaxation's own, a larger cap would not raise it)."""

    bound: float
    settled: bool
    reached: int  #: nodes the flood reached


class RelaxedSpace:
    """Lower bounds on leg lengths from the relaxed grid (module docstring, docs/lower-bound.md).

    ``zone``: radius of the approach zone round a stop in which the leg rule lets a leg come
    closer than the clearance (``max_snap * cell``, :mod:`weldpath.environment.rules`).
    """

    def __init__(self, grid: VoxelGrid, triangles: np.ndarray, zone: float = 0.0) -> None:
        if grid.rule != "distance":
            raise ValueError("the relaxed space needs the grid's distance rule")
        self.grid = grid
        self.zone = float(zone)
        c = grid.clearance
        self.cell = grid.cell
        #: the floods' bucket width, mm: half a cell (their radii and keys are rounded down to it)
        self.width = 0.5 * grid.cell
        thr = c - grid.cell * math.sqrt(3.0) / 4.0 - MARGIN
        self.thr2 = thr * thr if thr > 0 else -1.0
        fthr = c - grid.cell / (2.0 * math.sqrt(2.0)) - MARGIN
        self.fthr2 = fthr * fthr if fthr > 0 else -1.0
        self.checker = ClearanceChecker.build(
            triangles, max(c, 1e-3), bucket_size=max(2 * c, 4 * grid.cell)
        )
        self._clear: np.ndarray | None = None  #: clear blocks, built on the first escape
        #: each flooding thread's memo of cell and face tests (:meth:`_memo`)
        self._memos = threading.local()
        self._threads: ThreadPoolExecutor | None = None
        self._pool = 1024  #: non-clear blocks one flood may hold (doubled when short)

    def map(self, fn: Callable[[_T], _R], items: Iterable[_T], threads: int) -> Iterator[_R]:
        """``fn(item)`` for every item, in order, on up to ``threads`` threads (the floods
        release the GIL). Each thread keeps its own memo of cell and face tests for all the
        floods it runs, here and in later calls: memo slots are taken as floods go, which one
        memo shared between threads could not do safely. The results do not depend on the
        threads (a memo only remembers what a test returns)."""
        todo = list(items)
        if threads <= 1 or len(todo) < 2:
            yield from map(fn, todo)
            return
        self.prepare()  # (the clear blocks once, before the threads share them)
        if self._threads is None:
            self._threads = ThreadPoolExecutor(threads, thread_name_prefix="weldpath-flood")
        yield from self._threads.map(fn, todo)

    def close(self) -> None:
        """Stop the flooding threads (the space stays usable; they start again on demand)."""
        if self._threads is not None:
            self._threads.shutdown(wait=True, cancel_futures=True)
            self._threads = None

    def _memo(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The calling thread's memo: block slots, (slots taken, capacity), cell tests and
        face tests (:data:`MEMO_BLOCKS` blocks, filled as its floods go)."""
        m = getattr(self._memos, "arrays", None)
        if m is None:
            clear = self.prepare()
            m = (
                np.full(clear.shape, -1, dtype=np.int32),
                np.array([0, MEMO_BLOCKS], dtype=np.int64),
                np.full(MEMO_BLOCKS * _B3, -1, dtype=np.int8),
                np.full((3, MEMO_BLOCKS * _B3), -1, dtype=np.int8),
            )
            self._memos.arrays = m
        return m

    def ends(
        self, a: np.ndarray, b: np.ndarray, za: np.ndarray | None, zb: np.ndarray | None
    ) -> tuple[np.ndarray, float, np.ndarray, float, float]:
        """Search balls (centre, radius) round both ends, and the length a leg spends before
        and after its free part (docs/lower-bound.md, "approach zones").

        ``za``/``zb``: the stop (weld point) whose approach zone relaxes the clearance near
        ``a``/``b``, or None when the whole leg keeps it there."""
        half = self.cell * math.sqrt(3.0) / 2.0
        r = self.zone
        extra = 0.0
        out = []
        for v, z, w, zw in ((a, za, b, zb), (b, zb, a, za)):
            if z is None:
                out.append((v, half))
                continue
            dv = float(np.linalg.norm(v - z))
            out.append((z, max(r, dv) + half))
            # the free part starts on this zone's sphere if the leg must leave the zone
            # (the other end outside it) and that sphere misses the other zone
            leaves = float(np.linalg.norm(w - z)) > r
            apart = zw is None or float(np.linalg.norm(z - zw)) > 2.0 * r
            if leaves and apart:
                extra += max(0.0, r - dv)
        return out[0][0], out[0][1], out[1][0], out[1][1], extra

    def query(
        self,
        a: np.ndarray,
        b: np.ndarray,
        target: float,
        za: np.ndarray | None = None,
        zb: np.ndarray | None = None,
    ) -> RelaxedResult:
        """A lower bound on every leg from ``a`` to ``b``, searched until it reaches ``target``
        (or the local box limit, :data:`MAX_BOX`). ``za``, ``zb``: see :meth:`ends`."""
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        s = float(np.linalg.norm(a - b))
        ca, ra, cb, rb, extra = self.ends(a, b, za, zb)
        # the search runs between two balls of one radius (the larger: a superset of starts)
        radius = max(ra, rb)
        sc = float(np.linalg.norm(ca - cb))
        if sc <= 2.0 * radius:
            return RelaxedResult(s, False, 0)
        cap = K * (max(target - extra, 0.0) + self.cell)
        grid = self.grid
        ia = (ca - grid.origin) / grid.cell
        ib = (cb - grid.origin) / grid.cell
        lo, dims = self._box(ia, ib, cap, radius, sc)
        if dims.max() > MAX_BOX:  # lower the cap until the box fits
            cap = min(cap, (MAX_BOX - 9) * grid.cell - 2.0 * radius)
            if cap <= sc - 2.0 * radius:  # (not even the straight line fits)
                return RelaxedResult(s, False, 0)
            lo, dims = self._box(ia, ib, cap, radius, sc)
        d, reached, expanded = relaxed_search(
            grid.flags,
            grid.origin,
            grid.cell,
            self.thr2,
            self.fthr2,
            self.checker.mesh,
            ca,
            cb,
            radius,
            cap,
            lo,
            dims,
            _MOVES,
        )
        return RelaxedResult(max(s, extra + d / K - self.cell), bool(reached), int(expanded))

    def prepare(self) -> np.ndarray:
        """The clear blocks of the escape floods (built once, about a second on a car body's
        90 M cells; call it before forking workers or starting threads so that they share
        it)."""
        if self._clear is None:
            self._clear = clear_blocks(self.grid.flags, BLOCK)
        return self._clear

    def _seed(self, v: np.ndarray, z: np.ndarray | None) -> tuple[np.ndarray, float]:
        """The ball (centre, radius) an end's free part starts in: the approach zone round its
        stop ``z`` (radius ``max(zone, |v - z|)``), or the end itself."""
        if z is None:
            return v, 0.0
        return z, max(self.zone, float(np.linalg.norm(v - z)))

    def escape(
        self,
        a: np.ndarray,
        za: np.ndarray | None,
        targets: np.ndarray,
        zones: list[np.ndarray | None],
        cap: float,
    ) -> EscapeResult:
        """Lower bounds on every leg from ``a`` to each of ``targets`` (k, 3) from one flood,
        proven up to about ``2 * cap`` (docs/lower-bound.md, "escape radius").

        Every point ``x`` of a leg from ``a`` to ``b`` gives ``L >= |a x| + |x b| >= 2 |a x| -
        |a b|``, and the leg's free part must reach a cell at least the escape radius ``R`` from
        ``a``: ``L >= 2 R - |a b|``. ``za``, ``zones``: the stops whose approach zones relax
        the clearance near the ends (see :meth:`ends`); a target whose zone meets ``a``'s gets
        the straight line only (the leg need not leave the zones)."""
        a = np.asarray(a, dtype=np.float64)
        pts = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
        straight = np.linalg.norm(pts - a, axis=1)
        grid = self.grid
        cap = min(cap, ESCAPE_CAP)
        width = self.width
        buckets = int(cap / width)
        ca, ra = self._seed(a, za)
        seeds = [self._seed(p, z) for p, z in zip(pts, zones, strict=True)]
        apart = np.array([float(np.linalg.norm(c - ca)) > ra + r for c, r in seeds], dtype=bool)
        if buckets <= 0 or not apart.any():
            return EscapeResult(straight, np.zeros(len(pts)), 0)
        half = grid.cell * math.sqrt(3.0) / 2.0
        tc = np.array([c for c, _ in seeds], dtype=np.float64).reshape(-1, 3)
        tr = np.array([r + half for _, r in seeds], dtype=np.float64)
        # (cells closer than cap to a lie within cap of a's cell)
        radii, reached = self._flood(a.reshape(1, 3), ca, ra + half, buckets, a, cap, tc, tr)
        radii = np.where(apart, radii, 0.0)
        bound = np.maximum(straight, 2.0 * radii - straight)
        return EscapeResult(bound, radii, int(reached))

    def ellipse(
        self,
        a: np.ndarray,
        za: np.ndarray | None,
        b: np.ndarray,
        zb: np.ndarray | None,
        cap: float,
    ) -> EllipseResult:
        """A lower bound on every leg from ``a`` to ``b``, proven up to ``cap``
        (docs/lower-bound.md, "ellipse").

        Every point ``x`` of such a leg gives ``L >= |a x| + |x b|``, and the leg's free part
        passes a chain of S-cells from ``a``'s start ball to ``b``'s: ``L`` is at least the
        least, over such chains, of the largest ``|a x| + |x b|`` bound of a cell on the chain
        (the bottleneck a flood keyed by the two distances finds). ``za``, ``zb``: the stops
        whose approach zones relax the clearance near the ends (see :meth:`ends`)."""
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        straight = float(np.linalg.norm(a - b))
        grid = self.grid
        cap = min(cap, ELLIPSE_CAP)
        width = self.width
        buckets = int(cap / width)
        ca, ra = self._seed(a, za)
        cb, rb = self._seed(b, zb)
        if buckets <= 0 or cap <= straight or float(np.linalg.norm(ca - cb)) <= ra + rb:
            return EllipseResult(straight, straight >= cap, 0)
        half = grid.cell * math.sqrt(3.0) / 2.0
        # a cell keyed below cap has its centre within cap / 2 + a cell of the midpoint
        keys, reached = self._flood(
            np.stack([a, b]),
            ca,
            ra + half,
            buckets,
            0.5 * (a + b),
            0.5 * cap + grid.cell,
            cb.reshape(1, 3),
            np.array([rb + half]),
        )
        key = float(keys[0])
        return EllipseResult(max(straight, key), key < buckets * width, int(reached))

    def _flood(
        self,
        foci: np.ndarray,
        seed: np.ndarray,
        seed_r: float,
        buckets: int,
        centre: np.ndarray,
        reach: float,
        targets: np.ndarray,
        target_r: np.ndarray,
    ) -> tuple[np.ndarray, int]:
        """One :func:`escape_flood` (keys in half cells) in the local box of the blocks within
        ``reach`` mm (plus a cell) of ``centre``; run again with a larger pool of fine blocks
        until it had room (a flood that ran out of room may have missed a chain). Returns
        (the targets' keys, nodes reached)."""
        grid = self.grid
        clear = self.prepare()
        gslot, gused, gins, gfo = self._memo()
        c = np.rint((centre - grid.origin) / grid.cell).astype(np.int64)
        r = math.ceil(reach / grid.cell) + 1
        blo = np.floor_divide(c - r, BLOCK)
        bdims = np.floor_divide(c + r, BLOCK) - blo + 1
        while True:
            keys, reached, ok = escape_flood(
                grid.flags,
                grid.origin,
                grid.cell,
                self.thr2,
                self.fthr2,
                self.checker.mesh,
                clear,
                foci,
                seed,
                seed_r,
                self.width,
                buckets,
                blo,
                bdims,
                self._pool,
                targets,
                target_r,
                gslot,
                gused,
                gins,
                gfo,
            )
            if ok:
                return keys, int(reached)
            self._pool *= 2

    def _box(
        self, ia: np.ndarray, ib: np.ndarray, cap: float, radius: float, sc: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Local box (lowest index, dims) holding every cell whose ``g + h`` stays below
        ``cap``: such a cell has ``|x - ca| + |x - cb| < cap + 2 radius``, so it lies within
        half of that of the midpoint (``|x - ca| + |x - cb| >= 2 |x - mid|``); three cells of
        margin keep each expanded cell's 3 x 3 x 3 neighbourhood inside."""
        half = (cap + 2.0 * radius) / 2.0 / self.cell + 3.0
        mid = (ia + ib) / 2.0
        lo = np.floor(mid - half).astype(np.int64)
        hi = np.ceil(mid + half).astype(np.int64)
        return lo, hi - lo + 1


@njit(cache=True)
def clear_blocks(flags: np.ndarray, block: int) -> np.ndarray:  # pragma: no cover
    """``out[bi + 1, bj + 1, bk + 1]``: block (bi, bj, bk) of ``block``\\ ^3 cells (blocks -1 to
    the last one past the grid on every axis) holds no obstacle cell, nor does the layer of
    cells round it. Every cell of such a block is in S and every face touching one of its
    cells is open, without a test (cells outside the grid are free)."""
    nx, ny, nz = flags.shape
    bx = (nx + block - 1) // block + 2
    by = (ny + block - 1) // block + 2
    bz = (nz + block - 1) // block + 2
    out = np.ones((bx, by, bz), dtype=np.bool_)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if (flags[i, j, k] & OBSTACLE) == 0:
                    continue
                # every block whose cells or surrounding layer hold (i, j, k)
                for a in (i - 1, i, i + 1):
                    for b in (j - 1, j, j + 1):
                        for c in (k - 1, k, k + 1):
                            out[a // block + 1, b // block + 1, c // block + 1] = False
    return out


@_hot
def _lblock(gi: int, gj: int, gk: int, blo: np.ndarray, bdims: np.ndarray) -> int:
    """Local index of the block holding cell (gi, gj, gk), -1 outside the local box."""
    bi = (gi >> _SHIFT) - blo[0]
    bj = (gj >> _SHIFT) - blo[1]
    bk = (gk >> _SHIFT) - blo[2]
    if bi < 0 or bj < 0 or bk < 0 or bi >= bdims[0] or bj >= bdims[1] or bk >= bdims[2]:
        return -1
    return (bi * bdims[1] + bj) * bdims[2] + bk


@_hot
def _is_clear(lb: int, blo: np.ndarray, bdims: np.ndarray, clear: np.ndarray) -> bool:
    """Is local block ``lb`` clear (:func:`clear_blocks`; blocks past its padding are)?"""
    nby, nbz = bdims[1], bdims[2]
    ci = lb // (nby * nbz) + blo[0] + 1
    cj = (lb // nbz) % nby + blo[1] + 1
    ck = lb % nbz + blo[2] + 1
    if ci < 0 or cj < 0 or ck < 0:
        return True
    if ci >= clear.shape[0] or cj >= clear.shape[1] or ck >= clear.shape[2]:
        return True
    return clear[ci, cj, ck]


@_hot
def _block_r(
    lb: int, blo: np.ndarray, bdims: np.ndarray, origin: np.ndarray, cell: float, a: np.ndarray
) -> float:
    """Distance from ``a`` to the box of local block ``lb`` (its cells' boxes together)."""
    nby, nbz = bdims[1], bdims[2]
    g0 = ((lb // (nby * nbz) + blo[0]) << _SHIFT) * cell + origin[0] - 0.5 * cell
    g1 = (((lb // nbz) % nby + blo[1]) << _SHIFT) * cell + origin[1] - 0.5 * cell
    g2 = ((lb % nbz + blo[2]) << _SHIFT) * cell + origin[2] - 0.5 * cell
    span = BLOCK * cell
    e0 = max(0.0, g0 - a[0], a[0] - g0 - span)
    e1 = max(0.0, g1 - a[1], a[1] - g1 - span)
    e2 = max(0.0, g2 - a[2], a[2] - g2 - span)
    return math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)


@_hot
def _fine(gi: int, gj: int, gk: int, slot: int) -> int:
    """Index of cell (gi, gj, gk) in its block's slot."""
    inner = ((gi & _MASK) << (2 * _SHIFT)) | ((gj & _MASK) << _SHIFT) | (gk & _MASK)
    return (slot << (3 * _SHIFT)) | inner


@_hot
def _cell_r(gi: int, gj: int, gk: int, origin: np.ndarray, cell: float, a: np.ndarray) -> float:
    """Distance from ``a`` to the box of cell (gi, gj, gk)."""
    half = 0.5 * cell
    e0 = max(0.0, abs(origin[0] + gi * cell - a[0]) - half)
    e1 = max(0.0, abs(origin[1] + gj * cell - a[1]) - half)
    e2 = max(0.0, abs(origin[2] + gk * cell - a[2]) - half)
    return math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)


@_hot
def _target_best(
    t: int,
    targets: np.ndarray,
    target_r: np.ndarray,
    origin: np.ndarray,
    cell: float,
    blo: np.ndarray,
    bdims: np.ndarray,
    bkey: np.ndarray,
    bslot: np.ndarray,
    fkey: np.ndarray,
    buckets: int,
) -> int:
    """Least key of a node holding a cell of target ball ``t`` (``buckets`` if none)."""
    rt = int(np.ceil(target_r[t] / cell)) + 1
    c0 = int(np.rint((targets[t, 0] - origin[0]) / cell))
    c1 = int(np.rint((targets[t, 1] - origin[1]) / cell))
    c2 = int(np.rint((targets[t, 2] - origin[2]) / cell))
    rr = target_r[t] * target_r[t]
    best = buckets
    for di in range(-rt, rt + 1):
        for dj in range(-rt, rt + 1):
            for dk in range(-rt, rt + 1):
                gi, gj, gk = c0 + di, c1 + dj, c2 + dk
                x = origin[0] + gi * cell - targets[t, 0]
                y = origin[1] + gj * cell - targets[t, 1]
                z = origin[2] + gk * cell - targets[t, 2]
                if x * x + y * y + z * z > rr:
                    continue
                lb = _lblock(gi, gj, gk, blo, bdims)
                if lb < 0:
                    continue
                if bkey[lb] >= 0:  # (only clear blocks get a key)
                    kk = bkey[lb]
                elif bslot[lb] >= 0:
                    kk = fkey[_fine(gi, gj, gk, bslot[lb])]
                else:
                    kk = -1
                if 0 <= kk < best:
                    best = kk
    return best


@_hot
def _push(head: np.ndarray, nxt: np.ndarray, key: np.ndarray, at: int, node: int, kq: int) -> None:
    """Give ``node`` the key ``kq`` (``key[at]``) and put it in bucket ``kq``."""
    key[at] = kq
    nxt[node] = head[kq]
    head[kq] = node


@_hot
def _reach_block(
    lb: int,
    kmin: int,
    head: np.ndarray,
    nxt: np.ndarray,
    bkey: np.ndarray,
    blo: np.ndarray,
    bdims: np.ndarray,
    origin: np.ndarray,
    cell: float,
    foci: np.ndarray,
    width: float,
    buckets: int,
) -> int:
    """Reach clear block ``lb``: unless it has a key, key it by its summed distance from the
    ``foci`` (at least ``kmin``) and push it; 1 when pushed, 0 when keyed before or past the
    last bucket."""
    if bkey[lb] >= 0:
        return 0
    r = 0.0
    for m in range(foci.shape[0]):
        r += _block_r(lb, blo, bdims, origin, cell, foci[m])
    kq = max(kmin, int(r / width))
    if kq >= buckets:
        return 0
    _push(head, nxt, bkey, lb, lb, kq)
    return 1


@_hot
def _reach_cell(
    f: int,
    gi: int,
    gj: int,
    gk: int,
    kmin: int,
    head: np.ndarray,
    nxt: np.ndarray,
    fkey: np.ndarray,
    nb: int,
    origin: np.ndarray,
    cell: float,
    foci: np.ndarray,
    width: float,
    buckets: int,
) -> int:
    """Reach fine cell ``f`` (cell (gi, gj, gk)), not keyed yet: key it by its summed distance
    from the ``foci`` (at least ``kmin``) and push it; 1 when pushed, 0 when past the last
    bucket."""
    r = 0.0
    for m in range(foci.shape[0]):
        r += _cell_r(gi, gj, gk, origin, cell, foci[m])
    kq = max(kmin, int(r / width))
    if kq >= buckets:
        return 0
    _push(head, nxt, fkey, f, nb + f, kq)
    return 1


@_hot
def _cell_in_s(
    f: int,
    gi: int,
    gj: int,
    gk: int,
    fins: np.ndarray,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    thr2: float,
    mesh: BucketedMesh,
    q: np.ndarray,
    gslot: np.ndarray,
    gused: np.ndarray,
    gins: np.ndarray,
) -> bool:
    """Is fine cell ``f`` (cell (gi, gj, gk)) in S? Asked once per flood (``fins``), and
    through the space's memo across floods."""
    if fins[f] < 0:
        ok = _memo_in_s(gi, gj, gk, flags, origin, cell, thr2, mesh, q, gslot, gused, gins)
        fins[f] = 1 if ok else 0
    return fins[f] == 1


@_hot
def _slot(lb: int, bslot: np.ndarray, slot_block: np.ndarray, used: np.ndarray) -> int:
    """The slot of local block ``lb``'s cells, taken from the pool on first use (``used``:
    slots taken, pool size); -1 when the pool is full."""
    sl = bslot[lb]
    if sl < 0:
        if used[0] == used[1]:
            return -1
        sl = used[0]
        bslot[lb] = sl
        slot_block[sl] = lb
        used[0] += 1
    return sl


@_hot
def _memo_index(gi: int, gj: int, gk: int, gslot: np.ndarray, gused: np.ndarray) -> int:
    """Index of cell (gi, gj, gk) in the space's memo of cell and face tests (its block gets a
    slot on first use; ``gused``: slots taken, capacity); -1 when the block lies past the
    padding of :func:`clear_blocks` or the memo is full (the test is then just run)."""
    bi, bj, bk = (gi >> _SHIFT) + 1, (gj >> _SHIFT) + 1, (gk >> _SHIFT) + 1
    if bi < 0 or bj < 0 or bk < 0:
        return -1
    if bi >= gslot.shape[0] or bj >= gslot.shape[1] or bk >= gslot.shape[2]:
        return -1
    sl = gslot[bi, bj, bk]
    if sl < 0:
        if gused[0] == gused[1]:
            return -1
        sl = gused[0]
        gslot[bi, bj, bk] = sl
        gused[0] += 1
    return _fine(gi, gj, gk, sl)


@_hot
def _memo_in_s(
    gi: int,
    gj: int,
    gk: int,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    thr2: float,
    mesh: BucketedMesh,
    q: np.ndarray,
    gslot: np.ndarray,
    gused: np.ndarray,
    gins: np.ndarray,
) -> bool:
    """:func:`_hot_in_s`, remembered across floods (it depends on the cell only)."""
    m = _memo_index(gi, gj, gk, gslot, gused)
    if m >= 0 and gins[m] >= 0:
        return gins[m] == 1
    ok = _in_s(gi, gj, gk, flags, origin, cell, thr2, mesh, q)
    if m >= 0:
        gins[m] = 1 if ok else 0
    return ok


@_hot
def _memo_face(
    gi: int,
    gj: int,
    gk: int,
    ax: int,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    fthr2: float,
    mesh: BucketedMesh,
    q: np.ndarray,
    gslot: np.ndarray,
    gused: np.ndarray,
    gfo: np.ndarray,
) -> bool:
    """:func:`_hot_face_open` of the face above (gi, gj, gk) along ``ax``, remembered."""
    m = _memo_index(gi, gj, gk, gslot, gused)
    if m >= 0 and gfo[ax, m] >= 0:
        return gfo[ax, m] == 1
    ok = _face_open(gi, gj, gk, ax, flags, origin, cell, fthr2, mesh, q)
    if m >= 0:
        gfo[ax, m] = 1 if ok else 0
    return ok


@njit(cache=True, nogil=True)
def escape_flood(
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    thr2: float,
    fthr2: float,
    mesh: BucketedMesh,
    clear: np.ndarray,
    foci: np.ndarray,
    seed: np.ndarray,
    seed_r: float,
    width: float,
    buckets: int,
    blo: np.ndarray,
    bdims: np.ndarray,
    pool: int,
    targets: np.ndarray,
    target_r: np.ndarray,
    gslot: np.ndarray,
    gused: np.ndarray,
    gins: np.ndarray,
    gfo: np.ndarray,
) -> tuple[np.ndarray, int, bool]:  # pragma: no cover
    """Bottleneck keys from a seed ball (docs/lower-bound.md, "escape radius" and "ellipse").

    A node's key is the summed distance from the ``foci`` (m, 3) to its box: one focus ``a``
    (the escape radius) or the leg's two ends (the ellipse). For each target ball (centre
    ``targets[t]``, radius ``target_r[t]``): the least ``R``, in steps of ``width`` rounded
    down, such that a chain of S-cells joined by open faces leads from a cell within
    ``seed_r`` of ``seed`` to a cell within the target ball while every cell of the chain has
    a key below ``R``; ``buckets * width`` when no chain stays below that. Breadth-first by
    bucket: a node's key is final when first reached, since buckets are taken in increasing
    order.

    Two kinds of nodes: a **clear block** (``clear``, no obstacle in or next to it) is one node
    keyed by the distances to the block's box, at most those of any of its cells; every
    other block's cells are nodes of their own (``pool`` blocks of them at most). A chain of
    cells maps onto a chain of nodes whose keys are no larger, so the radii stay lower bounds.
    Work follows the cells near the mesh, not the volume of the ball.

    The cell and face tests are remembered across floods in ``gslot``, ``gused``, ``gins`` and
    ``gfo`` (:meth:`RelaxedSpace.prepare`): neighbouring sources flood the same cells.

    The local box is ``bdims`` blocks from block ``blo``. Returns (radii, nodes reached, the
    pool was large enough)."""
    nbx, nby, nbz = bdims[0], bdims[1], bdims[2]
    nb = nbx * nby * nbz
    bkey = np.full(nb, -1, dtype=np.int32)
    bslot = np.full(nb, -1, dtype=np.int32)
    slot_block = np.empty(pool, dtype=np.int64)
    fkey = np.full(pool * _B3, -1, dtype=np.int32)
    fins = np.full(pool * _B3, -1, dtype=np.int8)
    ffo = np.full((3, pool * _B3), -1, dtype=np.int8)
    nxt = np.full(nb + pool * _B3, -1, dtype=np.int64)
    head = np.full(buckets, -1, dtype=np.int64)
    q = np.empty(3)
    used = np.array([0, pool], dtype=np.int64)  # slots taken, pool size
    reached = 0
    ok_pool = True
    # node ids: block node lb in [0, nb); fine cell node nb + slot * _B3 + in-block index

    r = int(np.ceil(seed_r / cell)) + 1
    cs0 = int(np.rint((seed[0] - origin[0]) / cell))
    cs1 = int(np.rint((seed[1] - origin[1]) / cell))
    cs2 = int(np.rint((seed[2] - origin[2]) / cell))
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            for dk in range(-r, r + 1):
                gi, gj, gk = cs0 + di, cs1 + dj, cs2 + dk
                x = origin[0] + gi * cell - seed[0]
                y = origin[1] + gj * cell - seed[1]
                z = origin[2] + gk * cell - seed[2]
                if x * x + y * y + z * z > seed_r * seed_r:
                    continue
                lb = _lblock(gi, gj, gk, blo, bdims)
                if lb < 0:
                    continue
                if _is_clear(lb, blo, bdims, clear):
                    reached += _reach_block(
                        lb, 0, head, nxt, bkey, blo, bdims, origin, cell, foci, width, buckets
                    )
                    continue
                sl = _slot(lb, bslot, slot_block, used)
                if sl < 0:
                    ok_pool = False
                    continue
                f = _fine(gi, gj, gk, sl)
                if fkey[f] >= 0:
                    continue
                if _cell_in_s(
                    f, gi, gj, gk, fins, flags, origin, cell, thr2, mesh, q, gslot, gused, gins
                ):
                    reached += _reach_cell(
                        f, gi, gj, gk, 0, head, nxt, fkey, nb, origin, cell, foci, width, buckets
                    )

    nt = targets.shape[0]
    settled = 0  # targets before this one have their final radius (it stays final)
    for k in range(buckets):
        if k % 8 == 0:
            while settled < nt and (
                _target_best(
                    settled,
                    targets,
                    target_r,
                    origin,
                    cell,
                    blo,
                    bdims,
                    bkey,
                    bslot,
                    fkey,
                    buckets,
                )
                <= k
            ):
                settled += 1
            if settled == nt:
                break
        while head[k] >= 0:
            u = head[k]
            head[k] = nxt[u]
            if u < nb:  # a clear block: its six face neighbours
                bk = u % nbz
                bj = (u // nbz) % nby
                bi = u // (nby * nbz)
                for ax in range(3):
                    for sgn in (-1, 1):
                        ni, nj, nk = bi, bj, bk
                        if ax == 0:
                            ni += sgn
                        elif ax == 1:
                            nj += sgn
                        else:
                            nk += sgn
                        if ni < 0 or nj < 0 or nk < 0 or ni >= nbx or nj >= nby or nk >= nbz:
                            continue
                        lb = (ni * nby + nj) * nbz + nk
                        if _is_clear(lb, blo, bdims, clear):
                            reached += _reach_block(
                                lb,
                                k,
                                head,
                                nxt,
                                bkey,
                                blo,
                                bdims,
                                origin,
                                cell,
                                foci,
                                width,
                                buckets,
                            )
                            continue
                        # the block's cells on the shared face: they lie in the clear block's
                        # surrounding layer, so they and their faces with it are free
                        sl = _slot(lb, bslot, slot_block, used)
                        if sl < 0:
                            ok_pool = False
                            continue
                        g0 = (ni + blo[0]) << _SHIFT
                        g1 = (nj + blo[1]) << _SHIFT
                        g2 = (nk + blo[2]) << _SHIFT
                        fixed = 0 if sgn > 0 else BLOCK - 1
                        for x in range(BLOCK):
                            for y in range(BLOCK):
                                if ax == 0:
                                    gi, gj, gk = g0 + fixed, g1 + x, g2 + y
                                elif ax == 1:
                                    gi, gj, gk = g0 + x, g1 + fixed, g2 + y
                                else:
                                    gi, gj, gk = g0 + x, g1 + y, g2 + fixed
                                f = _fine(gi, gj, gk, sl)
                                if fkey[f] >= 0:
                                    continue
                                if _reach_cell(
                                    f,
                                    gi,
                                    gj,
                                    gk,
                                    k,
                                    head,
                                    nxt,
                                    fkey,
                                    nb,
                                    origin,
                                    cell,
                                    foci,
                                    width,
                                    buckets,
                                ):
                                    fins[f] = 1
                                    reached += 1
                continue
            f = u - nb
            sl = f >> (3 * _SHIFT)
            lb0 = slot_block[sl]
            inb = f & (_B3 - 1)
            gi = ((lb0 // (nby * nbz) + blo[0]) << _SHIFT) + (inb >> (2 * _SHIFT))
            gj = ((((lb0 // nbz) % nby) + blo[1]) << _SHIFT) + ((inb >> _SHIFT) & _MASK)
            gk = ((lb0 % nbz + blo[2]) << _SHIFT) + (inb & _MASK)
            for ax in range(3):
                for sgn in (-1, 1):
                    ni, nj, nk = gi, gj, gk
                    if ax == 0:
                        ni += sgn
                    elif ax == 1:
                        nj += sgn
                    else:
                        nk += sgn
                    lb = _lblock(ni, nj, nk, blo, bdims)
                    if lb < 0:
                        continue
                    # the face between the lower of the two cells along ax and the upper one
                    li, lj, lk = (gi, gj, gk) if sgn > 0 else (ni, nj, nk)
                    if _is_clear(lb, blo, bdims, clear):
                        if bkey[lb] >= 0:
                            continue
                        if not _face_open(li, lj, lk, ax, flags, origin, cell, fthr2, mesh, q):
                            continue
                        reached += _reach_block(
                            lb, k, head, nxt, bkey, blo, bdims, origin, cell, foci, width, buckets
                        )
                        continue
                    sl = _slot(lb, bslot, slot_block, used)
                    if sl < 0:
                        ok_pool = False
                        continue
                    fn = _fine(ni, nj, nk, sl)
                    if fkey[fn] >= 0:
                        continue
                    if not _cell_in_s(
                        fn, ni, nj, nk, fins, flags, origin, cell, thr2, mesh, q, gslot, gused, gins
                    ):
                        continue
                    lower = _fine(li, lj, lk, bslot[_lblock(li, lj, lk, blo, bdims)])
                    fo = ffo[ax, lower]
                    if fo < 0:
                        ok = _memo_face(
                            li, lj, lk, ax, flags, origin, cell, fthr2, mesh, q, gslot, gused, gfo
                        )
                        fo = 1 if ok else 0
                        ffo[ax, lower] = fo
                    if fo == 0:
                        continue
                    reached += _reach_cell(
                        fn, ni, nj, nk, k, head, nxt, fkey, nb, origin, cell, foci, width, buckets
                    )
    out = np.empty(nt)
    for t in range(nt):
        best = _target_best(
            t, targets, target_r, origin, cell, blo, bdims, bkey, bslot, fkey, buckets
        )
        out[t] = best * width
    return out, reached, ok_pool
