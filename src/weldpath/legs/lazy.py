"""Lazy leg planning: plan only the legs an order uses.

For thousands of joints all pairs are far too many. Lazy mode plans each joint's nearest
neighbours first, then repeats: sequence on what is known (planned lengths, and for the other
pairs an estimate), plan the legs that order uses but that are not planned yet, until the order
uses only planned legs.

With straight-line estimates (valid lower bounds) the final order is as good on the true
matrix as on the lazy one, so an exact sequencer's optimum is the true optimum. With the
collision-aware estimates of :mod:`weldpath.legs.estimate` (the default for heuristic
sequencers on a mesh) far fewer rounds and detour legs are needed; bounds still use the
straight line. The 1-tree bound of a lazy matrix rests on unplanned pairs; :func:`tighten_bound`
raises them to the relaxed grid's proven lower bounds (:mod:`weldpath.environment.relaxed`,
no leg planned) and, if asked, plans some of them.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from weldpath.environment.relaxed import ELLIPSE_CAP, EllipseResult, EscapeResult, RelaxedSpace
from weldpath.environment.rules import TOL
from weldpath.errors import JointError, ParameterError
from weldpath.legs.estimate import coarse_estimates
from weldpath.legs.matrix import LegMatrix, Pair, straight_matrix
from weldpath.legs.planning import LegJob

log = logging.getLogger(__name__)


def first_legs(
    job: LegJob,
    points: np.ndarray,
    ids: Sequence[str],
    initial_pairs: Callable[[LegMatrix], list[Pair]] | None,
    exact: bool,
) -> LegMatrix:
    """The first round of legs between ``points`` (n, 3): every pair, or in lazy mode (an
    ``initial_pairs`` rule, e.g. each joint's nearest neighbours,
    :meth:`~weldpath.pipeline.route.Route.initial_pairs`) only those, chosen by coarse
    estimates unless the sequencer is ``exact`` (estimates are not lower bounds)."""
    lazy = initial_pairs is not None
    legs = straight_matrix(points, ids)
    if lazy and job.env is not None and job.params.estimates and not exact:
        t0 = time.perf_counter()
        legs.estimate = coarse_estimates(job.env, points)
        legs.stats.estimate_time_s = time.perf_counter() - t0
    pairs = initial_pairs(legs) if initial_pairs is not None else None
    return job.more(legs, pairs, "legs, round 1" if lazy else "legs")


def refine_legs(
    job: LegJob, legs: LegMatrix, used_pairs: Callable[[LegMatrix], list[Pair]]
) -> LegMatrix:
    """Plan the legs an order actually uses until all of them are planned.

    ``used_pairs(legs)`` sequences on the current matrix and returns the pairs the order uses.
    Its rounds add to ``stats.lazy_rounds`` (a later call, e.g. after the bound's legs, counts
    on from the earlier ones).
    """
    before = legs.stats.lazy_rounds or 0
    for rounds in range(1, job.params.max_rounds + 1):
        todo = legs.unplanned(used_pairs(legs))
        legs.stats.lazy_rounds = before + rounds
        if not todo:
            return legs
        log.info("lazy round %d: %d legs of the order are not planned yet", rounds, len(todo))
        legs = job.more(legs, todo, f"legs, round {rounds + 1}")
    raise ParameterError(
        f"lazy leg planning did not settle in {job.params.max_rounds} rounds; "
        "raise legs.max_rounds or use legs mode 'all'"
    )


#: First relaxed search target, as a multiple of the straight line (then doubled while the
#: 1-tree keeps resting on the pair).
FIRST_TARGET = 3.0
#: Search a pair only when its coarse estimate is at least this multiple of the straight line:
#: the relaxed bound is about 1 / sqrt(3) of the way round, so it can only beat the straight
#: line on real detours (measured on biw: most 1-tree pairs are not).
WORTH = 1.8
#: First target as a share of the coarse estimate (what the relaxed bound can reach).
EST_SHARE = 0.6


#: With the 1-tree's needs: search a pair to this multiple of its need plus one cell (a little
#: beyond, so the raised pair leaves the tree even after the penalties move) ...
NEED_MARGIN = 1.1
#: ... and a pair the next 1-tree still rests on this many times farther than its last target.
GROWTH = 1.5


def relaxed_space(job: LegJob) -> RelaxedSpace | None:
    """The relaxed space of the job's environment (None without a mesh or with the paper's
    grid rule, under which a leg need not keep the clearance)."""
    env = job.env
    if env is None or env.grid.rule != "distance":
        return None
    zone = env.params.max_snap * env.grid.cell  # the leg rule's approach zone
    return RelaxedSpace(env.grid, env.checker.triangles, zone)


def flood_threads(job: LegJob) -> int:
    """Threads for the bound's floods: the job's workers, at most this machine's cores (the
    floods run in this process whatever executes the legs)."""
    cores = os.cpu_count() or 1
    return max(1, min(job.params.workers or cores, cores))


def zone_stops(job: LegJob, legs: LegMatrix) -> list[np.ndarray | None]:
    """For each point of ``legs``: the stop whose approach zone lets a leg come closer than
    the clearance near it (the weld point, or home itself), or None when the point keeps the
    clearance, so that the leg rule asks the full clearance near it too."""
    env = job.env
    assert env is not None
    c = env.grid.clearance
    d = env.checker.point_distance(legs.points)
    out: list[np.ndarray | None] = []
    for i, name in enumerate(legs.ids):
        if d[i] >= c - TOL:
            out.append(None)
            continue
        try:
            out.append(np.asarray(env.joints[env.joint_index(name)].position, dtype=np.float64))
        except JointError:  # home: its own stop
            out.append(legs.points[i])
    return out


def relax_bound(
    job: LegJob,
    legs: LegMatrix,
    bound_pairs: Callable[[LegMatrix], list[Pair]],
    bound_needs: Callable[[LegMatrix], dict[Pair, float]] | None = None,
    space: RelaxedSpace | None = None,
) -> LegMatrix:
    """Raise the unplanned pairs the 1-tree rests on to their relaxed lower bounds, for
    ``job.params.bound_relaxed`` rounds (no leg is planned).

    ``legs.dist`` of an unplanned pair becomes ``max(straight line, relaxed bound)``: still a
    lower bound on every collision-free leg between the two points (docs/lower-bound.md), so
    everything that treats unplanned entries as lower bounds stays valid. A pair is searched
    until its bound reaches :data:`FIRST_TARGET` times the straight line; a pair the next
    1-tree still rests on is searched again with the target doubled, a pair whose search
    reached its goal is final.

    With ``bound_needs`` (the pairs with the length each must exceed for the 1-tree to leave
    it, :meth:`~weldpath.pipeline.solver.Solver.bound_needs`) a pair is searched only that far
    (:data:`NEED_MARGIN` beyond it), and again :data:`GROWTH` times farther while the next
    1-tree still rests on it: the search's work follows what the bound can gain, not the
    detour (docs/lower-bound.md). ``space``: the job's relaxed space if built already.
    """
    space = space or relaxed_space(job)
    if space is None or job.params.bound_relaxed == 0:
        return legs
    t0 = time.perf_counter()
    stops = zone_stops(job, legs)
    target: dict[Pair, float] = {}
    final: set[Pair] = set()
    searched = raised = expansions = 0
    for k in range(job.params.bound_relaxed):
        needs = bound_needs(legs) if bound_needs is not None else {}
        pairs = [p for p in (needs if needs else bound_pairs(legs)) if p not in final]
        if not pairs:
            break
        changed = 0
        for i, j in pairs:
            s = float(np.linalg.norm(legs.points[i] - legs.points[j]))
            cur = float(legs.dist[i, j])
            est = float(legs.estimate[i, j]) if legs.estimate is not None else math.inf
            if est < WORTH * s:  # (a choice of pairs only: the bound stays valid)
                final.add((i, j))
                continue
            need = needs.get((i, j), math.nan)
            if math.isfinite(need):
                goal = max(NEED_MARGIN * need + space.cell, GROWTH * target.get((i, j), 0.0))
            else:
                first = min(FIRST_TARGET * s, EST_SHARE * est)
                goal = max(first, 2.0 * target.get((i, j), 0.0))
            res = space.query(legs.points[i], legs.points[j], goal, stops[i], stops[j])
            searched += 1
            expansions += res.expansions
            target[(i, j)] = goal
            if res.reached or res.expansions == 0:
                final.add((i, j))
            if res.bound > cur:
                legs.dist[i, j] = legs.dist[j, i] = res.bound
                changed += 1
        raised += changed
        log.info("relaxed bound round %d: %d of %d pairs raised", k + 1, changed, len(pairs))
        if not changed:
            break
    legs.stats.relaxed_searches = searched
    legs.stats.relaxed_raised = raised
    legs.stats.relaxed_expansions = expansions
    legs.stats.relaxed_time_s = time.perf_counter() - t0
    return legs


#: Escape floods: candidate partners per joint (nearest unplanned pairs by straight line whose
#: estimate shows a detour of at least :data:`ESCAPE_WORTH` times the straight line: the bound
#: ``2 R - |a b|`` beats the straight line only when the way out is much longer than it. At
#: 300 welds, 2 against 1.8: biw 49 floods instead of 57, the same gap (7.65 %); biw-closed the
#: same gap (12.98 %); 3 lost 0.9 points on biw-closed).
ESCAPE_PARTNERS = 12
ESCAPE_WORTH = 2.0


def escape_pairs(legs: LegMatrix) -> dict[int, list[int]]:
    """Which floods to run: for each source joint the partners its flood bounds.

    Candidates are each joint's :data:`ESCAPE_PARTNERS` nearest unplanned partners whose
    coarse estimate is at least :data:`ESCAPE_WORTH` times the straight line (the pairs a 1-tree on
    straight lines takes although the torch must go round a sheet). A flood bounds every
    partner of its source at once, so sources are picked greedily by how many uncovered pairs
    they hold. A choice of pairs only: every bound written stays valid."""
    if legs.estimate is None or legs.n < 3:
        return {}
    d = legs.dist
    worth = ~legs.exact & np.isfinite(legs.estimate) & (legs.estimate >= ESCAPE_WORTH * d)
    np.fill_diagonal(worth, False)
    masked = np.where(worth, d, np.inf)
    k = min(ESCAPE_PARTNERS, legs.n - 1)
    near = np.argpartition(masked, k - 1, axis=1)[:, :k]
    partners: dict[int, set[int]] = {}
    for i in range(legs.n):
        for j in near[i]:
            j = int(j)
            if math.isfinite(masked[i, j]):
                partners.setdefault(i, set()).add(j)
                partners.setdefault(j, set()).add(i)
    out: dict[int, list[int]] = {}
    while partners:
        src = max(partners, key=lambda u: (len(partners[u]), -u))
        todo = sorted(partners.pop(src))
        out[src] = todo
        for j in todo:
            left = partners.get(j)
            if left is not None:
                left.discard(src)
                if not left:
                    del partners[j]
    return out


def escape_bound(job: LegJob, legs: LegMatrix, space: RelaxedSpace | None = None) -> LegMatrix:
    """Raise unplanned detour pairs to their escape bounds (no leg planned).

    One flood from a source joint proves, for every partner, that each leg to it is at least
    ``2 R - |a b|`` long, ``R`` the radius the leg must leave the source's ball to get round
    the sheets (:meth:`~weldpath.environment.relaxed.RelaxedSpace.escape`,
    docs/lower-bound.md). ``legs.dist`` of those pairs becomes the larger of that and its
    previous lower bound, so everything that reads unplanned entries as lower bounds stays
    valid; the sequencer's estimates are never below it either. ``space``: the job's relaxed
    space if built already.

    The floods run in this process on :func:`flood_threads` threads (they release the GIL):
    each thread remembers the cell and face tests its floods ran for its next ones (and for
    the ellipse floods after them), which pays more than forked workers whose memos are lost
    (biw-closed at 300 welds, escape and ellipse floods together: 7.0 s in one thread,
    8.1-8.7 s on 2 forked workers). The bounds are the same on any number of threads: the
    floods' pairs are disjoint, and their results are applied in order."""
    space = space or relaxed_space(job)
    if space is None or not job.params.bound_escape:
        return legs
    t0 = time.perf_counter()
    plan = escape_pairs(legs)
    if not plan:
        return legs
    stops = zone_stops(job, legs)
    est_m = legs.estimate
    assert est_m is not None
    pts, dist = legs.points, legs.dist
    radius = job.params.escape_radius

    def flood(src: int, todo: list[int]) -> EscapeResult:
        s = dist[src, todo]
        cap = min(float(np.max(0.5 * (est_m[src, todo] + s))) + space.cell, radius)
        return space.escape(pts[src], stops[src], pts[todo], [stops[j] for j in todo], cap)

    raised = cells = 0
    floods = space.map(lambda item: flood(*item), plan.items(), flood_threads(job))
    for (src, todo), res in zip(plan.items(), floods, strict=True):
        cells += res.reached
        for j, b in zip(todo, res.bound, strict=True):
            if b > legs.dist[src, j] and not legs.exact[src, j]:
                legs.dist[src, j] = legs.dist[j, src] = float(b)
                raised += 1
    legs.stats.escape_floods = (legs.stats.escape_floods or 0) + len(plan)
    legs.stats.escape_raised = (legs.stats.escape_raised or 0) + raised
    legs.stats.escape_cells = (legs.stats.escape_cells or 0) + cells
    legs.stats.escape_time_s = (legs.stats.escape_time_s or 0.0) + time.perf_counter() - t0
    log.info(
        "escape bounds: %d floods raised %d pairs (%d cells, %.1f s)",
        len(plan),
        raised,
        cells,
        time.perf_counter() - t0,
    )
    return legs


#: Ellipse rounds: besides the 1-tree's unplanned pairs, each of their ends' next cheapest
#: unplanned pairs (by current bound) this many, so that the tree that replaces a raised pair
#: finds its replacement raised too (biw-closed at 300 welds from the escape bounds alone:
#: 12 rounds without look-ahead 11.6 % for 99 floods, 15 rounds with 3 10.0 % for 552).
ELLIPSE_AHEAD = 3
#: A pair is worth an ellipse flood when its estimate exceeds its bound by this much, mm.
ELLIPSE_WORTH = 10.0
#: The first cap of a pair without a leave value, as a multiple of the straight line, and the
#: largest cap, as a multiple of the estimate (what a leg there is likely to be).
ELLIPSE_FIRST = 2.0
ELLIPSE_EST = 1.2
#: Ellipse rounds before each bound round after the first: the pairs a new 1-tree rests on
#: are flooded (about 10 ms each) before the legs it still rests on are planned (about 60 ms).
ELLIPSE_BETWEEN = 2


@dataclass
class EllipseState:
    """What :func:`ellipse_bound` knows of its pairs between calls: how far each was flooded
    (``target``) and which are done (``final``: the flood settled or reached its largest cap)."""

    target: dict[Pair, float] = field(default_factory=dict)
    final: set[Pair] = field(default_factory=set)


def ellipse_bound(
    job: LegJob,
    legs: LegMatrix,
    bound_needs: Callable[[LegMatrix], dict[Pair, float]],
    space: RelaxedSpace | None = None,
    rounds: int | None = None,
    state: EllipseState | None = None,
) -> LegMatrix:
    """Raise the unplanned pairs the 1-tree rests on to their ellipse bounds, for
    ``job.params.bound_ellipse`` rounds (no leg is planned).

    One flood per pair proves that every leg between its ends is at least the bottleneck of
    ``|a x| + |x b|`` over the relaxed grid's chains between them
    (:meth:`~weldpath.environment.relaxed.RelaxedSpace.ellipse`, docs/lower-bound.md). Each
    pair is flooded to a little beyond its leave value (:data:`NEED_MARGIN`), :data:`GROWTH`
    times farther while the next 1-tree still rests on it, never beyond :data:`ELLIPSE_EST`
    times its estimate; with it, :data:`ELLIPSE_AHEAD` next cheapest unplanned pairs of each
    end. A choice of work only: every value written is a proven bound. ``space``: the job's
    relaxed space if built already; its floods run here (see :func:`escape_bound`).
    ``rounds``: instead of ``bound_ellipse``; ``state``: what earlier calls flooded (a call
    then goes on from there instead of flooding those pairs again)."""
    space = space or relaxed_space(job)
    rounds = job.params.bound_ellipse if rounds is None else rounds
    if space is None or rounds == 0 or legs.estimate is None:
        return legs
    t0 = time.perf_counter()
    stops = zone_stops(job, legs)
    est, pts, cell = legs.estimate, legs.points, space.cell
    state = state if state is not None else EllipseState()
    target, final = state.target, state.final
    floods = raised = cells = done = 0

    def goal(pair: Pair, need: float) -> float | None:
        """The cap of ``pair``'s flood (None: not worth one): a little past its need, or
        :data:`ELLIPSE_FIRST` times the straight line for a pair without one (a look-ahead
        pair), farther each time it is flooded again, at most :data:`ELLIPSE_EST` times its
        estimate."""
        i, j = pair
        s = float(np.linalg.norm(pts[i] - pts[j]))
        top = min(ELLIPSE_EST * float(est[i, j]) + 2.0 * cell, ELLIPSE_CAP)
        if pair in final or not est[i, j] > legs.dist[i, j] + ELLIPSE_WORTH or legs.exact[i, j]:
            return None
        first = NEED_MARGIN * need + cell if math.isfinite(need) else ELLIPSE_FIRST * s
        g = min(max(first, GROWTH * target.get(pair, 0.0)), top)
        if g <= target.get(pair, 0.0):  # (searched that far already)
            return None
        return g

    for _ in range(rounds):
        needs = bound_needs(legs)
        items: list[tuple[Pair, float]] = []
        for pair, need in needs.items():
            g = goal(pair, need)
            if g is not None:
                items.append((pair, g))
        have = {p for p, _ in items}
        open_ = ~legs.exact & np.isfinite(est) & (est > legs.dist + ELLIPSE_WORTH)
        for e in sorted({e for p in have for e in p}) if ELLIPSE_AHEAD > 0 else ():
            cand = np.flatnonzero(open_[e])
            added = 0
            for c in cand[np.argsort(legs.dist[e, cand], kind="stable")]:
                pair = (min(e, int(c)), max(e, int(c)))
                g = None if pair in have else goal(pair, math.nan)
                if g is None:
                    continue
                items.append((pair, g))
                have.add(pair)
                added += 1
                if added >= ELLIPSE_AHEAD:
                    break
        if not items:
            break
        done += 1

        def flood(item: tuple[Pair, float]) -> EllipseResult:
            (i, j), cap = item
            return space.ellipse(pts[i], stops[i], pts[j], stops[j], cap)

        # (the caps are fixed before the round's floods, which read nothing they write)
        for (pair, cap), r in zip(items, space.map(flood, items, flood_threads(job)), strict=True):
            i, j = pair
            b, settled, reached = r.bound, r.settled, r.reached
            target[pair] = cap
            cells += reached
            # (no flood at all: the ends' zones meet, the pair keeps its straight line)
            if settled or reached == 0 or cap >= min(ELLIPSE_EST * float(est[i, j]), ELLIPSE_CAP):
                final.add(pair)
            if b > legs.dist[i, j]:
                legs.dist[i, j] = legs.dist[j, i] = b
                raised += 1
        floods += len(items)
    legs.stats.ellipse_rounds = (legs.stats.ellipse_rounds or 0) + done
    legs.stats.ellipse_floods = (legs.stats.ellipse_floods or 0) + floods
    legs.stats.ellipse_raised = (legs.stats.ellipse_raised or 0) + raised
    legs.stats.ellipse_cells = (legs.stats.ellipse_cells or 0) + cells
    legs.stats.ellipse_time_s = (legs.stats.ellipse_time_s or 0.0) + time.perf_counter() - t0
    log.info(
        "ellipse bounds: %d rounds, %d floods raised %d pairs (%.1f s)",
        done,
        floods,
        raised,
        time.perf_counter() - t0,
    )
    return legs


def tighten_bound(
    job: LegJob,
    legs: LegMatrix,
    bound_pairs: Callable[[LegMatrix], list[Pair]],
    bound_needs: Callable[[LegMatrix], dict[Pair, float]] | None = None,
) -> LegMatrix:
    """Raise the unplanned pairs the 1-tree bound rests on to proven lower bounds (the escape
    floods, :func:`escape_bound`; the ellipse floods, :func:`ellipse_bound`; the relaxed
    searches, :func:`relax_bound`), then plan those it still rests on,
    ``job.params.bound_rounds`` times.

    An unplanned pair counts at its straight-line length; on a car body the cheapest such
    pairs are welds on the two sides of a sheet, metres apart for the torch, and the 1-tree
    takes exactly those. Planning them raises the bound to what the legs really cost; it stays
    a bound, since a planned length is never below a lower bound.
    """
    space = relaxed_space(job)  # (one for all three: its clear blocks and memos are shared)
    state = EllipseState()
    try:
        legs = escape_bound(job, legs, space)
        if bound_needs is not None:
            legs = ellipse_bound(job, legs, bound_needs, space, state=state)
        legs = relax_bound(job, legs, bound_pairs, bound_needs, space)
        for k in range(job.params.bound_rounds):
            if k and bound_needs is not None and ELLIPSE_BETWEEN and job.params.bound_ellipse:
                legs = ellipse_bound(job, legs, bound_needs, space, ELLIPSE_BETWEEN, state)
            pairs = bound_pairs(legs)
            if not pairs:
                break
            log.info("bound round %d: the bound rests on %d unplanned legs", k + 1, len(pairs))
            legs = job.more(legs, pairs, f"legs for the bound, round {k + 1}")
    finally:
        if space is not None:
            space.close()  # (its flooding threads)
    return legs
