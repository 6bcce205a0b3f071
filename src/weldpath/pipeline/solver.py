"""Sequencing a route over a leg matrix: the order, its bound, and the lazy rounds around them.

:class:`Solver` builds the route's problem from the legs (:mod:`weldpath.pipeline.route`) and
runs the chosen sequencer; everything it hands out is in route lengths. :func:`sequence` and
:func:`prove` are the pipeline's sequence and bound stages.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from weldpath.errors import NoPathError
from weldpath.legs.lazy import refine_legs, tighten_bound
from weldpath.legs.matrix import LegMatrix, Pair
from weldpath.legs.planning import LegJob
from weldpath.pipeline.route import Route, route_problem, start_offset, true_result
from weldpath.sequencing.base import SequenceProblem, SequenceResult, missing_legs

log = logging.getLogger(__name__)

if TYPE_CHECKING:
    from weldpath.pipeline.config import PlanParams


def proves_optimality(p: PlanParams, nodes: int) -> bool:
    """Will the chosen sequencer prove its order optimal on ``nodes`` nodes?"""
    from weldpath.sequencing.registry import SEQUENCERS

    if SEQUENCERS[p.sequencer].exact:
        return True
    return p.sequencer == "auto" and nodes <= getattr(p.sequencer_params, "max_exact", 0)


class Solver:
    """Builds the route's sequencing problem from a leg matrix and runs the chosen sequencer.

    Problems, results and bounds it returns are in route lengths (the start surcharge of
    :func:`~weldpath.pipeline.route.start_offset` stays inside ``__call__``)."""

    def __init__(self, route: Route, p: PlanParams, seed: int, lower_bounds: bool = True) -> None:
        self.route, self.p, self.seed = route, p, seed
        self.lower_bounds = lower_bounds  #: sequence unplanned pairs on their lower bounds
        self.time_s = 0.0
        self.rounds = 0
        self.last: tuple[SequenceProblem, SequenceResult] | None = None

    def view(self, legs: LegMatrix) -> LegMatrix:
        """The matrix the objective is measured on (lengths here; times in a subclass)."""
        return legs

    def problem(
        self, legs: LegMatrix, bounds: bool = False, settle: bool = False
    ) -> SequenceProblem:
        """The route's problem on ``legs``; ``bounds``: on the matrix of lower bounds (planned
        lengths, straight lines elsewhere) that plan bounds are computed on; ``settle``: on
        planned legs only (see ``LegParams.explore_rounds``)."""
        v = self.view(legs)
        d = v.dist if bounds else v.sequencing_matrix(self.lower_bounds, settle)
        return route_problem(self.route, d, self.p.closed)

    def _solve(self, problem: SequenceProblem) -> tuple[SequenceProblem, SequenceResult]:
        """Run the chosen sequencer on ``problem``, from the last order when there is one of
        its size (returns the problem with that start)."""
        from weldpath.sequencing.registry import solve_sequence

        if self.last is not None and self.last[0].n == problem.n:
            problem = dataclasses.replace(problem, initial=tuple(self.last[1].order))
        rng = np.random.default_rng(self.seed)
        return problem, solve_sequence(
            problem, self.p.sequencer, self.p.sequencer_params, rng, allow_missing=True
        )

    def __call__(self, legs: LegMatrix) -> tuple[SequenceProblem, SequenceResult]:
        """Sequence on ``legs``; from the second call on, starting from the last order."""
        v = self.view(legs)
        settle = not self.lower_bounds and self.rounds >= self.p.legs.explore_rounds
        t0 = time.perf_counter()
        offset = start_offset(self.route, v.sequencing_matrix(self.lower_bounds))
        for planned_only in (True, False) if settle else (False,):
            d = v.sequencing_matrix(self.lower_bounds, planned_only)
            problem = route_problem(self.route, d, self.p.closed, offset)
            problem, result = self._solve(problem)
            if not result.stats.get("missing_legs"):  # (settling failed: explore once more)
                break
        self.time_s += time.perf_counter() - t0
        self.rounds += 1
        if offset:
            problem = route_problem(self.route, d, self.p.closed)
            result = true_result(result, offset)
        self.last = (problem, result)
        return problem, result

    def used_pairs(self, legs: LegMatrix) -> list[Pair]:
        """Lazy mode: the point pairs of the order found on ``legs``."""
        return order_pairs(*self(legs))

    def bound(self, legs: LegMatrix, result: SequenceResult) -> tuple[float, bool]:
        """(lower bound, proven optimal) of the route over ``legs``: the optimum when the
        sequencer proved it on the matrix of lower bounds, else the 1-tree bound of that matrix
        (exact DP for small problems, which may prove it too). Estimates and capped legs never
        enter it: unplanned and capped pairs count at their straight-line length, avoided ones
        at their planned length (the sequencer's optimum without them bounds nothing)."""
        same = self.lower_bounds and not legs.capped and not legs.avoid
        if same and result.optimal and math.isfinite(result.length):
            return result.length, True
        from weldpath.sequencing.bound import lower_bound

        lb = lower_bound(self.problem(legs, bounds=True))
        proven = lb.optimal and math.isclose(lb.value, result.length, rel_tol=1e-9)
        return max(float(lb.value), 0.0), proven

    def bound_pairs(self, legs: LegMatrix, iterations: int = 100) -> list[Pair]:
        """The unplanned pairs (``i < j``) that the 1-tree bound on ``legs`` rests on: their
        straight-line lengths are what keeps the bound low (``LegParams.bound_rounds``).

        With ``LegParams.bound_tour`` also those of the best order found on the matrix of
        lower bounds: the crossings an order must make, which the 1-tree (one edge into a
        cluster where an order needs two) undercounts. On biw-closed at 300 welds, 2 rounds
        with them gave a gap of 9.5 % against 10.4 % without (4 rounds without: 9.9 %, for
        about the same time)."""
        from weldpath.sequencing.bound import lower_bound

        if legs.n <= 12:  # the bound is the exact DP there: no tree to tighten
            return []
        problem = self.problem(legs, bounds=True)
        lb = lower_bound(problem, method="1-tree", iterations=iterations)
        pairs = legs.unplanned((int(a), int(b)) for a, b in lb.edges)
        if not self.p.legs.bound_tour:
            return pairs
        return sorted(set(pairs) | set(legs.unplanned(order_pairs(*self._solve(problem)))))

    def bound_needs(self, legs: LegMatrix, iterations: int = 100) -> dict[Pair, float]:
        """:meth:`bound_pairs` with, for each, the length the pair must be proven to exceed for
        the 1-tree to leave it (:func:`~weldpath.sequencing.bound.leave_values`; ``nan`` when
        not known): what a search for a better lower bound on it needs to reach."""
        from weldpath.sequencing.bound import leave_values, lower_bound

        if legs.n <= 12:
            return {}
        lb = lower_bound(self.problem(legs, bounds=True), method="1-tree", iterations=iterations)
        pairs = legs.unplanned((int(a), int(b)) for a, b in lb.edges)
        if not pairs:
            return {}
        need = leave_values(lb, np.array(pairs, dtype=np.int64))
        return {p: float(v) for p, v in zip(pairs, need, strict=True)}


def order_pairs(problem: SequenceProblem, result: SequenceResult) -> list[Pair]:
    """The node pairs ``result``'s order runs through (back to the start when closed)."""
    nodes = list(result.order)
    if problem.closed and nodes:
        nodes.append(nodes[0])
    return list(itertools.pairwise(nodes))


def check_reachable(problem: SequenceProblem, result: SequenceResult, legs: LegMatrix) -> None:
    """Raise :class:`NoPathError` if the order needs a leg without a collision-free path."""
    used = missing_legs(problem, result.order)
    if not used:
        return
    pairs = legs.missing_pairs()
    listed = ", ".join(f"{a}-{b}" for a, b in pairs[:20]) + (" ..." if len(pairs) > 20 else "")
    capped = (
        f" ({len(legs.capped)} of them because the planner's search budget ran out: "
        "raise its max_expansions)"
        if legs.capped
        else ""
    )
    raise NoPathError(
        f"no collision-free path for {len(pairs)} joint pair(s) ({listed}){capped} and no weld "
        f"order avoids them (the best order still needs "
        f"{', '.join(f'{a}-{b}' for a, b in used)}); "
        "check those joints, lower the clearance or use a finer cell",
        pairs=pairs,
    )


def sequence(
    job: LegJob, legs: LegMatrix, solve: Solver, lazy: bool
) -> tuple[LegMatrix, SequenceProblem, SequenceResult]:
    """The sequence stage: the order over ``legs`` (in lazy mode after planning the legs it
    uses until it uses only planned ones); raises :class:`NoPathError` if it needs a leg
    without a path."""
    if lazy:
        legs = refine_legs(job, legs, solve.used_pairs)
    # refine_legs stops after a round that planned nothing: its last solve is on these legs
    problem, result = solve.last if lazy and solve.last else solve(legs)
    check_reachable(problem, result, legs)
    return legs, problem, result


def prove(
    job: LegJob,
    legs: LegMatrix,
    solve: Solver,
    problem: SequenceProblem,
    result: SequenceResult,
    lazy: bool,
) -> tuple[LegMatrix, SequenceProblem, SequenceResult, float, bool]:
    """The bound stage: (legs, problem, order, lower bound, proven optimal).

    In lazy mode without a proof it first plans the legs the bound rests on
    (:func:`~weldpath.legs.lazy.tighten_bound`). Those legs are real legs too: when it planned
    some, the order is sought once more on the larger matrix (lazy rounds again, from the
    last order) and kept when it is shorter. On biw-closed at 300 welds the legs of 40 bound
    rounds shortened the route by 1.4 % (BENCHMARKS.md, "Where the gap is")."""
    if lazy and not result.optimal:
        before = int(legs.exact.sum())
        legs = tighten_bound(job, legs, solve.bound_pairs, solve.bound_needs)
        if int(legs.exact.sum()) > before:
            solve.rounds = 0  # (explore again: the estimates may now lead to legs not tried)
            legs, p2, r2 = sequence(job, legs, solve, lazy)
            if r2.length < result.length - 1e-9:
                log.info("route after the bound's legs: %.1f (was %.1f)", r2.length, result.length)
                problem, result = p2, r2
    bound, optimal = solve.bound(legs, result)
    return legs, problem, result, bound, optimal
