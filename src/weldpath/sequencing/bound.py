"""Lower bounds on the optimal sequence length, to report a heuristic's gap.

Small problems get the optimum itself (Held-Karp DP). Otherwise: the Held-Karp 1-tree bound
(Held & Karp 1970, 1971): a minimum spanning tree on all nodes but a special one plus that
node's two cheapest edges is never longer than a tour, and neither is it after adding node
penalties ``pi`` to the edges and subtracting ``2 sum(pi)``; subgradient ascent on ``pi`` (step
schedule and 0.6/0.4 direction smoothing of Volgenant & Jonker 1982) raises it close to the
optimum. Open paths use the same closed form as the sequencers: a dummy node at 0 from every
joint (free ends) or at 0 from the start and ``C`` from the rest (fixed start, ``C``
subtracted again). Missing legs carry the usual penalty, which keeps the bound valid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from weldpath.errors import ParameterError
from weldpath.sequencing.base import SequenceProblem, penalised

EXACT_LIMIT = 12


@dataclass(frozen=True)
class LowerBound:
    """``value`` <= the optimal length; ``optimal`` when it is proven equal to the optimum.
    ``edges``: the node pairs (m, 2) of the best 1-tree (the legs the bound rests on; empty
    for the exact DP)."""

    value: float
    method: str
    optimal: bool
    iterations: int = 0
    edges: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))
    #: node penalties of the best 1-tree (problem's closed matrix, dummy node last; empty for
    #: the exact DP)
    pi: np.ndarray = field(default_factory=lambda: np.empty(0))
    #: the closed matrix the 1-tree was built on (``closed_bound_matrix``; None for the DP)
    matrix: np.ndarray | None = None
    special: int = 0  #: the 1-tree's special node


def gap(length: float, bound: float | LowerBound) -> float:
    """Relative excess ``(length - bound) / bound`` (0 for a zero bound and length)."""
    b = bound.value if isinstance(bound, LowerBound) else float(bound)
    if b <= 0:
        return 0.0 if length <= 0 else math.inf
    return (length - b) / b


@njit(cache=True)
def one_tree(
    d: np.ndarray, pi: np.ndarray, special: int, deg: np.ndarray, edges: np.ndarray
) -> float:  # pragma: no cover
    """Penalised 1-tree weight minus 2*sum(pi); node degrees written to ``deg`` and the tree's
    n edges to ``edges`` (n, 2) (dense Prim)."""
    n = d.shape[0]
    key = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    deg[:] = 0
    m = 0
    done[special] = True
    root = 1 if special == 0 else 0
    key[root] = 0.0
    total = 0.0
    for _ in range(n - 1):
        u = -1
        best = np.inf
        for v in range(n):
            if not done[v] and (u < 0 or key[v] < best):
                best = key[v]
                u = v
        done[u] = True
        total += best
        if parent[u] >= 0:
            deg[u] += 1
            deg[parent[u]] += 1
            edges[m, 0], edges[m, 1] = parent[u], u
            m += 1
        pu = pi[u]
        for v in range(n):
            if not done[v]:
                c = d[u, v] + pu + pi[v]
                if c < key[v]:
                    key[v] = c
                    parent[v] = u
    b1 = np.inf
    b2 = np.inf
    i1 = -1
    i2 = -1
    for v in range(n):
        if v == special:
            continue
        c = d[special, v] + pi[special] + pi[v]
        if c < b1:
            b2, i2 = b1, i1
            b1, i1 = c, v
        elif c < b2:
            b2, i2 = c, v
    total += b1 + b2
    deg[special] += 2
    deg[i1] += 1
    deg[i2] += 1
    edges[m, 0], edges[m, 1] = special, i1
    edges[m + 1, 0], edges[m + 1, 1] = special, i2
    return total - 2.0 * pi.sum()


@njit(cache=True)
def ascent(
    d: np.ndarray,
    special: int,
    iterations: int,
    t1_factor: float,
    best_edges: np.ndarray,
    best_pi: np.ndarray,
) -> tuple[float, int, bool]:  # pragma: no cover
    """Subgradient ascent; returns the best bound, iterations used and whether a tour was hit;
    the edges of the best 1-tree are left in ``best_edges`` (n, 2), its penalties in
    ``best_pi`` (n).

    Step ``t_k`` follows Volgenant & Jonker's schedule: it falls from ``t1`` to 0 over the run
    with constant second difference; ``t1 = t1_factor * L0 / n`` scales it to an average edge.
    """
    n = d.shape[0]
    pi = np.zeros(n)
    deg = np.zeros(n, dtype=np.int64)
    g_prev = np.zeros(n)
    edges = np.empty((n, 2), dtype=np.int64)
    best = one_tree(d, pi, special, deg, edges)
    best_edges[:] = edges
    best_pi[:] = pi
    t1 = t1_factor * abs(best) / n
    m = max(iterations, 3)
    for k in range(1, iterations + 1):
        value = one_tree(d, pi, special, deg, edges)
        if value > best:
            best = value
            best_edges[:] = edges
            best_pi[:] = pi
        tour = True
        for i in range(n):
            if deg[i] != 2:
                tour = False
                break
        if tour:
            return best, k, True
        tk = t1 * (
            (k - 1) * (2 * m - 5) / (2 * (m - 1))
            - (k - 2)
            + (k - 1) * (k - 2) / (2 * (m - 1) * (m - 2))
        )
        for i in range(n):
            g = deg[i] - 2.0
            pi[i] += tk * (0.6 * g + 0.4 * g_prev[i])
            g_prev[i] = g
    return best, iterations, False


def closed_bound_matrix(problem: SequenceProblem) -> tuple[np.ndarray, int, float, float]:
    """Closed-tour matrix, special node, constant to subtract and the missing-leg penalty."""
    d, penalty = penalised(problem.dist)
    if problem.closed:
        return d, 0, 0.0, penalty
    n = problem.n
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = d
    offset = 0.0
    if problem.start is not None:
        offset = float(d.max()) + 1.0
        aug[n, :n] = aug[:n, n] = offset
        aug[n, problem.start] = aug[problem.start, n] = 0.0
    return aug, n, offset, penalty


def lower_bound(
    problem: SequenceProblem,
    *,
    method: str = "auto",
    iterations: int | None = None,
    t1_factor: float = 0.1,
) -> LowerBound:
    """A lower bound on the optimal length of ``problem``.

    ``method``: ``"auto"`` (exact DP up to 12 nodes, else 1-tree), ``"exact"`` or ``"1-tree"``.
    ``iterations`` of subgradient ascent default to ``clamp(3e8 / n², 200, 3000)`` (each is a
    dense O(n²) Prim); ``t1_factor`` = 0.1 was the best of 0.01-3 on eil51, st70 and random
    n = 200-2000 (within 0.01 % of the converged bound). The value is lowered by a relative
    1e-10 so floating-point rounding cannot lift it above the optimum.
    """
    if method not in ("auto", "exact", "1-tree"):
        raise ParameterError(f"unknown bound method {method!r}; choose auto, exact or 1-tree")
    if method == "exact" or (method == "auto" and problem.n <= EXACT_LIMIT):
        from weldpath.sequencing.exact import ExactParams, ExactSequencer

        res = ExactSequencer()(problem, ExactParams(max_joints=max(problem.n, 2)))
        return LowerBound(res.length, "held-karp-dp", True, 1)
    d, special, offset, penalty = closed_bound_matrix(problem)
    m = d.shape[0]
    iters = iterations if iterations is not None else int(min(max(3e8 / m**2, 200), 3000))
    edges = np.empty((m, 2), dtype=np.int64)
    pi = np.zeros(m)
    value, used, hit_tour = ascent(d, special, iters, t1_factor, edges, pi)
    value -= offset
    value -= 1e-10 * max(1.0, abs(value))
    if value >= penalty:
        value = math.inf
    keep = (edges < problem.n).all(axis=1)  # pairs of the problem's nodes (no dummy)
    return LowerBound(
        float(value), "held-karp-1-tree", bool(hit_tour), int(used), edges[keep], pi, d, special
    )


def leave_values(bound: LowerBound, pairs: np.ndarray) -> np.ndarray:
    """For each edge ``pairs[k]`` of the bound's best 1-tree: the length it must exceed for
    that 1-tree to drop it, i.e. the cheapest penalised edge that joins the two parts the
    spanning tree (the 1-tree without its special node) falls into without it, less the two
    end penalties.

    A pair's lower bound raised beyond this value no longer changes that 1-tree: it is what a
    search for a better lower bound on the pair needs to prove (the relaxed bound's target,
    :func:`weldpath.legs.lazy.relax_bound`). ``nan`` for an edge at the special node or not in
    the tree, ``inf`` when no other edge joins the parts."""
    d, pi, sp = bound.matrix, bound.pi, bound.special
    assert d is not None
    m = d.shape[0]
    adj: list[list[int]] = [[] for _ in range(m)]
    for a, b in bound.edges:
        if sp not in (a, b):
            adj[int(a)].append(int(b))
            adj[int(b)].append(int(a))
    out = np.full(len(pairs), np.nan)
    for k, (a, b) in enumerate(pairs):
        a, b = int(a), int(b)
        if sp in (a, b) or b not in adj[a]:
            continue
        side = np.zeros(m, dtype=np.bool_)  # a's part once the tree edge a-b is cut
        side[a] = True
        stack = [a]
        while stack:
            u = stack.pop()
            for v in adj[u]:
                if not side[v] and not (u == a and v == b):
                    side[v] = True
                    stack.append(v)
        other = ~side
        other[sp] = False
        one, two = np.flatnonzero(side), np.flatnonzero(other)
        pen = d[np.ix_(one, two)] + pi[one][:, None] + pi[two][None, :]
        pen[np.searchsorted(one, a), np.searchsorted(two, b)] = np.inf  # the edge itself
        out[k] = float(pen.min()) - pi[a] - pi[b] if pen.size else np.inf
    return out
