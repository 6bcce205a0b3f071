"""Parameters of leg planning (:mod:`weldpath.legs`)."""

from __future__ import annotations

import os
from dataclasses import dataclass

from weldpath.errors import ParameterError
from weldpath.util.builder import check_types

LEG_MODES: tuple[str, ...] = ("auto", "all", "neighbours")


@dataclass(frozen=True)
class LegParams:
    """How the leg matrix is computed (none of these change a planned leg except
    ``straight_first``; ``mode``, ``neighbours`` and ``estimates`` change which legs are
    planned, and so possibly the order found).

    Attributes
    ----------
    straight_first
        Use the straight segment when it keeps the clearance, without running the planner.
        Turn it off to reproduce the paper, whose ACO/SO-ACO plan every leg on the grid.
    mode
        ``"all"``: every pair. ``"neighbours"``: lazy mode (:func:`weldpath.legs.refine_legs`).
        ``"auto"`` (default): lazy when the sequencer proves optimality (the lazy result is
        then the same optimum, usually from a small fraction of the legs) or from
        ``all_pairs_below`` joints on; all pairs otherwise.
    neighbours
        Lazy mode: exact legs planned up front to this many nearest joints of each joint
        (nearest by the collision-aware estimate when there is one, else by straight line).
    all_pairs_below
        ``auto`` switches to the lazy mode from this many joints on (default 60: all pairs of
        60 joints are 1,770 legs; on a car body a leg across the body is a detour of metres).
    max_rounds
        Lazy mode: give up refining after this many sequence/plan rounds.
    explore_rounds
        Lazy mode with estimates: after this many rounds the sequencer may only use planned
        legs (default 6). Estimates are close to the planned lengths, so without this limit a
        heuristic sequencer keeps trading a planned leg for an unplanned one a little shorter
        on paper: on 3,880 car-body welds more than 40 rounds of 4 legs each. The previous
        order is then fully planned, so one more round always settles. When the route is
        sought again on the bound's legs, it gets this many exploring rounds again.
    bound_rounds
        Lazy mode, when the order is not proven optimal: rounds of planning the unplanned legs
        the 1-tree lower bound rests on before it is reported (default 8; 0 = report the bound
        on straight lines as it is), each after a round of ellipse floods on the pairs the new
        1-tree rests on. See :func:`weldpath.legs.lazy.tighten_bound`. On biw-closed at 300
        welds (library, 2 workers) 8 rounds give a gap of 4.8 % where 2 gave 9.3 %, for about
        9 s more; the route too is shorter (29,300 mm instead of 29,984), since the order is
        sought again on the bound's legs (BENCHMARKS.md, "Scale: the harder body").
    bound_tour
        The bound rounds also plan the unplanned legs of the best order found on the matrix
        of lower bounds, not only those of the 1-tree (default True;
        :meth:`weldpath.pipeline.solver.Solver.bound_pairs`).
    bound_relaxed
        Lazy mode, when the order is not proven optimal: rounds of raising the unplanned pairs
        the 1-tree rests on to their proven lower bounds from the relaxed grid
        (:mod:`weldpath.environment.relaxed`, docs/lower-bound.md) before any leg is planned
        for the bound (0 = off, the default: on biw at 300 welds 8 rounds raised 5 pairs and
        moved the gap from 11.0 % to 10.9 % for about 15 s; docs/lower-bound.md). No leg is
        planned in these rounds; try 8 on bodies with long closed panels.
    bound_escape
        Lazy mode, when the order is not proven optimal: before the bound rounds, raise the
        unplanned pairs whose coarse estimate shows a detour round a sheet to their escape
        bounds (:func:`weldpath.legs.lazy.escape_bound`, docs/lower-bound.md), one flood of
        the relaxed grid per source joint, no leg planned (default on).
    bound_ellipse
        Lazy mode, when the order is not proven optimal: after the escape floods and before
        the bound rounds, rounds of raising the unplanned pairs the 1-tree rests on (and the
        next cheapest unplanned pairs of their ends) to their ellipse bounds, one flood of the
        relaxed grid per pair keyed by ``|a x| + |x b|`` (:func:`weldpath.legs.lazy.ellipse_bound`,
        docs/lower-bound.md), no leg planned (default 2; 0 = off; two more run before every
        bound round after the first, see ``bound_rounds``).
    escape_radius
        The largest escape radius a flood proves, mm; its bounds reach about twice it. The
        work grows with its cube: on biw-closed at 300 welds 400 mm (default) gave a gap of
        13.0 % for 18 s of floods in one process, 600 mm 12.6 % for 42 s (before the floods
        shared a memo of their cell tests).
    estimates
        Lazy mode with a sequencer that does not prove optimality: sequence unplanned pairs on
        the coarse level's collision-aware estimate (:mod:`weldpath.legs.estimate`) instead of
        the straight line (default True). Bounds always use the straight line.
    cache
        Read and write the on-disk leg cache.
    cache_dir
        Cache folder; default ``$WELDPATH_CACHE/legs`` or ``~/.cache/weldpath/legs``.
    workers
        Worker processes; ``None`` = CPU count, 1 = in this process.
    batch_size
        Legs per task; ``None`` picks about four batches per worker (at most 256 legs).
    serial_below
        Plan in this process when fewer legs than this are left to plan (default 8: a bound
        round plans 10-20 detour legs of about 60 ms each, worth the workers; forking them
        costs about 15 ms).
    """

    straight_first: bool = True
    mode: str = "auto"
    neighbours: int = 3
    all_pairs_below: int = 60
    max_rounds: int = 100
    explore_rounds: int = 6
    bound_rounds: int = 8
    bound_tour: bool = True
    bound_relaxed: int = 0
    bound_escape: bool = True
    bound_ellipse: int = 2
    escape_radius: float = 400.0
    estimates: bool = True
    cache: bool = True
    cache_dir: str | os.PathLike[str] | None = None
    workers: int | None = None
    batch_size: int | None = None
    serial_below: int = 8

    def __post_init__(self) -> None:
        check_types(self)
        if self.mode not in LEG_MODES:
            raise ParameterError(
                f"legs mode must be one of {', '.join(LEG_MODES)}, got {self.mode!r}"
            )
        if (
            self.neighbours < 1
            or self.all_pairs_below < 2
            or self.max_rounds < 1
            or self.explore_rounds < 1
            or self.bound_rounds < 0
            or self.bound_relaxed < 0
            or self.bound_ellipse < 0
            or not self.escape_radius > 0
        ):
            raise ParameterError(
                "legs: neighbours >= 1, all_pairs_below >= 2, max_rounds >= 1, "
                "explore_rounds >= 1, bound_rounds >= 0, bound_relaxed >= 0, bound_ellipse >= 0, "
                "escape_radius > 0"
            )
        if self.workers is not None and self.workers < 1:
            raise ParameterError(f"workers must be >= 1, got {self.workers}")
        if self.batch_size is not None and self.batch_size < 1:
            raise ParameterError(f"batch_size must be >= 1, got {self.batch_size}")

    def lazy(self, n: int, exact: bool = False) -> bool:
        """True if ``n`` joints are planned in the lazy neighbours mode; ``exact``: the
        sequencer will prove its order optimal."""
        return self.mode == "neighbours" or (
            self.mode == "auto" and (exact or n >= self.all_pairs_below)
        )
