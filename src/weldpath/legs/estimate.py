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
import math
import time
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.distance import cdist

from weldpath.environment import Environment

if TYPE_CHECKING:
    from collections.abc import Iterable

    from weldpath.legs.matrix import LegMatrix, Pair

log = logging.getLogger(__name__)


#: Points each joint's bounded coarse search settles (:func:`coarse_estimates`): three times
#: the sequencer's candidate lists (ILS uses 8), so the pairs it tries are estimated.
ESTIMATED_NEIGHBOURS = 24


def coarse_estimates(
    env: Environment, points: np.ndarray, k: int = ESTIMATED_NEIGHBOURS
) -> np.ndarray | None:
    """(n, n) estimated collision-free distance between ``points`` (n, 3) mm, or None when
    ``env`` has no coarse level.

    One bounded search over the coarse graph per distinct region of the points settles about
    the ``k`` nearest points of each (the cost follows the neighbourhood, not the body). A
    settled pair gets the larger of the straight line and the coarse distance; an unsettled
    pair the larger of the straight line and the distance its searches reached (the coarse
    distance is at least that); a pair the coarse level does not connect gets ``inf``.
    """
    coarse = env.coarse
    if coarse is None:
        return None
    t0 = time.perf_counter()
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(pts)
    regions = coarse.region_of(env.grid.world_to_index(pts))
    distinct, rows, frontier = coarse.nearest(regions, k + 1, slack=coarse.block * coarse.cell)
    row_of = np.full(n, -1, dtype=np.int64)
    ok = regions >= 0
    row_of[ok] = np.searchsorted(distinct, regions[ok])
    one_way = np.full((n, n), np.inf)  # distance from i's search to j (inf: not settled)
    reach = np.full(n, np.inf)  # how far i's search went (inf: it saw its whole component)
    one_way[ok] = rows[row_of[ok]]
    reach[ok] = frontier[row_of[ok]]
    est = np.minimum(one_way, one_way.T)  # settled from either side
    del one_way
    # unsettled both ways: at least as far as both searches reached, unless one of them saw
    # its whole component (then the pair is not connected)
    np.copyto(est, np.maximum.outer(reach, reach), where=~np.isfinite(est))
    comp = np.where(ok, coarse.component[np.maximum(regions, 0)], -1)
    comp[~ok] = -1 - np.arange(int((~ok).sum()))  # a point not in a region joins nothing
    est[np.not_equal.outer(comp, comp)] = np.inf
    np.maximum(est, cdist(pts, pts), out=est)  # (cdist: no (n, n, 3) temporary)
    np.fill_diagonal(est, 0.0)
    log.info(
        "coarse leg estimates for %d points (%d regions) in %.2f s",
        n,
        len(distinct),
        time.perf_counter() - t0,
    )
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


#: A planned leg corrects the estimates round its ends when it came out at least this much
#: longer than its estimate, mm (:func:`sharpen_estimates`).
SHARPEN_EXCESS = 50.0


def sharpen_estimates(legs: LegMatrix, pairs: Iterable[Pair]) -> int:
    """Raise the estimates of the pairs round a planned leg that came out much longer than its
    estimate; returns how many entries rose.

    The coarse level can miss a detour: on biw-closed a row of welds under the roof and one
    behind a body side, 1.1 m apart, are estimated at the straight line, and each of their 18
    pairs, planned, is a 2.1 m detour. A lazy sequencer then tries them one by one, a round
    each. A planned leg ``k l`` of length ``L`` says, through the triangle inequality with the
    estimates standing in for the legs, that ``i j`` is about at least
    ``L - est(i, k) - est(l, j)``; only ``i`` and ``j`` within ``L - est(k, l)`` of the ends can
    gain. The estimates guide the sequencer and bound nothing, so this changes which orders
    are tried first, never a bound.
    """
    est = legs.estimate
    if est is None:
        return 0
    raised = 0
    for k, m in pairs:
        length = float(legs.dist[k, m])
        excess = length - float(est[k, m])
        if not legs.exact[k, m] or not math.isfinite(length) or not excess >= SHARPEN_EXCESS:
            continue
        near_k = np.flatnonzero(est[k] < excess)
        near_m = np.flatnonzero(est[m] < excess)
        block = est[np.ix_(near_k, near_m)]
        guess = length - est[near_k, k][:, None] - est[m, near_m][None, :]
        up = guess > block
        if not up.any():
            continue
        raised += int(up.sum())
        est[np.ix_(near_k, near_m)] = np.maximum(block, guess)
        both = np.ix_(*(np.union1d(near_k, near_m),) * 2)  # (mirrored; the sets may overlap)
        est[both] = np.maximum(est[both], est[both].T)
        np.fill_diagonal(est, 0.0)
    return raised
