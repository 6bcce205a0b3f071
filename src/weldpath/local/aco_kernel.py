"""The Numba kernel of the paper's ant colony (:mod:`weldpath.local.aco` has the parameters,
the readings of the paper and the planner around it).

The kernel follows the paper's steps (section 4.2): :func:`colony` runs the iterations
(steps 3-4, 9, 11-12); :func:`_walk` is one ant's route construction (steps 5-8), choosing each
move by the state transition rule of equation 3 (:func:`_transition`);
:func:`_record` keeps the best route and the iteration's statistics (steps 8, 12) and
:func:`_update` is the pheromone update of equations 4-5 (step 10).

Cells are flat C-order indices of the grid; the six axis directions are numbered +x, -x, +y,
-y, +z, -z, so direction ``d ^ 1`` is the opposite of ``d``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from weldpath.environment.labelling import NEAR
from weldpath.environment.motion import (
    MOVES,
    cell_slot,
    cell_traversable,
    memo_lookup,
    move_ok,
)
from weldpath.local.kernel_types import GridMotion

#: Index into ``motion.MOVES`` of the six axis directions +x, -x, +y, -y, +z, -z.
_AXIS_MOVE = np.array(
    [
        int(np.flatnonzero(np.all(np.asarray(m) == MOVES, axis=1))[0])
        for m in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
    ],
    dtype=np.int64,
)


class AcoRule(NamedTuple):
    """The colony's settings (:class:`~weldpath.local.aco.AcoParams`; Table 2 by default)."""

    alpha: float  #: weight of the pheromone in equation 3
    beta: float  #: weight of the heuristic in equation 3
    rho: float  #: fraction of the pheromone kept per iteration (equation 4)
    q: float  #: pheromone quality Q of equation 5
    iterations: int  #: N
    ants: int  #: M
    tau0: float  #: initial pheromone
    max_steps: int  #: moves after which an ant counts as dead
    on_edges: bool  #: pheromone per directed move (tau_ij) rather than per cell (tau_j)


class Ends(NamedTuple):
    """Start and goal of the colony, as flat cell indices."""

    start: int
    goal: int


class Colony(NamedTuple):
    """What :func:`colony` returns, field by field (it returns a plain tuple in this order)."""

    route: np.ndarray  #: best route, flat cell indices from start to goal (empty if none)
    length: float  #: its length, mm (inf if no ant arrived)
    best: np.ndarray  #: (N,) best length of each iteration
    mean: np.ndarray  #: (N,) mean length over the ants that arrived
    dead: np.ndarray  #: (N,) ants that did not arrive
    exact_tests: int  #: exact move tests run (moves with a NEAR end not in the memo)
    capped: int  #: ants stopped by ``max_steps``


@njit(cache=True, inline="always")
def _power(x: float, beta: float, ibeta: int) -> float:
    """``x ** beta``; by repeated squaring when beta is a small whole number (``ibeta >= 0``),
    several times cheaper than ``pow`` in the innermost loop (Table 2's beta is 11)."""
    if ibeta < 0:
        return x**beta
    r = 1.0
    while ibeta:
        if ibeta & 1:
            r *= x
        x *= x
        ibeta >>= 1
    return r


# --------------------------------------------------------------------------- pheromone
#: Pheromone is stored in pages of 2**PAGE_SHIFT cells, allocated when an ant first deposits
#: there: untouched pages all hold the initial value, so memory follows the explored region.
PAGE_SHIFT = 9


class Pheromone(NamedTuple):
    """The pheromone field. Values are stored divided by ``level[1]`` (the running product of
    the evaporation factors), so evaporation (equation 4) is one multiply and untouched entries
    keep the stored background ``level[0]``."""

    pages: np.ndarray  #: (pages, slots << PAGE_SHIFT) stored values of the allocated pages
    page_of: np.ndarray  #: int32 page of each block of 2**PAGE_SHIFT cells, -1 if none yet
    level: np.ndarray  #: (2,) background value and scale
    used: np.ndarray  #: (1,) int64 pages in use
    slots: int  #: values per cell: 6 (one per direction) or 1


@njit(cache=True, inline="always")
def _tau(pages: np.ndarray, page_of: np.ndarray, bg: float, c: int, slot: int, k: int) -> float:
    """Stored pheromone of slot ``slot`` (of ``k``) of cell ``c``."""
    p = page_of[c >> PAGE_SHIFT]
    if p < 0:
        return bg
    return pages[p, (c & ((1 << PAGE_SHIFT) - 1)) * k + slot]


@njit(cache=True)
def _deposit(
    pages: np.ndarray,
    page_of: np.ndarray,
    n_pages: int,
    bg: float,
    c: int,
    slot: int,
    k: int,
    amount: float,
) -> tuple[np.ndarray, int]:
    """Add ``amount`` to slot ``slot`` of cell ``c``, allocating (and growing) pages as needed.
    Returns the page array (it may be reallocated) and the pages in use."""
    pg = c >> PAGE_SHIFT
    p = page_of[pg]
    if p < 0:
        if n_pages == pages.shape[0]:
            grown = np.empty((2 * pages.shape[0], pages.shape[1]))
            grown[:n_pages] = pages[:n_pages]
            pages = grown
        pages[n_pages, :] = bg
        page_of[pg] = n_pages
        p = n_pages
        n_pages += 1
    pages[p, (c & ((1 << PAGE_SHIFT) - 1)) * k + slot] += amount
    return pages, n_pages


# --------------------------------------------------------------------------- one ant
class Walk(NamedTuple):
    """Route buffers of one iteration: the cells of every ant's route, one after another."""

    cells: np.ndarray  #: int64 cells of the routes
    moves: np.ndarray  #: int8 direction of the move into each cell (-1 at a start)
    offset: np.ndarray  #: (M + 1,) int64 first entry of each ant's route
    length: np.ndarray  #: (M,) route length of each ant, mm (inf: dead)


class Scratch(NamedTuple):
    """Work arrays of the state transition rule (one entry per candidate direction)."""

    cand: np.ndarray  #: int64 candidate cells
    cdir: np.ndarray  #: int64 their directions
    cdist: np.ndarray  #: distance of each candidate to the goal, cells
    cw: np.ndarray  #: running sums of the roulette wheel
    goal: np.ndarray  #: (3,) int64 goal cell (i, j, k)
    offs: np.ndarray  #: (6,) int64 flat-index step of each direction


@njit(cache=True)
def _transition(
    alpha: float,
    beta: float,
    ibeta: int,
    on_edges: bool,
    pages: np.ndarray,
    page_of: np.ndarray,
    bg: float,
    cur: int,
    m: int,
    cand: np.ndarray,
    cdir: np.ndarray,
    cdist: np.ndarray,
    cw: np.ndarray,
    x: float,
) -> int:
    """Step 6, the state transition rule (equation 3): roulette wheel among the ``m``
    candidates (cells ``cand``, directions ``cdir``, distances to the goal ``cdist``; ``cw``
    holds the running sums) for the uniform number ``x`` in [0, 1); returns the direction
    taken. eta is taken relative to the nearest candidate, so it does not underflow."""
    dmin = cdist[0]
    for a in range(1, m):
        dmin = min(dmin, cdist[a])
    total = 0.0
    for a in range(m):
        if on_edges:
            t = _tau(pages, page_of, bg, cur, cdir[a], 6)
        else:
            t = _tau(pages, page_of, bg, cand[a], 0, 1)
        w = t if alpha == 1.0 else t**alpha
        w *= _power(dmin / cdist[a], beta, ibeta)
        total += w
        cw[a] = total
    x *= total
    nd = cdir[m - 1]
    for a in range(m):
        if x < cw[a]:
            nd = cdir[a]
            break
    return nd


@njit(cache=True)
def _walk(
    motion: GridMotion,
    rule: AcoRule,
    ibeta: int,
    ph: Pheromone,
    ends: Ends,
    visited: np.ndarray,
    token: int,
    walk: Walk,
    pos: int,
    sc: Scratch,
    rng: np.random.Generator,
    counts: np.ndarray,
) -> tuple[Walk, int, int, bool]:
    """Steps 5-8 for one ant: clear its tabu list (a new ``token``), then step 6 until it
    reaches the goal, a dead end (step 7) or ``max_steps``: the legal, non-tabu axis
    neighbours of its cell are the candidates, and :func:`_transition` picks one. The route is
    appended to ``walk`` at ``pos``. Returns the buffers (grown if needed), the end of the
    route, the moves made and whether the ant died. ``counts``: exact move tests, ants capped.
    (The hot loop reads the grid and the pheromone from locals: a NamedTuple handed to an
    inlined helper on every step costs a reference count per array.)"""
    grid, memo = motion.flags, motion.memo
    nx, ny, nz = grid.shape
    by, bz = (ny + 7) >> 3, (nz + 7) >> 3
    flags = grid.reshape(-1)
    offs = sc.offs
    pages, page_of, bg = ph.pages, ph.page_of, ph.level[0]
    cand, cdir, cdist, cw = sc.cand, sc.cdir, sc.cdist, sc.cw
    alpha, beta, on_edges, max_steps = rule.alpha, rule.beta, rule.on_edges, rule.max_steps
    gi, gj, gk = sc.goal[0], sc.goal[1], sc.goal[2]
    goal = ends.goal
    cur = ends.start
    ci, cj, ck = cur // (ny * nz), (cur // nz) % ny, cur % nz
    visited[cur] = token
    steps = 0
    dead = False
    into = -1
    while True:
        if pos >= walk.cells.size:
            walk = Walk(
                np.concatenate((walk.cells, np.empty(walk.cells.size, dtype=np.int64))),
                np.concatenate((walk.moves, np.empty(walk.moves.size, dtype=np.int8))),
                walk.offset,
                walk.length,
            )
        walk.cells[pos] = cur
        walk.moves[pos] = into
        pos += 1
        if cur == goal:
            break
        if steps >= max_steps:
            dead = True
            counts[1] += 1
            break
        m = 0
        nd = -1
        for d in range(6):  # step 6: the legal, non-tabu axis neighbours
            ni = ci + (1 if d == 0 else -1 if d == 1 else 0)
            nj = cj + (1 if d == 2 else -1 if d == 3 else 0)
            nk = ck + (1 if d == 4 else -1 if d == 5 else 0)
            if ni < 0 or nj < 0 or nk < 0 or ni >= nx or nj >= ny or nk >= nz:
                continue
            v = cur + offs[d]
            if visited[v] == token or not cell_traversable(grid, ni, nj, nk):
                continue
            if ((flags[cur] | flags[v]) & NEAR) != 0:  # the exact segment rule
                e = _AXIS_MOVE[d]
                legal = memo_lookup(memo, cell_slot(ci, cj, ck, by, bz), e)
                if legal < 0:
                    counts[0] += 1
                    legal = (
                        1
                        if move_ok(
                            grid,
                            memo,
                            ci,
                            cj,
                            ck,
                            e,
                            motion.origin,
                            motion.cell,
                            motion.clearance,
                            motion.mesh,
                        )
                        else 0
                    )
                if not legal:
                    continue
            if v == goal:  # eta = 1/0: the food is next door
                nd = d
                break
            cand[m] = v
            cdir[m] = d
            cdist[m] = math.sqrt((gi - ni) ** 2 + (gj - nj) ** 2 + (gk - nk) ** 2)
            m += 1
        if nd < 0:
            if m == 0:  # dead end (step 7)
                dead = True
                break
            x = rng.random()
            nd = _transition(
                alpha, beta, ibeta, on_edges, pages, page_of, bg, cur, m, cand, cdir, cdist, cw, x
            )
        into = nd
        cur += offs[nd]
        ci += 1 if nd == 0 else -1 if nd == 1 else 0
        cj += 1 if nd == 2 else -1 if nd == 3 else 0
        ck += 1 if nd == 4 else -1 if nd == 5 else 0
        visited[cur] = token
        steps += 1
    return walk, pos, steps, dead


# --------------------------------------------------------------------------- one iteration
@njit(cache=True)
def _record(walk: Walk, ants: int, it: int, hist: np.ndarray, best: float) -> tuple[float, int]:
    """Steps 8 and 12: the iteration's best and mean over the arrived ants and the dead count
    into ``hist[:, it]`` (rows best, mean, dead); returns the best length so far and the ant
    that improved it (-1 if none did)."""
    arrived = 0
    total = 0.0
    improved = -1
    for k in range(ants):
        lk = walk.length[k]
        if lk < np.inf:
            arrived += 1
            total += lk
            if lk < hist[0, it]:
                hist[0, it] = lk
            if lk < best:
                best = lk
                improved = k
    hist[2, it] = ants - arrived
    if arrived:
        hist[1, it] = total / arrived
    return best, improved


@njit(cache=True)
def _update(ph: Pheromone, rule: AcoRule, walk: Walk) -> Pheromone:
    """Step 10, equations 4-5: evaporate (``rho``), then add Q / L_k on every move (or cell)
    of every arrived ant's route."""
    pages, n_pages, bg, k = ph.pages, ph.used[0], ph.level[0], ph.slots
    scale = ph.level[1] * rule.rho
    for a in range(rule.ants):
        lk = walk.length[a]
        if lk < np.inf:
            dep = rule.q / (lk * scale)
            for p in range(walk.offset[a], walk.offset[a + 1]):
                if rule.on_edges:
                    if p + 1 < walk.offset[a + 1]:
                        pages, n_pages = _deposit(
                            pages, ph.page_of, n_pages, bg, walk.cells[p], walk.moves[p + 1], k, dep
                        )
                else:
                    pages, n_pages = _deposit(
                        pages, ph.page_of, n_pages, bg, walk.cells[p], 0, k, dep
                    )
    if scale < 1e-100:  # fold the scale back before it underflows
        pages[:n_pages] *= scale
        bg *= scale
        scale = 1.0
    ph.level[0] = bg
    ph.level[1] = scale
    ph.used[0] = n_pages
    return Pheromone(pages, ph.page_of, ph.level, ph.used, k)


@njit(cache=True)
def colony(
    motion: GridMotion, rule: AcoRule, ends: Ends, rng: np.random.Generator
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Run N iterations of M ants (steps 3-12) from ``ends.start`` to ``ends.goal``.
    Pheromone is per directed move (``rule.on_edges``: tau_ij, 6 per cell) or per cell
    (tau_j)."""
    n = motion.flags.size
    cell = motion.cell
    beta = rule.beta
    ibeta = int(beta) if beta == math.floor(beta) and beta <= 64 else -1
    slots = 6 if rule.on_edges else 1
    ph = Pheromone(
        np.empty((16, slots << PAGE_SHIFT)),
        np.full((n >> PAGE_SHIFT) + 1, -1, dtype=np.int32),
        np.array([rule.tau0, 1.0]),
        np.zeros(1, dtype=np.int64),
        slots,
    )
    visited = np.zeros(n, dtype=np.int32)  # tabu list: visited[c] == token <=> ant was at c
    token = 0
    _, ny, nz = motion.flags.shape
    goal = ends.goal
    sc = Scratch(
        np.empty(6, dtype=np.int64),
        np.empty(6, dtype=np.int64),
        np.empty(6),
        np.empty(6),
        np.array([goal // (ny * nz), (goal // nz) % ny, goal % nz]),
        np.array([ny * nz, -ny * nz, nz, -nz, 1, -1], dtype=np.int64),
    )
    size = max(rule.ants * 64, 1024)
    walk = Walk(
        np.empty(size, dtype=np.int64),
        np.empty(size, dtype=np.int8),
        np.zeros(rule.ants + 1, dtype=np.int64),
        np.empty(rule.ants),
    )
    best_route = np.empty(0, dtype=np.int64)
    best_len = np.inf
    hist = np.full((3, rule.iterations), np.inf)
    hist[2, :] = 0.0
    counts = np.zeros(2, dtype=np.int64)  # exact move tests, capped ants
    for it in range(rule.iterations):  # steps 3, 11
        pos = 0
        for k in range(rule.ants):  # steps 4, 9
            token += 1
            walk.offset[k] = pos
            walk, pos, steps, dead = _walk(
                motion, rule, ibeta, ph, ends, visited, token, walk, pos, sc, rng, counts
            )
            walk.offset[k + 1] = pos
            walk.length[k] = np.inf if dead else steps * cell  # step 8
        best_len, improved = _record(walk, rule.ants, it, hist, best_len)
        if improved >= 0:
            best_route = walk.cells[walk.offset[improved] : walk.offset[improved + 1]].copy()
        ph = _update(ph, rule, walk)
    # a plain tuple: Numba boxes a named tuple by calling its Python class, and a Ctrl-C
    # handled inside that call crashes the process (see weldpath.local.grid_kernel.search)
    return best_route, best_len, hist[0], hist[1], hist[2], counts[0], counts[1]
