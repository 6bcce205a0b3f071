"""Collision-aware leg estimates from the coarse level, and the neighbours lazy mode plans first.

On a car body the straight line is a poor guess of a leg: two welds 131 mm apart on the two
sides of the roof are 5 m apart for the torch. Lazy leg planning that sequences on straight
lines keeps choosing such pairs, plans them (each a long detour) and finds them useless. The
coarse level (:mod:`weldpath.environment.coarse`) knows the detour: one Dijkstra over its
regions per joint gives every joint's distance to every other joint to within about a block.

The estimates only guide: which legs are planned first (each joint's nearest neighbours by
this distance, not by straight line) and which order the sequencer tries before the legs are
planned. Bounds never use them (:class:`~weldpath.legs.matrix.LegMatrix`).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from weldpath.environment import Environment

log = logging.getLogger(__name__)


def coarse_estimates(env: Environment, points: np.ndarray) -> np.ndarray | None:
    """(n, n) estimated collision-free distance between ``points`` (n, 3) mm: the larger of
    the straight line and the coarse-graph distance between their regions (``inf`` where the
    coarse level does not connect them). None when ``env`` has no coarse level."""
    coarse = env.coarse
    if coarse is None:
        return None
    t0 = time.perf_counter()
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    regions = coarse.region_of(env.grid.world_to_index(pts))
    straight = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    est = np.full_like(straight, np.inf)
    distinct, inverse = np.unique(regions, return_inverse=True)
    for u, r in enumerate(distinct):
        if r < 0:  # not in a traversable cell: leave it to the planner to say why
            continue
        rows = np.flatnonzero(inverse == u)
        d, _ = coarse.distances(np.array([r]))
        col = np.where(regions >= 0, d[np.maximum(regions, 0)], np.inf)
        est[rows] = col[None, :]
    est = np.maximum(est, straight)
    est = np.minimum(est, est.T)  # (the region graph is symmetric; keep exact symmetry)
    np.fill_diagonal(est, 0.0)
    log.info("coarse leg estimates for %d points (%d regions) in %.2f s", len(pts),
             len(distinct), time.perf_counter() - t0)
    return est


def nearest_pairs(dist: np.ndarray, k: int) -> list[tuple[int, int]]:
    """Pairs ``i < j`` where ``j`` is among the ``k`` nearest of ``i`` by ``dist`` (n, n) or
    vice versa (infinite entries never count; ties broken by index)."""
    d = np.asarray(dist, dtype=np.float64)
    n = len(d)
    k = min(k, n - 1)
    if k < 1:
        return []
    work = d.copy()
    np.fill_diagonal(work, np.inf)
    pairs: set[tuple[int, int]] = set()
    for i in range(n):
        row = work[i]
        order = np.lexsort((np.arange(n), row))[:k]
        for j in order:
            if np.isfinite(row[j]):
                pairs.add((min(i, int(j)), max(i, int(j))))
    return sorted(pairs)
