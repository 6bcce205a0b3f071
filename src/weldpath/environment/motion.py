"""Motion validity: the one rule every grid planner, line-of-sight test and shortcut uses.

Paper eq. (2) asks for every piece ``X_k X_{k+1}`` of a local path to be a *safe path*. weldpath
makes that exact:

* **Segment rule.** Segment ``ab`` is acceptable iff its exact minimum distance to the mesh is at
  least ``min(clearance, d(a), d(b)) - TOL`` and it does not touch the mesh. With the default
  ``distance`` grid rule every traversable cell centre has ``d >= clearance``, so this is simply
  "keeps the clearance"; under the paper's rule (section 3, projection inside a triangle) cells
  near triangle edges may be closer than the clearance, and then a segment may not come closer
  than its closer end. A chord between two free cell centres can dip below both ends around a
  convex edge (two points 5 mm from an edge and 5 mm apart have a chord 4.33 mm from it), so
  cell labels alone never prove a segment safe: the mesh is queried exactly.
* **Grid moves.** A move between 26-neighbours ``u -> v`` is legal iff every cell of the move's
  bounding box is traversable (no corner cutting, as in the Moving AI 3D benchmark, Brewer &
  Sturtevant 2018) and, when ``u`` or ``v`` is NEAR, the segment rule holds. Moves between two
  non-NEAR cells keep the clearance by construction of the NEAR band (``GridParams.band``).
* **Line of sight** (any-angle search, shortcutting) is the segment rule with both end cells
  traversable; it is not a cell walk, so it accepts every segment the rule accepts.

Grid planners ask :func:`move_ok` / :func:`cell_moves` (:func:`memo_lookup` first in hot
loops): :func:`move_legal` memoised per environment (:func:`move_memo`). :func:`join_endpoint`
joins a world-space start or goal to its cell.

All kernels are ``@njit`` and take the flags array, the grid frame (``origin``, ``cell``) and the
bucketed mesh (:class:`~weldpath.environment.clearance.BucketedMesh`,
``ClearanceChecker.mesh``), so they also run on a bare grid without a mesh
(:func:`empty_checker`). The segment queries are those of
:mod:`weldpath.environment.clearance` (one bucket walk with per-query stamps and bounding
spheres); :func:`motion_index` gives the planners the environment's triangles re-bucketed for the
clearance (buckets about one cell wide, registered only as far as the clearance reaches), on
which the rule decides exactly as on the environment's own checker (tested against each other).
"""

from __future__ import annotations

import contextlib
import importlib
import math
import weakref
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numba import njit

from weldpath.environment.clearance import (
    BucketedMesh,
    ClearanceChecker,
    point_min_dist2,
    segment_closer,
)
from weldpath.environment.labelling import BLOCKED, NEAR

if TYPE_CHECKING:
    from weldpath.environment.grid import VoxelGrid

#: Distance tolerance of the segment rule, mm.
TOL = 1e-9

_BLOCKED = np.uint8(BLOCKED)
_NEAR = np.uint8(NEAR)
#: Smallest positive squared distance: "closer than this" means touching (distance 0).
_TOUCH2 = 5e-324


@njit(cache=True)
def segment_acceptable(
    p: np.ndarray,
    q: np.ndarray,
    clearance: float,
    mesh: BucketedMesh,
) -> bool:
    """The exact segment rule for ``pq``: min distance >= min(clearance, d(p), d(q)) - TOL, and
    the segment does not touch the mesh (``mesh``: :attr:`ClearanceChecker.mesh`).

    The common case costs one early-exit segment query; endpoint distances are only computed
    when the segment comes closer than the clearance.
    """
    lim = max(clearance - TOL, 0.0)
    lim2 = max(lim * lim, _TOUCH2)
    d2 = segment_closer(p, q, lim2, mesh)
    if d2 >= lim2:
        return True
    # Closer than the clearance somewhere: allowed only down to the closer end's distance.
    dp = math.sqrt(point_min_dist2(p, mesh))
    dq = math.sqrt(point_min_dist2(q, mesh))
    return _down_to_ends(p, q, d2, dp, dq, clearance, mesh)


@njit(cache=True, inline="always")
def _down_to_ends(
    p: np.ndarray,
    q: np.ndarray,
    d2: float,
    dp: float,
    dq: float,
    clearance: float,
    mesh: BucketedMesh,
) -> bool:
    """The second half of :func:`segment_acceptable`, once ``pq`` came closer than the
    clearance (``d2``: the early-exit value there): acceptable when it keeps at least the
    closer end's distance (``dp``, ``dq``)."""
    t = min(clearance, dp, dq)
    if t >= clearance:
        return False
    tlim = max(t - TOL, 0.0)
    tlim2 = max(tlim * tlim, _TOUCH2)
    if d2 < tlim2:  # the early-exit value is an upper bound of the minimum
        return False
    d2 = segment_closer(p, q, tlim2, mesh)
    return d2 >= tlim2


@njit(cache=True)
def route_point_distance(route: np.ndarray, i: int, known: np.ndarray, mesh: BucketedMesh) -> float:
    """The distance of ``route[i]`` to the mesh, computed once: ``known`` (k,) holds it from
    then on (NaN: not computed yet)."""
    d = known[i]
    if d != d:
        d = math.sqrt(point_min_dist2(route[i], mesh))
        known[i] = d
    return d


@njit(cache=True)
def route_segment_acceptable(
    route: np.ndarray, i: int, j: int, known: np.ndarray, clearance: float, mesh: BucketedMesh
) -> bool:
    """:func:`segment_acceptable` for ``route[i] route[j]`` with the end distances kept in
    ``known`` (see :func:`route_point_distance`): the same verdict, computed the same way. A
    greedy shortcut tests one end against many others, and most of those tests fail, each
    needing both end distances."""
    p, q = route[i], route[j]
    lim = max(clearance - TOL, 0.0)
    lim2 = max(lim * lim, _TOUCH2)
    d2 = segment_closer(p, q, lim2, mesh)
    if d2 >= lim2:
        return True
    dp = route_point_distance(route, i, known, mesh)
    dq = route_point_distance(route, j, known, mesh)
    return _down_to_ends(p, q, d2, dp, dq, clearance, mesh)


@njit(cache=True, inline="always")
def cell_centre(
    out: np.ndarray, origin: np.ndarray, cell: float, i: int, j: int, k: int
) -> np.ndarray:
    """Write the centre of cell ``(i, j, k)`` into ``out`` (3,) and return it."""
    out[0] = origin[0] + i * cell
    out[1] = origin[1] + j * cell
    out[2] = origin[2] + k * cell
    return out


@njit(cache=True, inline="always")
def cell_traversable(flags: np.ndarray, i: int, j: int, k: int) -> bool:
    """Cell ``(i, j, k)`` lies inside the grid and is neither OBSTACLE nor SEALED."""
    nx, ny, nz = flags.shape
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return False
    return (flags[i, j, k] & _BLOCKED) == 0


@njit(cache=True, inline="always")
def _move_cells(flags: np.ndarray, i: int, j: int, k: int, di: int, dj: int, dk: int) -> int:
    """The cell part of :func:`move_legal`: 0 if a cell of the move's bounding box is not
    traversable, 1 if neither end is NEAR (legal), 2 if the segment rule decides."""
    free = True  # (no early return from the loops: Numba compiles that much slower inlined)
    for a in range(min(i, i + di), max(i, i + di) + 1):
        for b in range(min(j, j + dj), max(j, j + dj) + 1):
            for c in range(min(k, k + dk), max(k, k + dk) + 1):
                if not cell_traversable(flags, a, b, c):
                    free = False
    if not free:
        return 0
    return 2 if ((flags[i, j, k] | flags[i + di, j + dj, k + dk]) & _NEAR) != 0 else 1


@njit(cache=True, inline="always")
def _move_ends(
    p: np.ndarray,
    q: np.ndarray,
    origin: np.ndarray,
    cell: float,
    i: int,
    j: int,
    k: int,
    di: int,
    dj: int,
    dk: int,
) -> None:
    """The move's segment: ``p`` the centre of cell ``(i, j, k)``, ``q = p + d * cell``."""
    cell_centre(p, origin, cell, i, j, k)
    q[0] = p[0] + di * cell
    q[1] = p[1] + dj * cell
    q[2] = p[2] + dk * cell


@njit(cache=True)
def move_legal(
    flags: np.ndarray,
    i: int,
    j: int,
    k: int,
    di: int,
    dj: int,
    dk: int,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    mesh: BucketedMesh,
) -> bool:
    """Grid move from cell ``(i, j, k)`` by ``(di, dj, dk)`` (each in -1..1): every cell of the
    move's bounding box traversable (no corner cutting) and, if either end is NEAR, the exact
    segment rule between the two cell centres."""
    cells = _move_cells(flags, i, j, k, di, dj, dk)
    if cells < 2:
        return cells == 1
    p = np.empty(3)
    q = np.empty(3)
    _move_ends(p, q, origin, cell, i, j, k, di, dj, dk)
    return segment_acceptable(p, q, clearance, mesh)


@njit(cache=True)
def line_of_sight(
    flags: np.ndarray,
    ia: int,
    ja: int,
    ka: int,
    ib: int,
    jb: int,
    kb: int,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    mesh: BucketedMesh,
) -> bool:
    """Line of sight between two cell centres: both cells traversable and the exact segment
    rule holds (no cell walk)."""
    if not (cell_traversable(flags, ia, ja, ka) and cell_traversable(flags, ib, jb, kb)):
        return False
    p = cell_centre(np.empty(3), origin, cell, ia, ja, ka)
    q = cell_centre(np.empty(3), origin, cell, ib, jb, kb)
    return segment_acceptable(p, q, clearance, mesh)


@njit(cache=True)
def polyline_acceptable(
    points: np.ndarray,
    clearance: float,
    mesh: BucketedMesh,
) -> np.ndarray:
    """(k-1,) bool: the segment rule for every segment of the polyline ``points`` (k, 3)."""
    n = max(points.shape[0] - 1, 0)
    out = np.empty(n, dtype=np.bool_)
    for s in range(n):
        out[s] = segment_acceptable(points[s], points[s + 1], clearance, mesh)
    return out


def empty_checker(radius: float = 1.0) -> ClearanceChecker:
    """A checker with no triangles (every distance is ``radius``): lets the grid planners run on
    a bare voxel grid such as a Moving AI benchmark map."""
    return ClearanceChecker.build(np.zeros((0, 3, 3)), radius)


def segments_acceptable(
    points: np.ndarray, clearance: float, checker: ClearanceChecker
) -> np.ndarray:
    """(k-1,) bool: the segment rule for each segment of the polyline ``points`` (k, 3) mm."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    return polyline_acceptable(pts, float(clearance), checker.mesh)


def motion_index(checker: ClearanceChecker, clearance: float, cell: float) -> ClearanceChecker:
    """``checker``'s triangles bucketed for the segment rule at ``clearance`` (exact just beyond
    it, buckets of ``max(1.4 clearance, cell)`` mm), built once and kept with ``checker``."""
    radius = float(clearance) * (1.0 + 1e-6) + 1e-6
    return checker.for_radius(radius, max(1.4 * float(clearance), float(cell), 1e-3))


# --------------------------------------------------------------------------- memoised grid moves
#: The 26 grid moves (26, 3) int64 in lexicographic order, so the reverse of move ``d`` is
#: ``25 - d``; the six axis moves are 4 (-x), 10 (-y), 12 (-z), 13 (+z), 15 (+y), 21 (+x).
MOVES = np.array(
    [
        (i, j, k)
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
        for k in (-1, 0, 1)
        if (i, j, k) != (0, 0, 0)
    ],
    dtype=np.int64,
)
#: Memo bit of "move d known" is ``_KNOWN << d``; "move d legal" is bit d.
_KNOWN = np.uint64(1) << np.uint64(32)


# ------------------------------------------------------------------ per-cell state, block by block
# The move memo and the search state hold one entry per cell, but a search only touches the
# cells near its path. Stored in the grid's i-major order, a compact region of cells is spread
# over many memory pages (cells one step apart in i lie ny * nz entries apart), and on a car
# body the first touch of those pages cost more than the search itself. Stored block by block
# (8 x 8 x 8 cells, 512 entries: one 4 KiB page of 8-byte values), a region touches about as
# many pages as it holds blocks, and the memory a search makes resident follows the region it
# searched, not the grid.
@contextlib.contextmanager
def small_pages() -> Iterator[None]:
    """Arrays allocated inside are not backed by transparent huge pages.

    NumPy asks Linux for 2 MiB huge pages on large allocations. For the per-cell state that
    searches touch sparsely (the move memo, the search workspace) that makes every touched
    4 KiB page cost 2 MiB: a worker planning legs over a car body grew to 3 GB. Outside Linux
    (or an old NumPy) this does nothing."""
    multiarray: Any = None
    for name in ("numpy._core.multiarray", "numpy.core.multiarray"):  # NumPy 2, NumPy 1
        with contextlib.suppress(ImportError):
            multiarray = importlib.import_module(name)
            break
    set_madvise = getattr(multiarray, "_set_madvise_hugepage", None)
    if set_madvise is None:  # pragma: no cover - not in this NumPy
        yield
        return
    before = set_madvise(False)
    try:
        yield
    finally:
        set_madvise(before)


def slot_dims(shape: tuple[int, int, int]) -> tuple[int, int, int]:
    """(blocks along y, blocks along z, number of slots) of the block-by-block layout of a
    grid of ``shape`` (slots: whole blocks, so a few more than cells)."""
    bx, by, bz = ((int(n) + 7) >> 3 for n in shape)
    return by, bz, bx * by * bz * 512


@njit(cache=True, inline="always")
def cell_slot(i: int, j: int, k: int, by: int, bz: int) -> int:
    """Slot of cell ``(i, j, k)`` in the block-by-block layout (:func:`slot_dims`)."""
    return (
        ((((i >> 3) * by + (j >> 3)) * bz + (k >> 3)) << 9)
        | ((i & 7) << 6)
        | ((j & 7) << 3)
        | (k & 7)
    )


@njit(cache=True, inline="always")
def slot_cell(s: int, by: int, bz: int) -> tuple[int, int, int]:
    """Cell ``(i, j, k)`` of slot ``s`` (inverse of :func:`cell_slot`)."""
    b = s >> 9
    low = s & 511
    bk = b % bz
    b //= bz
    bj = b % by
    bi = b // by
    return (bi << 3) | (low >> 6), (bj << 3) | ((low >> 3) & 7), (bk << 3) | (low & 7)


@njit(cache=True, inline="always")
def memo_lookup(memo: np.ndarray, u: int, d: int) -> int:
    """The memoised decision on move ``MOVES[d]`` out of the cell in slot ``u``
    (:func:`cell_slot`): 1 legal, 0 illegal,
    -1 not decided yet (then ask :func:`move_ok`). Hot loops look here first: it does not
    touch the mesh."""
    m = memo[u]
    if m & (_KNOWN << np.uint64(d)):
        return 1 if m & (np.uint64(1) << np.uint64(d)) else 0
    return -1


@njit(cache=True)
def cell_moves(
    flags: np.ndarray,
    memo: np.ndarray,
    i: int,
    j: int,
    k: int,
    sel: np.uint64,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    mesh: BucketedMesh,
) -> np.uint64:
    """Bit mask of the legal moves among ``sel`` (bit d: ``MOVES[d]``) out of cell
    ``(i, j, k)``: :func:`move_legal` for each, memoised in ``memo[cell slot]`` (bit 32 + d:
    decided, bit d: legal)."""
    _, ny, nz = flags.shape
    u = cell_slot(i, j, k, (ny + 7) >> 3, (nz + 7) >> 3)
    m = memo[u]
    todo = sel & ~(m >> np.uint64(32))
    if todo:
        p = np.empty(3)
        q = np.empty(3)
        for d in range(26):
            bit = np.uint64(1) << np.uint64(d)
            if not todo & bit:
                continue
            di, dj, dk = MOVES[d, 0], MOVES[d, 1], MOVES[d, 2]
            cells = _move_cells(flags, i, j, k, di, dj, dk)
            ok = cells == 1
            if cells == 2:  # (the mesh is only touched here: passing it on costs refcounts)
                _move_ends(p, q, origin, cell, i, j, k, di, dj, dk)
                ok = segment_acceptable(p, q, clearance, mesh)
            m |= (bit << np.uint64(32)) | (bit if ok else np.uint64(0))
        memo[u] = m
    return m & sel


@njit(cache=True)
def move_ok(
    flags: np.ndarray,
    memo: np.ndarray,
    i: int,
    j: int,
    k: int,
    d: int,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    mesh: BucketedMesh,
) -> bool:
    """:func:`move_legal` for move ``MOVES[d]`` out of cell ``(i, j, k)``, memoised in
    ``memo`` (:func:`move_memo`; ``mesh``: :attr:`ClearanceChecker.mesh`)."""
    return (
        cell_moves(
            flags, memo, i, j, k, np.uint64(1) << np.uint64(d), origin, cell, clearance, mesh
        )
        != 0
    )


_MEMOS: dict[int, tuple] = {}
#: Expansions after which the move memo of a grid is dropped and begun afresh: its pages stay
#: resident once written, so a long-lived worker would otherwise hold a memo for every block
#: it ever searched (up to 8 bytes per cell of a car body).
MEMO_EXPANSIONS = 4_000_000


def move_memo(
    flags: np.ndarray, origin: np.ndarray, cell: float, clearance: float, checker: ClearanceChecker
) -> np.ndarray:
    """The uint64 move memo of :func:`move_ok` for grid ``flags``, one entry per cell slot
    (:func:`slot_dims`), kept as long as ``flags`` lives: the motion rule depends only on the
    environment, so every query and planner on it shares one memo. Zero pages are only made
    resident where a search writes."""
    key = id(flags)
    sig = (float(cell), float(clearance), tuple(float(v) for v in np.asarray(origin).ravel()))
    entry = _MEMOS.get(key)
    if entry is not None and entry[0]() is flags and entry[1] is checker and entry[2] == sig:
        return entry[3]
    with small_pages():
        memo = np.zeros(slot_dims(flags.shape)[2], dtype=np.uint64)
    if entry is None or entry[0]() is not flags:
        weakref.finalize(flags, _MEMOS.pop, key, None)
    _MEMOS[key] = (weakref.ref(flags), checker, sig, memo, [0])
    return memo


def memo_used(flags: np.ndarray, expansions: int) -> None:
    """Count ``expansions`` against the memo of ``flags``; past :data:`MEMO_EXPANSIONS` it is
    dropped, and the next :func:`move_memo` call starts a fresh one (decisions are then made
    again; they do not change)."""
    entry = _MEMOS.get(id(flags))
    if entry is None or entry[0]() is not flags:
        return
    entry[4][0] += int(expansions)
    if entry[4][0] > MEMO_EXPANSIONS:
        _MEMOS.pop(id(flags), None)


# --------------------------------------------------------------------------- world endpoints
class MotionSpace(Protocol):
    """What the world-point queries need of an environment (OMPL's state space and validity
    checker, in one): the grid, the exact clearance checker and the clearance.
    :class:`~weldpath.environment.model.Environment` is one."""

    @property
    def grid(self) -> VoxelGrid: ...

    @property
    def checker(self) -> ClearanceChecker: ...

    @property
    def clearance(self) -> float: ...


def segment_acceptable_in(env: MotionSpace, a: np.ndarray, b: np.ndarray) -> bool:
    """The segment rule for world points ``a``, ``b`` (3,) mm in ``env`` (on its
    :func:`motion_index`)."""
    mesh = motion_index(env.checker, env.clearance, env.grid.cell).mesh
    return bool(
        segment_acceptable(
            np.asarray(a, dtype=np.float64),
            np.asarray(b, dtype=np.float64),
            float(env.clearance),
            mesh,
        )
    )


def traversable_index(grid: VoxelGrid, idx: np.ndarray) -> bool:
    """Cell ``idx`` lies inside ``grid`` and is neither OBSTACLE nor SEALED."""
    i, j, k = (int(v) for v in idx)
    return bool(cell_traversable(grid.flags, i, j, k))


def join_endpoint(
    env: MotionSpace, point: np.ndarray, tol: float
) -> tuple[np.ndarray, bool] | None:
    """The cell (3,) holding world point ``point`` (3,) mm and whether the point lies more than
    ``tol`` mm off its centre; None if the cell is not traversable or the segment joining an
    off-centre point to the centre fails the segment rule."""
    grid = env.grid
    idx = grid.world_to_index(point)
    if not traversable_index(grid, idx):
        return None
    centre = grid.index_to_world(idx)
    off = bool(np.linalg.norm(centre - point) > tol)
    if off and not segment_acceptable_in(env, point, centre):
        return None
    return idx, off
