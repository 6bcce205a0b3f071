"""The Numba kernel of the paper's ant colony (:mod:`weldpath.local.aco` has the parameters,
the readings of the paper and the planner around it).

Cells are flat C-order indices of the grid; the six axis directions are numbered +x, -x, +y,
-y, +z, -z, so direction ``d ^ 1`` is the opposite of ``d``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from weldpath.environment.clearance import BucketedMesh
from weldpath.environment.labelling import NEAR
from weldpath.environment.motion import (
    MOVES,
    cell_slot,
    cell_traversable,
    memo_lookup,
    move_ok,
)

#: Index into ``motion.MOVES`` of the six axis directions +x, -x, +y, -y, +z, -z.
_AXIS_MOVE = np.array(
    [
        int(np.flatnonzero(np.all(np.asarray(m) == MOVES, axis=1))[0])
        for m in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
    ],
    dtype=np.int64,
)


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


# --------------------------------------------------------------------------- the colony
#: Pheromone is stored in pages of 2**PAGE_SHIFT cells, allocated when an ant first deposits
#: there: untouched pages all hold the initial value, so memory follows the explored region.
PAGE_SHIFT = 9


@njit(cache=True, inline="always")
def _tau(pages: np.ndarray, page_of: np.ndarray, bg: float, c: int, slot: int, k: int) -> float:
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


@njit(cache=True)
def colony(
    grid: np.ndarray,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    start: int,
    goal: int,
    alpha: float,
    beta: float,
    rho: float,
    q: float,
    iterations: int,
    ants: int,
    tau0: float,
    max_steps: int,
    on_edges: bool,
    rng: np.random.Generator,
    mesh: BucketedMesh,
    memo: np.ndarray,
) -> tuple:
    """Run N iterations of M ants (steps 3-12). ``grid`` is the flags array (nx, ny, nz),
    ``mesh`` the checker's bucketed mesh (``ClearanceChecker.mesh``) and ``memo`` the
    environment's move memo (:func:`weldpath.environment.motion.move_memo`). Pheromone is
    per directed move (``on_edges``: tau_ij, 6 per cell) or per cell (tau_j).

    Returns (best route as flat cell indices, best length, per-iteration best, mean over
    arrived ants, dead ants, number of exact move tests run, ants stopped by ``max_steps``).
    """
    nx, ny, nz = grid.shape
    by, bz = (ny + 7) >> 3, (nz + 7) >> 3
    flags = grid.reshape(-1)
    n = flags.size
    ibeta = int(beta) if beta == math.floor(beta) and beta <= 64 else -1
    offs = np.array([ny * nz, -ny * nz, nz, -nz, 1, -1], dtype=np.int64)
    # tau is stored divided by ``scale``, so evaporation (eq. 4) is one multiply of ``scale``
    # and untouched entries keep the stored background ``bg``
    slots = 6 if on_edges else 1
    page_of = np.full((n >> PAGE_SHIFT) + 1, -1, dtype=np.int32)
    pages = np.empty((16, slots << PAGE_SHIFT))
    n_pages = 0
    bg = tau0
    scale = 1.0
    visited = np.zeros(n, dtype=np.int32)  # tabu list: visited[c] == token <=> ant was at c
    token = 0
    gi, gj, gk = goal // (ny * nz), (goal // nz) % ny, goal % nz
    cand = np.empty(6, dtype=np.int64)
    cdir = np.empty(6, dtype=np.int64)
    cdist = np.empty(6)
    cw = np.empty(6)
    routes = np.empty(max(ants * 64, 1024), dtype=np.int64)  # cells of every route this round
    moves = np.empty(routes.size, dtype=np.int8)  # direction of the move into each cell
    r_off = np.zeros(ants + 1, dtype=np.int64)
    r_len = np.empty(ants)
    best_route = np.empty(0, dtype=np.int64)
    best_len = np.inf
    h_best = np.full(iterations, np.inf)
    h_mean = np.full(iterations, np.inf)
    h_dead = np.zeros(iterations)
    n_capped = 0
    n_exact = 0
    for it in range(iterations):
        pos = 0
        for k in range(ants):
            token += 1
            r_off[k] = pos
            cur = start
            ci, cj, ck = start // (ny * nz), (start // nz) % ny, start % nz
            visited[cur] = token
            steps = 0
            dead = False
            into = -1
            while True:
                if pos >= routes.size:
                    routes = np.concatenate((routes, np.empty(routes.size, dtype=np.int64)))
                    moves = np.concatenate((moves, np.empty(moves.size, dtype=np.int8)))
                routes[pos] = cur
                moves[pos] = into
                pos += 1
                if cur == goal:
                    break
                if steps >= max_steps:
                    dead = True
                    n_capped += 1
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
                            n_exact += 1
                            legal = (
                                1
                                if move_ok(grid, memo, ci, cj, ck, e, origin, cell, clearance, mesh)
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
                    dmin = cdist[0]
                    for a in range(1, m):
                        dmin = min(dmin, cdist[a])
                    total = 0.0
                    for a in range(m):  # equation 3; eta relative to the nearest: no underflow
                        if on_edges:
                            t = _tau(pages, page_of, bg, cur, cdir[a], 6)
                        else:
                            t = _tau(pages, page_of, bg, cand[a], 0, 1)
                        w = t if alpha == 1.0 else t**alpha
                        w *= _power(dmin / cdist[a], beta, ibeta)
                        total += w
                        cw[a] = total
                    x = rng.random() * total  # roulette wheel
                    nd = cdir[m - 1]
                    for a in range(m):
                        if x < cw[a]:
                            nd = cdir[a]
                            break
                into = nd
                cur += offs[nd]
                ci += 1 if nd == 0 else -1 if nd == 1 else 0
                cj += 1 if nd == 2 else -1 if nd == 3 else 0
                ck += 1 if nd == 4 else -1 if nd == 5 else 0
                visited[cur] = token
                steps += 1
            r_off[k + 1] = pos
            r_len[k] = np.inf if dead else steps * cell  # step 8
        # iteration summary and the best route so far (step 12)
        arrived = 0
        total_len = 0.0
        for k in range(ants):
            lk = r_len[k]
            if lk < np.inf:
                arrived += 1
                total_len += lk
                if lk < h_best[it]:
                    h_best[it] = lk
                if lk < best_len:
                    best_len = lk
                    best_route = routes[r_off[k] : r_off[k + 1]].copy()
        h_dead[it] = ants - arrived
        if arrived:
            h_mean[it] = total_len / arrived
        # step 10: equations 4-5, Q / L_k on every move (or cell) of every arrived ant's route
        scale *= rho
        for k in range(ants):
            lk = r_len[k]
            if lk < np.inf:
                dep = q / (lk * scale)
                for p in range(r_off[k], r_off[k + 1]):
                    if on_edges:
                        if p + 1 < r_off[k + 1]:
                            pages, n_pages = _deposit(
                                pages, page_of, n_pages, bg, routes[p], moves[p + 1], 6, dep
                            )
                    else:
                        pages, n_pages = _deposit(pages, page_of, n_pages, bg, routes[p], 0, 1, dep)
        if scale < 1e-100:
            pages[:n_pages] *= scale
            bg *= scale
            scale = 1.0
    return best_route, best_len, h_best, h_mean, h_dead, n_exact, n_capped
